"""TRACE's one entry point: ``python run.py [subcommand] ...`` (``--help`` lists them)."""

import sys

from app.cli import main

if __name__ == "__main__":
    sys.exit(main())
