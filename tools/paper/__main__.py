"""Command line: ``python -m tools.paper [--output FILE] [--examples FILE] [--check]``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from .compute import compute_results
from .data import DEFAULT_OUTPUT, EXAMPLES_PATH, load_examples
from .render import render_markdown


def _parser() -> argparse.ArgumentParser:
    """The options: output file, examples file, check only."""
    parser = argparse.ArgumentParser(
        prog="python -m tools.paper",
        description="Regenerate the reproduction document of the seed paper's examples.",
    )
    parser.add_argument(
        "--output",
        default=DEFAULT_OUTPUT,
        help=f"Markdown file to write (default: {DEFAULT_OUTPUT})",
    )
    parser.add_argument(
        "--examples",
        default=None,
        help=f"paper_examples.json with the printed values (default: {EXAMPLES_PATH}, "
        "read as package data)",
    )
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if OUTPUT differs from what would be written",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Regenerate (or with ``--check`` compare) the reproduction document; the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        data = load_examples(args.examples)
    except FileNotFoundError as exc:
        parser.error(str(exc))
    text = render_markdown(compute_results(data))
    out = Path(args.output)
    if args.check:
        current = out.read_bytes() if out.is_file() else None
        if current != text.encode("utf-8"):
            print(f"{out} is stale: regenerate it with python -m tools.paper", file=sys.stderr)
            return 1
        print(f"{out} is up to date", file=sys.stderr)
        return 0
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
