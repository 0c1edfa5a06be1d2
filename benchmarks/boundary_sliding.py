"""Boundary sliding: ``smooth_mesh(boundary="slide")`` on the smooth and the faceted surface,
with and without ``preserve_volume``, vs the fixed boundary, and vs Mmg.

Six meshes made by gmsh (``hepsmooth.testing.gmsh_meshes``: written by gmsh as
``.msh`` 4.1, read back with ``hepsmooth.read``, gmsh's surface triangles/quads,
lines and vertices included), smoothed as gmsh wrote them (no distortion): tets in
a sphere, a torus, a box with a cylindrical hole and two nested balls (two regions, the
interface sliding too); hexahedra in a sphere and an extruded cylinder. hepsmooth's
``getme`` and ``getme-simultaneous`` run with the boundary fixed and sliding: on the
default smooth surface (``slide_surface="smooth"``), on the input's facets
(``slide_surface="faceted"``), and on the smooth surface with ``preserve_volume=True``. On
the one-region tet meshes Mmg3d runs with its surface free (``-optim -noinsert [-noswap]
-hausd 0.01 h``). Every output is measured by the same code: hepsmooth's quality
(``hs.cell_quality``), the volume of each region (summed cell volumes), the distance of
every boundary (and interface) node from the *exact* geometry the mesh was made from (the
CAD surfaces, known in closed form: :data:`EXACT`), and from the *input's* facets
(trimesh's ``proximity.closest_point``)::

    python benchmarks/boundary_sliding.py           # prints the section's markdown
    python benchmarks/boundary_sliding.py --quick   # small meshes (checks the script)

Also a section of ``compare.py`` (``--sections sliding``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import peers
from sections import Goal, Section, fmt, section_main, table

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh.facetable import face_table
from hepsmooth.mesh.surface import boundary_triangles
from hepsmooth.mesh.volumes import cell_region_ids, volume_changes
from hepsmooth.testing import gmsh_meshes as gm

SPHERE = 4.0 / 3.0 * math.pi

#: ``(generator, size parameters, what it is, exact volume of each region ({region: volume};
#: "all" for one region), the region array (None: one region))``.
CASES = (
    ("tet_sphere", {"h": 0.1}, "OCC unit sphere, tets", {"all": SPHERE}, None),
    (
        "torus",
        {"h": 0.1},
        "OCC torus (radii 1, 0.4 about z), tets",
        {"all": 2.0 * math.pi**2 * 0.4**2},
        None,
    ),
    (
        "box_with_hole",
        {"h": 0.08},
        "unit cube minus a radius-0.25 z-cylinder through its centre, tets",
        {"all": 1.0 - math.pi * 0.25**2},
        None,
    ),
    # h = 0.2: 10 776 hexahedra, 2 294 boundary nodes, a surface resolution like the tet
    # sphere's. At h = 0.3 (3 592 hexahedra, 1 142 boundary nodes) faceted sliding lost
    # 0.615 % of the volume (2026-12-15): the input's own faceting (-0.669 % off the exact
    # sphere), as nodes slide within its flat facets; the loss falls with h^2.
    (
        "hex_sphere",
        {"h": 0.2},
        "OCC unit sphere, tets split into 4 hexahedra",
        {"all": SPHERE},
        None,
    ),
    (
        "extruded_cylinder",
        {"h": 0.08, "layers": 12},
        "disk (radius 0.5 about z) in quads extruded into hexahedron layers (z = 0 to 1)",
        {"all": math.pi * 0.25},
        None,
    ),
    (
        "nested_spheres",
        {"h": 0.1},
        "OCC ball of radius 0.5 (region 1) in a ball of radius 1 (region 2), tets; "
        "boundary and interface slide",
        {"1": SPHERE * 0.125, "2": SPHERE * 0.875},
        "gmsh:physical",
    ),
)
#: ``--quick`` (compare.py's too): a few hundred cells each.
QUICK_PARAMS = {
    "tet_sphere": {"h": 0.3},
    "torus": {"h": 0.3},
    "box_with_hole": {"h": 0.2},
    "hex_sphere": {"h": 0.7},
    "extruded_cylinder": {"h": 0.2, "layers": 5},
    "nested_spheres": {"h": 0.3},
}
METHODS = ("getme", "getme-simultaneous")
#: hepsmooth's runs per method: ``(label, smooth_mesh options)``; the first is the fixed
#: boundary every "Δ vs fixed" is taken from.
VARIANTS = (
    ("fixed", {"boundary": "hold"}),
    ("slide", {"boundary": "slide"}),
    ("slide faceted", {"boundary": "slide", "slide_surface": "faceted"}),
    ("slide preserve_volume", {"boundary": "slide", "preserve_volume": True}),
)
#: Options added to the sliding runs of a mesh with regions.
REGION_OPTIONS = {"interfaces": "slide"}
#: Mmg's Hausdorff bound as a fraction of the mesh size ``h``.
HAUSD = 0.01
#: The goals' bounds.
VOLUME_BOUND = 0.5  # percent
SMOOTH_VS_FACETED = 0.5  # |volume change| smooth / faceted
PRESERVED_BOUND = 1e-9  # relative volume change with preserve_volume
DISTANCE_BOUND = 1e-9  # × bounding-box diagonal
EDGE_BOUND = 1e-12  # the on-edge coordinates of box-edge nodes
FEATURE_ANGLE = 30.0  # hepsmooth's default, for classifying the farthest nodes
#: Barycentric grid order of the samples of each input facet (for its chord error).
FACET_SAMPLES = 8


# -- the exact geometry -----------------------------------------------------------------------


def _radius(P: np.ndarray) -> np.ndarray:
    return np.linalg.norm(P, axis=1)


def _axial(P: np.ndarray, cx: float = 0.0, cy: float = 0.0) -> np.ndarray:
    return np.hypot(P[:, 0] - cx, P[:, 1] - cy)


def _box_with_hole(P: np.ndarray) -> np.ndarray:
    """Distance from the surface of ``[0, 1]³`` minus the cylinder ``ρ < 0.25`` about
    ``(0.5, 0.5)``: the nearest of the cylinder wall and the six planes, the planes z = 0, 1
    without the hole's disk (a point over the disk is measured to the disk's rim)."""
    rho = _axial(P, 0.5, 0.5)
    x, y, z = P.T
    over_hole = np.maximum(0.25 - rho, 0.0)
    planes = [np.abs(x), np.abs(1 - x), np.abs(y), np.abs(1 - y)]
    planes += [np.hypot(z, over_hole), np.hypot(1 - z, over_hole)]
    return np.min(np.stack([*planes, np.abs(rho - 0.25)]), axis=0)


#: The distance of points ``(n, 3)`` from the exact surfaces (boundary and interfaces) of
#: the geometry each generator meshes (its CAD model; gmsh puts the input's nodes on it).
EXACT: dict[str, tuple[str, Callable[[np.ndarray], np.ndarray]]] = {
    "tet_sphere": ("`| |x| − 1 |`", lambda P: np.abs(_radius(P) - 1.0)),
    "hex_sphere": ("`| |x| − 1 |`", lambda P: np.abs(_radius(P) - 1.0)),
    "torus": (
        "`| √((ρ − 1)² + z²) − 0.4 |`",
        lambda P: np.abs(np.hypot(_axial(P) - 1.0, P[:, 2]) - 0.4),
    ),
    "box_with_hole": ("nearest of the six planes and the cylinder wall", _box_with_hole),
    "extruded_cylinder": (
        "`min(|ρ − 0.5|, |z|, |1 − z|)`",
        lambda P: np.minimum(
            np.abs(_axial(P) - 0.5), np.minimum(np.abs(P[:, 2]), np.abs(1 - P[:, 2]))
        ),
    ),
    "nested_spheres": (
        "`min(| |x| − 1 |, | |x| − 0.5 |)` (boundary and interface)",
        lambda P: np.minimum(np.abs(_radius(P) - 1.0), np.abs(_radius(P) - 0.5)),
    ),
}


def facet_samples(
    vertices: np.ndarray, tris: np.ndarray, order: int = FACET_SAMPLES
) -> np.ndarray:
    """Points of the barycentric grid of ``order`` on every triangle (corners, edge points,
    centroid-near points): ``(T × (order + 1)(order + 2) / 2, 3)``."""
    i, j = np.meshgrid(np.arange(order + 1), np.arange(order + 1), indexing="ij")
    keep = i + j <= order
    b = np.stack([i[keep], j[keep], order - i[keep] - j[keep]], axis=1) / order  # (S, 3)
    return np.einsum("sk,tkj->tsj", b, vertices[tris]).reshape(-1, 3)


# -- measures ---------------------------------------------------------------------------------


def volume_types(mesh: hs.Mesh) -> list[str]:
    return [t for t in mesh.cell_types if t in CELL_TYPES]


def enclosed_volume(mesh: hs.Mesh) -> float:
    """Summed signed cell volumes (= the volume the boundary surface encloses)."""
    return float(np.nansum(mesh.cell_volumes()))


def interface_triangles(mesh: hs.Mesh, region_array: str | None) -> np.ndarray:
    """The faces between cells of two regions, fanned like :func:`boundary_triangles` would
    (tets only here: their faces are triangles), ``(T, 3)`` point ids."""
    if region_array is None:
        return np.zeros((0, 3), dtype=np.int64)
    t = face_table(mesh)
    region = cell_region_ids(mesh, region_array)
    inner = np.flatnonzero(t.neighbour >= 0)
    between = inner[region[t.owner[inner]] != region[t.neighbour[inner]]]
    sizes = t.offsets[between + 1] - t.offsets[between]
    if len(between) and np.any(sizes != 3):
        raise ValueError("interface faces other than triangles")
    return np.stack([t.nodes[t.offsets[between] + k] for k in range(3)], axis=1)


@dataclass
class Geometry:
    """What every output is measured against: the input's surfaces, its volumes and the exact
    geometry."""

    mesh: hs.Mesh
    surface: Any  # trimesh.Trimesh of the input's boundary and interface facets
    diagonal: float
    volume: float
    region_array: str | None
    nodes: np.ndarray  # the input's boundary and interface node ids
    node_class: np.ndarray  # (P,) str: the feature class of each boundary node
    corners: np.ndarray  # box: the nodes at the cube's 8 corners (else empty)
    edge_nodes: np.ndarray  # box: nodes with exactly two coordinates in {0, 1}
    edge_axes: np.ndarray  # (E, 3) bool: which two coordinates those are
    exact: Callable[[np.ndarray], np.ndarray]
    chord: float  # the input facets' largest distance from the exact geometry (length)
    node_exact: float  # the input's nodes' largest distance from it (length)
    fan_exact: float  # its quads' centroids' (the fan centres') largest distance (or NaN)

    @classmethod
    def of(cls, mesh: hs.Mesh, name: str, region_array: str | None) -> Geometry:
        import trimesh

        P = mesh.points
        box = name == "box_with_hole"
        on01 = (P == 0.0) | (P == 1.0)
        k = on01.sum(axis=1) if box else np.zeros(len(P), dtype=int)
        edges = np.flatnonzero(k == 2)
        vertices, tris = boundary_triangles(mesh)
        tris = np.concatenate([tris, interface_triangles(mesh, region_array)])
        surface = trimesh.Trimesh(vertices=vertices, faces=tris, process=False)
        nodes = np.unique(tris[tris < mesh.num_points])
        exact = EXACT[name][1]
        return cls(
            mesh,
            surface,
            float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))),
            enclosed_volume(mesh),
            region_array,
            nodes,
            node_classes(mesh),
            np.flatnonzero(k == 3),
            edges,
            on01[edges],
            exact,
            float(exact(facet_samples(vertices, tris)).max()),
            float(exact(P[nodes]).max()),
            float(exact(vertices[len(P) :]).max()) if len(vertices) > len(P) else math.nan,
        )

    def distances(self, points: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """Distance of ``points[nodes]`` from the input's facets (length units)."""
        import trimesh

        if len(nodes) == 0:
            return np.zeros(0)
        _, d, _ = trimesh.proximity.closest_point(self.surface, points[nodes])
        return np.asarray(d, dtype=np.float64)

    def region_changes(self, points: np.ndarray) -> dict[str, float]:
        """Each region's relative volume change at ``points`` (``volume_changes``)."""
        return volume_changes(self.mesh, points, self.region_array)


def node_classes(mesh: hs.Mesh) -> np.ndarray:
    """The feature class of each boundary node (others: ``""``): ``gmsh vertex`` (a node of
    gmsh's vertex elements), ``gmsh line`` (of its line elements), ``feature corner`` /
    ``feature curve`` (on 1 or >= 3 / on 2 edges whose faces' normals differ by more than
    ``FEATURE_ANGLE``), else ``surface``. Classified on the input's boundary polygons."""
    out = np.full(mesh.num_points, "", dtype=object)
    out[mesh.boundary_nodes()] = "surface"
    feature = []
    for s, faces in mesh.boundary_faces().items():
        if len(faces) == 0:
            continue
        p = mesh.points[faces]
        n = np.cross(p, np.roll(p, -1, axis=1)).sum(axis=1)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        e = np.stack([faces, np.roll(faces, -1, axis=1)], axis=-1).reshape(-1, 2)
        feature.append((np.sort(e, axis=1), np.repeat(n, s, axis=0)))
    edges = np.concatenate([e for e, _ in feature])
    normals = np.concatenate([n for _, n in feature])
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges, normals = edges[order], normals[order]
    pair = np.all(edges[1:] == edges[:-1], axis=1)
    cos = np.einsum("ij,ij->i", normals[1:], normals[:-1])
    sharp = edges[1:][pair & (cos < math.cos(math.radians(FEATURE_ANGLE)))]
    degree = np.bincount(sharp.ravel(), minlength=mesh.num_points)
    out[(degree == 2)] = "feature curve"
    out[(degree == 1) | (degree >= 3)] = "feature corner"
    if "line" in mesh.cell_types:
        out[np.unique(mesh.cells("line"))] = "gmsh line"
    if "vertex" in mesh.cell_types:
        out[np.unique(mesh.cells("vertex"))] = "gmsh vertex"
    return out


@dataclass
class Row:
    """One tool's output on one mesh, measured by the same code as every other."""

    tool: str
    seconds: float
    q_min: float
    q_mean: float
    volume: float  # relative change of the enclosed volume
    regions: dict[str, float]  # relative volume change per region ("all": one region)
    exact: float  # largest boundary-node distance from the exact geometry / diagonal
    distance: float  # largest boundary-node distance from the input's facets / diagonal
    invalid: int = 0
    sliding: int | None = None
    held: str = "—"
    gain_min: float = math.nan
    gain_mean: float = math.nan
    corners_moved: int | None = None
    edge_change: float = math.nan  # largest change of an on-edge coordinate of a box-edge node
    edge_moved: int | None = None  # box-edge nodes that moved (along their edge)
    note: str = ""
    far: str = ""  # the boundary nodes farthest from the exact geometry: class, distance
    boundary_points: np.ndarray | None = None  # the output's boundary nodes (hepsmooth)
    before: dict[str, float] = field(default_factory=dict)  # preserve_volume: before it

    @property
    def variant(self) -> str:
        """``"slide"``, ``"slide faceted"``, … of a hepsmooth row, else ``""``."""
        return self.tool.split(", ", 1)[1] if self.tool.startswith("hepsmooth ") else ""

    @property
    def method(self) -> str:
        return self.tool.removeprefix("hepsmooth ").split(", ", 1)[0]

    @property
    def worst_volume(self) -> float:
        """The largest |relative volume change| of a region."""
        return max((abs(v) for v in self.regions.values()), default=abs(self.volume))

    def row(self, box: bool) -> list[str]:
        cells = [
            self.tool,
            fmt(self.seconds, 3),
            fmt(self.q_min, 4),
            fmt(self.q_mean, 4),
            _signed(self.gain_min),
            _signed(self.gain_mean),
            volume_text(self.regions, self.volume),
            _sci(self.exact),
            _sci(self.distance),
            "—" if self.sliding is None else str(self.sliding),
            self.held,
        ]
        if box:
            cells += [
                "—" if self.corners_moved is None else f"{8 - self.corners_moved}/8",
                _sci(self.edge_change),
                "—" if self.edge_moved is None else str(self.edge_moved),
            ]
        return [*cells, self.note]


def volume_text(regions: dict[str, float], total: float = math.nan, digits: int = 4) -> str:
    """``+0.1234`` (one region) or ``1: -0.1020, 2: -0.0231`` (percent)."""
    if not regions or list(regions) == ["all"]:
        x = regions.get("all", total) if regions else total
        return "—" if math.isnan(x) else f"{100 * x:+.{digits}f}"
    return ", ".join(f"{r}: {100 * v:+.{digits}f}" for r, v in regions.items())


def _signed(x: float) -> str:
    return "—" if math.isnan(x) else f"{x:+.4f}"


def _sci(x: float) -> str:
    if math.isnan(x):
        return "—"
    return "0" if x == 0 else f"{x:.2e}"


def measure(tool: str, geo: Geometry, out: hs.Mesh, seconds: float, same_nodes: bool) -> Row:
    """Quality, volume changes, distances (and the box checks) of ``out``.

    ``same_nodes``: ``out``'s nodes are the input's (same count and order), so the box
    checks and the per-region volumes apply, and the nodes measured are the input's boundary
    and interface nodes; else ``out``'s own boundary nodes."""
    stats = hs.cell_quality(out, energy=False).values()
    q = np.concatenate([c.quality for c in stats])
    nodes = geo.nodes if same_nodes else out.boundary_nodes()
    d = geo.distances(out.points, nodes)
    e = geo.exact(out.points[nodes])
    regions = geo.region_changes(out.points) if same_nodes else {}
    row = Row(
        tool,
        seconds,
        float(q.min()),
        float(q.mean()),
        enclosed_volume(out) / geo.volume - 1.0,
        regions,
        float(e.max()) / geo.diagonal if len(e) else 0.0,
        float(d.max()) / geo.diagonal if len(d) else 0.0,
        invalid=int(sum(np.count_nonzero(~c.valid) for c in stats)),
    )
    if same_nodes and len(nodes):
        far = np.argsort(e)[::-1][:3]
        row.far = ", ".join(
            f"{geo.node_class[nodes[i]] or 'interface'} {_sci(e[i] / geo.diagonal)}" for i in far
        )
    if same_nodes and len(geo.corners):
        P0, P = geo.mesh.points, out.points
        row.corners_moved = int(np.any(P[geo.corners] != P0[geo.corners], axis=1).sum())
        k = geo.edge_nodes
        change = np.abs(P[k] - P0[k])
        row.edge_change = float(change[geo.edge_axes].max())
        row.edge_moved = int(np.any(P[k] != P0[k], axis=1).sum())
    return row


# -- the tools --------------------------------------------------------------------------------


def hepsmooth_rows(geo: Geometry) -> list[Row]:
    """``getme`` and ``getme-simultaneous``, each :data:`VARIANTS` (defaults otherwise)."""
    rows = []
    for method in METHODS:
        fixed = None
        for label, options in VARIANTS:
            options = dict(options)
            if geo.region_array is not None and options["boundary"] == "slide":
                options.update(REGION_OPTIONS)
            t0 = time.perf_counter()
            out, info = hs.smooth_mesh(geo.mesh, method, return_info=True, **options)
            seconds = time.perf_counter() - t0
            row = measure(f"hepsmooth {method}, {label}", geo, out, seconds, True)
            if info.after["all"].invalid != row.invalid:
                raise AssertionError(
                    f"{row.tool}: MeshInfo and cell_quality differ on invalid cells"
                )
            row.sliding = info.slid_nodes
            row.boundary_points = out.points[geo.nodes]
            row.held = ", ".join(f"{r} {n}" for r, n in info.held.items() if n) or "0"
            row.before = dict(info.region_volume_corrected or {})
            row.note = "; ".join(_notes(row, info, geo))
            if fixed is None:
                fixed = row
            else:
                row.gain_min = row.q_min - fixed.q_min
                row.gain_mean = row.q_mean - fixed.q_mean
            rows.append(row)
    return rows


def _notes(row: Row, info: Any, geo: Geometry) -> list[str]:
    """What the run reports, where it differs from the measurement, and its limits."""
    notes = []
    if row.invalid:
        notes.append(f"**{row.invalid} invalid**")
    if abs(info.after["all"].min - row.q_min) > 1e-12:
        notes.append(f"reports min {info.after['all'].min:.4f}")
    if info.volume_change is not None and abs(info.volume_change - row.volume) > 1e-9:
        notes.append(f"reports volume change {100 * info.volume_change:+.4f} %")
    reported = info.region_volume_change
    if row.sliding:
        # MeshInfo's per-region changes against volume_changes, and (one region) against the
        # summed cell volumes of this script
        if reported is None or set(reported) != set(row.regions):
            notes.append(f"**reports region volume changes {reported}**")
        else:
            off = max(abs(reported[r] - row.regions[r]) for r in reported)
            if geo.region_array is None:
                off = max(off, abs(row.regions["all"] - row.volume))
            if off > 1e-12:
                notes.append(f"**region volume changes differ by {off:.2e}**")
    if row.before:
        notes.append(f"before the correction {volume_text(row.before, digits=3)} %")
    if not info.converged:
        notes.append("at its iteration limit")
    if info.slid_nodes:
        notes.append(f"slid up to {info.max_slide:.3g}")
    return notes


def mmg_remesh(
    points: np.ndarray, tets: np.ndarray, *, swaps: bool, hausd: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """Mmg3d (``mmgpy``) optimization with the surface free: ``remesh(optim=1, noinsert=1,
    noswap=not swaps, hausd=hausd, verbose=-1)`` (no ``nosurf``: surface nodes may move
    within the Hausdorff bound of Mmg's own surface reconstruction). Returns ``(points,
    oriented 0-based tets, seconds of the remesh call)``."""
    import mmgpy

    mesh = mmgpy.MmgMesh3D(
        np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(tets, np.int32)
    )
    t0 = time.perf_counter()
    mesh.remesh(optim=1, noinsert=1, noswap=int(not swaps), hausd=hausd, verbose=-1)
    seconds = time.perf_counter() - t0
    out_points = np.asarray(mesh.get_vertices(), dtype=np.float64)
    out_tets = peers.orient(out_points, np.asarray(mesh.get_tetrahedra(), dtype=np.int64))
    return out_points, out_tets, seconds


def mmg_rows(geo: Geometry, h: float) -> list[Row]:
    """Mmg with the surface free and ``hausd = HAUSD × h``: relocation only, and with swaps."""
    mesh = geo.mesh
    tets = peers.orient(mesh.points, mesh.cells("tetra"))
    boundary = mesh.boundary_nodes()
    rows = []
    for swaps in (False, True):
        tool = "Mmg -optim -noinsert" + ("" if swaps else " -noswap") + f" -hausd {HAUSD * h:g}"
        P, T, seconds = mmg_remesh(mesh.points, tets, swaps=swaps, hausd=HAUSD * h)
        out = hs.Mesh(P, [hs.CellBlock("tetra", T)])
        row = measure(tool, geo, out, seconds, len(P) == mesh.num_points)
        same = T.shape == tets.shape and np.array_equal(np.sort(T, 1), np.sort(tets, 1))
        row.note = "same tets" if same else f"tets changed ({len(tets)} → {len(T)})"
        if len(P) == mesh.num_points:
            moved = np.any(P[boundary] != mesh.points[boundary], axis=1)
            row.note += f", {int(moved.sum())} of {len(boundary)} boundary nodes moved"
        else:
            row.note += f", nodes {mesh.num_points} → {len(P)}"
        rows.append(row)
    return rows


# -- the section ------------------------------------------------------------------------------


def warm_up() -> None:
    """Compile (or load) the kernels, import trimesh/rtree: not timed."""
    import trimesh

    for name, params in (("tet_sphere", {"h": 0.5}), ("hex_sphere", {"h": 0.9})):
        mesh = gm.GENERATORS[name](**params)
        for method in METHODS:
            for _, options in VARIANTS:
                limits = {"max_steps": 100} if method == "getme" else {}
                hs.smooth_mesh(mesh, method, max_iter=2, **options, **limits)
        hs.cell_quality(mesh)
        vertices, tris = boundary_triangles(mesh)
        surface = trimesh.Trimesh(vertices=vertices, faces=tris, process=False)
        trimesh.proximity.closest_point(surface, mesh.points[:3])


@dataclass
class Case:
    name: str
    params: dict
    rows: list[Row]
    geo: Geometry

    @property
    def mmg(self) -> Row | None:
        """The relocation-only Mmg row."""
        return next(
            (r for r in self.rows if r.tool.startswith("Mmg") and "-noswap" in r.tool), None
        )

    def hepsmooth(self, method: str, variant: str) -> Row:
        return next(r for r in self.rows if r.method == method and r.variant == variant)


def counts(mesh: hs.Mesh) -> str:
    short = {"tetra": "tets", "hexahedron": "hexahedra"}
    return " + ".join(f"{len(mesh.cells(t))} {short.get(t, t)}" for t in volume_types(mesh))


def input_volume_text(geo: Geometry, exact: dict[str, float]) -> str:
    """How far the input's volume (each region's) is off the exact geometry's."""
    region = cell_region_ids(geo.mesh, geo.region_array)
    vol = geo.mesh.cell_volumes()
    parts = []
    for r, v in exact.items():
        mine = np.isfinite(region) if r == "all" else region == float(r)
        off = float(np.nansum(vol[mine & np.isfinite(vol)])) / v - 1
        parts.append(f"{100 * off:+.3f} %" if r == "all" else f"region {r} {100 * off:+.3f} %")
    return ", ".join(parts)


def case_lines(
    name: str, params: dict, what: str, exact: dict[str, float], region_array: str | None
) -> tuple[list[str], Case]:
    t0 = time.perf_counter()
    mesh = gm.GENERATORS[name](**params)
    made = time.perf_counter() - t0
    box = name == "box_with_hole"
    geo = Geometry.of(mesh, name, region_array)
    q = np.concatenate([c.quality for c in hs.cell_quality(mesh, energy=False).values()])
    start = {r: 0.0 for r in exact}
    rows = [
        Row(
            "input (gmsh)",
            math.nan,
            float(q.min()),
            float(q.mean()),
            0.0,
            start,
            geo.node_exact / geo.diagonal,
            0.0,
            note=f"its facets: up to {_sci(geo.chord / geo.diagonal)} from the exact surface",
        )
    ]
    rows += hepsmooth_rows(geo)
    if volume_types(mesh) == ["tetra"] and region_array is None:
        rows += mmg_rows(geo, params["h"])
    size = ", ".join(f"{k} = {v}" for k, v in params.items())
    header = ["tool", "time [s]", "min q", "mean q", "Δmin vs fixed", "Δmean vs fixed"]
    header += [
        "volume change [%]" if region_array is None else "volume change per region [%]",
        "max exact dist. / diag",
        "max facet dist. / diag",
        "sliding nodes",
        "held nodes",
    ]
    if box:
        header += ["corners kept", "max edge-coord. change", "edge nodes moved"]
    header.append("note")
    classes = {c: int((geo.node_class == c).sum()) for c in sorted(set(geo.node_class) - {""})}
    interface = len(geo.nodes) - len(mesh.boundary_nodes())
    lines = [
        f"### `{name}({size})`: {counts(mesh)}",
        "",
        f"{what}; {mesh.num_points} nodes, {len(mesh.boundary_nodes())} on the boundary ("
        + ", ".join(f"{n} {c}" for c, n in classes.items())
        + ")"
        + (f", {interface} on the interface" if interface else "")
        + f"; bounding-box diagonal {geo.diagonal:.4f}; generated, written and read back "
        f"in {made:.2f} s. The input's volume is {input_volume_text(geo, exact)} off the "
        f"exact geometry's (its faceting). Exact surface: {EXACT[name][0]}; the input's "
        f"nodes lie within {_sci(geo.node_exact / geo.diagonal)} diag of it, its facets "
        f"within **{_sci(geo.chord / geo.diagonal)}** (its chord error: the largest "
        f"distance over a barycentric grid of order {FACET_SAMPLES} on every facet)"
        + (
            ""
            if math.isnan(geo.fan_exact)
            else f"; its quads' centroids, the fan centres both sliding surfaces pass through, "
            f"lie up to {_sci(geo.fan_exact / geo.diagonal)} from it"
        )
        + ".",
        "",
        *table(header, [r.row(box) for r in rows], "lrrrrrrrrrl" + "rrr" * box + "l"),
        "",
    ]
    far = [f"{r.tool}: {r.far}" for r in rows if r.far and ("slide" in r.tool or "Mmg" in r.tool)]
    if far:
        lines += [
            "Farthest boundary nodes from the exact surface (class, distance / diag): "
            + "; ".join(far)
            + ".",
            "",
        ]
    for variant in ("slide", "slide faceted"):
        slid = [r.boundary_points for r in rows if r.variant == variant]
        if len(slid) == 2:
            same = np.array_equal(slid[0], slid[1])
            lines += [
                f"The boundary nodes of `getme` and `getme-simultaneous` ({variant}) are "
                + (
                    "bit-identical: the sequential phase moved none of them."
                    if same
                    else f"not the same (up to {np.abs(slid[0] - slid[1]).max():.3g} apart)."
                ),
                "",
            ]
    if name in SPHERES:
        lines += [sphere_lines(geo, rows), ""]
    if box:
        lines += [
            f"Box checks: {len(geo.corners)} nodes at the cube's corners, "
            f"{len(geo.edge_nodes)} box-edge nodes (two coordinates exactly 0 or 1 in the input); "
            "**corners kept**: bit-identical; **max edge-coord. change**: the largest change "
            "of those two coordinates.",
            "",
        ]
    return lines, Case(name, params, rows, geo)


#: The unit spheres: their sliding nodes' depth below the exact sphere explains the volume.
SPHERES = ("tet_sphere", "hex_sphere")


def sphere_lines(geo: Geometry, rows: list[Row]) -> str:
    """How deep the boundary nodes of ``getme`` sank below the exact unit sphere (gmsh's
    boundary nodes lie on it) on each surface, and ``3 ×`` their mean depth (≈ the relative
    volume lost, ``dV / V = 3 dr / r``)."""
    r0 = np.linalg.norm(geo.mesh.points[geo.nodes], axis=1)
    parts = []
    for variant in ("slide faceted", "slide"):
        row = next(r for r in rows if r.tool == f"hepsmooth getme, {variant}")
        depth = 1.0 - np.linalg.norm(row.boundary_points, axis=1)
        parts.append(
            f"`{variant}` up to {depth.max():.2e} (above it: {max(-depth.min(), 0.0) + 0.0:.2e}), "
            f"mean {depth.mean():.2e}, 3 × mean depth = {300 * depth.mean():.3f} % of the "
            f"volume (measured change {100 * row.volume:+.3f} %)"
        )
    return (
        f"Depth of the boundary nodes below the exact sphere (`getme`): input "
        f"{np.abs(1.0 - r0).max():.1e} at most; " + "; ".join(parts) + ". On the facets the "
        "nodes sink below the curved surface their corners lie on; the smooth surface keeps "
        "them near it."
    )


def slide_rows(cases: list[Case], variant: str) -> list[tuple[Case, Row]]:
    return [(c, r) for c in cases for r in c.rows if r.variant == variant]


def goals_of(cases: list[Case]) -> tuple[list[Goal], list[str]]:
    """The section's goals and one line per goal saying where it was measured."""
    smooth = slide_rows(cases, "slide")
    faceted = slide_rows(cases, "slide faceted")
    kept = slide_rows(cases, "slide preserve_volume")
    every = smooth + faceted + kept
    n = len(cases)

    vol_case, vol_row = max(smooth, key=lambda x: x[1].worst_volume)
    ratios = [
        (c, r, c.hepsmooth(r.method, "slide faceted"), reg) for c, r in smooth for reg in r.regions
    ]
    ratio = max(
        ratios,
        key=lambda x: abs(x[1].regions[x[3]]) / max(abs(x[2].regions[x[3]]), 1e-300),
    )
    ratio_value = abs(ratio[1].regions[ratio[3]]) / max(abs(ratio[2].regions[ratio[3]]), 1e-300)
    kept_case, kept_row = max(kept, key=lambda x: x[1].worst_volume)
    invalid = sum(r.invalid for _, r in kept)
    dist_case, dist_row = max(faceted, key=lambda x: x[1].distance)
    exact_case, exact_row = max(
        smooth, key=lambda x: x[1].exact / (x[0].geo.chord / x[0].geo.diagonal)
    )
    exact_value = exact_row.exact / (exact_case.geo.chord / exact_case.geo.diagonal)
    box = [r for c, r in every if c.name == "box_with_hole"]
    worst_box = max(box, key=lambda r: (r.corners_moved, r.edge_change)) if box else None
    margins = [(c.name, r.q_mean - c.mmg.q_mean, r.q_mean, c.mmg.q_mean)
               for c, r in smooth if c.mmg is not None and r.method == "getme"]  # fmt: skip
    low = min(margins, key=lambda m: m[1]) if margins else None

    def where(c: Case, r: Row, reg: str | None = None) -> str:
        return f"{c.name}, {r.tool}" + ("" if reg in (None, "all") else f", region {reg}")

    vol_reg = max(vol_row.regions, key=lambda k: abs(vol_row.regions[k]))
    kept_reg = max(kept_row.regions, key=lambda k: abs(kept_row.regions[k]))
    goals = [
        Goal(
            "hepsmooth slide (smooth surface): largest absolute volume change of a region [%] "
            f"({n} gmsh meshes, getme and getme-simultaneous)",
            100 * vol_row.worst_volume,
            "<=",
            VOLUME_BOUND,
            where(vol_case, vol_row, vol_reg),
        ),
        Goal(
            "hepsmooth slide: absolute volume change on the smooth / on the faceted surface, "
            "largest over the curved meshes, methods and regions",
            ratio_value,
            "<=",
            SMOOTH_VS_FACETED,
            f"{where(ratio[0], ratio[1], ratio[3])}: {100 * ratio[1].regions[ratio[3]]:+.4f} "
            f"% vs {100 * ratio[2].regions[ratio[3]]:+.4f} %",
        ),
        Goal(
            "hepsmooth slide preserve_volume: largest absolute volume change of a region [1e-9]",
            kept_row.worst_volume / PRESERVED_BOUND,
            "<=",
            1.0,
            where(kept_case, kept_row, kept_reg),
        ),
        Goal("hepsmooth slide preserve_volume: invalid cells (all meshes)", invalid, "<=", 0),
        Goal(
            "hepsmooth slide faceted: largest distance of a boundary node from the input's "
            "facets [1e-9 × bounding-box diagonal]",
            dist_row.distance / DISTANCE_BOUND,
            "<=",
            1.0,
            where(dist_case, dist_row),
        ),
        Goal(
            "hepsmooth slide (smooth surface): largest distance of a boundary node from the "
            "exact geometry / the input facets' largest distance from it (chord error)",
            exact_value,
            "<=",
            1.0,
            f"{where(exact_case, exact_row)}: {_sci(exact_row.exact)} vs "
            f"{_sci(exact_case.geo.chord / exact_case.geo.diagonal)} diag",
        ),
        Goal(
            "hepsmooth slide (all three), box with hole: box corners not bit-identical (of 8)",
            None if worst_box is None else worst_box.corners_moved,
            "<=",
            0,
        ),
        Goal(
            "hepsmooth slide (all three), box with hole: largest change of a box-edge node's "
            "on-edge coordinates [1e-12]",
            None if worst_box is None else worst_box.edge_change / EDGE_BOUND,
            "<=",
            1.0,
        ),
        Goal(
            "hepsmooth getme slide (smooth surface) mean q − Mmg relocation-only (surface "
            "free) mean q, smallest over the one-region tet meshes",
            None if low is None else low[1],
            ">=",
            0.0,
            "" if low is None else f"{low[0]}: {low[2]:.4f} vs {low[3]:.4f}",
        ),
    ]
    lines = [
        f"- goal: {g.name} {g.op} {g.bound:g}: measured {_goal_value(g.measured)}"
        + (f" ({g.detail})" if g.detail else "")
        + f", {g.verdict}"
        for g in goals
    ]
    return goals, lines


def _goal_value(x: float | None) -> str:
    return "—" if x is None else f"{x:.4g}"


def per_mesh_lines(cases: list[Case]) -> list[str]:
    """The goals per mesh and method: volumes, smooth / faceted, preserve_volume, distances
    (and the Mmg margin on the one-region tet meshes)."""
    rows = []
    for c in cases:
        chord = c.geo.chord / c.geo.diagonal
        for method in METHODS:
            smooth = c.hepsmooth(method, "slide")
            faceted = c.hepsmooth(method, "slide faceted")
            kept = c.hepsmooth(method, "slide preserve_volume")
            ratio = max(
                abs(smooth.regions[r]) / max(abs(faceted.regions[r]), 1e-300)
                for r in smooth.regions
            )
            vol_ok = smooth.worst_volume * 100 <= VOLUME_BOUND
            margin = smooth.q_mean - c.mmg.q_mean if c.mmg is not None else math.nan
            rows.append(
                [
                    c.name,
                    method,
                    volume_text(smooth.regions) + ("" if vol_ok else " **(> 0.5)**"),
                    volume_text(faceted.regions),
                    f"{ratio:.3f}" + ("" if ratio <= SMOOTH_VS_FACETED else " **(> 0.5)**"),
                    f"{kept.worst_volume:.1e}"
                    + ("" if kept.worst_volume <= PRESERVED_BOUND else " **(> 1e-9)**")
                    + (f", **{kept.invalid} invalid**" if kept.invalid else ""),
                    _sci(chord),
                    _sci(smooth.exact) + ("" if smooth.exact <= chord else " **(> chord)**"),
                    _sci(faceted.exact),
                    _sci(kept.exact),
                    _sci(faceted.distance)
                    + ("" if faceted.distance <= DISTANCE_BOUND else " **(> 1e-9)**"),
                    _sci(smooth.distance),
                    "—" if math.isnan(margin) else f"{margin:+.4f}",
                ]
            )
    return table(
        [
            "mesh",
            "method",
            "volume change smooth [%]",
            "faceted [%]",
            "smooth / faceted",
            "preserve_volume max abs. change",
            "input chord error / diag",
            "exact dist. smooth",
            "exact dist. faceted",
            "exact dist. preserve_volume",
            "facet dist. faceted",
            "facet dist. smooth",
            "mean q − Mmg -noswap",
        ],
        rows,
        "llrrrrrrrrrrr",
    )


def summary_line(cases: list[Case]) -> str:
    """This run's numbers in a paragraph: volumes and distances, smooth vs faceted."""

    def worst(variant: str) -> tuple[Case, Row, str]:
        c, r = max(slide_rows(cases, variant), key=lambda x: x[1].worst_volume)
        region = max(r.regions, key=lambda k: abs(r.regions[k]))
        return c, r, region

    def at(c: Case, r: Row, region: str) -> str:
        where = "" if region == "all" else f" region {region}"
        return f"{100 * r.regions[region]:+.3f} % (`{c.name}`{where}, `{r.method}`)"

    ratios = []
    for c, r in slide_rows(cases, "slide"):
        f = c.hepsmooth(r.method, "slide faceted")
        for k in r.regions:
            ratios.append((abs(r.regions[k]) / max(abs(f.regions[k]), 1e-300), c))
    low, high = min(ratios, key=lambda x: x[0]), max(ratios, key=lambda x: x[0])
    fan = high[1].geo
    why = (
        ""
        if math.isnan(fan.fan_exact)
        else f": its quads' fan centres, vertices of the smooth surface too, lie up to "
        f"{_sci(fan.fan_exact / fan.diagonal)} diag off the exact surface"
    )

    def spread(variant: str) -> str:
        x = [r.exact / (c.geo.chord / c.geo.diagonal) for c, r in slide_rows(cases, variant)]
        return f"{min(x):.2g}–{max(x):.2g}"

    kept = max(r.worst_volume for _, r in slide_rows(cases, "slide preserve_volume"))
    invalid = sum(r.invalid for _, r in slide_rows(cases, "slide preserve_volume"))
    return (
        f"In this run the smooth surface changed a region's volume by {at(*worst('slide'))} "
        f"at most, the faceted one by up to {at(*worst('slide faceted'))}; smooth / faceted "
        f"{low[0]:.3f} (`{low[1].name}`) to {high[0]:.3f} (`{high[1].name}`{why}). The "
        "largest distance of a sliding boundary node from the exact geometry was "
        f"{spread('slide')} × the input's chord error on the smooth surface, "
        f"{spread('slide faceted')} × on the faceted one (there the nodes lie on the "
        f"chords). With `preserve_volume` every region's volume came back to within "
        f"{kept:.1e} (relative), {invalid} invalid cells."
    )


def sliding_section(cfg: Any = None) -> Section:
    """The six gmsh meshes, every mode; ``cfg``: compare.py's Config (only ``quick``)."""
    sec = Section("Boundary sliding (gmsh meshes)")
    missing = [m for m in ("gmsh", "trimesh", "rtree", "mmgpy") if not peers.have(m)]
    if missing:
        sec.lines.append(f"Not measured: needs {', '.join(missing)} (`pip install -e '.[test]'`).")
        sec.goals.append(Goal("hepsmooth slide: boundary sliding section", None, "<=", 0))
        return sec
    quick = bool(getattr(cfg, "quick", False))
    warm_up()
    sec.lines += [
        "gmsh meshes as gmsh wrote them (`.msh` 4.1 read back with `hs.read`, no "
        "distortion), smoothed with `smooth_mesh(mesh, method, boundary=...)` (every other "
        "option default: `feature_angle = 30`, `tagged = 'hold'`; gmsh's tagged vertices "
        "are held, its tagged lines slide along their curve), per method: **fixed** "
        "(`boundary='hold'`), **slide** (`boundary='slide'`, the default "
        "`slide_surface='smooth'`), **slide faceted** (`slide_surface='faceted'`, the "
        "surface sliding used before) and **slide preserve_volume** (smooth surface, "
        "`preserve_volume=True`); on `nested_spheres` the sliding runs add "
        "`interfaces='slide'`. **q** = `hs.cell_quality` (tets: mean ratio; hexahedra: "
        "corner quality) on every tool's output; **Δ vs fixed**: this run − fixed of the same "
        "method; **volume change**: summed cell volumes after / before − 1, per region on "
        "`nested_spheres` (`hepsmooth.mesh.volumes.volume_changes`; the note flags any "
        "difference from `MeshInfo.region_volume_change` above 1e-12, and, on one region, "
        "from this script's own sum); **max exact dist. / diag**: the largest distance of an "
        "output boundary (and interface) node from the exact geometry the mesh was made "
        "from (the CAD surfaces in closed form, named under each mesh) over the input's "
        "bounding-box diagonal; **max facet dist. / diag**: the same from the input's "
        "facets (trimesh `proximity.closest_point` on the input's boundary and interface "
        "triangles; quads fanned from their centroids, as the slider does); the input "
        "row's note gives its facets' chord error, the scale both are compared with; "
        "**held nodes** by `MeshInfo.held` reason. Wall time of the smoothing call only "
        "(the slide runs include building the surface constraint and, with "
        "`preserve_volume`, the correction), one run, kernels warm. Mmg (one-region tet "
        "meshes only, mmgpy): `remesh(optim=1, noinsert=1, noswap=1 or 0, "
        f"hausd={HAUSD} h)` with the surface free (no `nosurf`): Mmg moves surface nodes "
        "onto its own smooth reconstruction of the surface, within its Hausdorff bound "
        "(not run on `nested_spheres`: given the tets alone it would not keep the interface).",
        "",
        "By default a sliding node is lifted from the input's facets onto a smooth surface "
        "through the input's nodes (Phong's projection with factor ½ on each patch, cubic "
        "Hermite segments along feature curves; docs/spec.md §4.3). On a curved boundary "
        "the faceted surface lets the nodes sink into the facets' chords, so the volume "
        "falls by about the input's own faceting error (which falls with h²); the smooth "
        "surface keeps them within a fraction of that chord error of the exact geometry, and "
        "the volume changes by a fraction of the faceted change. "
        "`preserve_volume=True` then gives each region its input volume back by moving the "
        "sliding patch nodes along their normals (one distance per bounding surface), so "
        "those nodes leave the smooth surface by that distance. On the flat faces and "
        "straight edges of the box both surfaces are the input's own planes and lines.",
        "",
    ]
    summary_at = len(sec.lines)
    cases = []
    for name, params, what, exact, region_array in CASES:
        params = QUICK_PARAMS[name] if quick else params
        lines, case = case_lines(name, params, what, exact, region_array)
        sec.lines += lines
        cases.append(case)
    goals, goal_lines = goals_of(cases)
    sec.goals += goals
    sec.lines[summary_at:summary_at] = [summary_line(cases), ""]
    sec.lines += [
        "### Goals per mesh",
        "",
        "Volume changes per region (`1: …, 2: …` on `nested_spheres`); **smooth / "
        "faceted**: the largest ratio of their |volume change| over the regions; distances "
        "over the bounding-box diagonal; the smooth surface's goal is the input's chord "
        "error (the facets' largest distance from the exact geometry), the faceted "
        "surface's 1e-9 from the input's facets.",
        "",
        *per_mesh_lines(cases),
        "",
        *goal_lines,
    ]
    return sec


def main(argv=None) -> int:
    return section_main(sliding_section, __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(main())
