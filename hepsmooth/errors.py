"""The base class of the errors in the caller's input, and the wrapper that makes them.

An :class:`InputError` says the input is at fault: an argument out of range, a file that
cannot be read or written, a mesh that cannot be smoothed. It is a ``ValueError`` (and
:class:`InputTypeError` also a ``TypeError``), so code that catches those keeps working;
the command line reports these as one line (exit 2) and every other exception as an
internal error (exit 1). Validation code outside this package's reach (the element
layer's ``as_count``, ``as_choice``, …, which raise plain ``ValueError``/``TypeError``)
is called inside :func:`input_checks`, which judges an error by where it was raised.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


class InputError(ValueError):
    """Bad input: an argument, a file or a mesh that hepsmooth cannot take.

    A ``ValueError``; the command line reports it as one line and exits with status 2.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> issubclass(hs.InputError, ValueError)
    True
    >>> hs.honeycomb(2, 2, 1, edge=-1.0)
    Traceback (most recent call last):
        ...
    hepsmooth.errors.InputError: edge must be a positive length, got -1.0
    """


class InputTypeError(InputError, TypeError):
    """Bad input of the wrong type (a ``TypeError`` too, as the check raised it)."""


@contextlib.contextmanager
def input_checks() -> Iterator[None]:
    """Turn the ``ValueError``/``TypeError`` raised inside into :class:`InputError` /
    :class:`InputTypeError` with the same message. Wrap input validation only: an error
    raised there is the input's fault, the same exception type raised elsewhere a bug."""
    try:
        yield
    except InputError:
        raise
    except TypeError as exc:
        raise InputTypeError(*exc.args) from exc
    except ValueError as exc:
        raise InputError(*exc.args) from exc


#: Modules whose every ``ValueError``/``TypeError`` is an input check's (see
#: :func:`from_validation`): the element layer's argument validation.
VALIDATION_MODULES = ("hepsmooth.elements.validation",)


def from_validation(exc: BaseException) -> bool:
    """Whether ``exc`` is an :class:`InputError`, or a ``ValueError``/``TypeError`` raised
    in one of :data:`VALIDATION_MODULES`: judged by the innermost hepsmooth frame of its
    traceback (NumPy's frames below it are the check's tools), not by its type, since the
    same ``ValueError`` from anywhere else is a bug."""
    if isinstance(exc, InputError):
        return True
    if not isinstance(exc, (ValueError, TypeError)):
        return False
    tb, module = exc.__traceback__, None
    while tb is not None:
        name = tb.tb_frame.f_globals.get("__name__", "")
        if name == "hepsmooth" or name.startswith("hepsmooth."):
            module = name
        tb = tb.tb_next
    return module in VALIDATION_MODULES
