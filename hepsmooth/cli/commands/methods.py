"""``hepsmooth methods``: the method table."""

from __future__ import annotations

import argparse

from ...methods import METHODS

NAME = "methods"
HELP = "List the transformations and mesh smoothers: what each does, its equation, default σ."


def add_arguments(p: argparse.ArgumentParser) -> None:
    """No options."""


def run(args: argparse.Namespace) -> int:
    width = max(len(m) for m in METHODS)
    for m in METHODS.values():
        sigma = "-" if m.sigma is None else f"{m.sigma:g}"
        print(f"{m.name:<{width}}  {m.kind:<14} σ {sigma:<4} {m.defined_in:<17} {m.title}")
    return 0
