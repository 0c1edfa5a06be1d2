"""Building blocks of the comparison report (``benchmarks/compare.py``).

A measurement function returns a :class:`Section`: markdown lines, the issue
goals it measured (:class:`Goal`) and the figures it drew. ``compare.py`` puts
the sections together into ``docs/benchmarks.md``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field


@dataclass
class Goal:
    """One goal of the issue: ``measured <op> bound`` (``op``: ``"<="`` or ``">="``)."""

    name: str
    measured: float | None
    op: str
    bound: float
    detail: str = ""

    @property
    def met(self) -> bool | None:
        """True/False, or None when not measured (e.g. a peer is not installed)."""
        if self.measured is None or math.isnan(self.measured):
            return None
        return self.measured <= self.bound if self.op == "<=" else self.measured >= self.bound

    @property
    def verdict(self) -> str:
        return {None: "not measured", True: "met", False: "**not met**"}[self.met]


@dataclass
class Section:
    """A titled part of the report."""

    title: str
    lines: list[str] = field(default_factory=list)
    goals: list[Goal] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)

    def markdown(self) -> list[str]:
        return [f"## {self.title}", "", *self.lines, ""]


def table(header: Sequence[str], rows: Sequence[Sequence[object]], align: str = "") -> list[str]:
    """A markdown table; ``align``: one character per column, ``l`` or ``r`` (default ``l``)."""
    align = align.ljust(len(header), "l")
    rule = ["---:" if a == "r" else "---" for a in align]
    return [
        "| " + " | ".join(header) + " |",
        "| " + " | ".join(rule) + " |",
        *("| " + " | ".join(str(c) for c in row) + " |" for row in rows),
    ]


def emit(text: str, output: str | None) -> None:
    """``text`` into the file ``output`` (UTF-8), or onto stdout when it is None."""
    if output:
        with open(output, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        print(text, end="")


def fmt(x: float | None, digits: int = 2) -> str:
    """``x`` with ``digits`` decimals, ``—`` for None/NaN."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return f"{x:.{digits}f}"


def ratio_text(x: float | None) -> str:
    """A ratio as ``12.3`` (>= 1) or ``1/4.2`` (< 1), ``—`` when missing."""
    if x is None or math.isnan(x) or x <= 0:
        return "—"
    return f"{x:.1f}" if x >= 1 else f"1/{1 / x:.1f}"


def timed(fn: Callable[[], object]) -> tuple[object, float]:
    """``(fn(), wall seconds)``."""
    t0 = time.perf_counter()
    result = fn()
    return result, time.perf_counter() - t0


def section_main(make: Callable[..., Section], doc: str, argv: Sequence[str] | None = None) -> int:
    """The command line of a section script: ``--quick``, ``--threads``; prints the markdown
    and the goals, the time on stderr."""
    import argparse
    import sys

    import numba
    import workloads

    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small inputs (checks the script)")
    p.add_argument("--threads", type=int, default=2, help="numba threads (default 2)")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    with workloads.numba_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS)):
        sec = make(argparse.Namespace(quick=args.quick))
    print("\n".join(sec.markdown()))
    for g in sec.goals:
        print(f"- goal: {g.name} {g.op} {g.bound:g}: {fmt(g.measured, 3)}, {g.verdict}")
    print(f"[{make.__name__}] {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
