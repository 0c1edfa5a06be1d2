"""The former home of the command line, kept for the code that imports it from here:
see :mod:`hepsmooth.cli` (the entry point) and :mod:`hepsmooth.cli.commands`."""

import sys

from . import as_typed, build_parser, main
from .common import (
    EXIT_INTERNAL_ERROR,
    EXIT_REQUIREMENT_FAILED,
    EXIT_STILL_INVALID,
    EXIT_USER_ERROR,
    UserError,
)

__all__ = [
    "EXIT_INTERNAL_ERROR",
    "EXIT_REQUIREMENT_FAILED",
    "EXIT_STILL_INVALID",
    "EXIT_USER_ERROR",
    "UserError",
    "as_typed",
    "build_parser",
    "main",
]

if __name__ == "__main__":
    sys.exit(main())
