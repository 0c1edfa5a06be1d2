"""The ``hepsmooth`` command line: a thin shell over the public API.

This module builds the parser from the sub-commands (:mod:`~hepsmooth.cli.commands`, one
module each: ``add_arguments(parser)``, ``run(args)``) and runs one, deciding how its
errors and signals end; :mod:`~hepsmooth.cli.common` holds what the commands share at run
time, :mod:`~hepsmooth.cli.options` the options several take,
:mod:`~hepsmooth.cli.text` and :mod:`~hepsmooth.cli.records` format what they print.

Argument parsing only imports the standard library; numpy/numba (and VTK) are
imported inside the sub-command that needs them, so ``hepsmooth --help`` is
instant. User errors (bad arguments, missing/corrupt/unsupported files,
invalid meshes: :class:`~.common.UserError`, the library's
:class:`~hepsmooth.errors.InputError` and its element checks, ``OSError``) print one line
to stderr and exit with status 2; any other exception is a bug: one line saying so, exit
status 1 (``--debug`` or ``HEPSMOOTH_DEBUG=1``: with its traceback). A cell failing a
``--require`` bound (``quality``, ``smooth``) ends with status 4 after the whole report.
Outputs are written atomically, so a failed command never leaves a partial file.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import warnings
from collections.abc import Sequence

from . import signals
from .commands import COMMANDS
from .common import EXIT_INTERNAL_ERROR, EXIT_USER_ERROR, UserError, end_compile_notice

__all__ = [
    "EXIT_INTERNAL_ERROR",
    "EXIT_USER_ERROR",
    "UserError",
    "as_typed",
    "build_parser",
    "main",
]


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``hepsmooth`` and its sub-commands."""
    parser = argparse.ArgumentParser(
        prog="hepsmooth",
        description="Regularize and smooth finite elements with GETMe (heptahedra and more).",
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    parser.add_argument(
        "--debug",
        action="store_true",
        help="show the traceback of an error (also HEPSMOOTH_DEBUG=1); without it an"
        " internal error is one line",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        p = sub.add_parser(command.NAME, help=command.HELP, description=command.HELP)
        p.set_defaults(run=command.run, subparser=p)
        # Also after the command; SUPPRESS keeps ``hepsmooth --debug CMD`` from being reset.
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="on an internal error, show the traceback")  # fmt: skip
        command.add_arguments(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``hepsmooth`` with the arguments ``argv`` (default ``sys.argv[1:]``); returns the
    exit status. Parsing errors exit through argparse (status 2)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        from .. import __version__

        print(__version__)
        return 0
    if args.command is None:
        parser.print_help()
        return EXIT_USER_ERROR
    restore_signals = signals.install()
    show_warning = warnings.showwarning
    _one_line_warnings(args.command)
    try:
        code = args.run(args)
        signals.check()  # a signal whose exception C code swallowed, and that went on
        return code
    except BrokenPipeError:
        # The reader went away (``hepsmooth info x | head``): not an error. Point stdout
        # at devnull so that Python's exit flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        return signals.stopped(args.command, signal.SIGINT)
    except signals.Terminated:
        return signals.stopped(args.command, signal.SIGTERM)
    except Exception as exc:
        if signals.stopped_by is not None:  # the signal's exception was lost in a C callback
            return signals.stopped(args.command, signals.stopped_by)
        return _failed(args, exc)
    finally:
        end_compile_notice()
        warnings.showwarning = show_warning
        restore_signals()


def _one_line_warnings(command: str) -> None:
    """Show warnings as ``hepsmooth CMD: warning: ...`` lines (no source line, no class)."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = str(message).strip().splitlines()[0] if str(message).strip() else category.__name__
        print(f"hepsmooth {command}: warning: {text}", file=sys.stderr)

    warnings.showwarning = show


def _debug(args: argparse.Namespace) -> bool:
    """``--debug`` (before or after the command) or ``HEPSMOOTH_DEBUG`` set and not 0."""
    env = os.environ.get("HEPSMOOTH_DEBUG", "")
    return bool(getattr(args, "debug", False)) or env not in ("", "0")


def _is_input_error(exc: BaseException) -> bool:
    """The CLI's own errors, the library's input errors and element checks (by where they
    were raised), and the operating system's file errors; everything else is a bug."""
    from ..errors import from_validation

    return isinstance(exc, (UserError, OSError)) or from_validation(exc)


def _failed(args: argparse.Namespace, exc: Exception) -> int:
    """Report ``exc`` in one line: an input error (status 2) or an internal one (status 1);
    with ``--debug`` its traceback first."""
    debug = _debug(args)
    if debug:
        import traceback

        traceback.print_exception(type(exc), exc, exc.__traceback__)
    text = str(exc).strip()
    message = text.splitlines()[0] if text else type(exc).__name__
    if _is_input_error(exc):
        if not isinstance(exc, UserError):  # the library names its keywords, not options
            message = as_typed(message, _options(args.subparser))
        print(f"hepsmooth {args.command}: error: {message}", file=sys.stderr)
        return EXIT_USER_ERROR
    how = "" if debug else "; rerun with --debug (or HEPSMOOTH_DEBUG=1) for the traceback"
    print(f"hepsmooth {args.command}: internal error (a bug in hepsmooth, please report it):"
          f" {type(exc).__name__}: {message}{how}", file=sys.stderr)  # fmt: skip
    return EXIT_INTERNAL_ERROR


def _options(p: argparse.ArgumentParser) -> dict[str, str]:
    """Keyword name -> option of the command's options named after their keyword
    (``max_iter`` -> ``--max-iter``; not ``binary`` -> ``--ascii``)."""
    out = {}
    for action in p._actions:  # argparse has no public list of a parser's options
        option = "--" + action.dest.replace("_", "-")
        if option in action.option_strings:
            out[action.dest] = option
    return out


_KEYWORD = re.compile(r"(?<![\w'\"-])[a-z]+(?:_[a-z]+)+(?![\w'\"(-])")
_LEADING = re.compile(r"^([a-z]+(?:_[a-z]+)*)(=|\s)")
_UNUSED = re.compile(r"(does not use )([a-z_]+(?:, [a-z_]+)*)")


def as_typed(message: str, options: dict[str, str]) -> str:
    """``message`` with the library's keyword names as the options the user typed: a name
    with an underscore wherever it stands (``max_iter`` -> ``--max-iter``), a plain one
    where it starts the message (``sigma must be``, ``regions='x' is``) or is listed as
    unused (``does not use sigma``); words that are no option of the command stay."""

    def typed(name: str) -> str:
        return options.get(name, name)

    message = _KEYWORD.sub(lambda m: typed(m[0]), message)
    message = _UNUSED.sub(lambda m: m[1] + ", ".join(map(typed, m[2].split(", "))), message)
    m = _LEADING.match(message)
    if m and m[1] in options:  # "regions='x' is" -> "--regions 'x' is"
        message = f"{options[m[1]]} {message[m.end() :]}"
    return message
