"""TRACE: the application (perception, scenes, evaluation, command line)."""

__version__ = "0.1.0"
