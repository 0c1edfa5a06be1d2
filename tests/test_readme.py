"""The README's promises: its Python blocks run, its method table and test command are current."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

from hepsmooth import methods

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)


def test_python_blocks_run(tmp_path, monkeypatch):
    """Every Python block, in order, in one namespace, from a directory with the sample data."""
    blocks = _blocks("python")
    assert len(blocks) >= 2
    shutil.copytree(ROOT / "data", tmp_path / "data")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md python block {i + 1}", "exec"), namespace)
    assert (tmp_path / "smoothed.vtu").stat().st_size > 0


def test_method_table_is_the_librarys():
    assert methods.markdown_table() in README


def test_ci_runs_the_readme_test_command():
    commands = [b.strip() for b in _blocks("bash")]
    test_command = next(c for c in commands if "pytest" in c)
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert test_command in ci
    assert os.access(ROOT / ".ci" / "run", os.R_OK)
