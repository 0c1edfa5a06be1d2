"""The shared table and number formatting of the tools (tools.tables)."""

from __future__ import annotations

import math

from tools.tables import compact, fixed, markdown_table, percent, point


def test_markdown_table_escapes_pipes():
    assert markdown_table(["a", "b|c"], [["1", "|x|"]]) == [
        "| a | b\\|c |",
        "|---|---|",
        "| 1 | \\|x\\| |",
    ]


def test_fixed():
    assert fixed(0.25, None) == "0.25"
    assert fixed(-0.0001, 3) == "0.000"  # no negative zero
    assert fixed(1.23456, 2) == "1.23"
    assert fixed(1e-13, -1) == "< 1e-12"
    assert fixed(0.012345, -1) == "0.0123"
    assert point([1, -0.0001, 2.5], 2) == "(1.00, 0.00, 2.50)"


def test_compact_and_percent():
    assert compact(math.nan) == "–" and compact(None) == "–"
    assert compact(0.0) == "0"
    assert compact(12345.0) == "1.23e+04"
    assert compact(0.0001234, 4) == "1.234e-04"
    assert compact(0.25) == "0.25"
    assert percent(1.0) == "100" and percent(0.0) == "0" and percent(0.99991) == "99.99"
