"""Mesh smoothing: GETMe simultaneous, sequential and combined, and the smart Laplacian.

docs/spec.md §4. Every volume cell type of a mixed mesh (the types of
:data:`hepsmooth.elements.cells.CELL_TYPES`) is transformed with its regularizing
decomposition GETMe (the cell split into tets, each tet takes a classic GETMe
step, each node moves to the mean of its images) and measured by its *normalized*
quality (docs/spec.md §4.2), 1 for the ideal cell of every type: square pyramids, wedges,
hexahedra, pentagonal prisms and hexagonal prisms at their corners (harmonic mean of the
corners' mean ratios against the regular cell), tetrahedra, heptahedra and pentagonal
pyramids by their decomposition tets' mean ratio over ``CellType.q_max``. A cell is
invalid when one of its corners or decomposition tets has non-positive volume (§4.1).

The methods and the phases each one runs come from the method table
(:mod:`hepsmooth.methods`); this module is the one driver over them.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..elements import validation as v
from ..elements.cells import TYPE_NAMES
from ..errors import InputError, input_checks
from ..methods import DEFAULT_MESH_METHOD
from . import passes
from .arrays import POLY_TYPE, MeshArrays, kernel_arrays, mesh_arrays
from .constraints import NodeRoles, node_roles
from .foreign import as_mesh
from .layers import restore_heights
from .loops import MeshState
from .model import Mesh
from .options import NodePolicy, ObjectiveChoice, RunFlags, TargetChoice, defaults, names
from .phases import (
    PHASE_KEYWORDS,
    PHASE_PARAMETERS,
    START_PHASES,
    Log,
    PhaseResult,
    Settings,
    execute,
)
from .phases import settings as phase_settings
from .polygon_roles import polygon_roles
from .polygonal import area_and_volume, keep_enclosed_volume, rim_edges, surface_changes
from .quality import blocks_with_invalid_cells, check_mesh, left_handed_blocks, mirror_blocks
from .results import MeshHistory, MeshInfo, Progress, UntangleResult, stats_by_type
from .targets import frames, resolve, target_maps
from .untangle import TangledMeshError, UntangleParameters, only_polyhedra, refuse_folds
from .volumes import preserve_volumes, relative_changes, volumes_before_after

_POLICY, _FLAGS, _TARGET = defaults(NodePolicy), defaults(RunFlags), defaults(TargetChoice)
_OBJECTIVE = defaults(ObjectiveChoice)
#: Every keyword of a run: the phases' parameters and the fields of the option classes.
RUN_KEYWORDS = (*PHASE_KEYWORDS, *names(NodePolicy), *names(RunFlags), *names(TargetChoice),
                *names(ObjectiveChoice))  # fmt: skip


@dataclass(frozen=True)
class RunOptions:
    """Everything a smoothing run is told: the method and its phases' parameters, the node
    policy, the flags around the phases and the cells' target (validated, defaults filled
    in)."""

    settings: Settings
    policy: NodePolicy
    flags: RunFlags
    target: TargetChoice = field(default_factory=TargetChoice)
    objective: ObjectiveChoice = field(default_factory=ObjectiveChoice)

    @classmethod
    def of(cls, method: Any = DEFAULT_MESH_METHOD, **keywords: Any) -> RunOptions:
        """From :func:`smooth_mesh`'s keywords (unknown ones: ``TypeError``; ``fixed`` is
        the policy's ``hold``)."""
        if "fixed" in keywords:
            keywords["hold"] = keywords.pop("fixed")
        known = set(RUN_KEYWORDS)
        unknown = sorted(set(keywords) - known)
        if unknown:
            raise TypeError(f"smooth_mesh got unexpected options {', '.join(unknown)}")
        pick = lambda cls_: {k: keywords[k] for k in names(cls_) if k in keywords}  # noqa: E731
        if keywords.get("objective") is not None:  # lazily: the metrics import numba
            from .objective import check_objective

            keywords["objective"] = check_objective(keywords["objective"])
        return cls(
            phase_settings(method, {k: keywords.get(k) for k in PHASE_KEYWORDS}),
            NodePolicy.of(**pick(NodePolicy)),
            RunFlags.of(**pick(RunFlags)),
            TargetChoice.of(**pick(TargetChoice)),
            ObjectiveChoice.of(**pick(ObjectiveChoice)),
        )

    def keywords(self) -> dict[str, Any]:
        """The keywords of :func:`smooth_mesh` that give these options."""
        out = dict(self.settings.used())
        out.update({k: getattr(self.policy, k) for k in names(NodePolicy)})
        out.update({k: getattr(self.flags, k) for k in names(RunFlags)})
        out.update({k: getattr(self.target, k) for k in names(TargetChoice)})
        out.update({k: getattr(self.objective, k) for k in names(ObjectiveChoice)})
        return out


def _movement(mesh: Mesh, P: np.ndarray, roles: NodeRoles, boundary: str,
              A: MeshArrays) -> dict[str, Any]:  # fmt: skip
    """How far sliding nodes moved and, unless the boundary is fixed, how far boundary
    nodes moved (the volumes: :func:`_volume_report`)."""
    out: dict[str, Any] = {}
    if roles.slider is not None:
        n = roles.slider.nodes
        out["slid_nodes"] = len(n)
        out["max_slide"] = float(np.linalg.norm(P[n] - mesh.points[n], axis=1).max())
    if boundary != "hold":
        b = mesh.boundary_nodes() if A.polygons is None else np.unique(rim_edges(A.polygons))
        moved = np.linalg.norm(P[b] - mesh.points[b], axis=1)
        out["boundary_displacement"] = float(moved.max()) if len(b) else 0.0
    return out


def _volume_report(run: Prepared, state: Any) -> dict[str, Any]:
    """Each region's volume change, when sliding nodes or a free boundary could change it
    (and the whole domain's, unless the boundary is fixed); with ``preserve_volume`` also the
    change before the correction. NumPy volumes: about 10 s per 10⁶ cells, paid only then."""
    policy = run.options.policy
    if run.state.A.polygons is not None:
        out = surface_changes(run.mesh.points, state.P, run.state.A.polygons)
        if run.corrected is not None:
            out["region_volume_corrected"] = run.corrected
        return out
    if run.roles.slider is None and policy.boundary == "hold":
        return {}
    before, after = volumes_before_after(run.mesh, state.P, run.roles.region_array)
    out: dict[str, Any] = {
        "region_volume_change": relative_changes(before, after, run.roles.region_array)
    }
    if policy.boundary != "hold":
        out["volume_change"] = float(sum(after.values()) / sum(before.values()) - 1.0)
    if run.corrected is not None:
        out["region_volume_corrected"] = run.corrected
    return out


def _reoriented(mesh: Mesh, reorient: bool, candidates: list[int]) -> tuple[Mesh, int]:
    """``mesh`` with its left-handed blocks among ``candidates`` flipped (``CellType.mirror``)
    if ``reorient``, and the number of cells flipped; without it such blocks are an error."""
    left = left_handed_blocks(mesh, candidates)
    if not left:
        return mesh, 0
    if not reorient:
        b = mesh.blocks[left[0]]
        raise InputError(
            f"{len(left)} cell block{'s are' if len(left) > 1 else ' is'} left-handed (every "
            f"cell inverted; the first: block {left[0]}, {len(b)} {b.type} cells): pass "
            "reorient=True (hepsmooth smooth --reorient) to flip their node order"
        )
    return mirror_blocks(mesh, left), sum(len(mesh.blocks[i]) for i in left)


def smooth_mesh(
    mesh: Mesh,
    method: str = DEFAULT_MESH_METHOD,
    *,
    sigma: float | None = None,
    relaxation: float | None = None,
    max_iter: int | None = None,
    tol: float | None = None,
    eta: float | None = None,
    hold: Any = _POLICY["hold"],
    boundary: str = _POLICY["boundary"],
    regions: Any = _POLICY["regions"],
    interfaces: str = _POLICY["interfaces"],
    tagged: str = _POLICY["tagged"],
    feature_angle: float = _POLICY["feature_angle"],
    slide_surface: str = _POLICY["slide_surface"],
    preserve_volume: bool = _POLICY["preserve_volume"],
    layers: str = _POLICY["layers"],
    target: str = _TARGET["target"],
    target_field: str | None = _TARGET["target_field"],
    progress: Progress | None = None,
    sequential_relaxation: float | None = None,
    max_steps: int | None = None,
    sequential_tol: float | None = None,
    reorient: bool = _FLAGS["reorient"],
    untangle: str = _FLAGS["untangle"],
    allow_invalid: bool = _FLAGS["allow_invalid"],
    surface_only: bool = _FLAGS["surface_only"],
    displace: Any = None,
    steps: int = 1,
    return_info: bool = False,
    fixed: Any = None,
    objective: str | None = _OBJECTIVE["objective"],
    objective_rounds: int = _OBJECTIVE["objective_rounds"],
    objective_fraction: float = _OBJECTIVE["objective_fraction"],
    objective_tol: float = _OBJECTIVE["objective_tol"],
) -> Mesh | tuple[Mesh, MeshInfo]:
    """Smooth the node positions of a mixed volume mesh, or of a planar or surface mesh of
    polygons (docs/spec.md §4, §4.12).

    A mesh without volume cells is a *polygon run*: its triangles, quads and polygons are
    the cells, smoothed by the GETMe polygon transformation; a planar mesh's inner nodes
    move in its plane, a surface's nodes slide within the input surface (feature edges and
    rims kept as curves), and ``boundary`` applies to the rim (the edges of one polygon).

    Parameters
    ----------
    mesh : Mesh, meshio.Mesh or pyvista/VTK unstructured grid
        Invalid cells (a decomposition tet or corner not positive) are untangled first
        (``untangle``). Never modified. The smoothed mesh comes back as the same kind of
        object.
    method : str
        ``"getme"`` (default): combined GETMe, simultaneous then sequential on its
        result. ``"getme-simultaneous"``: raises the mean quality. ``"getme-sequential"``:
        raises the minimum quality (worst cell first). ``"laplace"``: smart
        Laplacian (a node moves to the mean of its edge neighbours only if every
        cell around it stays valid and their summed quality increases), the baseline.
        ``"laplace-plain"``: the plain Laplacian (every free node to the mean of its cells'
        centroids, no quality test), for sheared grids (docs/spec.md §4.5).
        See :data:`hepsmooth.methods.METHODS`.
    sigma : float >= 0, default 0.5
        GETMe step ``σ`` of both phases (dimensionless: normals are scaled
        ``n / sqrt|n|``). Every σ from 0.3 to 2 ends at about the same mean quality, larger σ
        in fewer iterations; 0.5 gave the best combined minimum (the measurements:
        docs/decisions.md, "Mesh smoothing"). (Element smoothing,
        ``hepsmooth.smooth``, has its own default σ = 2: no averaging damps its steps.)
    relaxation : float in (0, 1], default 1
        ``ρ`` of the simultaneous phase, ``x'' = (1-ρ) x + ρ x'``.
    max_iter : int, default 10 000
        Iteration limit of the simultaneous (or Laplacian) phase.
    tol : float >= 0, default 1e-4
        The simultaneous/Laplacian phase stops when the mean normalized quality
        improves by ``<= tol`` in one iteration; the best mesh seen is returned.
    eta : float >= 0, default 0
        Simultaneous averaging weights ``w = (1 - q)^η`` (``η = 0``: plain mean).
    hold : node indices or boolean mask ``(P,)``, optional
        Nodes to keep in place, whatever the other options say (``fixed=`` is its old
        name, accepted until release 0.2).
    boundary : {"hold", "slide", "free"}, default "hold"
        The nodes of faces that belong to exactly one volume cell (``"fixed"`` is the old
        spelling of ``"hold"``, until release 0.2): held; moving within
        the input's boundary surface (projected back after every step; feature edges,
        dihedral angle beyond ``feature_angle``, slide along their curve; feature corners
        are held; in the sequential phase they move within their tangent plane and are
        projected back after it); or free like interior nodes (the
        domain changes: ``MeshInfo.volume_change`` and ``boundary_displacement`` say
        by how much).
    regions : str, False or None (default: detect)
        The cell-data array whose values are regions (materials): nodes shared by cells
        of different regions are interface nodes. None: the first of
        ``hepsmooth.mesh.constraints.REGION_ARRAYS`` (``gmsh:physical``,
        ``CellEntityIds``, ``medit:ref``, ``material``, ``MaterialIds``,
        ``gmsh:geometrical``) with more than one value on the volume cells. False: none.
    interfaces : {"hold", "slide", "free"}, default "hold"
        Interface nodes are held, slide within their interface (never off it), or move
        like interior nodes (the regions are ignored, as with ``regions=False``).
    tagged : {"hold", "slide", "free"}, default "hold"
        Nodes of the file's 0D-2D cells (surface triangles and quads, lines, vertices):
        held; sliding on those triangles/quads and along those lines (vertices and
        higher-order cells held); or moving with the volume.
    feature_angle : float in [0, 180], default 30
        Degrees: sliding surfaces have a feature edge where neighbouring faces' normals
        differ by more than this.
    slide_surface : {"auto", "smooth", "faceted"}, default "auto"
        The surface sliding nodes stay on (:mod:`hepsmooth.mesh.sliding`, docs/spec.md
        §4.3): ``"smooth"``, curved through the input's nodes (Phong's projection on each
        patch, cubic Hermite segments along feature curves), which keeps the volume a
        curved boundary encloses; ``"faceted"``, the input's own faces and edges;
        ``"auto"``: smooth for a volume mesh's boundary, faceted for a surface mesh (its
        nodes stay on the input surface, §4.12).
    preserve_volume : bool, default False
        After the phases, move each region's sliding boundary nodes along their normals by
        one distance per region so that its volume is the input's again
        (:func:`hepsmooth.mesh.volumes.preserve_volumes`; kept only if every cell stays
        valid). ``MeshInfo.region_volume_change`` says what each region had lost.
    layers : {"auto", "slide", "hold", "free"}, default "auto"
        Boundary layers (columns of thin wedges or hexahedra grown from the boundary,
        :func:`hepsmooth.mesh.layers.find_layers`, docs/spec.md §4.10): ``"auto"`` and
        ``"slide"``: their nodes slide on their layer surfaces, so each keeps its distance
        from the wall (the layer heights and growth of the design) while it moves along
        its layer; ``"hold"``: their nodes are held; ``"free"``: not looked for, smoothed
        like every other cell (pulled toward regular cells). ``MeshInfo.layers`` reports
        what was found.
    target : {"auto", "regular", "initial-size", "initial", "field"}, default "auto"
        What each cell is measured against and moved toward (docs/spec.md §4.11,
        :mod:`hepsmooth.mesh.targets`): ``"regular"``, its type's ideal cell at its own
        size; ``"initial-size"``, the ideal shape at the start mesh's local size;
        ``"initial"``, the start mesh's own shape and size with the noise averaged out
        (keeps anisotropy and grading built on purpose); ``"field"``, the sizes or metric
        tensors of ``target_field``; ``"auto"``, ``"initial"`` for a mesh built with intent
        (strongly stretched cells, graded sizes: :func:`hepsmooth.mesh.targets.intent`),
        else ``"regular"``. The qualities of ``MeshInfo`` are measured against it
        (``MeshInfo.target`` names it, ``MeshInfo.target_reason`` says why ``"auto"`` chose
        ``"initial"``).
    target_field : str, optional
        Point- or cell-data array of the field target: a size per point or cell, or a
        metric tensor (6 values ``xx, yy, zz, xy, yz, xz`` or 9); given alone it implies
        ``target="field"``.
    progress : callable ``(iteration, mean_quality, min_quality)``, optional
        Called after every simultaneous/Laplacian iteration and every 1000
        sequential steps (``iteration`` = steps of that phase so far).
    sequential_relaxation : float in (0, 1], default 0.01
        ``ρ`` of the sequential phase.
    max_steps : int, default 1 000 000
        Step limit of the sequential phase.
    sequential_tol : float >= 0, default 1e-3
        The sequential phase stops when the minimum normalized quality (over cells with
        a free node) has not risen by more than ``sequential_tol`` in 20 cycles of 100
        steps; the best mesh seen is returned. 0: stop only when it stops rising at all.
    reorient : bool, default False
        Flip the node order of left-handed blocks (every cell of the block inverted, as
        some writers produce) before smoothing; the result keeps the corrected order.
        Without it such a block is a ``ValueError`` naming this option. Cells inverted
        among right-handed ones are untangled (``untangle``).
    untangle : {"auto", "off"}, default "auto"
        When the start mesh has invalid cells: ``"auto"`` first moves the free nodes near
        them until no cell is invalid (the untangling phase, docs/spec.md §4.8; held nodes
        stay bit-identical), then runs ``method`` on the valid mesh; ``"off"`` refuses an
        invalid start with a :class:`~hepsmooth.mesh.untangle.TangledMeshError`.
    allow_invalid : bool, default False
        When untangling cannot make every cell valid (a cell whose nodes are all held, a
        tangle the free nodes cannot undo): False raises ``TangledMeshError`` (a
        ``ValueError``) naming the cells left invalid and why; True returns the best mesh
        untangling found, without smoothing it (``MeshInfo.untangle.invalid_after`` says
        how many cells are still invalid).
    surface_only : bool, default False
        Smooth only the triangle, quad and polygon blocks, as a polygon run, even when the
        mesh has volume cells (by default such a mesh is a volume run, its surface cells
        following their volume's nodes). The volume cells keep their node ids; a warning
        says how many the moved surface left invalid.
    displace : point-data name or array ``(P, 3)``, optional
        Morph the mesh (docs/spec.md §4.9): the displacement is applied where it is given
        (non-zero) and at the held nodes, spread to the other nodes by its harmonic
        extension over the mesh edges, then the mesh is untangled and smoothed. The
        prescribed nodes end exactly at ``x + d`` (held while smoothing). Not with
        sliding nodes.
    steps : int >= 1, default 1
        Apply ``displace`` in this many increments, untangling and smoothing after each
        (larger deformations stay valid with more steps; ``MeshInfo.morph`` says what each
        increment left invalid).
    objective : str, optional
        Smoothing for a solver metric (docs/spec.md §9.5): after the method's phases, a
        greedy local search moves the free, non-sliding nodes of the worst cells by this
        metric of :data:`hepsmooth.mesh.metrics.METRICS` (``"non-orthogonality"``,
        ``"skewness"``, ``"scaled-jacobian"``, ...; its ``better`` says which way), or by
        several, comma-separated (``"non-orthogonality,skewness"``: each scaled to its worst
        value at the start, the worst of them), never making a cell invalid nor any cell's
        normalized quality lower than the mesh's minimum before the phase.
        ``MeshInfo.objective`` reports it.
        An unknown name raises ``ValueError`` naming the known ones.
    objective_rounds : int, default 50
        Round limit of that phase.
    objective_fraction : float in (0, 1], default 0.02
        The worst fraction of cells (at least one) whose nodes it may move.
    objective_tol : float >= 0, default 1e-3
        The least relative improvement a move must bring to some cell's value (compared
        worst first: no value may get worse before it). A node without a move 3 times in a
        row is passed over; the phase stops when the worst cells have no node left.
    return_info : bool, default False
        Also return a :class:`~hepsmooth.mesh.results.MeshInfo` (before/after
        statistics per cell type, history, timing), as ``smooth`` returns its
        ``SmoothInfo``.

    Returns
    -------
    mesh, or (mesh, MeshInfo) with ``return_info``; the mesh of the input's kind
        A new mesh: the input's topology and data with smoothed points (fixed nodes
        bit-identical).

    Notes
    -----
    Nodes of cells hepsmooth cannot evaluate (quadratic or unknown volume cells,
    polyhedra whose faces do not close) are held so that those cells keep their shape;
    nodes of 0D-2D cells follow ``tagged`` (docs/spec.md §4.3). Passing a parameter that
    no phase of the chosen method uses (``PHASE_PARAMETERS``) raises ``ValueError``. The
    options are validated into a :class:`RunOptions` (the phases' parameter dataclasses,
    :class:`~hepsmooth.mesh.options.NodePolicy`, :class:`~hepsmooth.mesh.options.RunFlags`:
    the one home of every default); the run is ``prepare`` → ``execute`` → ``finish``, as in
    the Dask drivers (docs/spec.md §4.7).

    Examples
    --------
    >>> import hepsmooth as hs
    >>> mesh = hs.honeycomb(3, 3, 2, distort=0.2)
    >>> out, info = hs.smooth_mesh(mesh, "getme-simultaneous", return_info=True)
    >>> info.after["all"].mean > info.before["all"].mean
    True
    >>> bool((out.points[mesh.boundary_nodes()] == mesh.points[mesh.boundary_nodes()]).all())
    True
    """
    keywords = {k: val for k, val in locals().items() if k in RUN_KEYWORDS}
    if fixed is not None:  # the old name of ``hold`` (until release 0.2)
        keywords["hold"] = _old_fixed(hold, fixed)
    options = RunOptions.of(method, **keywords)
    if displace is not None:
        return _morphed(mesh, options, displace, steps, return_info)
    if steps != 1:
        raise InputError("steps applies to displace= only (morphing increments)")
    run = prepare(mesh, options)
    outcome = PhaseResult()  # allow_invalid and still tangled: no smoothing
    if not run.untangled.invalid_after:
        outcome = execute(options.settings, run.state, Log(run.history, options.flags.progress))
        if options.objective.objective is not None:
            run.objective = _improve(run)
        run.corrected = _keep_volumes(run)
    return finish(run, run.state, outcome, return_info)


def _improve(run: Prepared) -> dict[str, Any]:
    """The solver-metric phase (docs/spec.md §9.5) on ``run.state``; its report."""
    from .objective import improve_metric  # lazily: the metrics import numba

    o = run.options.objective
    return improve_metric(run.mesh, run.state, o.objective, o.objective_rounds,
                          o.objective_fraction, o.objective_tol)  # fmt: skip


def _keep_volumes(run: Prepared) -> dict[str, float] | None:
    """``preserve_volume``: each region's volume back (:func:`preserve_volumes`) on
    ``run.state``; returns each region's change before it (None: nothing slides)."""
    state, slider = run.state, run.roles.slider
    if not run.options.policy.preserve_volume or slider is None:
        return None
    valid = state.valid.copy()

    def accept(P: np.ndarray) -> bool:
        old = state.P.copy()
        state.P[:] = P
        state.evaluate()
        if (valid & ~state.valid).any():
            state.P[:] = old
            state.evaluate()
            return False
        return True

    if state.A.polygons is not None:
        return _keep_enclosed_volume(run, accept)
    _, changes = preserve_volumes(run.mesh, state.P, slider.patch_mask(), run.roles.region_array,
                                  accept)  # fmt: skip
    return changes


def _keep_enclosed_volume(run: Prepared, accept) -> dict[str, float] | None:
    """``preserve_volume`` of a polygon run: a closed surface's patch nodes moved along their
    normals by one distance, so that it encloses its input volume again (kept if every
    polygon stays valid); returns the change before it (None: not closed)."""
    state, slider, cells = run.state, run.roles.slider, run.state.A.polygons
    v0 = area_and_volume(run.mesh.points, cells)[1]
    if v0 is None or not v0:
        return None
    before = area_and_volume(state.P, cells)[1] / v0 - 1.0
    kind, axis = slider.tangent_constraints(len(state.P))
    nodes = np.flatnonzero(kind == 1)
    moved = keep_enclosed_volume(state.P, cells, nodes, axis[nodes], v0)
    if moved is not None:
        accept(moved)
    return {"all": before}


def _old_fixed(hold: Any, fixed: Any) -> Any:
    if hold is not None:
        raise InputError("pass hold= (the held nodes) only: fixed= is its old name")
    warnings.warn(
        "smooth_mesh(fixed=...) is now hold=... (the old name goes in release 0.2)",
        DeprecationWarning,
        stacklevel=3,
    )
    return fixed


def _morphed(mesh: Any, options: RunOptions, displace: Any, steps: Any, want: bool):
    """``smooth_mesh`` with ``displace``: :func:`hepsmooth.mesh.morph.morph` over it."""
    from .morph import morph

    with input_checks():
        steps = v.as_count(steps, "steps")
    if steps < 1:
        raise InputError(f"steps must be a whole number >= 1, got {steps!r}")
    mesh, back = as_mesh(mesh)
    keywords = options.keywords()
    keywords.pop("hold")

    def smooth(m: Mesh, hold: np.ndarray):
        return smooth_mesh(m, options.settings.method, **keywords, hold=hold, return_info=True)

    out, info = morph(check_mesh(mesh), displace, steps, options.policy, smooth)
    return (back(out), info) if want else back(out)


@dataclass
class Prepared:
    """A validated smoothing run before its phases: the (reoriented) mesh, how to give the
    result back in the input's kind, the options, node roles, the evaluated (untangled)
    state, the history so far and what untangling did."""

    mesh: Mesh
    back: Any
    options: RunOptions
    roles: NodeRoles
    state: MeshState
    reoriented: int
    t0: float
    before: dict  # the start's stats per type (the phases then change ``state`` in place)
    history: MeshHistory
    untangled: UntangleResult
    layers: dict[str, Any] | None = None  # the boundary layers at the start (_layers_start)
    target: tuple[str, str | None] = ("regular", None)  # the kind, and why "auto" chose it
    corrected: dict[str, float] | None = None  # preserve_volume: the changes it undid
    objective: dict[str, Any] | None = None  # the solver-metric phase's report (§9.5)

    @property
    def settings(self) -> Settings:
        return self.options.settings

    @property
    def ranges(self) -> dict[str, tuple[int, int]]:
        return self.state.A.ranges_by_name


def prepare(mesh: Any, options: RunOptions, elsewhere: dict | None = None) -> Prepared:
    """Everything a smoothing run does before its phases, in every driver: the kernels'
    arrays, held and sliding nodes, the left-handed-block and overlap checks, the boundary
    layers, the start state and its untangling (docs/spec.md §4.8: on the whole mesh, before
    any split). ``elsewhere``: for one piece of a mesh in pieces, its faces other pieces
    share (:func:`~hepsmooth.mesh.constraints.node_roles`)."""
    t0 = time.perf_counter()
    mesh, back = as_mesh(mesh)
    mesh = check_mesh(mesh)
    policy, flags = options.policy, options.flags
    mesh, A, roles, state, reoriented = _start(mesh, options, elsewhere)
    _warn_tagged_hold(policy, roles)
    refuse_folds(mesh, flags.allow_invalid)
    before = stats_by_type(state.q, state.valid, state.A.ranges_by_name)
    history = MeshHistory()
    history.add("start", 0, state.mean, state.min)
    layers = _layers_start(roles, state, policy)
    if layers is not None and layers["moved"] > 0:  # the restored mesh's roles and state
        mesh = mesh.with_points(layers.pop("points"))
        roles = _roles(mesh, A, policy, elsewhere)
        state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
    untangling = UntangleParameters(mode=flags.untangle, allow_invalid=flags.allow_invalid)
    log = Log(history, flags.progress)
    untangled = START_PHASES["untangle"].run(state, untangling, log).detail
    if untangled.invalid_after and only_polyhedra(state, untangled.remaining):
        # Polyhedra still invalid (not star-shaped about their centroid) are held, as with
        # untangle="off"; the rest of the mesh is valid and is smoothed.
        mesh = mesh.with_points(state.P)
        A = _without_invalid_polyhedra(mesh, A)
        roles = _roles(mesh, A, policy, elsewhere)
        state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
        untangled.invalid_after, untangled.remaining = 0, untangled.remaining[:0]
    target: tuple[str, str | None] = (options.target.target, None)
    if state.A.polygons is not None:
        target = _polygon_target(options.target)
    elif target[0] != "regular":
        before, target = _aim(mesh, state, options.target, history, before, roles.layers)
    return Prepared(mesh, back, options, roles, state, reoriented, t0, before, history,
                    untangled, layers, target)  # fmt: skip


def _aim(mesh: Mesh, state: MeshState, choice: TargetChoice, history: MeshHistory,
         before: dict, layers: Any) -> tuple[dict, tuple[str, str | None]]:  # fmt: skip
    """Give ``state`` the cells' targets (made from its valid start, docs/spec.md §4.11) and
    measure the input (``mesh.points``) against them: ``(the start's stats per type, (target
    kind, why auto chose it))``; the history's start entry is measured again. Untangling,
    before, works on validity alone (no target)."""
    kind, why = resolve(choice.target, state.A, state.P)
    if kind == "regular":
        return before, (kind, why)
    W = target_maps(mesh.with_points(state.P), state.A, kind, choice.target_field, layers)
    state.set_frames(frames(W))
    start = MeshState(state.A, mesh.points, state.free)
    history.mean[0], history.min[0] = start.mean, start.min
    return stats_by_type(start.q, start.valid, start.A.ranges_by_name), (kind, why)


def _polygon_target(choice: TargetChoice) -> tuple[str, str]:
    """A polygon run's target: regular (docs/spec.md §4.12); ``auto`` says why, another
    target is refused."""
    if choice.target not in ("auto", "regular") or choice.target_field is not None:
        raise InputError(
            f"target={choice.target!r} applies to volume cells; a polygon mesh (no volume"
            " cells) is smoothed toward regular polygons: use target='regular' or 'auto'"
        )
    return "regular", "polygon mesh: polygons aim at the regular polygon"


def _warn_tagged_hold(policy: NodePolicy, roles: NodeRoles) -> None:
    """``boundary="free"`` while the file's tagged surface cells still hold boundary nodes
    (a gmsh ``.msh`` tags its whole surface): say so, and how to free them."""
    tagged = roles.counts.get("tagged", 0)
    if policy.boundary == "free" and policy.tagged == "hold" and tagged:
        warnings.warn(
            f"smooth_mesh: boundary='free', but {tagged} nodes of the file's tagged surface, "
            "line and vertex cells stay held; pass tagged='free' (--tagged free) to free them "
            "too",
            RuntimeWarning,
            stacklevel=4,
        )


def _start(mesh: Mesh, options: RunOptions, elsewhere) -> tuple:
    """``(mesh, arrays, node roles, start state, cells reoriented)``: the kernels' arrays (general
    polyhedra invalid at the start left out with ``untangle="off"``), held and sliding
    nodes, the state, left-handed blocks flipped with ``reorient``."""
    policy = options.policy
    A = kernel_arrays(mesh, options.flags.surface_only)
    if A.num_cells == 0:
        _no_cells(mesh, A)
    if A.polygons is not None and options.objective.objective is not None:
        raise InputError(
            f"objective={options.objective.objective!r} improves a volume mesh's solver"
            " metrics; a polygon mesh (no volume cells) has none of them"
        )
    _warn_rejected(A.poly.rejected)
    if options.flags.untangle == "off":  # else untangling tries them first
        A = _without_invalid_polyhedra(mesh, A)
    roles = _roles(mesh, A, policy, elsewhere)
    state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
    reoriented = 0
    if not state.valid.all():  # only blocks with invalid cells can be left-handed
        suspects = blocks_with_invalid_cells(mesh, state.valid, A.global_ids)
        mesh, reoriented = _reoriented(mesh, options.flags.reorient, suspects)
        if reoriented:  # the flip keeps every cell's node set: boundary and fixed nodes too
            A = mesh_arrays(mesh, poly=A.poly)
            state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
    if roles.layers is not None and roles.layers.count and not state.valid.all():
        roles, state = _untangleable_layers(mesh, A, policy, elsewhere, state)
    return mesh, A, roles, state, reoriented


def _untangleable_layers(mesh, A, policy: NodePolicy, elsewhere, state) -> tuple:
    """``(roles, state)`` with the nodes of ``state``'s invalid cells off the layer
    surfaces: a folded first layer's nodes must move freely to be untangled."""
    broken = np.zeros(mesh.num_cells, dtype=bool)
    broken[A.global_ids[~state.valid]] = True
    roles = _roles(mesh, A, policy, elsewhere, broken)
    return roles, MeshState(A, mesh.points, ~roles.fixed, roles.slider)


def _roles(mesh: Mesh, A: MeshArrays, policy: NodePolicy, elsewhere,
           broken: np.ndarray | None = None) -> NodeRoles:  # fmt: skip
    if A.polygons is not None:
        return polygon_roles(mesh, A.polygons, **policy.roles_keywords())
    return node_roles(mesh, measured=A.global_ids, elsewhere=elsewhere, broken=broken,
                      **policy.roles_keywords())  # fmt: skip


def finish(run: Prepared, state: Any, outcome: PhaseResult, want: bool):
    """The smoothed mesh in the input's kind (and its :class:`MeshInfo` if ``want``).

    ``state``: the final positions ``P`` and per-cell ``q``/``valid`` (a ``MeshState`` or
    an object with those arrays and ``A``).
    """
    if run.options.flags.surface_only:
        _check_volume_cells(run.mesh, state.P)
    smoothed = run.back(run.mesh.with_points(state.P))
    if not want:
        return smoothed
    info = run_info(
        run.settings,
        outcome,
        run.before,
        stats_by_type(state.q, state.valid, run.ranges),
        run.history,
        run.t0,
        fixed_nodes=int(run.roles.fixed.sum()),
        reoriented_cells=run.reoriented,
        held=run.roles.counts,
        region_array=run.roles.region_array,
        untangle=run.untangled,
        layers=_layers_report(run, state.P),
        target=run.target[0],
        target_reason=run.target[1],
        **({"objective": run.objective} if run.objective is not None else {}),
        **_movement(run.mesh, state.P, run.roles, run.options.policy.boundary, run.state.A),
        **_volume_report(run, state),
    )
    return smoothed, info


def _check_volume_cells(mesh: Mesh, P: np.ndarray) -> None:
    """``surface_only``: warn when volume cells a surface run moved nodes of turned invalid."""
    volume = mesh_arrays(mesh)
    if not volume.num_cells:
        return
    before = MeshState(volume, mesh.points, np.zeros(mesh.num_points, dtype=bool))
    after = MeshState(volume, P, np.zeros(mesh.num_points, dtype=bool))
    broken = int((before.valid & ~after.valid).sum())
    if broken:
        warnings.warn(
            f"smooth_mesh: surface_only moved the surface under {broken} volume cells, which"
            " are now invalid; re-mesh the volume from the smoothed surface",
            RuntimeWarning,
            stacklevel=3,
        )


def run_info(settings: Settings, outcome: PhaseResult, before: dict, after: dict,
             history: MeshHistory, t0: float, **more: Any) -> MeshInfo:  # fmt: skip
    """The :class:`MeshInfo` of a run (``more``: the driver's other fields)."""
    return MeshInfo(
        method=settings.method,
        iterations=outcome.iterations,
        sequential_steps=outcome.steps,
        converged=outcome.converged,
        before=before,
        after=after,
        history=history,
        seconds=time.perf_counter() - t0,
        reset_nodes=outcome.resets,
        parameters=settings.used(),
        **more,
    )


#: Rounds in which the column-edge averaging gives back the nodes of cells it inverted.
LAYER_REVERT_ROUNDS = 5


def _layers_start(roles: NodeRoles, state: MeshState, policy: NodePolicy) -> dict[str, Any] | None:
    """The boundary layers found at the start (None: not looked for): their report at the
    input's points and, when they slide, the points with their column edges averaged along
    each layer (``restore_heights``, docs/spec.md §4.10; a valid start only) and how far a
    node moved. Cells
    the averaging would invert (a held node above a moved one: the regions' interface on
    top of a gmsh extrusion) get their nodes' input positions back."""
    found, P = roles.layers, state.P
    if found is None:
        return None
    mode = policy.roles_keywords()["layers"]
    out: dict[str, Any] = {"mode": mode, "before": found.report(P), "moved": 0.0}
    if mode != "slide" or not found.count or not state.valid.all():
        return out  # a tangled start: its columns' offsets are no design to average
    restored = restore_heights(P, found, roles.fixed)
    A = state.A
    for _ in range(LAYER_REVERT_ROUNDS):
        check = MeshState(A, restored, ~roles.fixed)
        worse = np.flatnonzero(~check.valid & state.valid)
        if not len(worse):
            break
        nodes = np.concatenate([A.cnodes[A.cptr[c] : A.cptr[c + 1]] for c in worse])
        restored[nodes] = P[nodes]
    else:
        restored = P.copy()  # still inverting: the layers are smoothed as they are
    out["moved"] = float(np.abs(restored - P).max())
    out["points"] = restored
    return out


def _layers_report(run: Prepared, P: np.ndarray) -> dict[str, Any] | None:
    """``MeshInfo.layers``: the boundary layers before and after the run, and how far the
    thickness averaging moved a node (length units)."""
    if run.layers is None:
        return None
    found = run.roles.layers
    after = found.report(P) if found.count else None
    return {k: v for k, v in run.layers.items() if k != "points"} | {"after": after}


def _no_cells(mesh: Mesh, A: MeshArrays) -> None:
    types = mesh.cell_types
    shown = ", ".join(types[:6]) + (f" and {len(types) - 6} more" if len(types) > 6 else "")
    shown = shown or "no cells at all"
    hint = (
        f"; its {len(A.poly.rejected)} polyhedra have faces that do not close consistently"
        if len(A.poly.rejected)
        else ""
    )
    raise InputError(
        f"the mesh has no cells to smooth (supported: {', '.join(TYPE_NAMES)} and closed"
        f" polyhedra, or for a mesh without them triangles, quads and polygons); it has"
        f" {shown}{hint}"
    )


def _warn_rejected(rejected: np.ndarray) -> None:
    """Say which polyhedra are held because their faces do not close (docs/spec.md §4.6)."""
    if len(rejected):
        shown = ", ".join(str(int(c)) for c in rejected[:5]) + (
            " ..." if len(rejected) > 5 else ""
        )
        warnings.warn(
            f"smooth_mesh: {len(rejected)} polyhedra have faces that do not close consistently"
            f" (every edge once in each direction) and keep their nodes: cells {shown}",
            RuntimeWarning,
            stacklevel=3,
        )


def _without_invalid_polyhedra(mesh: Mesh, A: MeshArrays) -> MeshArrays:
    """``A`` without the general polyhedra that are invalid at the start (a decomposition tet
    or corner about their vertex centroid not positive: a cell not star-shaped about it, as
    some boundary cells of median duals are); their nodes are then held, with a warning."""
    if POLY_TYPE not in A.type_ranges:
        return A
    c0, c1 = A.type_ranges[POLY_TYPE]
    q, ok = np.empty(A.num_cells), np.ones(A.num_cells, dtype=bool)
    passes.range_kernels(A, POLY_TYPE).evaluate(mesh.points, c0, c1, A.cptr, A.cnodes, q, ok)
    bad = A.global_ids[c0:c1][~ok[c0:c1]]
    if not len(bad):
        return A
    shown = ", ".join(str(int(c)) for c in bad[:5]) + (" ..." if len(bad) > 5 else "")
    warnings.warn(
        f"smooth_mesh: {len(bad)} polyhedra are not star-shaped about their vertex centroid"
        f" (a decomposition tet or corner has volume <= 0) and keep their nodes: cells {shown}",
        RuntimeWarning,
        stacklevel=3,
    )
    return mesh_arrays(mesh, poly=A.poly.subset(ok[c0:c1]))


__all__ = ["PHASE_PARAMETERS", "RunOptions", "TangledMeshError", "smooth_mesh"]
