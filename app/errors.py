"""Domain exceptions: each carries a message a user can act on; the CLI prints it as one line."""


class TraceError(Exception):
    """Base class of every error TRACE reports to a user."""


class InputImageError(TraceError):
    """The input image is missing, unreadable, or not something TRACE can trace."""


class ConfigError(TraceError):
    """A configuration file is missing, malformed, or holds an invalid value."""


class GroundTruthError(TraceError):
    """A scene ground-truth or traces file does not follow CONTRACTS.md."""
