"""``targets.py --quick`` on its smallest mesh, so that the targets benchmark never rots."""

from __future__ import annotations


def test_targets_table_runs_on_the_hex_box(tmp_path):
    import targets

    output = tmp_path / "targets.md"
    assert targets.main(["--quick", "--meshes", "hex box", "--output", str(output)]) == 0
    rows = output.read_text(encoding="utf-8").splitlines()
    runs = len(targets.TARGETS)
    assert len(rows) == 2 + 2 * (1 + runs)  # per input: itself and getme with each target
    undistorted = next(r for r in rows if "| undistorted | getme |" in r)
    assert "1.000 / 1.000 / 1.000" in undistorted  # the layers come back as they were
