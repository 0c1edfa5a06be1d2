"""``quality --metric/--require`` and ``smooth --metric/--require``: solver metrics per cell
type in the text, the JSON and the HTML report, and the gate's exit status (issue 27)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli.common import EXIT_REQUIREMENT_FAILED, EXIT_USER_ERROR
from hepsmooth.mesh.metrics import cell_metrics
from hepsmooth.mesh.summary import FAILING_CELLS_SHOWN

from ..helpers import SAMPLE, assert_user_error, cli
from ..metric_fixtures import RADIUS, node_radius, radius_metric

BAR = re.compile(r"  \[ *([^,]+), *([^)\]]+)[)\]] +(\d+) #*$")
SHORT = ("--max-iter", "3", "--max-steps", "50", "--quiet")  # a quick smoothing run


def _quality(mesh) -> np.ndarray:
    """Normalized quality in global cell order, from cell_quality (not the registry)."""
    q = np.full(mesh.num_cells, np.nan)
    for c in hs.cell_quality(mesh).values():
        q[c.cells] = c.quality
    return q


def _line(text: str, start: str) -> str:
    (line,) = [x for x in text.splitlines() if x.startswith(start)]
    return line


def _ids(ids) -> str:
    return ", ".join(map(str, ids))


@pytest.fixture(scope="module")
def default():
    return cli("quality", str(SAMPLE), "--no-conformity", "--bins", "3")


def test_without_metric_the_report_is_unchanged(default):
    assert default.returncode == 0
    assert "requirement" not in default.stdout and "energy:" not in default.stdout
    record = json.loads(cli("quality", str(SAMPLE), "--no-conformity", "--json").stdout)
    assert "metrics" not in record and "requirements" not in record


def test_quality_metric_text_per_type_with_histograms(default):
    proc = cli("quality", str(SAMPLE), "--no-conformity", "--bins", "3", "--metric", "energy")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(default.stdout)  # today's report first, then the metric
    out = proc.stdout[len(default.stdout) :]
    assert "energy: mean tet energy (lower is better, ideal 0.3333)" in out
    mesh = hs.read(SAMPLE)
    e = cell_metrics(mesh, "energy")["energy"]
    for t in ("pyramid", "heptahedron"):
        v = e[mesh.cell_indices(t)]
        expected = f"{t} {len(v)} {len(v)} {v.min():.4g} {v.mean():.4g} {v.max():.4g}"
        assert " ".join(_line(out, t + " ").split()) == expected
        bars = out.split(f"energy histogram, {t}:\n")[1].splitlines()[:3]
        bins = [BAR.match(b).groups() for b in bars]
        assert sum(int(c) for _, _, c in bins) == len(v)
        assert (bins[0][0], bins[2][1]) == (f"{e.min():.4g}", f"{e.max():.4g}")  # all types
    assert "requirement" not in out


def test_quality_metric_json_record():
    proc = cli("quality", str(SAMPLE), "--no-conformity", "--json", "--bins", "4",
               "--metric", "quality,energy")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    assert list(record["metrics"]) == ["quality", "energy"] and record["requirements"] == []
    mesh = hs.read(SAMPLE)
    q = _quality(mesh)
    m = record["metrics"]["quality"]
    assert (m["title"], m["better"], m["unit"], m["ideal"], m["range"]) == (
        "normalized quality", "higher", "", 1.0, [0.0, 1.0])  # fmt: skip
    pyr = m["types"]["pyramid"]
    assert (
        pyr["cells"] == pyr["count"] == 864 and pyr["min"] == q[mesh.cell_indices("pyramid")].min()
    )
    assert pyr["histogram"]["edges"] == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert record["types"]["pyramid"]["count"] == 864  # the quality table is still there


def test_a_passing_requirement_exits_0_and_says_so():
    proc = cli("quality", str(SAMPLE), "--no-conformity", "--require", "quality>=0.4")
    assert proc.returncode == 0, proc.stderr
    q = _quality(hs.read(SAMPLE))
    assert _line(proc.stdout, "requirement") == (
        f"requirement quality>=0.4: holds (worst {q.min():.4g} at cell {int(np.argmin(q))})"
    )
    assert "quality: normalized quality" in proc.stdout  # the requirement's metric is reported


def test_a_failing_requirement_names_its_cells_and_exits_4():
    proc = cli("quality", str(SAMPLE), "--no-conformity", "--require", "quality>=0.6,energy<2")
    assert proc.returncode == EXIT_REQUIREMENT_FAILED == 4, proc.stderr
    q = _quality(hs.read(SAMPLE))
    fails = np.flatnonzero(q < 0.6)
    assert len(fails) > FAILING_CELLS_SHOWN
    assert _line(proc.stdout, "requirement quality") == (
        f"requirement quality>=0.6: FAILS in {len(fails)} of {len(q)} cells (worst "
        f"{q.min():.4g} at cell {int(np.argmin(q))}); first {FAILING_CELLS_SHOWN} failing "
        f"cells: {_ids(fails[:FAILING_CELLS_SHOWN])}"
    )
    assert _line(proc.stdout, "requirement energy").startswith("requirement energy<2: holds")
    assert proc.stdout.rstrip().splitlines()[-2].startswith("requirement quality")  # last lines
    assert proc.stderr == ""


def test_requirement_results_in_the_json_and_its_exit_status():
    proc = cli("quality", str(SAMPLE), "--no-conformity", "--json", "--require", "quality>0.7")
    assert proc.returncode == 4, proc.stderr
    (r,) = json.loads(proc.stdout)["requirements"]
    q = _quality(hs.read(SAMPLE))
    fails = np.flatnonzero(q <= 0.7)
    assert r == {
        "requirement": "quality>0.7", "metric": "quality", "op": ">", "bound": 0.7, "ok": False,
        "failing": len(fails), "defined": len(q), "worst": q.min(),
        "worst_cell": int(np.argmin(q)), "cells": fails[:FAILING_CELLS_SHOWN].tolist(),
    }  # fmt: skip


def test_a_metric_registered_by_the_caller_units_and_types_not_defined():
    with radius_metric():
        proc = cli("quality", str(SAMPLE), "--no-conformity", "--metric", RADIUS,
                   "--require", f"{RADIUS}<1")  # fmt: skip
        record = json.loads(cli("quality", str(SAMPLE), "--no-conformity", "--json",
                                "--metric", RADIUS).stdout)  # fmt: skip
    assert proc.returncode == 4, proc.stderr
    assert f"{RADIUS}: node radius [m] (lower is better)" in proc.stdout
    section = proc.stdout.split(f"{RADIUS}: node radius")[1]
    assert " ".join(_line(section, "heptahedron ").split()) == "heptahedron 144 0 not defined"
    assert f"{RADIUS} histogram, pyramid:" in section
    assert f"{RADIUS} histogram, heptahedron:" not in section
    r = node_radius(hs.read(SAMPLE))
    fails = np.flatnonzero(r >= 1)
    assert f"FAILS in {len(fails)} of 864 cells (worst {np.nanmax(r):.4g}" in proc.stdout
    assert _ids(fails[:FAILING_CELLS_SHOWN]) in proc.stdout
    m = record["metrics"][RADIUS]
    assert (m["unit"], m["better"], m["ideal"]) == ("m", "lower", None)
    assert m["types"]["heptahedron"]["count"] == 0 and m["types"]["heptahedron"]["min"] is None


@pytest.mark.parametrize(
    ("options", "words"),
    [
        (("--metric", "quality,nope"), ("--metric quality,nope", "unknown metric 'nope'",
                                        "known: quality, energy")),
        (("--metric", ""), ("--metric", "name at least one metric")),
        (("--require", "quality=>0.2"), ("--require", "cannot read the requirement")),
        (("--require", "quality>=x"), ("--require", "cannot read the requirement")),
        (("--require", "nope<1"), ("--require nope<1", "unknown metric 'nope'")),
    ],
)  # fmt: skip
@pytest.mark.parametrize("command", ["quality", "smooth"])
def test_bad_metric_options_are_one_line_and_status_2(tmp_path, command, options, words):
    files = [str(SAMPLE)] + ([str(tmp_path / "o.vtu")] if command == "smooth" else [])
    proc = cli(command, *files, *options)
    assert proc.returncode == EXIT_USER_ERROR
    assert_user_error(proc, *words)
    assert not (tmp_path / "o.vtu").exists()  # refused before any work


def test_smooth_metric_before_and_after(tmp_path):
    out = tmp_path / "o.vtu"
    plain = cli("smooth", str(SAMPLE), str(out), *SHORT)
    proc = cli("smooth", str(SAMPLE), str(out), *SHORT, "--metric", "energy")
    assert proc.returncode == plain.returncode == 0, proc.stderr
    assert "energy" not in plain.stdout.split("held nodes")[1]  # no --metric: as before
    table = plain.stdout.split("\nall ")[0]  # the quality table (the run's time differs)
    assert proc.stdout.startswith(table)
    assert _line(proc.stdout, "held nodes") == _line(plain.stdout, "held nodes")
    between = proc.stdout.split(_line(proc.stdout, "held nodes"))[1].split("\nwrote ")[0]
    assert between.startswith("\n\nenergy: mean tet energy")
    before = cell_metrics(hs.read(SAMPLE), "energy")["energy"]
    smoothed = hs.read(out)
    after = cell_metrics(smoothed, "energy")["energy"]
    ids = smoothed.cell_indices("pyramid")
    row = _line(proc.stdout[len(table) :], "pyramid ").split()
    assert row[:2] == ["pyramid", "864"]
    for k, f in enumerate((np.min, np.mean, np.max)):
        assert row[2 + 3 * k : 5 + 3 * k] == [
            f"{f(before[ids]):.4g}",
            "->",
            f"{f(after[ids]):.4g}",
        ]
    record = json.loads(cli("smooth", str(SAMPLE), str(out), *SHORT, "--json",
                            "--metric", "energy").stdout)  # fmt: skip
    a = record["metrics"]["after"]["energy"]["types"]["pyramid"]
    assert a["min"] == pytest.approx(after[ids].min(), rel=1e-12)
    assert record["metrics"]["before"]["energy"]["types"]["pyramid"]["max"] == before[ids].max()
    assert record["requirements"] == [] and a["histogram"] is None
    plain_record = json.loads(cli("smooth", str(SAMPLE), str(out), *SHORT, "--json").stdout)
    assert "metrics" not in plain_record and "requirements" not in plain_record


def test_smooth_require_gates_the_written_mesh(tmp_path):
    out = tmp_path / "o.vtu"
    proc = cli("smooth", str(SAMPLE), str(out), *SHORT, "--require", "quality>=0.8")
    assert proc.returncode == 4, proc.stderr
    q = _quality(hs.read(out))  # the output was written, and the gate is on it
    fails = np.flatnonzero(q < 0.8)
    assert 0 < len(fails)
    line = _line(proc.stdout, "requirement")
    assert line.startswith(f"requirement quality>=0.8 of the smoothed mesh: FAILS in {len(fails)}")
    assert line.endswith(_ids(fails[:FAILING_CELLS_SHOWN]))
    ok = cli("smooth", str(SAMPLE), str(out), *SHORT, "--json", "--require", "quality>=0.5")
    assert ok.returncode == 0 and json.loads(ok.stdout)["requirements"][0]["ok"]


def test_a_large_mesh_names_the_metric_stage(monkeypatch, capsys):
    import hepsmooth.cli.commands.quality as quality
    from hepsmooth.cli import main

    monkeypatch.setattr(quality, "STAGE_CELLS", 1000)  # the sample: 1008 cells
    assert main(["quality", str(SAMPLE), "--no-conformity", "--metric", "energy"]) == 0
    assert capsys.readouterr().err.splitlines() == [
        "hepsmooth quality: measuring 1008 cells...",
        "hepsmooth quality: computing the metrics...",
    ]


def test_the_quality_metric_is_measured_against_the_chosen_target(tmp_path):
    """``quality --target KIND --metric quality`` and ``smooth --metric quality`` measure
    the metric as the table does (issue 27: it used to ignore the target)."""
    plain = cli("quality", str(SAMPLE), "--metric", "quality", "--json")
    sized = cli("quality", str(SAMPLE), "--target", "initial", "--metric", "quality",
                "--json")  # fmt: skip
    assert plain.returncode == 0 and sized.returncode == 0, sized.stderr
    for proc in (plain, sized):
        data = json.loads(proc.stdout)
        for name, row in data["types"].items():
            metric = data["metrics"]["quality"]["types"][name]
            assert metric["min"] == pytest.approx(row["min"], rel=1e-12)
    a, b = json.loads(plain.stdout), json.loads(sized.stdout)
    assert a["metrics"]["quality"]["types"]["pyramid"]["min"] != pytest.approx(
        b["metrics"]["quality"]["types"]["pyramid"]["min"], rel=1e-6
    )  # the target changes the measure
