"""Mesh smoothing: GETMe simultaneous, sequential and combined, and the smart Laplacian.

SPEC §4. Every volume cell type of a mixed mesh (``tetra``, ``pyramid``,
``wedge``, ``hexahedron``, ``heptahedron``) is transformed with its regularizing
decomposition GETMe (:func:`hepsmooth.cells.cell_decomposition`: the cell split
into tets, each tet takes a classic GETMe step, each node moves to the mean of
its images) and measured by its *normalized* quality: the mean ratio over its
decomposition tets divided by that of the best-shaped cell of its type
(:data:`hepsmooth.cells.Q_MAX`), so 1 means ideal for every type. A cell is
invalid when one of its decomposition tets has non-positive volume.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from . import _validate as v
from ._meshdata import MeshArrays, mesh_arrays
from ._meshloops import MeshHistory, MeshState, run_iterations, run_sequential
from .cells import SMOOTH_TYPES
from .mesh import Mesh

METHODS = ("getme", "getme-simultaneous", "getme-sequential", "laplace")

#: GETMe σ of both phases (dimensionless with ``ν = n / sqrt|n|``), chosen from
#: measurements on distorted honeycombs and tet/wedge/hex/mixed blocks (see ``smooth_mesh``).
DEFAULT_SIGMA = 0.5
#: Relaxation ρ of the simultaneous and the sequential phase (SPEC §4 defaults).
DEFAULT_RELAXATION = 1.0
DEFAULT_SEQUENTIAL_RELAXATION = 0.01
#: Iteration limits (SPEC §4 reference defaults).
DEFAULT_MAX_ITER = 10_000
DEFAULT_MAX_STEPS = 1_000_000
DEFAULT_TOL = 1e-4

#: Block types whose cells are 0D-2D: their nodes move with the volume cells.
_LOW_DIMENSIONAL = ("vertex", "line", "triangle", "quad", "polygon", "pixel")

Progress = Callable[[int, float, float], object]


# --- reports -----------------------------------------------------------------------------


@dataclass(frozen=True)
class TypeStats:
    """Statistics of the cells of one type (or ``"all"``).

    ``min``/``mean``/``max``: normalized quality; ``energy_*``: mean tet energy
    (only from :meth:`CellQuality.stats` with energies). NaN where not available
    or for an empty type.
    """

    count: int
    invalid: int
    min: float
    mean: float
    max: float
    energy_min: float = np.nan
    energy_mean: float = np.nan
    energy_max: float = np.nan

    @classmethod
    def of(cls, q: np.ndarray, valid: np.ndarray, energy: np.ndarray | None = None) -> TypeStats:
        if len(q) == 0:
            return cls(0, 0, np.nan, np.nan, np.nan)
        e = (np.nan,) * 3 if energy is None else (energy.min(), energy.mean(), energy.max())
        return cls(
            len(q),
            int((~valid).sum()),
            float(q.min()),
            float(q.mean()),
            float(q.max()),
            *(float(x) for x in e),
        )


class CellQuality(NamedTuple):
    """Per-cell measures of one cell type, in the mesh's order of that type's cells.

    ``quality (M,)``: mean ratio over the decomposition tets / ``Q_MAX[type]``
    (dimensionless, 1 = best-shaped cell; invalid cells score what their positive
    tets give, often > 0). ``valid (M,)`` bool: every decomposition tet positive.
    ``energy (M,)``: mean tet energy over the decomposition tets (SPEC §2.2; for
    tetra, pyramid and heptahedron the BDAMe energy of :func:`hepsmooth.energy`;
    1/3 for the regular tet, lower is better); ``None`` unless requested.
    """

    quality: np.ndarray
    valid: np.ndarray
    energy: np.ndarray | None

    def stats(self) -> TypeStats:
        return TypeStats.of(self.quality, self.valid, self.energy)


def _stats(q: np.ndarray, valid: np.ndarray, A: MeshArrays) -> dict[str, TypeStats]:
    """Per-type statistics and ``"all"`` (the types present, in ``SMOOTH_TYPES`` order)."""
    out = {
        SMOOTH_TYPES[t]: TypeStats.of(q[a:b], valid[a:b]) for t, (a, b) in A.type_ranges.items()
    }
    out["all"] = TypeStats.of(q, valid)
    return out


@dataclass
class MeshReport:
    """What :func:`smooth_mesh` did.

    ``iterations``: simultaneous (or Laplacian) iterations; ``sequential_steps``:
    GETMe-sequential steps (cells picked). ``converged``: the last phase stopped by
    its own criterion (mean improvement ``<= tol``; sequential: 20 cycles without
    a better minimum), not by its iteration limit. ``before``/``after``: per cell
    type and ``"all"``. ``history``: mean/min normalized quality after each
    iteration or sequential cycle (its ``min`` for sequential cycles is over cells
    with a free node, the quantity that phase maximizes). ``seconds``: wall time.
    ``reset_nodes``: node resets of the invalid-cell reset (SPEC §4 step 3), summed.
    """

    method: str
    iterations: int
    sequential_steps: int
    converged: bool
    before: dict[str, TypeStats]
    after: dict[str, TypeStats]
    history: MeshHistory
    seconds: float
    fixed_nodes: int
    reset_nodes: int
    parameters: dict[str, Any] = field(default_factory=dict)

    def table(self) -> str:
        """Before/after table of normalized quality per cell type (plain text)."""
        head = f"{'cell type':<12} {'count':>7} | {'invalid':>7} {'min':>6} {'mean':>6} {'max':>6}"
        head += f" | {'invalid':>7} {'min':>6} {'mean':>6} {'max':>6}"
        top = f"{'':<12} {'':>7} | {'before':^28} | {'after':^28}"
        lines = [top, head, "-" * len(head)]
        for name, b in self.before.items():
            a = self.after[name]
            if name == "all":
                lines.append("-" * len(head))
            lines.append(f"{name:<12} {b.count:>7} | {_cols(b)} | {_cols(a)}")
        steps = f"{self.iterations} iterations"
        if self.sequential_steps:
            steps += f", {self.sequential_steps} sequential steps"
        lines.append(
            f"{self.method}: {steps}, {self.seconds:.2f} s, {self.fixed_nodes} fixed nodes"
            + ("" if self.converged else " (stopped at the iteration limit)")
        )
        return "\n".join(lines)


def _cols(s: TypeStats) -> str:
    return f"{s.invalid:>7} {s.min:6.3f} {s.mean:6.4f} {s.max:6.3f}"


# --- input checks ------------------------------------------------------------------------


def _check_mesh(mesh: Any) -> Mesh:
    if not isinstance(mesh, Mesh):
        raise TypeError(f"mesh must be a hepsmooth Mesh, got {type(mesh).__name__}")
    if not np.isfinite(mesh.points).all():
        bad = np.flatnonzero(~np.isfinite(mesh.points).all(axis=1))
        raise ValueError(f"mesh has {len(bad)} points with non-finite coordinates: {bad[:5]}")
    return mesh


def _fixed_mask(mesh: Mesh, fixed: Any, fix_boundary: bool) -> np.ndarray:
    """Fixed nodes: the boundary (optional), ``fixed``, and the nodes of cells hepsmooth
    cannot evaluate (passthrough polyhedra, quadratic and unknown volume cells)."""
    P = mesh.num_points
    mask = np.zeros(P, dtype=bool)
    if not isinstance(fix_boundary, (bool, np.bool_)):
        raise TypeError(f"fix_boundary must be True or False, got {fix_boundary!r}")
    if fix_boundary:
        mask[mesh.boundary_nodes()] = True
    if fixed is not None:
        f = np.asarray(fixed)
        if f.dtype == bool:
            if f.shape != (P,):
                raise ValueError(f"a boolean fixed mask must have shape ({P},), got {f.shape}")
            mask |= f
        else:
            if f.size and not np.issubdtype(f.dtype, np.integer):
                raise TypeError(f"fixed must be node indices or a boolean mask, got {f.dtype}")
            f = f.astype(np.int64).ravel()
            if f.size and (f.min() < 0 or f.max() >= P):
                raise ValueError(f"fixed node indices must lie in 0..{P - 1}")
            mask[f] = True
    for b in mesh.blocks:
        if b.type not in SMOOTH_TYPES and not b.type.startswith(_LOW_DIMENSIONAL):
            mask[b.cells.ravel()] = True
    return mask


def _require_valid(state: MeshState, mesh: Mesh) -> None:
    bad = np.flatnonzero(~state.valid)
    if not len(bad):
        return
    first = ", ".join(
        f"{int(state.A.global_ids[c])} ({SMOOTH_TYPES[state.A.ctype[c]]})" for c in bad[:5]
    )
    more = ", ..." if len(bad) > 5 else ""
    raise ValueError(
        f"the start mesh has {len(bad)} invalid cell{'s' if len(bad) > 1 else ''} (a "
        f"decomposition tet with volume <= 0): cells {first}{more}; mesh smoothing needs "
        "a valid start mesh (untangle or fix those cells first)"
    )


def _opt(value: Any, default: Any, check: Callable[[Any, str], Any], name: str) -> Any:
    return default if value is None else check(value, name)


# --- public API --------------------------------------------------------------------------


def cell_quality(mesh: Mesh, energy: bool = True) -> dict[str, CellQuality]:
    """Normalized quality, validity and (optionally) energy of every volume cell, by type.

    Returns ``{type: CellQuality}`` for the types of ``SMOOTH_TYPES`` present
    (other cells are not measured). Arrays follow ``mesh.cells(type)``'s order.
    See :class:`CellQuality` for the measures; ``energy=False`` skips the energy.
    """
    from .kernels import mesh as km

    mesh = _check_mesh(mesh)
    A = mesh_arrays(mesh)
    q = np.empty(A.num_cells)
    ok = np.empty(A.num_cells, dtype=bool)
    e = np.empty(A.num_cells) if energy else None
    for t, (a, b) in A.type_ranges.items():
        kernels = km.KERNELS[t]
        kernels.evaluate(mesh.points, a, b, A.cptr, A.cnodes, q, ok)
        if e is not None:
            kernels.evaluate_energy(mesh.points, a, b, A.cptr, A.cnodes, e)
    return {
        SMOOTH_TYPES[t]: CellQuality(q[a:b], ok[a:b], None if e is None else e[a:b])
        for t, (a, b) in A.type_ranges.items()
    }


def smooth_mesh(
    mesh: Mesh,
    method: str = "getme",
    *,
    sigma: float | None = None,
    relaxation: float | None = None,
    max_iter: int | None = None,
    tol: float = DEFAULT_TOL,
    eta: float = 0.0,
    fixed: Any = None,
    fix_boundary: bool = True,
    progress: Progress | None = None,
    sequential_relaxation: float | None = None,
    max_steps: int | None = None,
) -> tuple[Mesh, MeshReport]:
    """Smooth the node positions of a valid mixed volume mesh (SPEC §4).

    Parameters
    ----------
    mesh : Mesh
        Must be valid (every decomposition tet of every cell positive), else
        ``ValueError`` naming how many cells are invalid and the first few. Never
        modified.
    method : str
        ``"getme"`` (default): combined GETMe, simultaneous then sequential on its
        result. ``"getme-simultaneous"``: raises the mean quality. ``"getme-sequential"``:
        raises the minimum quality (worst cell first). ``"laplace"``: smart
        Laplacian (a node moves to the mean of its edge neighbours only if every
        cell around it stays valid and their summed quality increases), the baseline.
    sigma : float >= 0, default 0.5
        GETMe step ``σ`` of both phases (dimensionless: normals are scaled
        ``n / sqrt|n|``). Measured (simultaneous, ρ = 1): on distorted honeycombs and
        on distorted tet-, wedge- and hex-only blocks every σ from 0.3 to 2 ends within
        0.1 % of the same mean quality, larger σ in fewer iterations (0.3: 15-23,
        0.5: 11-16, 0.78: 9-13); on a mixed hex/pyramid/tet/wedge block the final
        mean drops with σ (0.8312 at 0.3, 0.8302 at 0.5, 0.8284 at 0.78 = GpuMesh's
        tet value, 0.8235 at 1.5). Sequentially, σ = 0.5 also gave the best combined
        minimum on the shipped sample. The same σ = 0.5 regularizes single elements
        (SPEC §1.4, ``hepsmooth.smooth``).
    relaxation : float in (0, 1], default 1
        ``ρ`` of the simultaneous phase, ``x'' = (1-ρ) x + ρ x'`` (SPEC default 1).
    max_iter : int, default 10 000
        Iteration limit of the simultaneous (or Laplacian) phase.
    tol : float >= 0, default 1e-4
        The simultaneous/Laplacian phase stops when the mean normalized quality
        improves by ``<= tol`` in one iteration; the best mesh seen is returned.
    eta : float >= 0, default 0
        Simultaneous averaging weights ``w = (1 - q)^η`` (``η = 0``: plain mean).
    fixed : node indices or boolean mask ``(P,)``, optional
        Nodes to keep in place, in addition to the boundary if ``fix_boundary``.
    fix_boundary : bool, default True
        Fix the nodes of faces that belong to exactly one volume cell.
    progress : callable ``(iteration, mean_quality, min_quality)``, optional
        Called after every simultaneous/Laplacian iteration and every 1000
        sequential steps (``iteration`` = steps of that phase so far).
    sequential_relaxation : float in (0, 1], default 0.01
        ``ρ`` of the sequential phase (SPEC default).
    max_steps : int, default 1 000 000
        Step limit of the sequential phase (it otherwise stops after 20 cycles of 100
        steps without a better minimum).

    Returns
    -------
    (Mesh, MeshReport)
        A new mesh: the input's topology and data with smoothed points (fixed nodes
        bit-identical), and a :class:`MeshReport`.

    Notes
    -----
    Nodes of cells hepsmooth cannot evaluate (polyhedra other than heptahedra,
    quadratic or unknown volume cells) are fixed so that those cells keep their
    shape; nodes of 0D-2D cells move with the volume. ``relaxation``/``max_iter``/
    ``eta``/``tol`` belong to the simultaneous or Laplacian phase and
    ``sequential_relaxation``/``max_steps`` to the sequential phase: passing one
    the chosen method has no use for raises ``ValueError``.
    """
    t0 = time.perf_counter()
    mesh = _check_mesh(mesh)
    method = v.as_choice(method, "method", METHODS)
    _reject_unused(method, relaxation, max_iter, eta, sequential_relaxation, max_steps, sigma)
    sigma = _opt(sigma, DEFAULT_SIGMA, v.as_nonnegative, "sigma")
    relaxation = _opt(relaxation, DEFAULT_RELAXATION, v.as_fraction, "relaxation")
    seq_relax = _opt(
        sequential_relaxation,
        DEFAULT_SEQUENTIAL_RELAXATION,
        v.as_fraction,
        "sequential_relaxation",
    )
    max_iter = _opt(max_iter, DEFAULT_MAX_ITER, v.as_count, "max_iter")
    max_steps = _opt(max_steps, DEFAULT_MAX_STEPS, v.as_count, "max_steps")
    tol = v.as_nonnegative(tol, "tol")
    eta = v.as_nonnegative(eta, "eta")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be callable or None, got {type(progress).__name__}")
    fixed_mask = _fixed_mask(mesh, fixed, fix_boundary)

    A = mesh_arrays(mesh)
    if A.num_cells == 0:
        raise ValueError(
            f"the mesh has no cells to smooth (supported: {', '.join(SMOOTH_TYPES)}); "
            f"it has {mesh.cell_types}"
        )
    state = MeshState(A, mesh.points, ~fixed_mask)
    _require_valid(state, mesh)
    before = _stats(state.q, state.valid, A)
    history = MeshHistory()
    history.add("start", 0, state.mean, state.min)
    iterations, steps, converged, resets = _run(
        method, state, sigma, relaxation, eta, seq_relax, max_iter, max_steps, tol, history,
        progress,
    )  # fmt: skip

    report = MeshReport(
        method=method,
        iterations=iterations,
        sequential_steps=steps,
        converged=converged,
        before=before,
        after=_stats(state.q, state.valid, A),
        history=history,
        seconds=time.perf_counter() - t0,
        fixed_nodes=int(fixed_mask.sum()),
        reset_nodes=resets,
        parameters=_parameters(
            method, sigma, relaxation, seq_relax, max_iter, max_steps, tol, eta
        ),
    )
    return mesh.with_points(state.P), report


def _run(
    method: str,
    state: MeshState,
    sigma: float,
    relaxation: float,
    eta: float,
    seq_relax: float,
    max_iter: int,
    max_steps: int,
    tol: float,
    history: MeshHistory,
    progress: Progress | None,
) -> tuple[int, int, bool, int]:
    """Run the phases of ``method``: ``(iterations, sequential steps, converged, resets)``."""
    resets = 0

    def getme() -> int:
        nonlocal resets
        n = state.getme_step(sigma, relaxation, eta)
        resets += n
        return n

    def laplace() -> int:
        nonlocal resets
        n = state.laplace_step()
        resets += n
        return n

    iterations = steps = 0
    converged = True
    if method in ("getme", "getme-simultaneous"):
        iterations, converged = run_iterations(
            state, getme, "simultaneous", max_iter, tol, history, progress
        )
    elif method == "laplace":
        iterations, converged = run_iterations(
            state, laplace, "laplace", max_iter, tol, history, progress
        )
    if method in ("getme", "getme-sequential"):
        steps, converged = run_sequential(state, sigma, seq_relax, max_steps, history, progress)
    return iterations, steps, converged, resets


def _reject_unused(
    method: str,
    relaxation: Any,
    max_iter: Any,
    eta: Any,
    sequential_relaxation: Any,
    max_steps: Any,
    sigma: Any,
) -> None:
    """Refuse parameters that ``method`` would silently ignore."""
    unused = []
    if method == "getme-sequential":
        unused += [("relaxation", relaxation), ("max_iter", max_iter)]
        if eta != 0.0:
            unused.append(("eta", eta))
    if method in ("getme-simultaneous", "laplace"):
        unused += [("sequential_relaxation", sequential_relaxation), ("max_steps", max_steps)]
    if method == "laplace":
        unused += [("sigma", sigma), ("relaxation", relaxation)]
        if eta != 0.0:
            unused.append(("eta", eta))
    names = [n for n, val in unused if val is not None]
    if names:
        raise ValueError(f"method {method!r} does not use {', '.join(names)}")


def _parameters(
    method: str,
    sigma: float,
    relaxation: float,
    seq_relax: float,
    max_iter: int,
    max_steps: int,
    tol: float,
    eta: float,
) -> dict[str, Any]:
    """The parameters the run used (for the report), by phase."""
    out: dict[str, Any] = {}
    if method != "laplace":
        out["sigma"] = sigma
    if method in ("getme", "getme-simultaneous"):
        out.update(relaxation=relaxation, eta=eta, max_iter=max_iter, tol=tol)
    if method == "laplace":
        out.update(max_iter=max_iter, tol=tol)
    if method in ("getme", "getme-sequential"):
        out.update(sequential_relaxation=seq_relax, max_steps=max_steps)
    return out


__all__ = [
    "METHODS",
    "CellQuality",
    "MeshHistory",
    "MeshReport",
    "TypeStats",
    "cell_quality",
    "smooth_mesh",
]
