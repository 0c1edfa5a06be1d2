"""``hepsmooth warmup``: compile (or load) every kernel once, at install time."""

from __future__ import annotations

import argparse
import os

NAME = "warmup"
HELP = "Compile every kernel into numba's cache now, so the first real job does not wait."
#: ``--target`` choices; ``host`` is the default (the install step: the fastest kernels).
TARGETS = ("host", "portable")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", action="store_true", help="print only the total")
    p.add_argument(
        "--target",
        choices=TARGETS,
        default="host",
        help="CPU to compile for: this host (default; later runs on this machine then use "
        "these kernels) or the portable x86-64-v3 of the shipped kernels",
    )


def run(args: argparse.Namespace) -> int:
    import sys

    from ...kernels import bundle

    os.environ[bundle.TARGET_ENV] = args.target  # before the kernels are imported
    from ...kernels import jit
    from ...mesh.warmup import warm_up

    wanted = "host" if args.target == "host" else bundle.PORTABLE_CPU
    if jit.TARGET != wanted:
        print(f"hepsmooth warmup: the kernels compile for {jit.TARGET} in this process, "
              f"not {wanted} (NUMBA_CPU_NAME, the CPU, or numba code run earlier)",
              file=sys.stderr)  # fmt: skip

    def step(name: str, seconds: float) -> None:
        if not args.quiet:
            print(f"  {name:<28} {seconds:6.1f} s")

    seconds = warm_up(step)
    if jit.TARGET == "host" and args.target == "host":
        bundle.mark_host_kernels()  # later runs on this machine choose these kernels
    print(f"kernels for {jit.TARGET} compiled or loaded in {seconds:.1f} s; "
          "later runs load them from the cache")  # fmt: skip
    return 0
