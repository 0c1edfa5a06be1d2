"""Element-level untangling (docs/spec.md §3.1, issue 24 item 4): ``smooth(H)`` on tangled
elements ends regular, or says per element why not."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import hepsmooth as hs
from hepsmooth.cli.text import paper_heptahedra
from hepsmooth.elements import regular_bipyramid, regular_pyramid
from hepsmooth.elements import untangle as u
from hepsmooth.testing import reference as ref
from hepsmooth.testing import reference_bipyramid as refb


def winding_by_loop(H: np.ndarray, family: str) -> int:
    """The base winding of one element with scalar arithmetic (an independent oracle)."""
    n = len(H) - (1 if family == "pyramid" else 2)
    c = [sum(H[i][k] for i in range(n)) / n for k in range(3)]
    top = H[n]
    bottom = c if family == "pyramid" else H[n + 1]
    ax = [top[k] - bottom[k] for k in range(3)]
    norm = math.sqrt(sum(a * a for a in ax))
    ax = [a / norm for a in ax]
    # an orthonormal frame (e1, e2) of the plane normal to the axis
    helper = [1.0, 0.0, 0.0] if abs(ax[0]) < 0.9 else [0.0, 1.0, 0.0]
    e1 = np.cross(ax, helper)
    e1 = e1 / math.sqrt(float(e1 @ e1))
    e2 = np.cross(ax, e1)
    angles = [math.atan2(float((H[i] - c) @ e2), float((H[i] - c) @ e1)) for i in range(n)]
    total = 0.0
    for i in range(n):
        d = angles[(i + 1) % n] - angles[i]
        total += (d + math.pi) % (2 * math.pi) - math.pi
    return round(total / (2 * math.pi))


def test_the_papers_invalid_examples_become_regular():
    names, H = paper_heptahedra()
    S, info = hs.smooth(H, return_info=True)
    assert not info.valid_input[names.index("E1")] and not info.valid_input[names.index("E4")]
    assert info.converged.all(), info.reasons()
    assert hs.is_regular(S).all()
    assert ref.valid(S).all()  # the independent BDAMe volumes
    assert info.untangled[[names.index("E1"), names.index("E4")]].all()
    assert not info.untangled[names.index("E11")]  # a valid input is not moved first
    assert "untangled" in info.summary()


def test_untangle_off_keeps_the_fixed_point_and_says_why():
    names, H = paper_heptahedra()
    S, info = hs.smooth(H, return_info=True, untangle="off")
    e1 = names.index("E1")
    assert not info.converged[e1]
    assert info.winding[e1] == 2 == winding_by_loop(S[e1], "pyramid")  # the doubled triangle
    assert ref.valid(S[e1 : e1 + 1]).all()  # positive BDAMe tets, yet tangled
    assert info.reasons()[e1] == "tangled input, untangle='off'"


@pytest.mark.parametrize(("family", "n"), [("pyramid", 3), ("pyramid", 4), ("pyramid", 5),
                                         ("pyramid", 6), ("pyramid", 7), ("bipyramid", 4),
                                         ("bipyramid", 6)])  # fmt: skip
def test_random_tangled_elements_become_regular(family, n):
    rng = np.random.default_rng(n + 10 * (family == "bipyramid"))
    size = 400 if n == 7 else 1500  # heptagons take up to ~1000 steps
    H = rng.normal(size=(size, n + (1 if family == "pyramid" else 2), 3))
    S, info = hs.smooth(H, return_info=True, family=family, max_iter=1000 if n == 7 else 300)
    assert info.tangled_input.mean() > 0.4  # most random node sets are tangled
    assert info.converged.all(), {r for r in info.reasons() if r}
    assert hs.is_regular(S, family=family).all()
    oracle = ref.valid if family == "pyramid" else refb.valid
    if family == "pyramid" and n != 6:
        oracle = hs.valid
    assert oracle(S).all()
    assert {winding_by_loop(s, family) for s in S[:50]} == {1}


def test_winding_matches_the_scalar_oracle():
    rng = np.random.default_rng(3)
    for family, k in (("pyramid", 7), ("bipyramid", 6)):
        H = rng.normal(size=(300, k, 3))
        np.testing.assert_array_equal(
            u.base_winding(H, family), [winding_by_loop(h, family) for h in H]
        )
    doubled = regular_pyramid(3)[[0, 1, 2, 0, 1, 2, 3]].copy()
    doubled[:6] += 1e-3 * rng.normal(size=(6, 3)) * [1, 1, 0]
    assert u.base_winding(doubled[None])[0] == 2
    assert u.base_winding(regular_pyramid(6)[None])[0] == 1
    assert u.base_winding((regular_pyramid(6) * [1, 1, -1])[None])[0] == -1


@pytest.mark.parametrize("family", ["pyramid", "bipyramid"])
def test_regular_fit_recovers_a_moved_regular_element(family):
    rng = np.random.default_rng(4)
    T = u.regular_template(family, 7 if family == "pyramid" else 8)
    Q = Rotation.random(20, random_state=5).as_matrix()
    X = 2.5 * np.einsum("ki,nji->nkj", T, Q) + rng.normal(size=(20, 1, 3))
    np.testing.assert_allclose(u.regular_fit(X, family), X, atol=1e-12)


def test_regular_fit_rotation_agrees_with_scipy():
    rng = np.random.default_rng(6)
    X = rng.normal(size=(30, 7, 3))
    T = u.regular_template("pyramid", 7).copy()
    fit = u.regular_fit(X)
    for x, f in zip(X, fit, strict=True):
        x0 = x - x.mean(axis=0)
        rot, _ = Rotation.align_vectors(x0, T)  # scipy's Kabsch: x0 ~ rot(T)
        scale = np.sqrt((x0**2).sum(axis=1).mean())
        np.testing.assert_allclose(f - x.mean(axis=0), scale * rot.apply(T), atol=1e-10)
    assert (hs.volume(fit) > 0).all()  # a proper rotation: never mirrored


def test_the_blend_is_the_smallest_that_untangles():
    rng = np.random.default_rng(8)
    H = rng.normal(size=(400, 7, 3))
    X = H.copy()
    tangled = u.tangled_array(H)
    blend, degenerate = u.untangle_elements(X)
    assert not degenerate.any()
    np.testing.assert_array_equal(X[~tangled], H[~tangled])  # bit-identical
    assert not u.tangled_array(X).any()
    i = np.flatnonzero(tangled & (blend < 1))
    R = u.regular_fit(H[i])
    t = (blend[i] - 2.0**-u.STEPS)[:, None, None]
    assert u.tangled_array(H[i] + t * (R - H[i])).all()  # one bisection step less: tangled


def test_degenerate_and_unattractive_elements_say_why():
    H = np.stack([np.zeros((7, 3)), regular_pyramid(6) * [1, 1, -1]])
    S, info = hs.smooth(H, return_info=True)
    assert info.reasons()[0] == "all nodes coincide: no shape to untangle"
    np.testing.assert_array_equal(S[0], 0.0)
    assert info.converged[1] and info.untangled[1]
    rng = np.random.default_rng(9)
    octagonal = regular_pyramid(8) + 0.1 * rng.normal(size=(3, 9, 3))
    S, info = hs.smooth(octagonal, return_info=True, max_iter=300)
    assert not info.converged.any() and info.restarted.all()
    assert all(r.startswith("ends in the winding-2 star") for r in info.reasons())


def test_restart_regularizes_the_heptagonal_stars():
    rng = np.random.default_rng(3)
    star = regular_pyramid(7)[[0, 2, 4, 6, 1, 3, 5, 7]]  # {7/2}: the base wound twice
    H = star + 0.02 * rng.normal(size=(4, 8, 3))
    _, off = hs.smooth(H, return_info=True, untangle="off")
    assert not off.converged.any() and (off.winding == 2).all()  # the star attracts them
    S, info = hs.smooth(H, return_info=True)
    assert info.restarted.any() and info.converged.all()
    assert hs.is_regular(S).all()


def test_float32_and_input_untouched():
    rng = np.random.default_rng(11)
    H = rng.normal(size=(200, 6, 3)).astype(np.float32)
    keep = H.copy()
    S, info = hs.smooth(H, return_info=True, family="bipyramid")
    np.testing.assert_array_equal(H, keep)
    assert S.dtype == np.float32 and info.converged.mean() > 0.99


def test_dask_smooth_takes_untangle():
    import dask.array as da

    import hepsmooth.dask as hd

    _, H = paper_heptahedra()
    out = hd.smooth(da.from_array(H, chunks=2), untangle="off").compute()
    np.testing.assert_array_equal(out, hs.smooth(H, untangle="off"))
    np.testing.assert_array_equal(hd.smooth(H).compute(), hs.smooth(H))


def test_bad_untangle_option():
    with pytest.raises(ValueError, match="untangle must be one of 'auto', 'off'"):
        hs.smooth(regular_pyramid(6), untangle="yes")


def test_bipyramid_template_is_the_regular_octahedron():
    T = u.regular_template("bipyramid", 6)
    np.testing.assert_allclose(T / np.linalg.norm(T[0]), regular_bipyramid(4), atol=1e-15)


def test_steps_after_untangling_match_the_reference():
    rng = np.random.default_rng(12)
    H = rng.normal(size=(60, 7, 3))
    start = H.copy()
    u.untangle_elements(start)
    got, info = hs.smooth(H, max_iter=3, tol=0.0, return_info=True)
    Y = start
    for _ in range(3):
        Y = ref.smooth_step(Y, "decomposition", 2.0)
    keep = ~info.restarted  # those still tangled after 3 steps took 3 more from a restart
    assert keep.sum() > 30
    np.testing.assert_allclose(got[keep], Y[keep], rtol=0, atol=1e-9)


def test_elements_that_never_tangle_are_bit_identical_to_untangle_off():
    rng = np.random.default_rng(21)
    H = regular_pyramid(6) + 0.4 * rng.normal(size=(600, 7, 3))
    auto, info = hs.smooth(H, return_info=True)
    off = hs.smooth(H, untangle="off")
    clean = ~info.tangled_input & ~info.restarted
    assert 0.2 < clean.mean() < 1.0  # both kinds are in the set
    np.testing.assert_array_equal(auto[clean], off[clean])
