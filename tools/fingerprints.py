"""Fingerprints of smoothing results: a refactoring must leave them bit-identical.

Smooths the shipped samples and small gmsh meshes (distorted interiors, a boundary layer,
two regions, a tangled start) with every mesh method and the node policies, in one
process, in Dask parts and as a ``.pvtu`` in pieces, plus element smoothing, and prints
(or writes) one SHA-256 of the output points and the run's counters per case. Run it
before and after a change and compare::

    python -m tools.fingerprints --out /tmp/before.json
    python -m tools.fingerprints --out /tmp/after.json --compare /tmp/before.json

Not part of the test run (cold numba compiles and LocalClusters: minutes).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

import hepsmooth as hs
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.testing import gmsh_meshes, samples

DATA = Path(__file__).resolve().parents[1] / "data"
MESH_METHODS = ("getme", "getme-simultaneous", "getme-sequential", "laplace")


def _digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _mesh_record(out: hs.Mesh, info: hs.MeshInfo) -> dict[str, Any]:
    return {
        "points": _digest(out.points),
        "iterations": info.iterations,
        "steps": info.sequential_steps,
        "resets": info.reset_nodes,
        "min": float(info.after["all"].min),
        "mean": float(info.after["all"].mean),
    }


def _meshes() -> Iterator[tuple[str, Callable[[], hs.Mesh]]]:
    yield "honeycomb_distorted", lambda: hs.read(DATA / "honeycomb_distorted.vtu")
    yield "prisms_distorted", lambda: hs.read(DATA / "prisms_distorted.vtu")
    yield "dual_sphere", lambda: hs.read(DATA / "dual_sphere.vtu")
    yield "hybrid_box", lambda: distort_interior(gmsh_meshes.hybrid_box(0.3), 0.3, seed=1)
    yield "layered_block", lambda: distort_interior(samples.layered_block(4), 0.25, seed=2)


def _cases() -> Iterator[tuple[str, Callable[[], dict[str, Any]]]]:
    for name, load in _meshes():
        for method in MESH_METHODS:
            yield f"{name}/{method}", _one(load, method)
    sphere = lambda: distort_interior(gmsh_meshes.hex_sphere(0.5), 0.2, seed=3)  # noqa: E731
    yield "hex_sphere/getme/slide", _one(sphere, "getme", boundary="slide")
    yield "hex_sphere/laplace/slide", _one(sphere, "laplace", boundary="slide")
    boxes = lambda: distort_interior(gmsh_meshes.two_boxes(0.25), 0.2, seed=4)  # noqa: E731
    yield "two_boxes/getme/interfaces-slide", _one(boxes, "getme", interfaces="slide")
    yield "two_boxes/getme/tagged-free", _one(boxes, "getme", tagged="free")
    wedge = lambda: gmsh_meshes.extruded_tet_wedge(growth=1.3)  # noqa: E731
    yield "extruded_wedge/getme/layers-auto", _one(wedge, "getme")
    yield "extruded_wedge/getme/layers-hold", _one(wedge, "getme", layers="hold")
    yield "tangled_honeycomb/getme", _one(_tangled, "getme")
    yield "honeycomb/getme/float32", _one(_float32, "getme")
    for method in ("getme", "getme-simultaneous", "laplace"):
        yield f"dask/prisms_distorted/{method}", _dask(method)
    yield "pvtu/prisms_distorted/getme", _pvtu
    yield "elements/heptahedra", _elements


def _one(load: Callable[[], hs.Mesh], method: str, **options: Any):
    def run() -> dict[str, Any]:
        out, info = hs.smooth_mesh(load(), method, return_info=True, **options)
        return _mesh_record(out, info)

    return run


def _tangled() -> hs.Mesh:
    mesh = hs.read(DATA / "honeycomb_distorted.vtu")
    P = mesh.points.copy()
    inner = np.setdiff1d(np.arange(len(P)), mesh.boundary_nodes())
    P[inner[::7]] += 0.8 * (P[inner[::7]] - P[inner[::7]].mean(axis=0)) @ np.diag([1, -1, 1])
    return mesh.with_points(P)


def _float32() -> hs.Mesh:
    mesh = hs.read(DATA / "honeycomb_distorted.vtu")
    return mesh.with_points(mesh.points.astype(np.float32))


def _dask(method: str):
    def run() -> dict[str, Any]:
        from hepsmooth.dask import smooth_mesh

        mesh = hs.read(DATA / "prisms_distorted.vtu")
        out, info = smooth_mesh(mesh, parts=2, method=method, return_info=True)
        return _mesh_record(out, info)

    return run


def _pvtu() -> dict[str, Any]:
    from hepsmooth.dask import smooth_pvtu

    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.pvtu", Path(tmp) / "out.pvtu"
        hs.write(src, hs.read(DATA / "prisms_distorted.vtu"), pieces=2)
        info = smooth_pvtu(src, dst)
        out = hs.read(dst)
        return {"points": _digest(out.points), "iterations": info.iterations,
                "steps": info.sequential_steps, "resets": info.reset_nodes,
                "min": float(info.after["all"].min)}  # fmt: skip


def _elements() -> dict[str, Any]:
    H = samples.noisy_pyramids(2000, noise=0.3, seed=5)
    out, info = hs.smooth(H, return_info=True)
    return {"points": _digest(out), "iterations": int(np.asarray(info.iterations).sum())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--compare", type=Path)
    ap.add_argument("--only", default="", help="run the cases whose name contains this")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    results: dict[str, Any] = {}
    for name, run in _cases():
        if args.only not in name:
            continue
        try:
            results[name] = run()
        except Exception as exc:  # a case that fails is part of the fingerprint
            results[name] = {"error": f"{type(exc).__name__}: {exc}"[:200]}
        print(name, results[name], flush=True)
    if args.out:
        args.out.write_text(json.dumps(results, indent=1, sort_keys=True))
    if args.compare:
        before = json.loads(args.compare.read_text())
        changed = [k for k in results if before.get(k) != results[k]]
        for k in changed:
            print(f"CHANGED {k}\n  before {before.get(k)}\n  after  {results[k]}")
        print(f"{len(results) - len(changed)} of {len(results)} cases identical")
        return 1 if changed else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
