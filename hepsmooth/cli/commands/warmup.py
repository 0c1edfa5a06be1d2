"""``hepsmooth warmup``: compile (or load) every kernel once, at install time."""

from __future__ import annotations

import argparse

NAME = "warmup"
HELP = "Compile every kernel into numba's cache now, so the first real job does not wait."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", action="store_true", help="print only the total")


def run(args: argparse.Namespace) -> int:
    from ...mesh.warmup import warm_up

    def step(name: str, seconds: float) -> None:
        if not args.quiet:
            print(f"  {name:<28} {seconds:6.1f} s")

    seconds = warm_up(step)
    print(f"kernels compiled or loaded in {seconds:.1f} s; later runs load them from the cache")
    return 0
