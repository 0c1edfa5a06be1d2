"""Machine-readable reports, phase-aware progress and the compile notice (issue 12)."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli import common, main
from hepsmooth.cli.text import ProgressLine

from ..helpers import SAMPLE, cli, vtk_scaled_jacobian


def test_smooth_json_has_the_numbers_of_the_table(tmp_path):
    proc = cli("smooth", str(SAMPLE), str(tmp_path / "o.vtu"), "--json", "--max-steps", "500")
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    _, info = hs.smooth_mesh(hs.read(SAMPLE), max_steps=500, return_info=True)
    assert record["output"].endswith("o.vtu")
    assert record["after"]["all"]["mean"] == pytest.approx(info.after["all"].mean, abs=1e-12)
    assert record["sequential_steps"] == info.sequential_steps
    assert record["held"] == info.held
    assert "compiling" not in proc.stderr  # --json keeps stderr for errors


def test_quality_json_and_no_conformity():
    proc = cli("quality", str(SAMPLE), "--json", "--bins", "4")
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    cq = hs.cell_quality(hs.read(SAMPLE))
    for name, q in cq.items():
        t = record["types"][name]
        assert t["count"] == len(q.quality) and t["min"] == pytest.approx(q.quality.min())
        assert sum(t["histogram"]["counts"]) == len(q.quality)
        assert len(t["histogram"]["counts"]) == 4
    assert record["conformity"]["conforming"] is True
    fast = cli("quality", str(SAMPLE), "--no-conformity")
    assert fast.returncode == 0 and "watertight" not in fast.stdout
    fast = json.loads(cli("quality", str(SAMPLE), "--no-conformity", "--json").stdout)
    assert fast["conformity"] is None


def test_info_json():
    record = json.loads(cli("info", str(SAMPLE), "--json").stdout)
    mesh = hs.read(SAMPLE)
    assert record["points"] == mesh.num_points and record["cells"] == mesh.num_cells
    assert [b["type"] for b in record["blocks"]] == [b.type for b in mesh.blocks]
    assert record["file_info"]["format"] == "vtu"


def test_progress_names_the_phase_and_counts_steps_in_the_sequential_one():
    stream = io.StringIO()
    line = ProgressLine("getme", stream=stream, interval=0.0)
    hs.smooth_mesh(hs.read(SAMPLE), "getme", max_iter=3, max_steps=2000, progress=line)
    text = stream.getvalue()
    assert "getme (simultaneous): iteration 3," in text
    assert "getme (sequential): step 1000," in text
    assert "(sequential): iteration" not in text


def test_the_compile_notice_appears_whenever_numba_compiles(capsys):
    """Not only without any cache file: a mesh with a new cell-type mix compiled for 17 s
    without a word while the sample's kernels were cached (issue 26, item 11)."""
    import numba

    def fresh():  # never compiled before: a cache miss, like a new cell-type mix
        return numba.njit(lambda x: x + 1)

    common.compile_notice(quiet=False)
    first, second = fresh(), fresh()
    assert first(1) == 2 and second(1) == 2
    err = capsys.readouterr().err
    assert err.count("compiling kernels") == 1  # once per command, however many compile
    common.compile_notice(quiet=True)
    assert fresh()(1) == 2 and capsys.readouterr().err == ""
    common.end_compile_notice()  # the command's end: no notice after it
    common.compile_notice(quiet=False)
    common.end_compile_notice()
    assert fresh()(1) == 2 and capsys.readouterr().err == ""
    for _ in range(2):  # the second run loads every kernel from the cache: no notice
        assert main(["quality", str(SAMPLE), "--no-conformity"]) == 0
        err = capsys.readouterr().err
    assert "compiling" not in err


def test_voxels_of_an_image_grid_are_smoothed_as_hexahedra():
    pv = pytest.importorskip("pyvista")
    grid = pv.ImageData(dimensions=(5, 5, 5)).cast_to_unstructured_grid()
    rng = np.random.default_rng(3)
    pts = np.asarray(grid.points).copy()
    inner = np.all((pts > 0) & (pts < 4), axis=1)
    pts[inner] += rng.uniform(-0.25, 0.25, (inner.sum(), 3))
    grid.points = pts
    assert set(grid.celltypes) == {pv.CellType.VOXEL}
    before = hs.cell_quality(grid)["hexahedron"]
    assert before.valid.all() and before.quality.min() < 0.9
    with pytest.warns(UserWarning, match="written as hexahedra"):  # they moved
        out, info = hs.smooth_mesh(grid, "getme", return_info=True)
    assert set(out.celltypes) == {pv.CellType.HEXAHEDRON}
    assert info.after["hexahedron"].min > info.before["hexahedron"].min
    from hepsmooth.io.vtk import grid_to_mesh

    assert (vtk_scaled_jacobian(grid_to_mesh(out))["hexahedron"] > 0).all()


def test_quality_names_its_stages_on_a_large_mesh(monkeypatch, capsys):
    import hepsmooth.cli.commands.quality as quality

    monkeypatch.setattr(quality, "STAGE_CELLS", 1000)  # the sample: 1008 cells
    assert main(["quality", str(SAMPLE)]) == 0
    assert capsys.readouterr().err.splitlines() == [
        "hepsmooth quality: measuring 1008 cells...",
        "hepsmooth quality: checking the boundary surface and volumes (--no-conformity skips"
        " this)...",
    ]
    assert main(["quality", str(SAMPLE), "--json"]) == 0
    assert capsys.readouterr().err == ""
