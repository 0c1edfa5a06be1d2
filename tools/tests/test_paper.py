"""The seed paper's examples (docs/spec.md §5) and the reproduction document (tools.paper)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.methods import METHODS as TABLE
from hepsmooth.methods import PAPER_METHODS
from tools import paper
from tools.paper.__main__ import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "hepsmooth" / "data" / "paper_examples.json"
DOC = ROOT / "docs" / "reproduction.md"

DATA = paper.load_examples()
E = DATA["heptahedra"]
EX = DATA["examples"]
METHODS = PAPER_METHODS


def T(H, method, scaling="sqrt", orientation="paper", sigma=0.1):
    """The paper's examples use paper orientation and σ = 0.1 (docs/spec.md §5)."""
    return hs.transform(H, method, sigma=sigma, orientation=orientation, scaling=scaling)


def lateral(H):
    return np.linalg.norm(H[:6] - H[6], axis=1)


@pytest.fixture(scope="module")
def results():
    return {s["id"]: s for s in paper.compute_results(DATA) if s["kind"] == "example"}


def _row(results, sid, label):
    (r,) = [r for r in results[sid]["rows"] if r["label"] == label]
    return r


# --------------------------------------------------------------------------- inputs


def test_equation_numbers_come_from_the_method_table():
    assert list(paper.EQUATIONS) == [1, 2, 3, 4, 5]
    assert tuple(paper.EQUATIONS.values()) == PAPER_METHODS
    for eq, name in paper.EQUATIONS.items():
        assert TABLE[name].defined_in == f"paper eq. ({eq})"
        assert TABLE[name].is_paper
    assert paper.EQUATIONS[1] == "face-normal"


def test_package_data_is_the_default_examples_file():
    from_path = paper.load_examples(EXAMPLES)
    assert from_path["examples"] == DATA["examples"]
    assert from_path["heptahedra"].keys() == E.keys()
    for name, H in E.items():
        assert H.shape == (7, 3)
        np.testing.assert_array_equal(from_path["heptahedra"][name], H)


def test_tool_transform_is_the_library_transform_with_sigma_0_1():
    H = E["E4"]
    for eq, name in paper.EQUATIONS.items():
        np.testing.assert_array_equal(
            paper.transform(H, eq, "consistent", "unit"),
            hs.transform(H, name, sigma=0.1, orientation="consistent", scaling="unit"),
        )


# ----------------------------------------------------------------- docs/spec.md §5 values


def test_ex1_face_normal_half_e1_matches_printed_table_except_node3_sign():
    H = T(0.5 * E["E1"], "face-normal")
    printed = np.array(EX["Ex1"]["printed_nodes"])
    dev = np.abs(H - printed)
    dev[2, 0] = 0.0  # the sign typo, checked below
    assert dev.max() <= 0.02
    assert H[2, 0] == pytest.approx(-0.02, abs=0.005)  # computed -0.018
    assert printed[2, 0] == pytest.approx(-H[2, 0], abs=0.005)  # printed +0.02


def test_ex2_centroid_half_e1_nodes_1_2_4_5_and_known_misprints():
    H = T(0.5 * E["E1"], "centroid")
    printed = np.array(EX["Ex2"]["printed_nodes"])
    for k in (0, 1, 3, 4):  # nodes 1, 2, 4, 5
        np.testing.assert_allclose(H[k], printed[k], atol=0.01)
    np.testing.assert_allclose(H[2, :2], [-0.151, 0.151], atol=1e-3)  # printed (-.11, .15)
    assert H[5, 1] == pytest.approx(0.046, abs=1e-3)  # printed .40
    assert H[6, 2] == pytest.approx(0.351, abs=1e-3)  # printed .85


@pytest.mark.parametrize(("scale", "apex_z", "printed_z"), [(0.5, 0.35, 0.85), (1.0, 0.70, 1.7)])
def test_ex3_ex10_apex_printed_formula_and_erratum(scale, apex_z, printed_z):
    H = scale * E["E1"]
    X = T(H, "apex-centroid-fixed-base")
    np.testing.assert_array_equal(X[:6], H[:6])
    np.testing.assert_allclose(X[6], [0.0, 0.0, apex_z], atol=0.01)
    # what the paper printed: a + c_6 + σν_6
    nu6 = hs.normals(H, "paper")[6]
    alt = H[6] + hs.face_centroids(H)[6] + 0.1 * nu6 / np.sqrt(np.linalg.norm(nu6))
    assert alt[2] == pytest.approx(printed_z, abs=0.01)
    assert paper.apex_plus_centroid_formula(H) == pytest.approx(alt[2], abs=1e-12)


def test_ex9_apex_transformation_on_e1():
    H = T(E["E1"], "apex")
    np.testing.assert_array_equal(H[:6], E["E1"][:6])
    np.testing.assert_allclose(H[6], [0.0, 0.0, 1.1], atol=0.01)


def test_ex11_unit_scaling_lateral_edges():
    H = E["E11"]
    s1 = T(H, "apex", "unit")
    s2 = T(s1, "apex", "unit")
    np.testing.assert_allclose(lateral(s1), [6.40, 5.00, 5.74, 7.00, 9.85, 9.43], atol=0.01)
    np.testing.assert_allclose(lateral(s2), [6.33, 4.90, 5.66, 6.93, 9.80, 9.38], atol=0.01)
    c = T(H, "centroid", "unit")
    np.testing.assert_allclose(lateral(c), [4.29, 3.30, 1.94, 2.14, 2.51, 3.66], atol=0.01)
    f = T(c, "apex-centroid-fixed-base", "unit")
    np.testing.assert_array_equal(f[:6], c[:6])
    np.testing.assert_allclose(f[6], [3.40, 5.33, 6.54], atol=0.01)


def test_ex12_unit_scaling_on_e4():
    H = T(E["E4"], "apex-centroid-fixed-base", "unit")
    np.testing.assert_allclose(H[6], [2.5, 3.0, 1.1], atol=0.01)
    np.testing.assert_allclose(lateral(H), [3.36, 2.5, 2.5, 3.36, 2.5, 2.5], atol=0.01)


def test_s6_energies_along_apex_iterates():
    H = E["S6"]
    center = np.array(EX["S6"]["center"])
    e = paper.energy_iterates(H, center)
    np.testing.assert_allclose(e, [0.7534, 0.7657, 0.7781, 0.7901], atol=1e-4)
    # the same by hand, paper orientation, sqrt scaling
    X, manual = H, []
    for _ in range(4):
        manual.append(hs.energy(X, center=center))
        X = T(X, "apex")
    np.testing.assert_allclose(manual, e, rtol=0, atol=1e-14)
    e2 = paper.energy_iterates(H, center, sigma=0.2)
    np.testing.assert_allclose(np.diff(e2), [0.0248, 0.0256, 0.0270], atol=1e-4)


# --------------------------------------------------------------------------- paper §4.1, §4.2


PAPER_INPUTS = {
    "E1": E["E1"],
    "0.5*E1": 0.5 * E["E1"],
    "E4": E["E4"],
    "E7": E["E7"],
    "E11": E["E11"],
    "S6": E["S6"],
}


@pytest.mark.parametrize("scaling", ["sqrt", "unit"])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", list(PAPER_INPUTS))
def test_vertex_centroid_not_preserved(name, method, scaling):
    H = PAPER_INPUTS[name]
    shift = np.linalg.norm(T(H, method, scaling).mean(axis=0) - H.mean(axis=0))
    assert shift > 1e-3


@pytest.mark.parametrize("orientation", ["paper", "consistent"])
@pytest.mark.parametrize("method", METHODS)
def test_scale_invariance_on_e1_sqrt_only(method, orientation):
    H, s = E["E1"], 0.5
    sqrt_dev = np.abs(
        T(s * H, method, "sqrt", orientation) - s * T(H, method, "sqrt", orientation)
    )
    assert sqrt_dev.max() < 1e-12
    unit_dev = np.abs(
        T(s * H, method, "unit", orientation) - s * T(H, method, "unit", orientation)
    )
    assert unit_dev.max() > 1e-2


# --------------------------------------------------------------------------- other errata


def test_paper_normals_n5_n6_n7_point_out_of_a_positive_element():
    H = paper.regular_hexagonal_pyramid()
    assert hs.volume(H) > 0
    inward = H.mean(axis=0) - hs.face_centroids(H)
    paper_sign = np.einsum("ij,ij->i", hs.normals(H, "paper"), inward)
    consistent_sign = np.einsum("ij,ij->i", hs.normals(H, "consistent"), inward)
    assert np.all(paper_sign[:4] > 0)
    assert np.all(paper_sign[4:] < 0)
    assert np.all(consistent_sign > 0)


def test_mean_ratio_variants():
    tet = np.vstack([np.zeros(3), paper.W_REGULAR.T])
    assert paper.tet_mean_ratio_variant(tet, paper.W_REGULAR) == pytest.approx(1.0)
    # printed, unsquared norm: sqrt(3) * edge, not scale invariant
    assert paper.tet_mean_ratio_variant(tet, paper.W_REGULAR, squared=False) == pytest.approx(
        np.sqrt(3)
    )
    assert paper.tet_mean_ratio_variant(2 * tet, paper.W_REGULAR, squared=False) == pytest.approx(
        2 * np.sqrt(3)
    )
    assert paper.tet_mean_ratio_variant(tet, paper.W_PRINTED) < 0.95
    assert paper.W_REGULAR[2, 2] == pytest.approx(0.8165, abs=1e-4)
    # the standard variant is the library's mean ratio (inverted tets: 0)
    tets = hs.decompose(E["E7"])
    ours = [paper.tet_mean_ratio_variant(t, paper.W_REGULAR) for t in tets]
    np.testing.assert_allclose(ours, hs.tet_mean_ratio(tets), atol=1e-12)
    assert np.mean(ours) == pytest.approx(hs.mean_ratio(E["E7"]), abs=1e-12)


def test_ex8_sigmas_from_printed_directions_are_the_printed_ones_up_to_sign():
    d = np.array(EX["Ex8"]["printed_directions"])
    sig = paper.equal_edge_sigmas(E["E4"], d)
    np.testing.assert_allclose(
        np.abs(sig), EX["Ex8"]["printed_sigma_for_equal_consecutive_base_edges"], atol=0.05
    )
    assert sum(s < 0 for s in sig) == 3


# --------------------------------------------------------------------------- the document


def test_verdicts_are_consistent(results):
    for s in results.values():
        for r in s["rows"]:
            assert r["verdict"] in paper.VERDICTS
            if r["tol"] is not None and r["verdict"] == paper.REPRODUCED:
                assert r["max_dev"] <= r["tol"] + 1e-9
            if r["tol"] is not None and r["verdict"] != paper.REPRODUCED:
                assert r["max_dev"] > r["tol"]


@pytest.mark.parametrize(
    ("sid", "label", "verdict"),
    [
        ("Ex1", "h3'", paper.ERRATUM),
        ("Ex1", "h1'", paper.REPRODUCED),
        ("Ex2", "h3'", paper.ERRATUM),
        ("Ex2", "h6'", paper.ERRATUM),
        ("Ex2", "h7'", paper.ERRATUM),
        ("Ex2", "h4'", paper.REPRODUCED),
        ("Ex3", "h7'", paper.ERRATUM),
        ("Ex10", "h7'", paper.ERRATUM),
        ("Ex7", "q(H)", paper.NOT_REPRODUCIBLE),
        ("Ex9", "(2): h7'", paper.REPRODUCED),
        ("Ex11", "(2) step 1: lateral edges", paper.REPRODUCED),
        ("Ex11", "(2) step 2: lateral edges", paper.REPRODUCED),
        ("Ex11", "(5) after (3): h7''", paper.REPRODUCED),
        ("Ex12", "h7'", paper.REPRODUCED),
        ("Ex12", "lateral edges", paper.REPRODUCED),
        ("S6", "energy, steps 1-4", paper.NOT_REPRODUCIBLE),
        ("S6", "changing cost with σ = 0.2", paper.NOT_REPRODUCIBLE),
    ],
)
def test_row_verdicts(results, sid, label, verdict):
    assert _row(results, sid, label)["verdict"] == verdict


def test_every_example_is_covered(results):
    ids = set(results)
    assert {f"Ex{k}" for k in range(1, 13)} <= ids
    assert "S6" in ids


@pytest.fixture(scope="module")
def document():
    return paper.render_markdown(paper.compute_results(DATA))


def test_render_is_deterministic(document):
    b = paper.render_markdown(paper.compute_results(paper.load_examples(EXAMPLES)))
    assert document == b
    assert document.splitlines()[0].startswith("> Generated by `python -m tools.paper`")
    assert "do not edit by hand" in document.splitlines()[0].lower()


def test_document_names_only_repository_files_and_new_method_names(document):
    assert "SPEC" not in document
    assert "../" not in document and "seed/" not in document  # no path outside the repository
    assert "docs/spec.md §5" in document
    assert "hepsmooth/data/paper_examples.json" in document
    assert "`bdame`" not in document.replace("was called `bdame`", "")
    assert "`getme`" not in document.replace("was called `getme`", "")
    assert "(1) `face-normal`" in document
    assert "`decomposition`" in document


def test_committed_document_is_up_to_date(tmp_path):
    out = tmp_path / "reproduction.md"
    subprocess.run(
        [sys.executable, "-m", "tools.paper", "--output", str(out)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    assert DOC.is_file(), "docs/reproduction.md missing: run python -m tools.paper"
    assert out.read_bytes() == DOC.read_bytes(), (
        "docs/reproduction.md is stale: regenerate it with python -m tools.paper"
    )


def test_check_option(tmp_path, capsys):
    out = tmp_path / "reproduction.md"
    assert main(["--check", "--output", str(out)]) == 1  # missing
    assert not out.exists()
    assert main(["--output", str(out)]) == 0
    assert main(["--check", "--output", str(out)]) == 0
    out.write_text(out.read_text(encoding="utf-8") + "edited\n", encoding="utf-8")
    assert main(["--check", "--output", str(out)]) == 1
    assert "stale" in capsys.readouterr().err


def test_missing_examples_file_is_a_clear_error(tmp_path, capsys):
    missing = tmp_path / "nope.json"
    with pytest.raises(SystemExit) as exc:
        main(["--examples", str(missing), "--output", str(tmp_path / "x.md")])
    assert exc.value.code == 2
    assert str(missing) in capsys.readouterr().err
    assert not (tmp_path / "x.md").exists()
