"""``compare.py --quick`` end to end, so that the report script never rots.

Runs in every benchmark run, ``--bench-smoke`` (CI) included: about a minute on
two cores. The numbers of a quick run mean nothing; the check is that every
section runs and the report has every goal.
"""

from __future__ import annotations

import compare
import element_ratios


def test_compare_quick_writes_the_whole_report(tmp_path, monkeypatch):
    # --quick shortens element_ratios.MIN_TIME for the process: undo it afterwards
    monkeypatch.setattr(element_ratios, "MIN_TIME", element_ratios.MIN_TIME)
    output = tmp_path / "benchmarks.md"
    assert compare.main(["--quick", "--output", str(output)]) == 0
    text = output.read_text(encoding="utf-8")
    headings = [line[3:] for line in text.splitlines() if line.startswith("## ")]
    # "Goals", one per section, "What limits the missed goals"
    assert len(headings) == 2 + len(compare.SECTIONS), headings
    assert "not measured" not in text  # every peer is installed by the test extra
    figures = sorted(p.name for p in tmp_path.glob("bench_*.png"))
    assert figures == ["bench_box_smoothers.png", "bench_kernels.png", "bench_scaling.png"]


def test_element_ratios_profile_runs_on_tiny_inputs(tmp_path, monkeypatch):
    """``element_ratios.py --profile`` (the kernel profile report) end to end on tiny inputs."""
    monkeypatch.setattr(element_ratios, "MIN_TIME", 0.0)
    output = tmp_path / "element_benchmarks.md"
    tiny = ["--n", "2000", "--k", "1", "--k-ref", "1", "--ref-n", "200", "--smooth-n", "50"]
    tiny += ["--smooth-numpy-n", "20", "--k-smooth", "1", "--k-smooth-numpy", "1"]
    element_ratios.main([*tiny, "--profile", "--output", str(output)])
    text = output.read_text(encoding="utf-8")
    assert "kernel call only" in text and "transform decomposition" in text


def test_element_untangling_table_runs_on_tiny_inputs(tmp_path):
    import element_untangling

    output = tmp_path / "untangling.md"
    assert element_untangling.main(["--quick", "--output", str(output)]) == 0
    rows = output.read_text(encoding="utf-8").splitlines()
    assert len(rows) == 2 + len(element_untangling.CASES) + 1


def test_boundary_layer_table_runs_on_a_coarse_plate(tmp_path):
    import layers

    output = tmp_path / "layers.md"
    assert layers.main(["--quick", "--output", str(output)]) == 0
    rows = output.read_text(encoding="utf-8").splitlines()
    assert len(rows) == 2 + 2 * 3  # per mesh: the input and two runs
    default = next(r for r in rows if r.startswith("| undistorted: getme  |"))
    assert "1.000 / 1.000 / 1.000" in default  # the layers come back as they were


def test_boundary_sliding_section_runs_on_coarse_meshes():
    """``boundary_sliding.py --quick``: every mesh, every sliding variant, every goal measured."""
    import argparse

    import boundary_sliding as bs

    sec = bs.sliding_section(argparse.Namespace(quick=True))
    text = "\n".join(sec.markdown())
    headings = [line.split("`")[1] for line in sec.lines if line.startswith("### `")]
    assert [h.split("(")[0] for h in headings] == [name for name, *_ in bs.CASES]
    for method in bs.METHODS:
        for label, _ in bs.VARIANTS:
            assert text.count(f"| hepsmooth {method}, {label} |") == len(bs.CASES)
    assert "| 1: +0.0000, 2: +0.0000 |" in text  # nested_spheres: per-region volume changes
    assert "**reports" not in text and "differ by" not in text  # MeshInfo agrees
    assert all(g.measured is not None for g in sec.goals)
    met = {g.name: g.met for g in sec.goals}
    for start in (
        "hepsmooth slide preserve_volume: invalid",
        "hepsmooth slide preserve_volume: largest",
        "hepsmooth slide faceted: largest",
    ):
        assert next(m for name, m in met.items() if name.startswith(start)), start
