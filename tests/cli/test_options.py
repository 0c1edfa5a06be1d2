"""The smooth command's options are the library's (issue 23 item 2): one home per default."""

from __future__ import annotations

import dataclasses

import pytest

from hepsmooth.cli import build_parser
from hepsmooth.cli.commands.smooth import smooth_keywords
from hepsmooth.mesh.options import NodePolicy, RunFlags, TargetChoice
from hepsmooth.mesh.phases import PHASE_KEYWORDS
from hepsmooth.mesh.smoothing import RunOptions
from hepsmooth.methods import DEFAULT_MESH_METHOD, MESH_METHODS


def _parse(*flags: str):
    return build_parser().parse_args(["smooth", "in.vtu", "out.vtu", *flags])


@pytest.mark.parametrize("method", MESH_METHODS)
def test_cli_defaults_are_the_library_defaults(method):
    args = _parse("--method", method)
    assert RunOptions.of(method, **smooth_keywords(args)) == RunOptions.of(method)
    assert args.method == "getme" or method != DEFAULT_MESH_METHOD


def test_every_option_field_has_its_flag():
    args = vars(_parse())
    fields = [f.name for cls in (NodePolicy, RunFlags, TargetChoice)
              for f in dataclasses.fields(cls)]  # fmt: skip
    for name in (*PHASE_KEYWORDS, *fields):
        if name != "progress":
            assert name in args, name


def test_old_spellings_of_the_flags_still_parse():
    old = smooth_keywords(_parse("--free-interfaces", "--boundary", "fixed"))
    new = smooth_keywords(_parse("--interfaces", "slide", "--boundary", "hold"))
    assert old["interfaces"] == new["interfaces"] == "slide"
    with pytest.warns(DeprecationWarning):
        assert RunOptions.of("getme", **old) == RunOptions.of("getme", **new)
    assert _parse("--fixed", "ids.txt").hold == _parse("--hold", "ids.txt").hold == "ids.txt"
