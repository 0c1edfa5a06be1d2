"""What a new user tripped over (issue 26): each a one-line error or a clean output now.

In-process through ``main(argv)``; every case failed (hung, traced back, or printed a
misleading line) before its fix.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli import EXIT_USER_ERROR, main
from hepsmooth.cli.text import ProgressLine

from ..helpers import SAMPLE


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--parts", "0"], "--parts must be a whole number >= 1"),
        (["--parts", "1000000"], "worker processes on this machine"),
        (["--parts", "5000", "--scheduler", "tcp://127.0.0.1:1"], "only 1008 cells"),
        (["--parts", "2", "--boundary", "slide"], "--boundary slide: sliding nodes"),
        (["--parts", "2", "--free-interfaces"], "cannot go with --interfaces slide"),
    ],
)
def test_parts_out_of_range_or_with_sliding_is_one_line(extra, words, tmp_path, capsys):
    out = tmp_path / "o.vtu"
    assert main(["smooth", str(SAMPLE), str(out), "--quiet", *extra]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and not out.exists()


def test_a_pvtu_in_pieces_with_sliding_is_one_line(tmp_path, capsys):
    src = tmp_path / "in.pvtu"
    hs.write(src, hs.read(SAMPLE), pieces=2)
    code = main(["smooth", str(src), str(tmp_path / "o.pvtu"), "--parts", "2", "--boundary",
                 "slide"])  # fmt: skip
    assert code == EXIT_USER_ERROR and "sliding nodes" in capsys.readouterr().err


def test_a_honeycomb_larger_than_memory_is_refused_before_allocating(tmp_path, capsys):
    args = ["generate", "honeycomb", str(tmp_path / "h.vtu")]
    code = main([*args, "--nx", "100000", "--ny", "100000", "--nz", "100000"])
    err = capsys.readouterr().err
    assert code == EXIT_USER_ERROR and "GiB of memory" in err and err.count("\n") == 1


def test_smooth_batch_refuses_negative_iterations(tmp_path, capsys):
    pytest.importorskip("distributed")
    src = tmp_path / "b.npy"
    np.save(src, hs.elements.regular_pyramid()[None].repeat(4, axis=0))
    code = main(["smooth-batch", str(src), str(tmp_path / "o.npy"), "--iterations", "-1"])
    assert code == EXIT_USER_ERROR and "--iterations must be >= 0" in capsys.readouterr().err


def test_no_negative_zero_in_the_table():
    from hepsmooth.mesh.results import TypeStats, _cols

    stats = TypeStats(count=1, invalid=1, min=-0.0, mean=-0.0, max=-0.0)
    assert "-0" not in _cols(stats)


def test_the_progress_line_leaves_no_stale_characters_on_a_terminal():
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal()
    line = ProgressLine("getme", stream, interval=0.0)
    line(100000, 0.5, 0.25)
    line(1, 0.5, -0.0)  # a shorter line redrawn over a longer one
    last = stream.getvalue().split("\r")[-1]
    first = stream.getvalue().split("\r")[1]
    assert len(last) >= len(first) and "-0.0000" not in last


def test_an_empty_mesh_says_it_has_no_cells():
    empty = hs.Mesh(np.zeros((0, 3)), [])
    with pytest.raises(ValueError, match=r"it has no cells at all$"):
        hs.smooth_mesh(empty)


def test_a_free_boundary_held_by_tagged_surfaces_says_so(tmp_path, capsys):
    from hepsmooth.testing import gmsh_meshes

    gmsh_meshes.tet_sphere(h=0.4, folder=tmp_path)  # gmsh writes its .msh with the surface
    src = tmp_path / "tet_sphere.msh"
    out = tmp_path / "o.vtu"
    assert main(["smooth", str(src), str(out), "--boundary", "free", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "tagged surface" in err and "--tagged free" in err and err.count("\n") == 1
    assert main(["smooth", str(src), str(out), "--boundary", "free", "--tagged", "free",
                 "--quiet"]) == 0  # fmt: skip
    assert "tagged surface" not in capsys.readouterr().err


GMSH22_TYPE_200 = """$MeshFormat
2.2 0 8
$EndMeshFormat
$Nodes
4
1 0 0 0
2 1 0 0
3 0 1 0
4 0 0 1
$EndNodes
$Elements
1
1 200 2 0 1 1 2 3 4
$EndElements
"""


def test_an_unknown_gmsh_element_type_is_named_as_such(tmp_path, capsys):
    src = tmp_path / "m.msh"
    src.write_text(GMSH22_TYPE_200)
    assert main(["info", str(src)]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "unsupported gmsh element type 200" in err and err.count("\n") == 1


def test_random_bytes_as_legacy_vtk_say_it_is_not_a_vtk_file(tmp_path, capsys):
    src = tmp_path / "noise.vtk"
    src.write_bytes(np.random.default_rng(0).bytes(2000))
    assert main(["info", str(src)]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "not a legacy VTK file" in err and "UnrecognizedFileTypeError" not in err


def test_a_directory_as_output_says_it_is_a_directory(tmp_path, capsys):
    assert main(["smooth", str(SAMPLE), str(tmp_path), "--quiet"]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert f"cannot write {tmp_path}: it is a directory" in err and "extension" not in err


def _unwritable_folder() -> str | None:
    """A folder that passes ``os.access`` but where no file can be created (Linux ``/proc``)."""
    import os
    import tempfile

    if not os.path.isdir("/proc") or not os.access("/proc", os.W_OK):
        return None
    try:
        fd, name = tempfile.mkstemp(dir="/proc")
    except OSError:
        return "/proc"
    os.close(fd)
    os.unlink(name)
    return None


@pytest.mark.skipif(_unwritable_folder() is None, reason="needs a folder like Linux's /proc")
def test_an_output_folder_where_no_file_can_be_created_fails_before_smoothing(monkeypatch, capsys):
    import hepsmooth.mesh.smoothing as smoothing

    def never(*args, **kwargs):
        raise AssertionError("smoothed before the output was checked")

    monkeypatch.setattr(smoothing, "smooth_mesh", never)
    out = f"{_unwritable_folder()}/o.vtu"
    assert main(["smooth", str(SAMPLE), out, "--quiet"]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert f"cannot write {out}: cannot create a file in /proc" in err and ".tmp" not in err


def _a_bug(*args, **kwargs):
    raise ValueError("operands could not be broadcast together with shapes (3,) (4,)")


def test_a_bug_is_an_internal_error_not_bad_input(monkeypatch, capsys):
    import hepsmooth.mesh.summary as summary
    from hepsmooth.cli import EXIT_INTERNAL_ERROR

    monkeypatch.setattr(summary, "quality_summary", _a_bug)
    monkeypatch.delenv("HEPSMOOTH_DEBUG", raising=False)
    assert main(["quality", str(SAMPLE)]) == EXIT_INTERNAL_ERROR
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error" in err and "--debug" in err
    assert "ValueError: operands could not be broadcast" in err and "Traceback" not in err


@pytest.mark.parametrize("how", ["before", "after", "env"])
def test_debug_shows_the_traceback_of_an_internal_error(how, monkeypatch, capsys):
    import hepsmooth.mesh.summary as summary

    monkeypatch.setattr(summary, "quality_summary", _a_bug)
    monkeypatch.delenv("HEPSMOOTH_DEBUG", raising=False)
    argv = ["quality", str(SAMPLE)]
    if how == "env":
        monkeypatch.setenv("HEPSMOOTH_DEBUG", "1")
    argv = (
        ["--debug", *argv] if how == "before" else [*argv, "--debug"] if how == "after" else argv
    )
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "_a_bug" in err and "internal error" in err


def test_element_checks_and_file_errors_stay_input_errors(tmp_path, capsys):
    batch = tmp_path / "b.npy"
    np.save(batch, hs.elements.regular_pyramid()[None].repeat(3, axis=0))
    code = main(["transform", str(batch), str(tmp_path / "o.npy"), "--sigma", "-1"])
    err = capsys.readouterr().err
    assert code == EXIT_USER_ERROR and "error: --sigma must be a finite number >= 0" in err
    noise = tmp_path / "noise.npy"
    noise.write_bytes(b"\x93NUMPY" + np.random.default_rng(1).bytes(300))
    assert main(["transform", str(noise), str(tmp_path / "o.npy")]) == EXIT_USER_ERROR
    assert main(["info", str(tmp_path / "missing.vtu")]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "internal error" not in err


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--max-iter", "-1"], "error: --max-iter must be an integer >= 0, got -1"),
        (["--sequential-tol", "-1"], "error: --sequential-tol must be a finite number >= 0"),
        (["--feature-angle", "200"], "error: --feature-angle must lie in [0, 180] degrees"),
        (["--method", "laplace", "--max-steps", "3"], "does not use --max-steps"),
        (["--method", "laplace", "--sigma", "0.3"], "--method 'laplace' does not use --sigma"),
        (["--regions", "foo"], "error: --regions 'foo' is not a cell-data array"),
        (["--pieces", "0"], "error: --pieces must be a whole number >= 1"),  # before smoothing
    ],
)
def test_errors_name_options_as_typed(extra, words, tmp_path, capsys):
    out = tmp_path / "o.vtu"
    assert main(["smooth", str(SAMPLE), str(out), "--quiet", *extra]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and not out.exists()


def test_the_json_history_says_which_entry_was_kept(tmp_path, capsys):
    import json

    out = tmp_path / "o.vtu"
    assert main(["smooth", str(SAMPLE), str(out), "--json", "--quiet"]) == 0
    record = json.loads(capsys.readouterr().out)
    history, kept = record["history"], record["history"]["kept"]
    assert history["phase"][kept] == "sequential" and kept < len(history["min"]) - 1
    assert history["min"][kept] == pytest.approx(record["after"]["all"]["min"], abs=1e-12)


def test_small_paper_cuts_of_item_14(tmp_path, capsys):
    """Issue 26, item 14: JSON histogram edges print as 0.3, not 0.30000000000000004; an
    integer batch *file* is read as float64 (integer coordinates in a file lose nothing),
    while ``hs.smooth`` refuses an integer array (convert explicitly); ``--pieces`` beyond
    the cell count says so; a ``.pvtu`` pieces folder gets the umask's mode, not 0700."""
    import json
    import os
    import stat
    import warnings

    assert main(["quality", str(SAMPLE), "--json", "--no-conformity"]) == 0
    edges = json.loads(capsys.readouterr().out)["types"]["heptahedron"]["histogram"]["edges"]
    assert edges == [round(0.1 * i, 1) for i in range(11)]
    batch = tmp_path / "b.npy"
    H = np.rint(10 * hs.elements.regular_pyramid())[None].repeat(3, axis=0)
    np.save(batch, H.astype(np.int64))
    assert main(["transform", str(batch), str(tmp_path / "o.npy"), "--no-normalize"]) == 0
    np.testing.assert_array_equal(np.load(tmp_path / "o.npy"), hs.transform(H))
    with pytest.raises(TypeError, match="float32 or float64"):
        hs.smooth(np.zeros((3, 7, 3), dtype=np.int64))
    mesh = hs.read(SAMPLE)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        hs.write(tmp_path / "p.pvtu", mesh, pieces=mesh.num_cells + 5)
    assert any(f"{mesh.num_cells} written" in str(w.message) for w in seen)
    mask = os.umask(0o022)
    os.umask(mask)
    mode = stat.S_IMODE((tmp_path / "p").stat().st_mode)
    assert mode == 0o777 & ~mask


def test_info_totals_per_type_says_how_written_and_reads_zarr(tmp_path):
    """Issue 26 item 14: alternating blocks are totals per type, the encoding is shown, and
    the .zarr that smooth-batch writes is described (shape, dtype, chunks) without loading."""
    from ..helpers import cli

    mesh = hs.read(SAMPLE)
    half = len(mesh.blocks[0]) // 2
    b = mesh.blocks[0]
    split = hs.Mesh(mesh.points, [hs.CellBlock(b.type, b.cells[:half]),
                                  hs.CellBlock(b.type, b.cells[half:])])  # fmt: skip
    from hepsmooth.cli.text import info

    assert f"cell types (in 2 blocks):\n    {b.type:<14} {len(b):>10d}" in info(split, "x")
    out = cli("info", str(SAMPLE)).stdout
    assert "written as vtu" in out and "float64 points" in out
    pytest.importorskip("zarr")
    da = pytest.importorskip("dask.array")
    da.from_array(np.zeros((12, 7, 3)), chunks=(5, 7, 3)).to_zarr(str(tmp_path / "b.zarr"))
    done = cli("info", str(tmp_path / "b.zarr"))
    assert done.returncode == 0, done.stderr
    assert "element batch, shape (12, 7, 3), dtype float64, chunks (5, 7, 3)" in done.stdout
