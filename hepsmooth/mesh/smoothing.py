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
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..elements import validation as v
from ..elements.cells import TYPE_NAMES
from ..errors import InputError, InputTypeError, input_checks
from ..methods import DEFAULT_MESH_METHOD, MESH_METHODS, METHODS
from . import passes
from .arrays import POLY_TYPE, MeshArrays, mesh_arrays
from .constraints import BOUNDARY_MODES, INTERFACE_MODES, TAGGED_MODES, NodeRoles, node_roles
from .foreign import as_mesh
from .layers import LAYER_MODES, restore_heights
from .loops import MeshState, run_iterations, run_sequential
from .model import Mesh
from .quality import blocks_with_invalid_cells, check_mesh, left_handed_blocks, mirror_blocks
from .results import MeshHistory, MeshInfo, Progress, UntangleResult, stats_by_type
from .untangle import (
    DEFAULT_UNTANGLE,
    UNTANGLE_MODES,
    TangledMeshError,
    only_polyhedra,
    refuse_folds,
    untangle_start,
)

#: Relaxation ρ of the simultaneous and the sequential phase (docs/spec.md §4 defaults).
DEFAULT_RELAXATION = 1.0
DEFAULT_SEQUENTIAL_RELAXATION = 0.01
#: Iteration limits (docs/spec.md §4 reference defaults).
DEFAULT_MAX_ITER = 10_000
DEFAULT_MAX_STEPS = 1_000_000
DEFAULT_TOL = 1e-4
#: The sequential phase stops when its minimum quality has not risen by more than this in
#: 20 cycles of 100 steps (measured: a distorted 12³ hexahedron block then stops after
#: ~2 000 steps instead of running 10⁶; the shipped sample keeps its minimum).
DEFAULT_SEQUENTIAL_TOL = 1e-3

#: The parameters each phase uses; passing one that no phase of the method uses is an error.
PHASE_PARAMETERS = {
    "simultaneous": ("sigma", "relaxation", "max_iter", "tol", "eta"),
    "sequential": ("sigma", "sequential_relaxation", "max_steps", "sequential_tol"),
    "laplace": ("max_iter", "tol"),
}
PHASE_PARAMETERS_ALL = tuple(dict.fromkeys(p for ps in PHASE_PARAMETERS.values() for p in ps))
_UNKNOWN_PHASES = {p for m in METHODS.values() for p in m.phases} - set(PHASE_PARAMETERS)
if _UNKNOWN_PHASES:  # a method table entry naming a phase no driver runs: fail at import
    raise ImportError(f"hepsmooth.methods names unknown phases {sorted(_UNKNOWN_PHASES)}")


@dataclass(frozen=True)
class _Settings:
    """The validated parameters of one run (defaults filled in)."""

    method: str
    sigma: float
    relaxation: float
    sequential_relaxation: float
    max_iter: int
    max_steps: int
    tol: float
    eta: float
    sequential_tol: float

    def used(self) -> dict[str, Any]:
        """The parameters the method's phases use (for the report), in phase order."""
        return {name: getattr(self, name) for name in _parameters_of(self.method)}


def _parameters_of(method: str) -> tuple[str, ...]:
    """The parameters the phases of ``method`` use, in phase order, each once."""
    phases = METHODS[method].phases
    return tuple(dict.fromkeys(p for phase in phases for p in PHASE_PARAMETERS[phase]))


def settings_for(method: str, given: dict[str, Any]) -> _Settings:
    """The validated settings of ``method`` from ``smooth_mesh``'s options ``given``."""
    return _settings(method, {k: given[k] for k in PHASE_PARAMETERS_ALL})


@input_checks()  # the element layer's checks raise plain ValueError/TypeError
def _settings(method: Any, given: dict[str, Any]) -> _Settings:
    """Validate the method and its parameters; refuse those the method would ignore."""
    method = v.as_choice(method, "method", MESH_METHODS)
    used = _parameters_of(method)
    # tol and eta have non-None defaults: eta counts as given when it is not 0.
    unused = [n for n, val in given.items() if n not in used and val is not None and n != "tol"]
    unused = [n for n in unused if not (n == "eta" and given["eta"] == 0.0)]
    if unused:
        raise InputError(f"method {method!r} does not use {', '.join(unused)}")

    def opt(name: str, default: Any, check) -> Any:
        return default if given[name] is None else check(given[name], name)

    return _Settings(
        method=method,
        sigma=opt("sigma", METHODS[method].sigma, v.as_nonnegative),
        relaxation=opt("relaxation", DEFAULT_RELAXATION, v.as_fraction),
        sequential_relaxation=opt(
            "sequential_relaxation", DEFAULT_SEQUENTIAL_RELAXATION, v.as_fraction
        ),
        max_iter=opt("max_iter", DEFAULT_MAX_ITER, v.as_count),
        max_steps=opt("max_steps", DEFAULT_MAX_STEPS, v.as_count),
        tol=v.as_nonnegative(given["tol"], "tol"),
        eta=v.as_nonnegative(given["eta"], "eta"),
        sequential_tol=opt("sequential_tol", DEFAULT_SEQUENTIAL_TOL, v.as_nonnegative),
    )


@input_checks()
def _node_options(boundary, interfaces, tagged, feature_angle, layers) -> dict[str, Any]:
    """The validated node options of :func:`node_roles` (``layers="auto"``: slide)."""
    layers = v.as_choice(layers, "layers", LAYER_MODES)
    angle = v.as_nonnegative(feature_angle, "feature_angle")
    if angle > 180.0:
        raise InputError(f"feature_angle must lie in [0, 180] degrees, got {feature_angle!r}")
    return {
        "boundary": v.as_choice(boundary, "boundary", BOUNDARY_MODES),
        "interfaces": v.as_choice(interfaces, "interfaces", INTERFACE_MODES),
        "tagged": v.as_choice(tagged, "tagged", TAGGED_MODES),
        "feature_angle": angle,
        "layers": "slide" if layers == "auto" else layers,
    }


def _movement(mesh: Mesh, P: np.ndarray, roles: NodeRoles, boundary: str) -> dict[str, Any]:
    """How far sliding nodes moved and, unless the boundary is fixed, how the domain changed
    (NumPy volumes: about 10 s per 10⁶ cells, paid only then)."""
    out: dict[str, Any] = {}
    if roles.slider is not None:
        n = roles.slider.nodes
        out["slid_nodes"] = len(n)
        out["max_slide"] = float(np.linalg.norm(P[n] - mesh.points[n], axis=1).max())
    if boundary != "fixed":
        b = mesh.boundary_nodes()
        moved = np.linalg.norm(P[b] - mesh.points[b], axis=1)
        out["boundary_displacement"] = float(moved.max()) if len(b) else 0.0
        before = mesh.cell_volumes()
        after = mesh.with_points(P).cell_volumes()
        ok = np.isfinite(before)
        out["volume_change"] = float(after[ok].sum() / before[ok].sum() - 1.0)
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
    tol: float = DEFAULT_TOL,
    eta: float = 0.0,
    fixed: Any = None,
    boundary: str = "fixed",
    regions: Any = None,
    interfaces: str = "hold",
    tagged: str = "hold",
    feature_angle: float = 30.0,
    layers: str = "auto",
    progress: Progress | None = None,
    sequential_relaxation: float | None = None,
    max_steps: int | None = None,
    sequential_tol: float | None = None,
    reorient: bool = False,
    untangle: str = DEFAULT_UNTANGLE,
    allow_invalid: bool = False,
    displace: Any = None,
    steps: int = 1,
    return_info: bool = False,
) -> Mesh | tuple[Mesh, MeshInfo]:
    """Smooth the node positions of a valid mixed volume mesh (docs/spec.md §4).

    Parameters
    ----------
    mesh : Mesh, meshio.Mesh or pyvista/VTK unstructured grid
        Must be valid (every decomposition tet and corner of every cell positive), else
        ``ValueError`` naming how many cells are invalid and the first few. Never
        modified. The smoothed mesh comes back as the same kind of object.
    method : str
        ``"getme"`` (default): combined GETMe, simultaneous then sequential on its
        result. ``"getme-simultaneous"``: raises the mean quality. ``"getme-sequential"``:
        raises the minimum quality (worst cell first). ``"laplace"``: smart
        Laplacian (a node moves to the mean of its edge neighbours only if every
        cell around it stays valid and their summed quality increases), the baseline.
        See :data:`hepsmooth.methods.METHODS`.
    sigma : float >= 0, default 0.5
        GETMe step ``σ`` of both phases (dimensionless: normals are scaled
        ``n / sqrt|n|``). Measured (simultaneous, ρ = 1): on distorted honeycombs and
        on distorted tet-, wedge- and hex-only blocks every σ from 0.3 to 2 ends within
        0.1 % of the same mean quality, larger σ in fewer iterations (0.3: 15-23,
        0.5: 11-16, 0.78: 9-13); on a mixed hex/pyramid/tet/wedge block the final
        mean drops with σ (0.8312 at 0.3, 0.8302 at 0.5, 0.8284 at 0.78 = GpuMesh's
        tet value, 0.8235 at 1.5). Sequentially, σ = 0.5 also gave the best combined
        minimum on the shipped sample. (Element smoothing, ``hepsmooth.smooth``, has
        its own default σ = 2: no averaging damps its steps.)
    relaxation : float in (0, 1], default 1
        ``ρ`` of the simultaneous phase, ``x'' = (1-ρ) x + ρ x'``.
    max_iter : int, default 10 000
        Iteration limit of the simultaneous (or Laplacian) phase.
    tol : float >= 0, default 1e-4
        The simultaneous/Laplacian phase stops when the mean normalized quality
        improves by ``<= tol`` in one iteration; the best mesh seen is returned.
    eta : float >= 0, default 0
        Simultaneous averaging weights ``w = (1 - q)^η`` (``η = 0``: plain mean).
    fixed : node indices or boolean mask ``(P,)``, optional
        Nodes to keep in place, whatever the other options say.
    boundary : {"fixed", "slide", "free"}, default "fixed"
        The nodes of faces that belong to exactly one volume cell: held; moving within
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
    interfaces : {"hold", "slide"}, default "hold"
        Interface nodes are held, or slide within their interface (never off it).
    tagged : {"hold", "slide", "free"}, default "hold"
        Nodes of the file's 0D-2D cells (surface triangles and quads, lines, vertices):
        held; sliding on those triangles/quads and along those lines (vertices and
        higher-order cells held); or moving with the volume.
    feature_angle : float in [0, 180], default 30
        Degrees: sliding surfaces have a feature edge where neighbouring faces' normals
        differ by more than this.
    layers : {"auto", "slide", "hold", "free"}, default "auto"
        Boundary layers (columns of thin wedges or hexahedra grown from the boundary,
        :func:`hepsmooth.mesh.layers.find_layers`, docs/spec.md §4.10): ``"auto"`` and
        ``"slide"``: their nodes slide on their layer surfaces, so each keeps its distance
        from the wall (the layer heights and growth of the design) while it moves along
        its layer; ``"hold"``: their nodes are held; ``"free"``: not looked for, smoothed
        like every other cell (pulled toward regular cells: a 0.001 first layer came back
        2-7 times as high). ``MeshInfo.layers`` reports what was found.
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
    Nodes of cells hepsmooth cannot evaluate (polyhedra other than heptahedra,
    quadratic or unknown volume cells) are fixed so that those cells keep their
    shape; nodes of 0D-2D cells follow ``tagged`` (docs/spec.md §4.3). Passing a parameter that no
    phase of the chosen method uses (``PHASE_PARAMETERS``) raises ``ValueError``.
    """
    if displace is not None:
        return _morphed(mesh, method, locals(), displace, steps, return_info)
    if steps != 1:
        raise InputError("steps applies to displace= only (morphing increments)")
    run = prepare(mesh, method, locals())
    outcome = (0, 0, False, 0)  # allow_invalid and still tangled: no smoothing
    if not run.untangled.invalid_after:
        outcome = _run_phases(run.settings, run.state, run.history, progress)
    return finish(run, run.state, outcome, run.history, return_info)


def _morphed(mesh: Any, method: str, given: dict, displace: Any, steps: Any, want: bool):
    """``smooth_mesh`` with ``displace``: :func:`hepsmooth.mesh.morph.morph` over it."""
    from .morph import morph

    with input_checks():
        steps = v.as_count(steps, "steps")
    if steps < 1:
        raise InputError(f"steps must be a whole number >= 1, got {steps!r}")
    mesh, back = as_mesh(mesh)
    options = {k: given[k] for k in OPTIONS if k != "fixed"}

    def smooth(m: Mesh, fixed: np.ndarray):
        return smooth_mesh(m, method, **options, fixed=fixed, return_info=True)

    out, info = morph(check_mesh(mesh), displace, steps, given, smooth)
    return (back(out), info) if want else back(out)


#: ``smooth_mesh``'s keyword options that ``prepare`` reads from its ``given`` mapping.
OPTIONS = ("sigma", "relaxation", "max_iter", "tol", "eta", "sequential_relaxation",
           "max_steps", "sequential_tol", "progress", "reorient", "boundary", "interfaces",
           "tagged", "feature_angle", "layers", "fixed", "regions", "untangle",
           "allow_invalid")  # fmt: skip


@dataclass
class Prepared:
    """A validated smoothing run before its phases: the (reoriented) mesh, how to give the
    result back in the input's kind, the settings, node roles, the evaluated (untangled)
    state, the history so far and what untangling did."""

    mesh: Mesh
    back: Any
    settings: _Settings
    options: dict[str, Any]
    roles: NodeRoles
    state: MeshState
    reoriented: int
    t0: float
    before: dict  # the start's stats per type (the phases then change ``state`` in place)
    history: MeshHistory
    untangled: UntangleResult
    layers: dict[str, Any] | None = None  # the boundary layers at the start (_layers_start)

    @property
    def ranges(self) -> dict[str, tuple[int, int]]:
        return self.state.A.ranges_by_name


def prepare(
    mesh: Any, method: str, given: dict[str, Any], elsewhere: dict | None = None
) -> Prepared:
    """Everything ``smooth_mesh`` does before its phases (``given``: its keyword options,
    :data:`OPTIONS`): argument checks, the kernels' arrays, held and sliding nodes, the
    left-handed-block and overlap checks, the start state and its untangling (docs/spec.md
    §4.8). ``hepsmooth.dask``
    prepares its partitioned runs with it too; ``elsewhere``: for one piece of a mesh in
    pieces, its faces other pieces share (:func:`~hepsmooth.mesh.constraints.node_roles`)."""
    t0 = time.perf_counter()
    mesh, back = as_mesh(mesh)
    mesh = check_mesh(mesh)
    settings = _settings(method, {k: given[k] for k in PHASE_PARAMETERS_ALL})
    _check_flags(given)
    options = _node_options(given["boundary"], given["interfaces"], given["tagged"],
                            given["feature_angle"], given["layers"])  # fmt: skip
    mesh, A, roles, state, reoriented = _start(mesh, given, options, elsewhere)
    _warn_tagged_hold(options, roles)
    refuse_folds(mesh, given["allow_invalid"])
    before = stats_by_type(state.q, state.valid, state.A.ranges_by_name)
    history = MeshHistory()
    history.add("start", 0, state.mean, state.min)
    layers = _layers_start(roles, state, options)
    if layers is not None and layers["moved"] > 0:  # the restored mesh's roles and state
        mesh = mesh.with_points(layers.pop("points"))
        roles = _roles(mesh, A, given, options, elsewhere)
        state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
    untangled = untangle_start(state, given["untangle"], given["allow_invalid"], history,
                               given["progress"])  # fmt: skip
    if untangled.invalid_after and only_polyhedra(state, untangled.remaining):
        # Polyhedra still invalid (not star-shaped about their centroid) are held, as with
        # untangle="off"; the rest of the mesh is valid and is smoothed.
        mesh = mesh.with_points(state.P)
        A = _without_invalid_polyhedra(mesh, A)
        roles = _roles(mesh, A, given, options, elsewhere)
        state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
        untangled.invalid_after, untangled.remaining = 0, untangled.remaining[:0]
    return Prepared(mesh, back, settings, options, roles, state, reoriented, t0, before,
                    history, untangled, layers)  # fmt: skip


def _warn_tagged_hold(options: dict[str, Any], roles: NodeRoles) -> None:
    """``boundary="free"`` while the file's tagged surface cells still hold boundary nodes
    (a gmsh ``.msh`` tags its whole surface): say so, and how to free them."""
    tagged = roles.counts.get("tagged", 0)
    if options["boundary"] == "free" and options["tagged"] == "hold" and tagged:
        warnings.warn(
            f"smooth_mesh: boundary='free', but {tagged} nodes of the file's tagged surface, "
            "line and vertex cells stay held; pass tagged='free' (--tagged free) to free them "
            "too",
            RuntimeWarning,
            stacklevel=4,
        )


@input_checks()
def _check_flags(given: dict[str, Any]) -> None:
    """``progress``, ``reorient``, ``allow_invalid`` and ``untangle`` of ``smooth_mesh``."""
    progress = given["progress"]
    if progress is not None and not callable(progress):
        raise InputTypeError(f"progress must be callable or None, got {type(progress).__name__}")
    for flag in ("reorient", "allow_invalid"):
        if not isinstance(given[flag], (bool, np.bool_)):
            raise InputTypeError(f"{flag} must be True or False, got {given[flag]!r}")
    v.as_choice(given["untangle"], "untangle", UNTANGLE_MODES)


def _start(mesh: Mesh, given: dict, options: dict, elsewhere) -> tuple:
    """``(mesh, arrays, node roles, start state, cells reoriented)``: the kernels' arrays (general
    polyhedra invalid at the start left out with ``untangle="off"``), held and sliding
    nodes, the state, left-handed blocks flipped with ``reorient``."""
    A = mesh_arrays(mesh)
    if A.num_cells == 0:
        _no_cells(mesh, A)
    _warn_rejected(A.poly.rejected)
    if given["untangle"] == "off":  # else untangling tries them first
        A = _without_invalid_polyhedra(mesh, A)
    roles = _roles(mesh, A, given, options, elsewhere)
    state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
    reoriented = 0
    if not state.valid.all():  # only blocks with invalid cells can be left-handed
        suspects = blocks_with_invalid_cells(mesh, state.valid, A.global_ids)
        mesh, reoriented = _reoriented(mesh, given["reorient"], suspects)
        if reoriented:  # the flip keeps every cell's node set: boundary and fixed nodes too
            A = mesh_arrays(mesh, poly=A.poly)
            state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
    if roles.layers is not None and roles.layers.count and not state.valid.all():
        roles, state = _untangleable_layers(mesh, A, given, options, elsewhere, state)
    return mesh, A, roles, state, reoriented


def _untangleable_layers(mesh, A, given, options, elsewhere, state) -> tuple:
    """``(roles, state)`` with the nodes of ``state``'s invalid cells off the layer
    surfaces: a folded first layer's nodes must move freely to be untangled."""
    broken = np.zeros(mesh.num_cells, dtype=bool)
    broken[A.global_ids[~state.valid]] = True
    roles = _roles(mesh, A, given, options, elsewhere, broken)
    return roles, MeshState(A, mesh.points, ~roles.fixed, roles.slider)


def _roles(mesh: Mesh, A: MeshArrays, given: dict, options: dict, elsewhere,
           broken: np.ndarray | None = None) -> NodeRoles:  # fmt: skip
    return node_roles(mesh, fixed=given["fixed"], regions=given["regions"],
                      measured=A.global_ids, elsewhere=elsewhere, broken=broken,
                      **options)  # fmt: skip


def finish(run: Prepared, state: Any, outcome: tuple, history: MeshHistory, want: bool):
    """The smoothed mesh in the input's kind (and its :class:`MeshInfo` if ``want``).

    ``state``: the final positions ``P`` and per-cell ``q``/``valid`` (a ``MeshState`` or
    an object with those arrays and ``A``); ``outcome``: ``(iterations, sequential steps,
    converged, resets)``.
    """
    smoothed = run.back(run.mesh.with_points(state.P))
    if not want:
        return smoothed
    iterations, steps, converged, resets = outcome
    info = MeshInfo(
        method=run.settings.method,
        iterations=iterations,
        sequential_steps=steps,
        converged=converged,
        before=run.before,
        after=stats_by_type(state.q, state.valid, run.ranges),
        history=history,
        seconds=time.perf_counter() - run.t0,
        fixed_nodes=int(run.roles.fixed.sum()),
        reset_nodes=resets,
        reoriented_cells=run.reoriented,
        parameters=run.settings.used(),
        held=run.roles.counts,
        region_array=run.roles.region_array,
        untangle=run.untangled,
        layers=_layers_report(run, state.P),
        **_movement(run.mesh, state.P, run.roles, run.options["boundary"]),
    )
    return smoothed, info


#: Rounds in which the column-edge averaging gives back the nodes of cells it inverted.
LAYER_REVERT_ROUNDS = 5


def _layers_start(roles: NodeRoles, state: MeshState, options: dict) -> dict[str, Any] | None:
    """The boundary layers found at the start (None: not looked for): their report at the
    input's points and, when they slide, the points with their column edges averaged along
    each layer (``restore_heights``, docs/spec.md §4.10; a valid start only) and how far a
    node moved. Cells
    the averaging would invert (a held node above a moved one: the regions' interface on
    top of a gmsh extrusion) get their nodes' input positions back."""
    found, P = roles.layers, state.P
    if found is None:
        return None
    out: dict[str, Any] = {"mode": options["layers"], "before": found.report(P), "moved": 0.0}
    if options["layers"] != "slide" or not found.count or not state.valid.all():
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
        f" polyhedra); it has {shown}{hint}"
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


def _run_phases(
    s: _Settings, state: MeshState, history: MeshHistory, progress: Progress | None
) -> tuple[int, int, bool, int]:
    """Run the phases of ``s.method``: ``(iterations, sequential steps, converged, resets)``."""
    resets = 0

    def counted(step):
        def run() -> int:
            nonlocal resets
            n = step()
            resets += n
            return n

        return run

    iterations = steps = 0
    converged = True
    for phase in METHODS[s.method].phases:
        if phase == "sequential":
            steps, converged = run_sequential(
                state, s.sigma, s.sequential_relaxation, s.max_steps, s.sequential_tol,
                history, progress,
            )  # fmt: skip
            continue
        if phase == "simultaneous":
            step = counted(lambda: state.getme_step(s.sigma, s.relaxation, s.eta))
        else:
            step = counted(state.laplace_step)
        iterations, converged = run_iterations(
            state, step, phase, s.max_iter, s.tol, history, progress
        )
    return iterations, steps, converged, resets


__all__ = ["PHASE_PARAMETERS", "TangledMeshError", "smooth_mesh"]
