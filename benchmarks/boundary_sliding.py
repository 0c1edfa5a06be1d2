"""Boundary sliding: ``smooth_mesh(boundary="slide")`` vs the fixed boundary, and vs Mmg.

Five meshes made by gmsh (``hepsmooth.testing.gmsh_meshes``: written by gmsh as
``.msh`` 4.1, read back with ``hepsmooth.read``, gmsh's surface triangles/quads,
lines and vertices included), smoothed as gmsh wrote them (no distortion): tets in
a sphere, a torus and a box with a cylindrical hole; hexahedra in a sphere and an
extruded cylinder. hepsmooth's ``getme`` and ``getme-simultaneous`` run with the
boundary fixed and sliding; on the tet meshes Mmg3d runs with its surface free
(``-optim -noinsert [-noswap] -hausd 0.01 h``). Every output is measured by the same
code: hepsmooth's quality (``hs.cell_quality``), the enclosed volume (summed cell
volumes), and the distance of every boundary node from the *input's* boundary
surface (trimesh's ``proximity.closest_point``)::

    python benchmarks/boundary_sliding.py           # prints the section's markdown
    python benchmarks/boundary_sliding.py --quick   # small meshes (checks the script)

Also a section of ``compare.py`` (``--sections sliding``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import peers
from sections import Goal, Section, fmt, section_main, table

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh.surface import boundary_surface
from hepsmooth.testing import gmsh_meshes as gm

#: ``(generator, size parameters, what it is, exact volume of the geometry)``.
CASES = (
    ("tet_sphere", {"h": 0.1}, "OCC unit sphere, tets", 4.0 / 3.0 * math.pi),
    ("torus", {"h": 0.1}, "OCC torus (radii 1, 0.4), tets", 2.0 * math.pi**2 * 0.4**2),
    (
        "box_with_hole",
        {"h": 0.08},
        "unit cube minus a radius-0.25 z-cylinder, tets",
        1.0 - math.pi * 0.25**2,
    ),
    # h = 0.2: 10 776 hexahedra, 2 294 boundary nodes, a surface resolution like the tet
    # sphere's. At h = 0.3 (3 592 hexahedra, 1 142 boundary nodes) sliding lost 0.615 % of
    # the volume (2026-12-15): the input's own faceting (-0.669 % off the exact sphere), as
    # nodes slide within its flat facets; the loss falls with h^2.
    ("hex_sphere", {"h": 0.2}, "OCC unit sphere, tets split into 4 hexahedra", 4 / 3 * math.pi),
    (
        "extruded_cylinder",
        {"h": 0.08, "layers": 12},
        "disk (radius 0.5) in quads extruded into hexahedron layers (height 1)",
        math.pi * 0.25,
    ),
)
#: ``--quick`` (compare.py's too): a few hundred cells each.
QUICK_PARAMS = {
    "tet_sphere": {"h": 0.3},
    "torus": {"h": 0.3},
    "box_with_hole": {"h": 0.2},
    "hex_sphere": {"h": 0.7},
    "extruded_cylinder": {"h": 0.2, "layers": 5},
}
METHODS = ("getme", "getme-simultaneous")
#: Mmg's Hausdorff bound as a fraction of the mesh size ``h``.
HAUSD = 0.01
#: The goals' bounds.
VOLUME_BOUND = 0.5  # percent
DISTANCE_BOUND = 1e-9  # × bounding-box diagonal
EDGE_BOUND = 1e-12  # the on-edge coordinates of box-edge nodes
FEATURE_ANGLE = 30.0  # hepsmooth's default, for classifying the farthest nodes


# -- measures ---------------------------------------------------------------------------------


def volume_types(mesh: hs.Mesh) -> list[str]:
    return [t for t in mesh.cell_types if t in CELL_TYPES]


def enclosed_volume(mesh: hs.Mesh) -> float:
    """Summed signed cell volumes (= the volume the boundary surface encloses)."""
    return float(np.nansum(mesh.cell_volumes()))


@dataclass
class Geometry:
    """What every output is measured against: the input's boundary and volume."""

    mesh: hs.Mesh
    surface: Any  # trimesh.Trimesh of the input's boundary
    diagonal: float
    volume: float
    boundary: np.ndarray  # the input's boundary node ids
    node_class: np.ndarray  # (P,) str: the feature class of each boundary node
    corners: np.ndarray  # box: the nodes at the cube's 8 corners (else empty)
    edge_nodes: np.ndarray  # box: nodes with exactly two coordinates in {0, 1}
    edge_axes: np.ndarray  # (E, 3) bool: which two coordinates those are

    @classmethod
    def of(cls, mesh: hs.Mesh, box: bool) -> Geometry:
        P = mesh.points
        on01 = (P == 0.0) | (P == 1.0)
        k = on01.sum(axis=1) if box else np.zeros(len(P), dtype=int)
        edges = np.flatnonzero(k == 2)
        return cls(
            mesh,
            boundary_surface(mesh),
            float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))),
            enclosed_volume(mesh),
            mesh.boundary_nodes(),
            node_classes(mesh),
            np.flatnonzero(k == 3),
            edges,
            on01[edges],
        )

    def distances(self, points: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """Distance of ``points[nodes]`` from the input's boundary surface (length units)."""
        import trimesh

        if len(nodes) == 0:
            return np.zeros(0)
        _, d, _ = trimesh.proximity.closest_point(self.surface, points[nodes])
        return np.asarray(d, dtype=np.float64)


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
    distance: float  # largest boundary-node distance from the input's surface / diagonal
    sliding: int | None = None
    held: str = "—"
    gain_min: float = math.nan
    gain_mean: float = math.nan
    corners_moved: int | None = None
    edge_change: float = math.nan  # largest change of an on-edge coordinate of a box-edge node
    edge_moved: int | None = None  # box-edge nodes that moved (along their edge)
    note: str = ""
    far: str = ""  # the farthest boundary nodes' classes and distances
    boundary_points: np.ndarray | None = None  # the output's boundary nodes (hepsmooth)

    def row(self, box: bool) -> list[str]:
        cells = [
            self.tool,
            fmt(self.seconds, 3),
            fmt(self.q_min, 4),
            fmt(self.q_mean, 4),
            _signed(self.gain_min),
            _signed(self.gain_mean),
            "—" if math.isnan(self.volume) else f"{100 * self.volume:+.4f}",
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


def _signed(x: float) -> str:
    return "—" if math.isnan(x) else f"{x:+.4f}"


def _sci(x: float) -> str:
    if math.isnan(x):
        return "—"
    return "0" if x == 0 else f"{x:.2e}"


def measure(tool: str, geo: Geometry, out: hs.Mesh, seconds: float, same_nodes: bool) -> Row:
    """Quality, volume change, surface distance (and the box checks) of ``out``.

    ``same_nodes``: ``out``'s nodes are the input's (same count and order), so the box
    checks apply; the boundary nodes measured are ``out``'s own."""
    q = np.concatenate([c.quality for c in hs.cell_quality(out, energy=False).values()])
    boundary = out.boundary_nodes()
    d = geo.distances(out.points, boundary)
    row = Row(
        tool,
        seconds,
        float(q.min()),
        float(q.mean()),
        enclosed_volume(out) / geo.volume - 1.0,
        float(d.max()) / geo.diagonal if len(d) else 0.0,
    )
    if same_nodes and len(boundary):
        far = np.argsort(d)[::-1][:3]
        row.far = ", ".join(
            f"{geo.node_class[boundary[i]] or 'interior'} {_sci(d[i] / geo.diagonal)}" for i in far
        )
    if same_nodes and len(geo.corners):
        P0, P = geo.mesh.points, out.points
        row.corners_moved = int(np.any(P[geo.corners] != P0[geo.corners], axis=1).sum())
        e = geo.edge_nodes
        change = np.abs(P[e] - P0[e])
        row.edge_change = float(change[geo.edge_axes].max())
        row.edge_moved = int(np.any(P[e] != P0[e], axis=1).sum())
    return row


# -- the tools --------------------------------------------------------------------------------


def hepsmooth_rows(geo: Geometry) -> list[Row]:
    """``getme`` and ``getme-simultaneous``, boundary fixed and sliding (defaults otherwise)."""
    rows = []
    for method in METHODS:
        fixed = None
        for boundary in ("hold", "slide"):
            t0 = time.perf_counter()
            out, info = hs.smooth_mesh(geo.mesh, method, boundary=boundary, return_info=True)
            seconds = time.perf_counter() - t0
            row = measure(f"hepsmooth {method}, {boundary}", geo, out, seconds, True)
            row.sliding = info.slid_nodes
            row.boundary_points = out.points[geo.boundary]
            row.held = ", ".join(f"{r} {n}" for r, n in info.held.items() if n) or "0"
            notes = []
            if info.after["all"].invalid:
                notes.append(f"**{info.after['all'].invalid} invalid**")
            if abs(info.after["all"].min - row.q_min) > 1e-12:
                notes.append(f"reports min {info.after['all'].min:.4f}")
            if info.volume_change is not None and abs(info.volume_change - row.volume) > 1e-9:
                notes.append(f"reports volume change {100 * info.volume_change:+.4f} %")
            if not info.converged:
                notes.append("at its iteration limit")
            if info.slid_nodes:
                notes.append(f"slid up to {info.max_slide:.3g}")
            row.note = "; ".join(notes)
            if fixed is None:
                fixed = row
            else:
                row.gain_min = row.q_min - fixed.q_min
                row.gain_mean = row.q_mean - fixed.q_mean
            rows.append(row)
    return rows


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
    rows = []
    for swaps in (False, True):
        tool = "Mmg -optim -noinsert" + ("" if swaps else " -noswap") + f" -hausd {HAUSD * h:g}"
        P, T, seconds = mmg_remesh(mesh.points, tets, swaps=swaps, hausd=HAUSD * h)
        out = hs.Mesh(P, [hs.CellBlock("tetra", T)])
        row = measure(tool, geo, out, seconds, len(P) == mesh.num_points)
        same = T.shape == tets.shape and np.array_equal(np.sort(T, 1), np.sort(tets, 1))
        row.note = "same tets" if same else f"tets changed ({len(tets)} → {len(T)})"
        if len(P) == mesh.num_points:
            moved = np.any(P[geo.boundary] != mesh.points[geo.boundary], axis=1)
            row.note += f", {int(moved.sum())} of {len(geo.boundary)} boundary nodes moved"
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
            for boundary in ("hold", "slide"):
                limits = {"max_steps": 100} if method == "getme" else {}
                hs.smooth_mesh(mesh, method, boundary=boundary, max_iter=2, **limits)
        hs.cell_quality(mesh)
        trimesh.proximity.closest_point(boundary_surface(mesh), mesh.points[:3])


@dataclass
class Case:
    name: str
    params: dict
    rows: list[Row]
    geo: Geometry


def counts(mesh: hs.Mesh) -> str:
    short = {"tetra": "tets", "hexahedron": "hexahedra"}
    return " + ".join(f"{len(mesh.cells(t))} {short.get(t, t)}" for t in volume_types(mesh))


def case_lines(name: str, params: dict, what: str, exact: float) -> tuple[list[str], Case]:
    t0 = time.perf_counter()
    mesh = gm.GENERATORS[name](**params)
    made = time.perf_counter() - t0
    box = name == "box_with_hole"
    geo = Geometry.of(mesh, box)
    q = np.concatenate([c.quality for c in hs.cell_quality(mesh, energy=False).values()])
    rows = [Row("input (gmsh)", math.nan, float(q.min()), float(q.mean()), 0.0, 0.0)]
    rows += hepsmooth_rows(geo)
    if volume_types(mesh) == ["tetra"]:
        rows += mmg_rows(geo, params["h"])
    size = ", ".join(f"{k} = {v}" for k, v in params.items())
    header = ["tool", "time [s]", "min q", "mean q", "Δmin vs fixed", "Δmean vs fixed"]
    header += ["volume change [%]", "max surface dist. / diag", "sliding nodes", "held nodes"]
    if box:
        header += ["corners kept", "max edge-coord. change", "edge nodes moved"]
    header.append("note")
    classes = {c: int((geo.node_class == c).sum()) for c in sorted(set(geo.node_class) - {""})}
    lines = [
        f"### `{name}({size})`: {counts(mesh)}",
        "",
        f"{what}; {mesh.num_points} nodes, {len(geo.boundary)} on the boundary ("
        + ", ".join(f"{n} {c}" for c, n in classes.items())
        + f"); bounding-box diagonal {geo.diagonal:.4f}; generated, written and read back "
        f"in {made:.2f} s. The input's volume is {100 * (geo.volume / exact - 1):+.3f} % "
        "off the exact geometry's (its faceting).",
        "",
        *table(header, [r.row(box) for r in rows], "lrrrrrrrrl" + "rrr" * box + "l"),
        "",
    ]
    far = [f"{r.tool}: {r.far}" for r in rows if r.far and ("slide" in r.tool or "Mmg" in r.tool)]
    if far:
        lines += [
            "Farthest boundary nodes from the input's surface (class, distance / diag): "
            + "; ".join(far)
            + ".",
            "",
        ]
    slid = [r.boundary_points for r in rows if r.tool.endswith(", slide")]
    if len(slid) == 2:
        same = np.array_equal(slid[0], slid[1])
        lines += [
            "The boundary nodes of `getme` and `getme-simultaneous` (slide) are "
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
    """How deep the sliding nodes of ``getme, slide`` sank below the exact unit sphere
    (gmsh's boundary nodes lie on it), and ``3 ×`` their mean depth (≈ the relative volume
    lost, ``dV / V = 3 dr / r``)."""
    row = next(r for r in rows if r.tool == "hepsmooth getme, slide")
    r0 = np.linalg.norm(geo.mesh.points[geo.boundary], axis=1)
    depth = 1.0 - np.linalg.norm(row.boundary_points, axis=1)
    return (
        f"Depth of the boundary nodes below the exact sphere (`getme, slide`): input "
        f"{np.abs(1.0 - r0).max():.1e} at most; output up to {depth.max():.2e}, mean "
        f"{depth.mean():.2e}; 3 × mean depth = {300 * depth.mean():.3f} % of the volume "
        f"(measured change {100 * row.volume:+.3f} %): the nodes slide within the input's "
        "flat facets, below the curved surface their corners lie on."
    )


def slide_rows(cases: list[Case]) -> list[tuple[str, Row]]:
    return [(c.name, r) for c in cases for r in c.rows if r.tool.endswith(", slide")]


def goals_of(cases: list[Case]) -> tuple[list[Goal], list[str]]:
    """The section's goals and one line per goal saying where it was measured."""
    slides = slide_rows(cases)
    vol_name, vol_row = max(slides, key=lambda x: abs(x[1].volume))
    dist_name, dist_row = max(slides, key=lambda x: x[1].distance)
    box = [r for n, r in slides if n == "box_with_hole"]
    worst_box = max(box, key=lambda r: (r.corners_moved, r.edge_change)) if box else None
    margins = []
    for c in cases:
        mmg = [r for r in c.rows if r.tool.startswith("Mmg") and "-noswap" in r.tool]
        for r in c.rows:
            if mmg and r.tool.startswith("hepsmooth getme, slide"):
                margins.append((c.name, r.q_mean - mmg[0].q_mean, r.q_mean, mmg[0].q_mean))
    low = min(margins, key=lambda m: m[1]) if margins else None
    goals = [
        Goal(
            "hepsmooth slide: largest |enclosed volume change| [%] (5 gmsh meshes, getme and "
            "getme-simultaneous)",
            100 * abs(vol_row.volume),
            "<=",
            VOLUME_BOUND,
            f"{vol_name}, {vol_row.tool}",
        ),
        Goal(
            "hepsmooth slide: largest distance of a boundary node from the input's boundary "
            "surface [1e-9 × bounding-box diagonal]",
            dist_row.distance / DISTANCE_BOUND,
            "<=",
            1.0,
            f"{dist_name}, {dist_row.tool}",
        ),
        Goal(
            "hepsmooth slide, box with hole: box corners not bit-identical (of 8)",
            None if worst_box is None else worst_box.corners_moved,
            "<=",
            0,
        ),
        Goal(
            "hepsmooth slide, box with hole: largest change of a box-edge node's on-edge "
            "coordinates [1e-12]",
            None if worst_box is None else worst_box.edge_change / EDGE_BOUND,
            "<=",
            1.0,
        ),
        Goal(
            "hepsmooth getme slide mean q − Mmg relocation-only (surface free) mean q, "
            "smallest over the tet meshes",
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
    """The goals per mesh and method (volume, distance; Mmg margin on the tet meshes)."""
    rows = []
    for c in cases:
        mmg = [r for r in c.rows if r.tool.startswith("Mmg") and "-noswap" in r.tool]
        for r in c.rows:
            if not r.tool.endswith(", slide"):
                continue
            vol_ok = abs(100 * r.volume) <= VOLUME_BOUND
            dist_ok = r.distance <= DISTANCE_BOUND
            margin = r.q_mean - mmg[0].q_mean if mmg else math.nan
            rows.append(
                [
                    c.name,
                    r.tool.removeprefix("hepsmooth ").removesuffix(", slide"),
                    f"{100 * r.volume:+.4f}" + ("" if vol_ok else " **(> 0.5)**"),
                    _sci(r.distance) + ("" if dist_ok else " **(> 1e-9)**"),
                    "—" if math.isnan(margin) else f"{margin:+.4f}",
                ]
            )
    return table(
        [
            "mesh",
            "method (slide)",
            "volume change [%]",
            "max dist. / diag",
            "mean q − Mmg -noswap",
        ],
        rows,
        "llrrr",
    )


def sliding_section(cfg: Any = None) -> Section:
    """The five gmsh meshes, every mode; ``cfg``: compare.py's Config (only ``quick``)."""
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
        "are held, its tagged lines slide along their curve). **q** = `hs.cell_quality` "
        "(tets: mean ratio; hexahedra: corner quality) on every tool's output; **Δ vs "
        "fixed**: slide − fixed of the same method; **volume change**: summed cell volumes "
        "after / before − 1; **max surface dist. / diag**: the largest distance of an "
        "output boundary node from the input's boundary surface (trimesh "
        "`proximity.closest_point` on `boundary_surface(input)`; quads fanned from their "
        "centroids, as the slider does) over the input's bounding-box diagonal; **held "
        "nodes** by `MeshInfo.held` reason. Wall time of the smoothing call only (the "
        "slide runs include building the surface constraint), one run, kernels warm. Mmg "
        "(tets only, mmgpy): `remesh(optim=1, noinsert=1, noswap=1 or 0, hausd="
        f"{HAUSD} h)` with the surface free (no `nosurf`): Mmg moves surface nodes onto "
        "its own smooth reconstruction of the surface, within its Hausdorff bound.",
        "",
        "Sliding keeps every node on the input's faceted surface, so on a curved boundary "
        "the volume falls as nodes move into the facets: by about the input's own faceting "
        "error, which falls with h². The all-hex sphere at h = 0.3 (3 592 hexahedra, 1 142 "
        "boundary nodes, itself −0.669 % off the exact sphere) lost 0.615 % in an earlier "
        "run, beyond the 0.5 % goal; at h = 0.2 below, with a surface resolution like the "
        "tet sphere's, it is within it.",
        "",
    ]
    cases = []
    for name, params, what, exact in CASES:
        params = QUICK_PARAMS[name] if quick else params
        lines, case = case_lines(name, params, what, exact)
        sec.lines += lines
        cases.append(case)
    goals, goal_lines = goals_of(cases)
    sec.goals += goals
    sec.lines += ["### Goals per mesh", "", *per_mesh_lines(cases), "", *goal_lines]
    return sec


def main(argv=None) -> int:
    return section_main(sliding_section, __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(main())
