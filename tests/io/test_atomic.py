"""Atomic writes: a failed write keeps the old file, no temporary files, permissions."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from hepsmooth import io
from hepsmooth.mesh.generate import honeycomb


def no_temp_files(directory):
    return [p.name for p in Path(directory).iterdir() if ".tmp" in p.name] == []


def test_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "keep.vtu"
    io.write(path, honeycomb(1, 1, 1))
    before = path.read_bytes()
    m = honeycomb(1, 1, 1)
    m.point_data = {"bad": np.array(["x"] * (m.num_points - 1))}  # wrong length
    with pytest.raises(ValueError, match="point_data 'bad'"):
        io.write(path, m)
    assert path.read_bytes() == before
    assert no_temp_files(tmp_path)


def test_write_into_missing_directory(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        io.write(tmp_path / "nope" / "h.vtu", honeycomb(1, 1, 1))


def test_written_file_permissions_follow_umask(tmp_path):
    path = tmp_path / "p.vtu"
    io.write(path, honeycomb(1, 1, 1))
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
