"""The hepsmooth command end to end: exit codes, messages, files.

In-process through ``hepsmooth.cli.main`` (:func:`tests.helpers.cli`), except the smoke
tests at the end, which start ``hepsmooth`` as a process: the entry points, a closed
pipe, an input error's status, and the signals (:mod:`hepsmooth.cli.signals`).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from ..helpers import ROOT, SAMPLE, assert_user_error, cli, run


def test_examples_command_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    proc = cli("examples")  # the examples ship as package data
    assert proc.returncode == 0, proc.stderr
    assert "E11" in proc.stdout and "elements regular" in proc.stdout
    assert list(tmp_path.iterdir()) == []
    explicit = cli("examples", str(ROOT / "hepsmooth" / "data" / "paper_examples.json"))
    assert explicit.stdout == proc.stdout


def test_info(tmp_path):
    proc = cli("info", str(SAMPLE))
    assert proc.returncode == 0, proc.stderr
    assert "heptahedron" in proc.stdout and "pyramid" in proc.stdout


def test_transform_batches(tmp_path):
    from hepsmooth.elements import regular_pyramid

    H = regular_pyramid() + 0.1 * np.random.default_rng(0).standard_normal((20, 7, 3))
    src, dst = tmp_path / "in.npy", tmp_path / "out.npy"
    np.save(src, H)
    proc = cli("transform", str(src), str(dst), "--method", "decomposition", "--sigma", "0.5",
               "--iterations", "3", "--no-normalize")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    import hepsmooth as hs

    expected = H
    for _ in range(3):
        expected = hs.transform(expected, "decomposition", sigma=0.5)
    np.testing.assert_array_equal(np.load(dst), expected)
    np.testing.assert_array_equal(np.load(src), H)  # input untouched


def test_transform_normalizes_its_steps_by_default(tmp_path, capsys):
    """Raw steps grew the batch to 9e8 after 20 steps and to inf at 1 000, and the error
    then blamed the input (issue 26, item 9)."""
    import hepsmooth as hs
    from hepsmooth.cli import EXIT_USER_ERROR, main
    from hepsmooth.elements import regular_pyramid

    H = regular_pyramid() + 0.1 * np.random.default_rng(0).standard_normal((20, 7, 3))
    src, dst = tmp_path / "in.npy", tmp_path / "out.npy"
    np.save(src, H)
    assert main(["transform", str(src), str(dst), "--method", "face-normal", "--iterations",
                 "100"]) == 0  # fmt: skip
    T = np.load(dst)

    def mean_edge(X):  # the 2n edges of spec §3: base ring and laterals, per element
        base = X[:, :6]
        ring = np.linalg.norm(base - np.roll(base, 1, axis=1), axis=2)
        return np.concatenate([ring, np.linalg.norm(base - X[:, 6:], axis=2)], 1).mean(1)

    np.testing.assert_allclose(mean_edge(T), mean_edge(H), rtol=1e-9)  # not 1e8 times
    np.testing.assert_allclose(T.mean(axis=1), H.mean(axis=1), atol=1e-12)  # centroids kept
    E = H
    for _ in range(100):  # independent: raw step, then back to centroid and mean edge
        Y = hs.transform(E, "face-normal")
        s = (mean_edge(E) / mean_edge(Y))[:, None, None]
        E = E.mean(axis=1, keepdims=True) + (Y - Y.mean(axis=1, keepdims=True)) * s
    np.testing.assert_allclose(T, E, rtol=0, atol=1e-9)
    capsys.readouterr()
    code = main(["transform", str(src), str(dst), "--iterations", "1000", "--no-normalize"])
    err = capsys.readouterr().err
    assert code == EXIT_USER_ERROR and "beyond float range" in err and "H contains" not in err


def test_generate_and_surface(tmp_path):
    mesh, surf = tmp_path / "h.vtu", tmp_path / "h.stl"
    proc = cli("generate", "honeycomb", str(mesh), "--nx", "2", "--ny", "2", "--nz", "2",
               "--distort", "0.2", "--seed", "3")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = cli("surface", str(mesh), str(surf))
    assert proc.returncode == 0, proc.stderr
    assert "watertight True" in proc.stdout
    import trimesh

    assert trimesh.load(str(surf)).is_watertight


@pytest.mark.parametrize("command", ["info", "quality", "smooth", "surface"])
def test_missing_file(tmp_path, command):
    extra = [str(tmp_path / "out.vtu")] if command in ("smooth", "surface") else []
    if command == "surface":
        extra = [str(tmp_path / "out.stl")]
    proc = cli(command, str(tmp_path / "missing.vtu"), *extra)
    assert_user_error(proc, "missing.vtu")
    assert not list(tmp_path.glob("out*"))


def test_corrupt_file(tmp_path):
    bad = tmp_path / "bad.vtu"
    bad.write_text("<VTKFile>this is not a mesh")
    proc = cli("smooth", str(bad), str(tmp_path / "out.vtu"))
    assert_user_error(proc, "bad.vtu")
    assert not (tmp_path / "out.vtu").exists()


def test_unsupported_extension(tmp_path):
    proc = cli("smooth", str(SAMPLE), str(tmp_path / "out.xyz"))
    assert_user_error(proc)
    assert not list(tmp_path.iterdir())


def test_surface_bad_extension(tmp_path):
    proc = cli("surface", str(SAMPLE), str(tmp_path / "s.docx"))
    assert_user_error(proc, ".stl")
    assert not list(tmp_path.iterdir())


def test_transform_rejects_a_mesh(tmp_path):
    proc = cli("transform", str(SAMPLE), str(tmp_path / "o.npy"))
    assert_user_error(proc, "mesh")


def test_no_command_prints_help():
    proc = cli()
    assert proc.returncode == 2 and "usage" in proc.stdout


def test_output_equal_to_input_is_refused(tmp_path):
    copy = tmp_path / "m.vtu"
    copy.write_bytes(SAMPLE.read_bytes())
    before = copy.read_bytes()
    proc = cli("smooth", str(copy), str(copy))
    assert_user_error(proc, "input")
    assert copy.read_bytes() == before


def test_smooth_end_to_end(tmp_path):
    out = tmp_path / "smoothed.vtu"
    before = SAMPLE.read_bytes()
    proc = cli("smooth", str(SAMPLE), str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # --quiet: no progress
    assert "before" in proc.stdout and "after" in proc.stdout and "heptahedron" in proc.stdout
    assert SAMPLE.read_bytes() == before
    import hepsmooth as hs

    a, b = hs.read(SAMPLE), hs.read(out)
    assert b.num_cells == a.num_cells
    qa, qb = hs.cell_quality(a), hs.cell_quality(b)
    for t in qa:
        assert qb[t].valid.all()
        assert qb[t].quality.min() > qa[t].quality.min()


def test_smooth_laplace_with_free_boundary(tmp_path):
    out = tmp_path / "s.vtk"
    proc = cli("smooth", str(SAMPLE), str(out), "--method", "laplace", "--boundary", "free",
               "--max-iter", "3", "--quiet")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert out.exists()


def test_smooth_bad_option_value(tmp_path):
    proc = cli("smooth", str(SAMPLE), str(tmp_path / "o.vtu"), "--relaxation", "2")
    assert_user_error(proc, "relaxation")
    assert not list(tmp_path.iterdir())


def test_quality_report():
    proc = cli("quality", str(SAMPLE))
    assert proc.returncode == 0, proc.stderr
    assert "heptahedron" in proc.stdout and "histogram" in proc.stdout
    assert "watertight: True" in proc.stdout and "conforming" in proc.stdout


def test_tangled_mesh_is_rejected_without_untangling(tmp_path):
    import hepsmooth as hs

    mesh = hs.read(SAMPLE)
    points = mesh.points.copy()
    interior = np.setdiff1d(np.arange(mesh.num_points), mesh.boundary_nodes())
    points[interior[0]] += 5.0  # one node far through its neighbours: cells invert
    bad = tmp_path / "tangled.vtu"
    hs.write(bad, mesh.with_points(points))
    proc = cli("smooth", str(bad), str(tmp_path / "out.vtu"), "--untangle", "off")
    assert_user_error(proc, "invalid", "--untangle off")
    assert not (tmp_path / "out.vtu").exists()


def test_smooth_sequential_limits(tmp_path):
    out = tmp_path / "s.vtu"
    proc = cli("smooth", str(SAMPLE), str(out), "--method", "getme-sequential", "--max-steps",
               "300", "--sequential-tol", "0.5", "--quiet")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "300 sequential steps" in proc.stdout and out.exists()
    proc = cli("smooth", str(SAMPLE), str(tmp_path / "t.vtu"), "--method", "laplace",
               "--sequential-tol", "0.5")  # fmt: skip
    assert_user_error(proc, "does not use --sequential-tol")


def test_small_cli_errors(tmp_path):
    assert_user_error(cli("quality", str(SAMPLE), "--bins", "0"), "--bins", ">= 1")
    single = tmp_path / "one.vtu"
    import hepsmooth as hs

    hs.write(
        single,
        hs.Mesh(hs.elements.regular_pyramid(4), [hs.CellBlock("pyramid", [[0, 1, 2, 3, 4]])]),
    )
    assert "5 points, 1 cell\n" in cli("info", str(single)).stdout


def test_surface_only_meshes_are_measured_by_quality_and_refused_by_surface(tmp_path):
    import hepsmooth as hs

    tri = tmp_path / "tri.vtu"
    hs.write(tri, hs.Mesh(np.eye(3), [hs.CellBlock("triangle", [[0, 1, 2]])]))
    assert_user_error(cli("surface", str(tri), str(tmp_path / "s.stl")), "no volume cells",
                      "triangle")  # fmt: skip
    assert not (tmp_path / "s.stl").exists()
    measured = cli("quality", str(tri))  # a polygon mesh (issue 28): q of the one triangle
    assert measured.returncode == 0 and "triangle" in measured.stdout


def test_every_option_has_help_and_no_markup():
    import argparse

    from hepsmooth.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in sub.choices.items():
        text = command.format_help()
        assert "``" not in text, name
        for action in command._actions:
            assert action.help, f"{name} {action.option_strings or action.dest} has no help"


# --- smoke tests: hepsmooth as a process ----------------------------------------------


def test_help_does_not_import_numba():
    code = (
        "import sys; from hepsmooth.cli import main; main(['--version']); "
        "print('numba' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["0.1.0", "False"]
    proc = run("--help")
    assert proc.returncode == 0 and "smooth" in proc.stdout


def test_the_console_script_and_an_input_error_s_status(tmp_path):
    script = os.path.join(os.path.dirname(sys.executable), "hepsmooth")
    proc = subprocess.run([script, "info", str(tmp_path / "missing.vtu")], capture_output=True,
                          text=True, timeout=600)  # fmt: skip
    assert_user_error(proc, "missing.vtu")
    assert proc.stderr.startswith("hepsmooth info: error: ")


def test_a_closed_pipe_is_not_an_error():
    pipe = subprocess.run(
        f"{sys.executable} -m hepsmooth quality {SAMPLE} --bins 3000 | head -n 1",
        shell=True, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert pipe.stdout.strip() and "Broken pipe" not in pipe.stderr and pipe.stderr == ""


def test_sigterm_leaves_no_partial_output(tmp_path):
    """SIGTERM in the middle of a long smoothing run: exit 143, no output, no temporary file.

    The input is a distorted 12³ hexahedron block, on which GETMe sequential with
    ``--sequential-tol 0`` never stops on its own (it ran all 10⁶ steps, 27 s).
    """
    import signal
    import time

    import hepsmooth as hs
    from hepsmooth.mesh.generate import distort_interior
    from hepsmooth.testing.samples import layered_block

    block = tmp_path / "block.vtu"
    hs.write(block, distort_interior(layered_block(12, ("hexahedron",) * 12), 0.35, seed=1))
    out = tmp_path / "out.vtu"
    cmd = [sys.executable, "-m", "hepsmooth", "smooth", str(block), str(out), "--method",
           "getme-sequential", "--max-steps", "100000000", "--sequential-tol", "0",
           "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # well into the run, whether the kernels are compiled or cached
    assert proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "terminated" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["block.vtu"]


@pytest.mark.parametrize(("name", "delays"), [("SIGTERM", (1.5, 3.0, 4.5)), ("SIGINT", (3.0,))])
def test_a_signal_while_numba_compiles_ends_in_one_line(tmp_path, name, delays):
    """With an empty kernel cache the first seconds of a run are numba compiling; a signal
    that lands inside llvmlite's object-cache callback printed "Exception ignored …" with a
    traceback and ended as an internal error, exit 1 (issue 29, item 2)."""
    import signal
    import time

    signum = getattr(signal, name)
    status, line = (130, "interrupted") if signum == signal.SIGINT else (143, "terminated")
    for i, delay in enumerate(delays):
        # the shipped kernels left out: this run must compile (kernels.bundle)
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / f"cache{i}"),
               "HEPSMOOTH_KERNEL_BUNDLE": "0"}  # fmt: skip
        out = tmp_path / f"out{i}.vtu"
        cmd = [sys.executable, "-m", "hepsmooth", "smooth", str(SAMPLE), str(out)]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=env)  # fmt: skip
        time.sleep(delay)
        assert proc.poll() is None, "the run ended before the signal"
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == status, err
        assert "Traceback" not in err and "Exception ignored" not in err, err
        assert err.splitlines()[-1] == f"hepsmooth smooth: {line}" and not out.exists()
