"""Input errors are one class, told from bugs by where they are raised (issue 26, item 5)."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.errors import InputError, InputTypeError, from_validation, input_checks
from hepsmooth.io import MeshFileError
from hepsmooth.mesh.untangle import TangledMeshError

from .helpers import SAMPLE


def test_the_library_errors_are_input_errors_and_stay_value_errors():
    assert issubclass(MeshFileError, InputError) and issubclass(TangledMeshError, InputError)
    assert issubclass(InputError, ValueError) and issubclass(InputTypeError, TypeError)
    mesh = hs.read(SAMPLE)
    with pytest.raises(InputError, match="max_iter must be an integer >= 0"):
        hs.smooth_mesh(mesh, max_iter=-1)  # the element layer's check, converted
    with pytest.raises(InputTypeError, match="reorient must be True or False"):
        hs.smooth_mesh(mesh, reorient="yes")
    with pytest.raises(InputError, match="no point-data array"):
        hs.smooth_mesh(mesh, displace="nothing")


def test_input_checks_convert_and_keep_the_message():
    with pytest.raises(InputTypeError, match=r"^bad type$"), input_checks():
        raise TypeError("bad type")
    with pytest.raises(InputError, match=r"^bad value$"), input_checks():
        raise ValueError("bad value")


def test_from_validation_judges_by_the_raising_module():
    from hepsmooth.elements import validation

    try:
        validation.as_count(-1, "n")
    except ValueError as exc:
        assert from_validation(exc)
    try:
        np.zeros(3) + np.zeros(4)
    except ValueError as exc:
        assert not from_validation(exc)
    assert not from_validation(ValueError("never raised")) and from_validation(InputError("x"))
