"""The one method table (``hepsmooth.methods``) and everything that must agree with it."""

from __future__ import annotations

import argparse
import subprocess
import sys

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth import methods
from hepsmooth.cli import build_parser
from hepsmooth.mesh.smoothing import PHASE_PARAMETERS
from hepsmooth.testing import reference as ref
from hepsmooth.testing.samples import noisy_pyramids


def _choices(command: str) -> tuple[str, ...]:
    """The ``--method`` choices of a sub-command of the CLI."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    action = next(a for a in sub.choices[command]._actions if a.dest == "method")
    return tuple(action.choices)


def test_cli_offers_exactly_the_librarys_methods():
    assert _choices("smooth") == methods.MESH_METHODS
    assert _choices("transform") == methods.TRANSFORMATIONS
    assert _choices("examples") == methods.TRANSFORMATIONS


def test_every_method_has_one_kind_and_unique_name():
    kinds = {m.kind for m in methods.METHODS.values()}
    assert kinds == {methods.TRANSFORMATION, methods.MESH}
    assert set(methods.TRANSFORMATIONS).isdisjoint(methods.MESH_METHODS)
    assert len(methods.METHODS) == len(methods.TRANSFORMATIONS) + len(methods.MESH_METHODS)


def test_paper_methods_are_equations_one_to_five_in_order():
    eqs = [methods.METHODS[m].defined_in for m in methods.PAPER_METHODS]
    assert eqs == [f"paper eq. ({i})" for i in range(1, 6)]
    assert all(methods.METHODS[m].node_rule is not None for m in methods.PAPER_METHODS)


def test_transform_and_smooth_accept_exactly_the_transformations():
    H = hs.elements.regular_pyramid()[None] + 0.05
    for m in methods.TRANSFORMATIONS:
        assert hs.transform(H, m).shape == H.shape
    for m in (*methods.MESH_METHODS, "bdame"):
        with pytest.raises(ValueError, match="method must be one of"):
            hs.transform(H, m)
        with pytest.raises(ValueError, match="method must be one of"):
            hs.smooth(H, m)


def test_default_sigma_comes_from_the_table():
    H = noisy_pyramids(5, seed=3)
    for m in methods.TRANSFORMATIONS:
        sigma = methods.default_sigma(m)
        np.testing.assert_array_equal(hs.transform(H, m), hs.transform(H, m, sigma=sigma))


def test_the_reference_implements_every_transformation():
    assert tuple(ref.PAPER_TRANSFORMS) == methods.PAPER_METHODS
    H = noisy_pyramids(7, seed=1)
    for m in methods.TRANSFORMATIONS:
        expected = ref.transform(H, m, 0.3)
        np.testing.assert_allclose(hs.transform(H, m, sigma=0.3), expected, rtol=1e-12, atol=1e-12)


def test_mesh_methods_run_known_phases_and_smooth_mesh_accepts_exactly_them():
    for m in methods.MESH_METHODS:
        assert methods.METHODS[m].phases and set(methods.METHODS[m].phases) <= set(
            PHASE_PARAMETERS
        )
    mesh = hs.honeycomb(1, 1, 1)
    for m in (*methods.TRANSFORMATIONS, "smart-laplace"):
        with pytest.raises(ValueError, match="method must be one of"):
            hs.smooth_mesh(mesh, m)


def test_methods_command_lists_the_table():
    out = subprocess.run(
        [sys.executable, "-m", "hepsmooth", "methods"], capture_output=True, text=True, check=True
    ).stdout
    listed = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert listed == list(methods.METHODS)
