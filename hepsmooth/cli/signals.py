"""SIGTERM and SIGINT during a command: one line, exit 143 / 130, no partial output.

The handler raises (``Terminated`` / ``KeyboardInterrupt``) so that the atomic writers
delete their temporary files (a plain SIGTERM left a hidden partial ``.out.vtu.*.tmp.vtu``
behind). A signal can land anywhere, also inside a callback from C that cannot pass the
exception on (llvmlite's object cache while numba compiles, ``weakref.finalize`` at
exit): Python then prints "Exception ignored …" with a traceback, and the C code either
fails with an error of its own or goes on as if nothing happened. So the handler first
records the signal; while it is set those "ignored" reports are dropped, whatever the
command raises is reported as the signal, and :func:`check` — called where a command
reports progress and before it writes — raises it again (docs/decisions.md).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable


class Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that partial outputs are removed."""


#: The signal that stopped the command (set by the handler before it raises), or None.
stopped_by: int | None = None


def _raise(signum: int) -> None:
    raise KeyboardInterrupt if signum == signal.SIGINT else Terminated


def check() -> None:
    """Raise the recorded signal's exception (a safe point: the first raise may have been
    swallowed by C code that went on)."""
    if stopped_by is not None:
        _raise(stopped_by)


def install() -> Callable[[], None]:
    """Install the handlers for one command; returns the function that restores the
    previous ones (after the command a signal takes the default action: the output is
    complete by then)."""
    global stopped_by
    stopped_by = None

    def handler(signum, frame) -> None:
        global stopped_by
        stopped_by = signum
        _raise(signum)

    default_hook = sys.unraisablehook

    def unraisable(info) -> None:
        if stopped_by is None:
            default_hook(info)

    previous = {n: signal.getsignal(n) for n in (signal.SIGTERM, signal.SIGINT)}
    sys.unraisablehook = unraisable
    signal.signal(signal.SIGTERM, handler)
    if previous[signal.SIGINT] is signal.default_int_handler:  # not if ignored
        signal.signal(signal.SIGINT, handler)

    def restore() -> None:
        if stopped_by is None:  # stopped: exit-time reports (atexit, finalizers) stay dropped
            sys.unraisablehook = default_hook
        for n, h in previous.items():
            signal.signal(n, h)

    return restore


def stopped(command: str, signum: int) -> int:
    """The one line and exit status of a command stopped by ``signum``."""
    if signum == signal.SIGINT:
        print(f"hepsmooth {command}: interrupted", file=sys.stderr)
        return 130
    print(f"hepsmooth {command}: terminated", file=sys.stderr)
    return 143
