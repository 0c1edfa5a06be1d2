"""The untangling phase: a start mesh with invalid cells made valid (docs/spec.md §4.8).

Every mesh method begins with it when the start mesh has invalid cells and
``untangle="auto"``: free nodes near the invalid cells move, node by node, down the
untangling energy of the cells around them (:mod:`hepsmooth.kernels.mesh.untangle`)
until no cell is invalid; the method then runs on the valid mesh. Held nodes never move.

Rounds of ``sweeps`` Gauss-Seidel sweeps over the free nodes of the invalid cells; when
``patience`` rounds neither lower the number of invalid cells nor the energy by 1 %, the
node set grows by one ring of cells (``max_rings`` at most; :class:`UntangleParameters`
holds these defaults), since a node whose
neighbours are tangled too may have no valid position of its own, and a basic-GETMe
kick (``getme_kick``) moves it out of the local minimum.

:class:`Untangle` is the phase (a start phase of :mod:`hepsmooth.mesh.phases`) and
:func:`untangle_start` its body as every driver's preparation runs it (or the
refusal with ``untangle="off"``, or when cells cannot be untangled); :func:`refuse_folds`
refuses cells that overlap by their connectivity, which no node move can undo, and
:func:`refuse_degenerate` collapsed cells that are no cell type (zero volume, not tangled).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..elements.cells import CELL_TYPES
from ..errors import InputError
from ..methods import DEFAULT_UNTANGLE, MESH_SIGMA, UNTANGLE_MODES  # noqa: F401
from . import passes
from .arrays import KERNEL_TYPE_NAMES, POLY_TYPE, MeshArrays
from .collapsed import degenerate_cells, describe_degenerate
from .loops import MeshState, start_phase
from .model import Mesh
from .phases import Log, Phase, PhaseResult
from .polygonal import polygon_name
from .results import MeshHistory, Progress, UntangleResult
from .topology import folded_faces, mirrored_cells

#: Basic-GETMe iterations of a kick (``getme_kick``) when the descent is stuck.
KICK_ITERATIONS = 10


@dataclass(frozen=True)
class UntangleParameters:
    """The untangling phase (docs/spec.md §4.8): what to do with an invalid start, and the
    descent's rounds (module docstring)."""

    mode: str = DEFAULT_UNTANGLE
    allow_invalid: bool = False
    #: A determinant counts as untangled at ``tau`` times its cell's mean ``|d|``.
    tau: float = 0.1
    sweeps: int = 4
    patience: int = 6
    max_rings: int = 3
    max_rounds: int = 400


class Untangle(Phase):
    """The untangling phase: a start phase, run by ``prepare`` on the whole mesh (the one
    in-process ``MeshState``) in every driver; ``detail``: the :class:`UntangleResult`."""

    name = "untangle"
    Parameters = UntangleParameters
    start = True

    def run(self, state: MeshState, p: UntangleParameters, log: Log) -> PhaseResult:
        result = untangle_start(state, p, log.history, log.progress)
        return PhaseResult(iterations=result.rounds, converged=not result.invalid_after,
                           detail=result)  # fmt: skip


class TangledMeshError(InputError):
    """The start mesh has invalid cells that untangling could not (or was not asked to)
    make valid. ``result``: the :class:`UntangleResult` (None with ``untangle="off"``)."""

    def __init__(self, message: str, result: UntangleResult | None = None) -> None:
        super().__init__(message)
        self.result = result


def nodes_near(A: MeshArrays, cells: np.ndarray, free: np.ndarray, rings: int) -> np.ndarray:
    """The free nodes of the cells ``cells (C,) bool`` and of ``rings`` rings of cells around
    them, ascending."""
    sizes = np.diff(A.cptr)
    mask = np.zeros(A.num_points, dtype=bool)
    mask[A.cnodes[np.repeat(cells, sizes)]] = True
    for _ in range(rings):
        grown = A.cells_touching(mask)
        mask[A.cnodes[np.repeat(grown, sizes)]] = True
    return np.flatnonzero(mask & free).astype(np.int64)


def getme_kick(state: MeshState, nodes: np.ndarray) -> None:
    """``KICK_ITERATIONS`` GETMe simultaneous iterations without the invalid-cell reset
    ("basic GETMe", docs/spec.md §4.8) that move only ``nodes``: every cell around them is
    transformed toward its regular shape at once, which unfolds clusters of tangled nodes
    that node-by-node descent leaves in a local minimum."""
    free, slider = state.free, state.slider
    local = np.zeros_like(free)
    local[nodes] = True
    state.free, state.slider = local, None  # sliding nodes are not in ``nodes``
    try:
        for _ in range(KICK_ITERATIONS):
            state.getme_step(MESH_SIGMA, 1.0, 0.0, reset=False)
    finally:
        state.free, state.slider = free, slider


def untangle(
    state: MeshState,
    movable: np.ndarray,
    history: MeshHistory,
    progress: Progress | None,
    p: UntangleParameters = UntangleParameters(),
) -> UntangleResult:
    """Untangle ``state`` in place, moving only the nodes ``movable (P,) bool`` (module
    docstring); the best state seen (fewest invalid cells) is left there. ``history`` gets
    an ``"untangle"`` entry per round."""
    t0 = time.perf_counter()
    A = state.A
    bad = ~state.valid
    result = UntangleResult(invalid_before=int(bad.sum()))
    if not result.invalid_before:
        return result
    start_phase(progress, "untangle")
    sweeps = passes.untangle_passes(A).sweeps
    start = state.P.copy()
    best_P, best_n, best_f = state.P.copy(), result.invalid_before, np.inf
    kept = history.kept  # the entry of best_P
    rings, stall = 0, 0
    nodes = nodes_near(A, bad, movable, rings)
    # On a surface the corner determinants are taken about the reference normals, so the
    # descent moves nodes within the tangent planes; projecting them back after each round
    # keeps them on the surface.
    reproject = state.slider if _on_surface(state) else None
    for rnd in range(1, p.max_rounds + 1):
        f = sweeps(state.P, movable, nodes, A.topo, A.neighbours, p.tau, p.sweeps)
        if reproject is not None:
            reproject.project(state.P)
        state.evaluate()
        n = int((~state.valid).sum())
        history.add("untangle", rnd, state.mean, state.min)
        if progress is not None:
            progress(rnd, state.mean, state.min)
        result.rounds = rnd
        if n < best_n or (n == best_n and f < 0.99 * best_f):
            stall = 0
            if n < best_n:
                np.copyto(best_P, state.P)
                kept = len(history.phase) - 1
            best_n, best_f = min(n, best_n), min(f, best_f)
        else:
            stall += 1
        if n == 0 or (stall >= p.patience and rings == p.max_rings):
            break
        if stall >= p.patience:  # stuck: more room, and a push out of the local minimum
            rings, stall, best_f = rings + 1, 0, np.inf
            getme_kick(state, nodes_near(A, ~state.valid, movable, rings))
            if reproject is not None:
                reproject.project(state.P)
                state.evaluate()
            result.kicks += 1
        nodes = nodes_near(A, ~state.valid, movable, rings)
    if int((~state.valid).sum()) > best_n:
        np.copyto(state.P, best_P)
        state.evaluate()
        history.kept = kept
    else:
        history.keep()  # the last round's mesh stays
    result.invalid_after = int((~state.valid).sum())
    result.remaining = np.flatnonzero(~state.valid).astype(np.int64)
    result.cells = A.global_ids[bad].astype(np.int64)
    result.invalid_by_type = {
        name: int((~state.valid[c0:c1]).sum()) for name, (c0, c1) in A.ranges_by_name.items()
    }
    result.moved_nodes = int(np.any(state.P != start, axis=1).sum())
    result.seconds = time.perf_counter() - t0
    return result


def describe_invalid(state: MeshState, cells: np.ndarray, shown: int = 5) -> str:
    """``"12 (hexahedron, all 8 nodes held), 40 (tetra)"``: the first ``shown`` of the internal
    cells ``cells`` by their index in the mesh, each with its type and, where none of its
    nodes may move or it is degenerate (repeated node ids), why it cannot be untangled."""
    A = state.A
    parts = []
    for c in cells[:shown]:
        nodes = A.cnodes[A.cptr[c] : A.cptr[c + 1]]
        why = "" if state.free[nodes].any() else f", all {len(nodes)} nodes held"
        if len(np.unique(nodes)) < len(nodes):  # a collapse that is no table type
            why += ", degenerate: repeated nodes"
        name = KERNEL_TYPE_NAMES[A.ctype[c]]
        if A.polygons is not None:  # a polygon run's cell: by its size (triangle, quad, ...)
            name = polygon_name(len(nodes))
        parts.append(f"{int(A.global_ids[c])} ({name}{why})")
    return ", ".join(parts) + (", ..." if len(cells) > shown else "")


def failure_message(state: MeshState, result: UntangleResult) -> str:
    """The one-line error when untangling leaves invalid cells."""
    left = result.invalid_after
    return (
        f"untangling left {left} of {result.invalid_before} invalid cell"
        f"{'s' if result.invalid_before > 1 else ''} invalid (a decomposition tet or corner "
        f"with volume <= 0) after {result.rounds} rounds: cells "
        f"{describe_invalid(state, result.remaining)}; free more nodes (boundary='free', fewer "
        "fixed nodes) or pass allow_invalid=True (--allow-invalid) to get the best mesh found"
    )


# --- the phase's start in smooth_mesh's preparation -----------------------------------------


def require_valid(state: MeshState) -> None:
    """Refuse an invalid start mesh (``untangle="off"``)."""
    bad = np.flatnonzero(~state.valid)
    if not len(bad):
        return
    raise TangledMeshError(
        f"the start mesh has {len(bad)} invalid cell{'s' if len(bad) > 1 else ''} (a "
        f"decomposition tet or a corner with volume <= 0): cells {describe_invalid(state, bad)};"
        " with untangle='off' (--untangle off) mesh smoothing needs a valid start mesh"
    )


class DegenerateCellError(InputError):
    """The mesh has degenerate cells (repeated node ids that form no cell type,
    :func:`hepsmooth.mesh.collapsed.degenerate`): zero volume wherever the nodes are, so
    neither untangling nor smoothing can make them valid. ``cells``: their indices."""

    def __init__(self, message: str, cells: np.ndarray) -> None:
        super().__init__(message)
        self.cells = cells


def refuse_degenerate(mesh: Mesh, allow_invalid: bool) -> np.ndarray:
    """Degenerate cells (docs/spec.md §4.4) are no tangle: one line naming them, as
    :class:`DegenerateCellError` (a warning with ``allow_invalid``). Returns their indices."""
    cells = degenerate_cells(mesh)
    if not len(cells):
        return cells
    message = (
        f"{describe_degenerate(mesh, cells)}; no node move can give "
        f"{'them' if len(cells) > 1 else 'it'} volume (a collapse, not a tangle): re-mesh or "
        f"remove {'them' if len(cells) > 1 else 'it'}"
    )
    if not allow_invalid:
        raise DegenerateCellError(message, cells)
    warnings.warn(f"smooth_mesh: {message}", RuntimeWarning, stacklevel=4)
    return cells


def refuse_folds(mesh: Mesh, allow_invalid: bool) -> None:
    """Cells that overlap by their topology (``topology.folded_faces``, over the cells of table
    types, whose faces are outward by construction) are no tangle node moves can undo: one
    line naming them (a warning with ``allow_invalid``). Degenerate cells are refused first
    (:func:`refuse_degenerate`), and their faces, which collapse onto each other, are left
    out of the match."""
    degenerate = refuse_degenerate(mesh, allow_invalid)
    table = np.zeros(mesh.num_cells, dtype=bool)
    off = mesh.block_offsets()
    for i, b in enumerate(mesh.blocks):
        table[off[i] : off[i + 1]] = b.type in CELL_TYPES
    table[degenerate] = False
    faces = {s: (n[table[c]], c[table[c]]) for s, (n, c) in mesh.faces().items()}
    pairs = folded_faces(faces)
    if not len(pairs):
        return
    mirrored = mirrored_cells(faces, pairs)
    if len(mirrored):
        shown = ", ".join(str(c) for c in mirrored[:5]) + (", ..." if len(mirrored) > 5 else "")
        message = (
            f"{len(mirrored)} cell{'s have' if len(mirrored) > 1 else ' has'} a mirrored node "
            f"order (cells {shown}): every face shared with a neighbour is held the same way "
            "by it; fix their node order (reorient=True, --reorient, flips whole left-handed "
            "blocks)"
        )
    else:
        shown = ", ".join(f"{a} and {b}" for a, b in pairs[:3]) + (
            ", ..." if len(pairs) > 3 else ""
        )
        message = (
            f"{len(pairs)} pair{'s' if len(pairs) > 1 else ''} of cells overlap (cells {shown}):"
            " each pair holds a face with the same orientation, or with a third cell (a fold);"
            " moving nodes cannot undo that, fix the connectivity"
        )
    if not allow_invalid:
        raise TangledMeshError(message)
    warnings.warn(f"smooth_mesh: {message}", RuntimeWarning, stacklevel=4)


def movable_nodes(state: MeshState) -> np.ndarray:
    """The nodes untangling may move: the free ones, less the sliding ones (projecting them
    back onto their surface would undo the untangling moves), but on a surface of polygons,
    where every node slides and untangling moves them within it (:func:`untangle`)."""
    movable = state.free.copy()
    if state.slider is not None and not _on_surface(state):
        movable[state.slider.nodes] = False
    return movable


def _on_surface(state: MeshState) -> bool:
    """Whether ``state`` is a polygon run on a (not planar) surface (docs/spec.md §4.12)."""
    polygons = state.A.polygons
    return polygons is not None and polygons.plane is None


def untangle_start(state: MeshState, p: UntangleParameters, history: MeshHistory,
                   progress: Progress | None) -> UntangleResult:  # fmt: skip
    """The untangling phase (docs/spec.md §4.8) of an invalid start, or the refusal."""
    allow_invalid = p.allow_invalid
    if state.valid.all():
        return UntangleResult()
    if p.mode == "off":
        require_valid(state)
    bad = np.flatnonzero(~state.valid)
    A = state.A
    movable = movable_nodes(state)
    stuck = [c for c in bad if not movable[A.cnodes[A.cptr[c] : A.cptr[c + 1]]].any()]
    lenient = allow_invalid or only_polyhedra(state, np.array(stuck, dtype=np.int64))
    if stuck and not lenient:
        raise TangledMeshError(
            f"{len(stuck)} of the {len(bad)} invalid cells cannot be untangled, every node of "
            f"them being held: cells {describe_invalid(state, np.array(stuck))}; free their "
            f"nodes (boundary='free', fewer fixed nodes{_corner_hint(state, stuck)}) or pass"
            " allow_invalid=True (--allow-invalid) to get the best mesh found"
        )
    result = untangle(state, movable, history, progress, p)
    if result.invalid_after and not (allow_invalid or only_polyhedra(state, result.remaining)):
        raise TangledMeshError(failure_message(state, result), result)
    return result


def _corner_hint(state: MeshState, cells: list) -> str:
    """``", a larger feature_angle: ..."`` when feature corners of the sliding surface hold
    a node of ``cells`` (a coarse curved surface: every edge a feature edge), else ``""``."""
    if state.slider is None or not len(state.slider.corners):
        return ""
    A = state.A
    nodes = np.concatenate([A.cnodes[A.cptr[c] : A.cptr[c + 1]] for c in cells])
    if not np.isin(nodes, state.slider.corners).any():
        return ""
    return (", or a larger feature_angle (--feature-angle): some are feature corners, where"
            " faces meet at more than it")  # fmt: skip


def only_polyhedra(state: MeshState, cells: np.ndarray) -> bool:
    """Whether the internal cells ``cells`` (not none) are all general polyhedra."""
    span = state.A.type_ranges.get(POLY_TYPE)
    return (
        span is not None
        and len(cells) > 0
        and bool(((cells >= span[0]) & (cells < span[1])).all())
    )
