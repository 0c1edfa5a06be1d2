"""``metrics.py`` (Verdict metrics vs VTK) end to end on tiny inputs, ``--bench-smoke`` too:
its tets only (one kernel to compile), a few seconds with numba's cache warm."""

from __future__ import annotations

import metrics


def test_metrics_table_runs_on_tiny_inputs(tmp_path):
    output = tmp_path / "metrics.md"
    assert (
        metrics.main(["--n", "2000", "--k", "1", "--types", "tetra", "--output", str(output)]) == 0
    )
    text = output.read_text(encoding="utf-8")
    assert "| tetra | equiangle-skew |" in text and "VTK / hepsmooth" in text
