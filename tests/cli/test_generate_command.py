"""`hepsmooth generate` through the in-process entry point hepsmooth.cli.main."""

import numpy as np

from hepsmooth import io
from hepsmooth.mesh.generate import honeycomb


def test_command_line(tmp_path, capsys):
    from hepsmooth.cli import main

    out = tmp_path / "h.vtu"
    args = ["generate", "honeycomb", str(out), "--nx", "2", "--ny", "2", "--nz", "1"]
    assert main([*args, "--distort", "0.2", "--edge", "2", "--height", "1.5"]) == 0
    got = io.read(out)
    assert got.num_cells == 28
    np.testing.assert_array_equal(got.points, honeycomb(2, 2, 1, 0.2, 0, 2.0, 1.5).points)
    assert main(["generate", "honeycomb", str(tmp_path / "h.msh"), "--nx", "2"]) == 2
    assert "cannot store heptahedron" in capsys.readouterr().err
    assert not (tmp_path / "h.msh").exists()
