"""The ``hepsmooth`` command line: a thin shell over the public API.

:mod:`~hepsmooth.cli.app` parses arguments and runs the sub-commands,
:mod:`~hepsmooth.cli.text` formats what they print.
"""

from .app import build_parser, main

__all__ = ["build_parser", "main"]
