"""hepsmooth warmup: every kernel compiled (or loaded) once, so first jobs do not wait."""

from __future__ import annotations

from hepsmooth.mesh.warmup import _every_type, warm_up

from ..helpers import run


def test_warm_up_covers_every_cell_type_and_reports_each_step():
    import hepsmooth as hs

    mesh = _every_type()
    q = hs.cell_quality(mesh)
    assert set(q) == {*hs.elements.cells.TYPE_NAMES, "polyhedron"}
    assert all(c.valid.all() for c in q.values())
    steps = []
    seconds = warm_up(lambda name, s: steps.append((name, s)))
    assert seconds >= sum(s for _, s in steps) * 0.99
    names = [n for n, _ in steps]
    assert names[:2] == ["mesh: getme (float64)", "mesh: getme-simultaneous (float64)"]
    assert {"mesh: getme (float32)", "mesh: tetra only", "mesh: hexahedron only",
            "mesh: every table type", "mesh: every cell type"} <= set(names)  # fmt: skip
    assert any(n.startswith("elements (float32)") for n, _ in steps)
    assert {"untangling: sample", "untangling: every cell type"} <= set(names)
    assert "mesh: Verdict metrics" in names


def test_warmup_from_the_command_line():
    """``--target portable``: the kernels this suite runs (the default, ``host``, would
    compile all of them again for this CPU: tests/test_kernel_bundle.py checks it)."""
    from hepsmooth.kernels.bundle import PORTABLE_CPU, _host_has_portable_features

    proc = run("warmup", "--quiet", "--target", "portable")
    assert proc.returncode == 0, proc.stderr
    target = PORTABLE_CPU if _host_has_portable_features() else "host"
    assert f"kernels for {target} compiled or loaded in" in proc.stdout
