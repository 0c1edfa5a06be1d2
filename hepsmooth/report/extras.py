"""The optional ``[plot]`` extra: matplotlib and pyvista, imported only where a picture is made."""

from __future__ import annotations

import importlib
from types import ModuleType

#: What to install for pictures and reports.
PLOT_EXTRA = "pip install 'hepsmooth[plot]'"


class MissingExtraError(ImportError):
    """A package of the ``[plot]`` extra is not installed (the message says what to install)."""


def require(module: str, what: str) -> ModuleType:
    """Import ``module`` (``"pyvista"``, ``"matplotlib"``) or raise :class:`MissingExtraError`
    naming the extra that provides it; ``what`` is the feature that needs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(
            f"{what} needs {module}, which is not installed: {PLOT_EXTRA}"
        ) from None


def require_plot(what: str) -> None:
    """Check both packages of the extra at once (before long work that ends in a report)."""
    for module in ("matplotlib", "pyvista"):
        require(module, what)
