"""MFEM's TMOP untangler on a legacy-VTK mesh, as an external benchmark peer.

Run by the Python of a separate virtual environment that has PyMFEM (``pip install mfem
numpy``; never a dependency of hepsmooth)::

    driver.py [--time-limit S] [options] IN.vtk OUT.npy

It reads ``IN.vtk`` (linear tets, pyramids, wedges, hexahedra; the layout
``benchmarks/untangling.py`` writes) into an MFEM mesh as the cells are (not through MFEM's
VTK reader, which turns inverted cells inside out), holds every boundary node (essential
conditions on every boundary attribute; the boundary is the skin), and minimizes MFEM's 3D
untangling shape metric 313, ``|T|^2 / (3 (det T - tau0)^(2/3))``, ``tau0`` below the
smallest ``det T`` and moved by ``TMOPNewtonSolver`` (``SetMinDetPtr``), with
``IDEAL_SHAPE_UNIT_SIZE`` targets: the settings of the 3D untangling sample of MFEM's
``miniapps/meshing/mesh-optimizer.cpp`` (``-mid 313 -tid 1 -rtol 1e-5 -li 50 -qo 4 -fd``:
Newton with MINRES, finite-difference derivatives, as 313 has no analytic ones; Gauss-
Lobatto points of order 4), on the linear (order 1) mesh, 50 Newton iterations at most.

It writes the node positions after, in the order of the file's ``POINTS``, as an ``(N, 3)``
``.npy`` array, and prints one JSON line on stdout (what MFEM prints goes to stderr):
``seconds`` (the solve's wall time), ``setup_seconds``, ``iterations`` (Newton),
``converged``, ``stopped_by_time_limit``, ``min_detT_before``/``min_detT_after`` (the
smallest ``det T`` at the quadrature points), ``fd_retries``/``fd_scale`` (see
:func:`solve`), ``energy_before``/``energy_after``, ``error`` (None, or the first line of
the exception; then nothing else). See README.md.

Smoothing against targets (``benchmarks/targets.py``): ``--metric 303`` (shape), ``321``
(shape and size, ``|T - T^-t|^2``), ``315`` (size), ``332``/``338`` (shape + ``--gamma``
size), any other 3D metric MFEM has without parameters; ``--target-id`` MFEM's
``-tid``: 1 ``IDEAL_SHAPE_UNIT_SIZE`` (the default), 2 ``IDEAL_SHAPE_EQUAL_SIZE``, 3
``IDEAL_SHAPE_GIVEN_SIZE``, 4 ``GIVEN_SHAPE_AND_SIZE``; the given sizes and shapes are those
of the input positions, or of ``--target-points P.npy`` (``(N, 3)``, the file's ``POINTS``
order: e.g. the undistorted mesh). Only 313 takes ``tau0``; the others are barriers
(``TMOPNewtonSolver``'s line search keeps ``det T > 0``) and have analytic derivatives
(``--no-fd``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

#: VTK cell type -> MFEM's ``Mesh.Add*``. The node orders are the same: hepsmooth's (and
#: gmsh's) positive wedge is MFEM's positive prism (MFEM's VTK reader permutes wedges by
#: ``(0, 2, 1, 3, 5, 4)``, the older VTK convention, which would invert every one).
CELLS = {10: "AddTet", 12: "AddHex", 13: "AddWedge", 14: "AddPyramid"}
#: MFEM's ``-tid`` numbers of the targets (``TargetConstructor.TargetType``).
TARGETS = {1: "IDEAL_SHAPE_UNIT_SIZE", 2: "IDEAL_SHAPE_EQUAL_SIZE",
           3: "IDEAL_SHAPE_GIVEN_SIZE", 4: "GIVEN_SHAPE_AND_SIZE"}  # fmt: skip
#: Metrics that take a weight ``gamma`` of their size part (MFEM 4.10).
GAMMA_METRICS = (328, 332, 338)


def make_metric(tmop, metric_id: int, mindet, gamma: float):
    """MFEM's 3D metric ``metric_id``: 313 with ``tau0`` in ``mindet``, 328/332/338 with
    ``gamma``, others as they are."""
    cls = getattr(tmop, f"TMOP_Metric_{metric_id:03d}", None)
    if cls is None or metric_id < 300:
        raise ValueError(f"no 3D TMOP metric {metric_id} in this MFEM")
    if metric_id == 313:
        return cls(mindet)
    if metric_id in GAMMA_METRICS:
        return cls(gamma)
    return cls()


def read_legacy_vtk(path: str) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """``POINTS``, ``CELLS`` (one node list a cell) and ``CELL_TYPES`` of a legacy ASCII VTK
    unstructured grid (the layout ``benchmarks/untangling.py`` writes)."""
    tokens = open(path, encoding="ascii").read().split()
    i = tokens.index("POINTS")
    n = int(tokens[i + 1])
    points = np.array(tokens[i + 3 : i + 3 + 3 * n], dtype=float).reshape(n, 3)
    i = tokens.index("CELLS")
    m, size = int(tokens[i + 1]), int(tokens[i + 2])
    flat = np.array(tokens[i + 3 : i + 3 + size], dtype=np.int64)
    cells, k = [], 0
    for _ in range(m):
        cells.append(flat[k + 1 : k + 1 + flat[k]])
        k += flat[k] + 1
    i = tokens.index("CELL_TYPES")
    types = np.array(tokens[i + 2 : i + 2 + m], dtype=int)
    return points, cells, types


def build_mesh(mfem, path: str):
    """An MFEM mesh of the file's cells, as they are: MFEM's own VTK reader swaps the nodes
    of every linear cell it finds inverted (``CheckElementOrientation(true)``), which would
    turn a tangled mesh into a folded one it sees as valid. The boundary is the skin
    (``FinalizeTopology`` makes it, attribute 1)."""
    points, cells, types = read_legacy_vtk(path)
    unknown = sorted(set(types.tolist()) - set(CELLS))
    if unknown:
        raise ValueError(f"VTK cell types {unknown} not taken (tets, hexes, wedges, pyramids)")
    mesh = mfem.Mesh(3, len(points), len(cells), 0, 3)
    for p in points:
        mesh.AddVertex(*map(float, p))
    for c, t in zip(cells, types, strict=True):
        getattr(mesh, CELLS[int(t)])(*map(int, c), 1)
    mesh.FinalizeTopology(True)
    mesh.Finalize(False, False)
    return mesh, points


def min_det(mfem, mesh, irules, order: int) -> float:
    """The smallest ``det(T)`` at the quadrature points: ``det(J)`` of the mesh's
    transformation over that of its geometry's ideal element (as the solver measures it;
    per cell, so that a mixed mesh gets each type's own)."""
    m = math.inf
    for i in range(mesh.GetNE()):
        geom = mesh.GetElementBaseGeometry(i)
        w = mfem.Geometries.GetGeomToPerfGeomJac(geom).Det()
        ir = irules.Get(geom, order)
        T = mesh.GetElementTransformation(i)
        for j in range(ir.GetNPoints()):
            T.SetIntPoint(ir.IntPoint(j))
            m = min(m, T.Jacobian().Det() / w)
    return m


def run(args: argparse.Namespace) -> dict:
    import mfem.ser as mfem

    tmop = mfem.tmop
    t0 = time.perf_counter()
    mesh, P0 = build_mesh(mfem, args.input)
    dim = mesh.Dimension()
    V = np.array([mesh.GetVertexArray(i) for i in range(mesh.GetNV())])
    if V.shape != P0.shape or not np.array_equal(V, P0):
        raise ValueError("MFEM's vertices are not the file's POINTS in order")

    fec = mfem.H1_FECollection(1, dim)
    fes = mfem.FiniteElementSpace(mesh, fec, dim)  # byNODES: x[d * N + i]
    mesh.SetNodalFESpace(fes)
    x = mfem.GridFunction(fes)
    mesh.SetNodalGridFunction(x)
    x.SetTrueVector()
    x.SetFromTrueVector()
    x0 = mfem.GridFunction(fes)
    x0.Assign(x)
    h0 = min(mesh.GetElementSize(i) for i in range(mesh.GetNE()))

    irules = mfem.IntegrationRules(0, mfem.Quadrature1D.GaussLobatto)
    detj = min_det(mfem, mesh, irules, args.quad_order)
    result = {"min_detT_before": detj, "cells": mesh.GetNE(), "nodes": mesh.GetNV()}

    # tau0, below the smallest det(T): the miniapp's 0.01 h0 under it (h0 the smallest cell
    # size), or the solver's own 1.5 times it (it sets that at its first step) when lower:
    # on a nearly flat cell h0 ~ 1e-7 and a finite-difference step would cross tau0 at once
    mindet = mfem.doublep()
    mindet.assign(min(detj - 0.01 * h0, 1.5 * detj) if detj < 0.0 else 0.0)
    metric = make_metric(tmop, args.metric, mindet, args.gamma)
    kind = getattr(tmop.TargetConstructor, TARGETS[args.target_id])
    target = tmop.TargetConstructor(kind)
    if args.target_points:  # the target's sizes/shapes from other positions (same cells)
        T = np.load(args.target_points)
        if T.shape != P0.shape:
            raise ValueError(f"--target-points has shape {T.shape}, not {P0.shape}")
        x0.Assign(mfem.Vector(np.ascontiguousarray(T.T).ravel()))
    target.SetNodes(x0)
    result.update(metric=args.metric, target=TARGETS[args.target_id])
    integ = tmop.TMOP_Integrator(metric, target)
    integ.SetIntegrationRules(irules, args.quad_order)
    if args.fd:
        integ.EnableFiniteDifferences(x)
        integ.SetFDhScale(args.fd_scale)
    form = mfem.NonlinearForm(fes)
    form.AddDomainIntegrator(integ)
    form.SetEssentialBC(mfem.intArray([1] * mesh.bdr_attributes.Max()))
    energy_before = form.GetGridFunctionEnergy(x)

    minres = mfem.MINRESSolver()
    minres.SetMaxIter(args.linear_iterations)
    minres.SetRelTol(1e-12)
    minres.SetAbsTol(0.0)
    minres.SetPrintLevel(-1)
    ir = irules.Get(mesh.GetTypicalElementGeometry(), args.quad_order)
    solver = tmop.TMOPNewtonSolver(ir, 1 if args.lbfgs else 0)
    solver.SetIntegrationRules(irules, args.quad_order)
    if not args.lbfgs:
        solver.SetPreconditioner(minres)
    if args.metric == 313:
        solver.SetMinDetPtr(mindet)
    solver.SetMaxIter(args.iterations)
    solver.SetRelTol(args.rtol)
    solver.SetAbsTol(0.0)
    solver.SetPrintLevel(1 if args.verbose else -1)
    solver.SetOperator(form)
    setup = time.perf_counter() - t0

    t1 = time.perf_counter()
    b = mfem.Vector(0)
    x.SetTrueVector()
    steps = solve(mfem, solver, integ, mindet, b, x.GetTrueVector(), args, t1)
    x.SetFromTrueVector()
    seconds = time.perf_counter() - t1

    n = mesh.GetNV()
    X = np.array(x.GetDataArray(), copy=True)
    P = np.stack([X[d * n : (d + 1) * n] for d in range(dim)], axis=1)
    np.save(args.output, P)
    result.update(
        seconds=seconds,
        setup_seconds=setup,
        **steps,
        min_detT_after=min_det(mfem, mesh, irules, args.quad_order),
        energy_before=finite(energy_before),
        energy_after=finite(form.GetGridFunctionEnergy(x)),
        error=None,
    )
    return result


def finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


class TimeLimit(Exception):
    """Raised from the solver's controller to stop it past the time limit."""


def watch(mfem, mindet, limit: float | None, t_start: float):
    """An ``IterativeSolverController`` that keeps the displacement and ``tau0`` of the last
    Newton iterate (``TMOPNewtonSolver`` solves for the displacement from the positions of
    the call's start, and writes the positions only at its end), to restart from, and stops
    the solver past ``limit`` seconds (by an exception through MFEM: its controllers can
    only end a solve as converged)."""

    class Watch(mfem.IterativeSolverController):
        def __init__(self):
            super().__init__()
            self.it, self.r0, self.d, self.tau0, self.stopped = 0, None, None, None, False

        def MonitorResidual(self, it, norm, r, final):
            self.it = it
            if self.r0 is None:
                self.r0 = norm

        def MonitorSolution(self, it, norm, d, final):
            self.d, self.tau0 = np.array(d.GetDataArray(), copy=True), mindet.value()
            if not final and limit is not None and time.perf_counter() - t_start > limit:
                self.stopped = True
                raise TimeLimit

        def RequiresUpdatedSolution(self):
            return True

    return Watch()


def solve(mfem, solver, integ, mindet, b, xt, args, t_start: float) -> dict:
    """One ``solver.Mult``, unless it stops: past the time limit (the positions are then
    the last iterate's), or on a residual that is not finite (NaN). That one is retried
    from the last iterate (positions and ``tau0``) with a finite-difference step 10 times
    smaller, at most 5 times: metric 313 is ``(tau - tau0)^(-2/3)``, and once ``tau0`` is
    close under the smallest ``det(T)`` (the solver keeps it at 1.5 times a negative
    minimum, and at 0 once the mesh is untangled) a difference step of MFEM's default size
    can cross it. A retry goes on to the first call's goal (``rtol`` times its first
    residual norm) with the iterations left; an L-BFGS retry starts a new memory."""
    w = watch(mfem, mindet, args.time_limit, t_start)
    solver.SetController(w)
    it, retries, scale = 0, 0, args.fd_scale
    out = {"stopped_by_time_limit": False}
    X = xt.GetDataArray()  # the positions (a view)
    while True:
        start = X.copy()
        w.d = None
        solver.SetMaxIter(args.iterations - it)
        try:
            solver.Mult(b, xt)
            it += solver.GetNumIterations()
            out["converged"] = bool(solver.GetConverged())
            break
        except Exception as exc:  # MFEM's wrapper turns TimeLimit into "unknown exception"
            if w.stopped:
                it += w.it
                X[:] = start + w.d
                out.update(converged=False, stopped_by_time_limit=True)
                break
            if "IsFinite" not in str(exc) or retries == 5 or not args.fd or w.d is None:
                raise
            it += w.it
            X[:] = start + w.d
            mindet.assign(w.tau0)
            retries += 1
            scale *= 10.0
            integ.SetFDhScale(scale)
            solver.SetRelTol(0.0)
            solver.SetAbsTol(args.rtol * w.r0)
            if args.verbose:
                print(f"non-finite residual: retry {retries}, step scale {scale:g}",
                      file=sys.stderr)  # fmt: skip
    return {"iterations": it, "fd_retries": retries, "fd_scale": scale, **out}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--iterations", type=int, default=50, help="Newton iterations (-ni)")
    p.add_argument("--rtol", type=float, default=1e-5, help="Newton relative tolerance")
    p.add_argument("--linear-iterations", type=int, default=50, help="MINRES iterations (-li)")
    p.add_argument("--quad-order", type=int, default=4, help="quadrature order (-qo)")
    p.add_argument("--no-fd", dest="fd", action="store_false", help="analytic derivatives")
    p.add_argument("--fd-scale", type=float, default=1e3,
                   help="finite-difference step: cell size / this (MFEM's 1e3)")  # fmt: skip
    p.add_argument("--lbfgs", action="store_true", help="L-BFGS, not Newton (-st 1)")
    p.add_argument("--time-limit", type=float, help="stop the iterations after S seconds")
    p.add_argument("--metric", type=int, default=313,
                   help="MFEM's 3D metric (-mid): 313 untangling (default), 303 shape, "
                   "321 shape+size, 315 size, 332/338 shape + gamma size")  # fmt: skip
    p.add_argument("--gamma", type=float, default=0.5, help="size weight of 328/332/338")
    p.add_argument("--target-id", type=int, default=1, choices=sorted(TARGETS),
                   help="MFEM's -tid: 1 ideal unit, 2 ideal equal size, 3 ideal shape "
                   "given size, 4 given shape and size")  # fmt: skip
    p.add_argument("--target-points", help="(N, 3) .npy: the target's positions (default: "
                   "the input's)")  # fmt: skip
    p.add_argument("--verbose", action="store_true")
    args = p.parse_args(argv)
    json_out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)  # what MFEM prints goes to stderr, the JSON line alone to stdout
    try:
        result = run(args)
        code = 0
    except Exception as exc:  # one JSON line whatever happens
        result = {"error": (str(exc).strip().splitlines() or [type(exc).__name__])[0]}
        code = 1
    print(json.dumps(result), file=json_out, flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
