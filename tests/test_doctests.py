"""The public API's docstrings: numpydoc sections, and their ``Examples`` run as doctests.

The modules are those that define the names of ``hepsmooth.__all__`` (not every module of
the package, so that collection imports nothing more than ``import hepsmooth`` does).
Each example imports what it uses: it runs in an empty namespace, as a reader's would.
"""

from __future__ import annotations

import doctest
import importlib
import inspect

import pytest

import hepsmooth

#: Documented by the mesh driver's own docstring work (issue 23), not checked here yet.
NOT_CHECKED = ("__version__", "smooth_mesh")
PUBLIC = [name for name in hepsmooth.__all__ if name not in NOT_CHECKED]
MODULES = sorted(
    {
        inspect.getmodule(getattr(hepsmooth, name)).__name__
        for name in hepsmooth.__all__
        if name != "__version__"
    }
)
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def run_examples(module_name: str) -> tuple[int, int, str]:
    """``(failed, attempted, report)`` of the doctests in the docstrings of ``module_name``."""
    module = importlib.import_module(module_name)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    report: list[str] = []
    for test in doctest.DocTestFinder().find(module, module_name, globs={}):
        runner.run(test, out=report.append)
    failed, attempted = runner.summarize(verbose=False)
    return failed, attempted, "".join(report)


@pytest.mark.parametrize("module_name", MODULES)
def test_examples_run(module_name):
    failed, _, report = run_examples(module_name)
    assert not failed, report


@pytest.mark.parametrize("name", PUBLIC)
def test_numpydoc_sections(name):
    obj = getattr(hepsmooth, name)
    doc = inspect.getdoc(obj) or ""
    sections = {"Examples"}
    if inspect.isfunction(obj):
        sections |= {"Parameters", "Returns"}  # and Raises where it checks its input
    for section in sorted(sections):
        assert f"\n{section}\n{'-' * len(section)}\n" in doc, f"{name}: no {section} section"
    examples = doc.split("\nExamples\n--------\n", 1)[1]
    assert ">>> " in examples, f"{name}: its Examples section has no doctest"
