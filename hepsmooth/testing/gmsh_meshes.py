"""Meshes made by gmsh, written by gmsh as ``.msh`` 4.1 and read back with :func:`hepsmooth.read`.

External inputs of every fixed-node cell type, for tests and benchmarks: the cells,
their node orders and the file all come from gmsh, and the reading path is the one
users take (meshio, then hepsmooth's node-order mapping to VTK's):

* :func:`hex_sphere`: hexahedra only (an OCC sphere of tets, each split into 4 hexahedra);
* :func:`hybrid_box`: hexahedra, pyramids and tets (a transfinite hex box glued to a tet box);
* :func:`extruded_tet_wedge`: wedges and tets (prism layers under a tet box, gmsh's t3);
* :func:`tet_sphere`: tets only (an OCC sphere), for the tet-only peers (Mmg).

Meshes with a designed size or layer structure (issue 25, targets; ``benchmarks/targets.py``):

* :func:`graded_cube`: tets of the unit cube graded 10:1 by a gmsh size field;
* :func:`extruded_cylinder_layers`: a pipe, wedge layers grown inward from its wall
  (``extrudeBoundaryLayer``) around a tet core;
* :func:`hex_layer_box`: hexahedra only, graded layers on the floor of a transfinite box;
* :func:`layered_hybrid_box`: hexahedron and wedge layers on the floor, a tet core above,
  pyramids where the tets meet the hexahedra.

2-D meshes, 2-D cells only (issue 28; ``benchmarks/surfaces.py``; :data:`GENERATORS_2D`):

* :func:`plate_with_holes_2d`: a plate with three holes (z = 0) in triangles, quads or
  both, optionally jittered or tangled (a few cells folded over);
* :func:`random_quad_square`: Mesquite's randomized 10 × 10 quad square, rebuilt;
* :func:`surface_mesh`: the triangles (or quads) of an OCC sphere, torus or CAD part,
  optionally jittered within the exact surface; :func:`cad_distance` measures from it.

Every volume generator checks that all volume cells are valid by the NumPy reference
(:func:`hepsmooth.testing.reference_mesh.quality`) and raises ``RuntimeError`` otherwise.
The returned mesh is what gmsh wrote: volume cells plus gmsh's vertex, line and
surface elements. gmsh (a test extra) is imported inside the functions only, with
one thread, so that the same size gives the same mesh (cell counts below: gmsh 4.15.2).

What did not work for the hex sphere (gmsh 4.15.2): ``Mesh.RecombineAll = 1`` with
``Mesh.SubdivisionAlgorithm = 2`` set before ``generate(3)`` gave invalid hexahedra
(67 of 2 652 at h = 0.9) and, at some sizes, a segmentation fault; ``Mesh.Algorithm
= 8`` (Frontal-Delaunay for quads) crashes the process (segmentation fault) while
meshing the sphere's surface at every size tried (h = 0.3-0.9), recombined or not.
:func:`hex_sphere` meshes tets first and subdivides them afterwards.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..elements.cells import CELL_TYPES
from ..mesh.generate import shortest_edges
from ..mesh.model import Mesh
from . import reference_mesh as rm

#: The volume cell types each generator gives.
CELL_TYPES_OF = {
    "hex_sphere": ("hexahedron",),
    "hybrid_box": ("hexahedron", "pyramid", "tetra"),
    "extruded_tet_wedge": ("tetra", "wedge"),
    "tet_sphere": ("tetra",),
    "torus": ("tetra",),
    "box_with_hole": ("tetra",),
    "extruded_cylinder": ("hexahedron",),
    "two_boxes": ("tetra",),
    "nested_spheres": ("tetra",),
    "sphere_in_box": ("tetra",),
    "graded_cube": ("tetra",),
    "extruded_cylinder_layers": ("tetra", "wedge"),
    "hex_layer_box": ("hexahedron",),
    "layered_hybrid_box": ("hexahedron", "pyramid", "tetra", "wedge"),
}

Folder = str | os.PathLike[str] | None


@contextlib.contextmanager
def gmsh_model(name: str, one_thread: bool = True) -> Iterator[Any]:
    """A fresh gmsh model named ``name``, quiet (and on one thread, so that a size always
    gives the same mesh, unless ``one_thread=False``).

    gmsh is initialized and finalized here unless it already is (then only the model
    is removed afterwards, and the options set here stay set)."""
    import gmsh

    own = not gmsh.isInitialized()
    if own:
        gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        if one_thread:
            gmsh.option.setNumber("General.NumThreads", 1)
            gmsh.option.setNumber("Mesh.MaxNumThreads3D", 1)
        gmsh.model.add(name)
        try:
            yield gmsh
        finally:
            gmsh.model.remove()
    finally:
        if own:
            gmsh.finalize()


@contextlib.contextmanager
def meshed(name: str, **params: Any) -> Iterator[Any]:
    """The gmsh module with generator ``name``'s mesh made in its current model (kept open):
    for changing that mesh in gmsh, then :func:`write_and_read`. ``params``: the generator's
    size parameters (``h``, and ``layers``, ``thickness`` for ``extruded_tet_wedge``)."""
    if name not in _BUILDERS:
        raise ValueError(f"unknown gmsh mesh {name!r}; choose from {', '.join(_BUILDERS)}")
    with gmsh_model(name) as gmsh:
        _BUILDERS[name](gmsh, **params)
        yield gmsh


def _sizes(gmsh: Any, h: float) -> None:
    if not h > 0:
        raise ValueError(f"the mesh size h must be positive, got {h!r}")
    gmsh.option.setNumber("Mesh.MeshSizeMin", h)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)


def write_and_read(gmsh: Any, name: str, folder: Folder = None, check: bool = True) -> Mesh:
    """gmsh writes the current model's mesh to ``folder/name.msh`` (4.1, ASCII; a temporary
    folder if ``folder`` is None); :func:`hepsmooth.read` reads it back. ``check``: the
    cell types must be those of generator ``name`` and every cell valid (else
    ``RuntimeError``)."""
    from ..io import read

    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.option.setNumber("Mesh.Binary", 0)
    with contextlib.ExitStack() as stack:
        if folder is None:
            folder = stack.enter_context(tempfile.TemporaryDirectory(prefix="hepsmooth-gmsh-"))
        path = Path(folder) / f"{name}.msh"
        path.parent.mkdir(parents=True, exist_ok=True)
        gmsh.write(str(path))
        mesh = read(path)
    if check:
        _check(mesh, name)
    return mesh


def _check(mesh: Mesh, name: str) -> None:
    expected = set(CELL_TYPES_OF[name])
    got = {t for t in mesh.cell_types if t in CELL_TYPES}
    if got != expected:
        raise RuntimeError(
            f"gmsh's {name} has the cell types {sorted(got)}, not {sorted(expected)}"
        )
    for t in sorted(got):
        _, valid = rm.quality(mesh.points[mesh.cells(t)], t)
        if not valid.all():
            raise RuntimeError(
                f"gmsh's {name} has {int((~valid).sum())} invalid {t} cells of {len(valid)}"
            )


def hex_sphere(h: float = 0.5, folder: Folder = None) -> Mesh:
    """The unit sphere (OCC, radius 1 at the origin) in hexahedra only.

    gmsh meshes it with tets of size ``h`` (Frontal-Delaunay surfaces, Delaunay
    volume), then ``mesh.refine()`` with ``Mesh.SubdivisionAlgorithm = 2`` splits
    every tet into 4 hexahedra (new surface nodes on the sphere). h = 0.9: 200
    hexahedra (305 nodes), 0.7: 312, 0.5: 1 024 (1 361 nodes), 0.4: 1 332, 0.3: 3 592
    (4 487 nodes), 0.25: 5 740.
    """
    with meshed("hex_sphere", h=h) as gmsh:
        return write_and_read(gmsh, "hex_sphere", folder)


def _build_hex_sphere(gmsh: Any, h: float) -> None:
    _sizes(gmsh, h)
    gmsh.model.occ.addSphere(0.0, 0.0, 0.0, 1.0)
    gmsh.model.occ.synchronize()
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.model.mesh.generate(3)
    gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 2)
    gmsh.model.mesh.refine()
    gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 0)


def hybrid_box(h: float = 0.2, folder: Folder = None) -> Mesh:
    """Two unit cubes side by side: ``[0, 1]³`` in hexahedra, ``[1, 2] × [0, 1]²`` in tets.

    Two OCC boxes fragmented (they share the face x = 1); the first one is
    transfinite with ``round(1 / h)`` cells per edge and recombined (hexahedra, quads on
    the shared face), the second one meshed with tets of size ``h``: gmsh puts a
    pyramid on every quad of the shared face. h = 0.25: 64 hexahedra, 16 pyramids,
    429 tets (254 nodes); 0.2: 125 + 25 + 789; 0.15: 343 + 49 + 1 712 (944 nodes);
    0.12: 512 + 64 + 3 231; 0.1: 1 000 + 100 + 5 082 (2 466 nodes).
    """
    with meshed("hybrid_box", h=h) as gmsh:
        return write_and_read(gmsh, "hybrid_box", folder)


def _two_unit_cubes(gmsh: Any, h: float) -> tuple[int, int]:
    """``[0, 1]³`` and ``[1, 2] × [0, 1]²`` sharing the face x = 1 (OCC fragment), size ``h``;
    returns their volume tags."""
    _sizes(gmsh, h)
    occ = gmsh.model.occ
    a = occ.addBox(0.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    b = occ.addBox(1.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    occ.fragment([(3, a)], [(3, b)])
    occ.synchronize()
    return a, b


def _build_hybrid_box(gmsh: Any, h: float) -> None:
    hexes, _ = _two_unit_cubes(gmsh, h)
    n = max(1, round(1.0 / h)) + 1  # nodes per edge
    mesh = gmsh.model.mesh
    faces = gmsh.model.getBoundary([(3, hexes)], combined=False, oriented=False)
    for _, curve in gmsh.model.getBoundary(faces, combined=False, oriented=False):
        mesh.setTransfiniteCurve(curve, n)
    for _, surface in faces:
        mesh.setTransfiniteSurface(surface)
        mesh.setRecombine(2, surface)
    mesh.setTransfiniteVolume(hexes)
    mesh.setRecombine(3, hexes)
    mesh.generate(3)


def extruded_tet_wedge(
    h: float = 0.15,
    layers: int = 3,
    thickness: float = 0.3,
    folder: Folder = None,
    growth: float = 1.0,
) -> Mesh:
    """The unit cube: ``layers`` layers of wedges up to z = ``thickness``, tets above.

    As gmsh's tutorial t3: the unit square (geo kernel, triangles of size ``h``) is
    extruded by ``thickness`` with ``numElements=[layers]`` and ``recombine=True``
    (prisms), its top face again up to z = 1 without layers (tets). 3 layers: h = 0.25:
    126 wedges, 310 tets (209 nodes); 0.15: 360 + 1 253 (604 nodes); 0.1: 726 + 3 490
    (1 306 nodes). ``growth`` != 1: a graded boundary layer, layer ``k`` (from 1 at
    z = 0) ``growth`` times as high as layer ``k - 1`` (:func:`layer_heights`).
    """
    params = dict(h=h, layers=layers, thickness=thickness, growth=growth)
    with meshed("extruded_tet_wedge", **params) as gmsh:
        return write_and_read(gmsh, "extruded_tet_wedge", folder)


def layer_heights(layers: int, thickness: float, growth: float = 1.0) -> np.ndarray:
    """The design heights of ``layers`` layers of total ``thickness``, each ``growth``
    times the one below: ``first * growth**k``, ``first = thickness (g - 1) / (g^L - 1)``."""
    if growth == 1.0:
        return np.full(layers, thickness / layers)
    first = thickness * (growth - 1.0) / (growth**layers - 1.0)
    return first * growth ** np.arange(layers)


def _build_extruded_tet_wedge(
    gmsh: Any, h: float, layers: int = 3, thickness: float = 0.3, growth: float = 1.0
) -> None:
    if isinstance(layers, bool) or int(layers) != layers or layers < 1:
        raise ValueError(f"layers must be a positive integer, got {layers!r}")
    if not 0 < thickness < 1:
        raise ValueError(f"thickness must lie in (0, 1), got {thickness!r}")
    if not growth > 0:
        raise ValueError(f"growth must be positive, got {growth!r}")
    _sizes(gmsh, h)
    g = gmsh.model.geo
    corners = [g.addPoint(x, y, 0.0, h) for x, y in ((0, 0), (1, 0), (1, 1), (0, 1))]
    lines = [g.addLine(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    square = g.addPlaneSurface([g.addCurveLoop(lines)])
    n = int(layers)
    graded = {}
    if growth != 1.0:  # one element per sub-layer, at the cumulative fractions
        top = np.cumsum(layer_heights(n, thickness, growth)) / thickness
        graded = dict(numElements=[1] * n, heights=[float(t) for t in top])
    else:
        graded = dict(numElements=[n])
    prisms = g.extrude([(2, square)], 0, 0, thickness, recombine=True, **graded)
    g.extrude([prisms[0]], 0, 0, 1.0 - thickness)  # the top face of the layers
    g.synchronize()
    gmsh.model.mesh.generate(3)


def tet_sphere(h: float = 0.2, folder: Folder = None) -> Mesh:
    """The unit sphere (OCC, radius 1 at the origin) in tets of size ``h`` (gmsh's defaults:
    Frontal-Delaunay surfaces, Delaunay volume, gmsh's tet optimizer). h = 0.5: 256 tets
    (92 nodes), 0.3: 898, 0.2: 2 694 (661 nodes), 0.18: 3 724, 0.15: 6 039."""
    with meshed("tet_sphere", h=h) as gmsh:
        return write_and_read(gmsh, "tet_sphere", folder)


def _build_tet_sphere(gmsh: Any, h: float) -> None:
    _sizes(gmsh, h)
    gmsh.model.occ.addSphere(0.0, 0.0, 0.0, 1.0)
    gmsh.model.occ.synchronize()
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.model.mesh.generate(3)


def torus(h: float = 0.12, folder: Folder = None) -> Mesh:
    """An OCC torus (radii 1 and 0.4 about the z axis) in tets of size ``h``."""
    with meshed("torus", h=h) as gmsh:
        return write_and_read(gmsh, "torus", folder)


def _build_torus(gmsh: Any, h: float) -> None:
    _sizes(gmsh, h)
    gmsh.model.occ.addTorus(0.0, 0.0, 0.0, 1.0, 0.4)
    gmsh.model.occ.synchronize()
    gmsh.model.mesh.generate(3)


def box_with_hole(h: float = 0.12, folder: Folder = None) -> Mesh:
    """The unit cube minus a cylinder of radius 0.25 along z through its centre, in tets:
    flat faces, sharp box edges and corners, and a curved hole (OCC boolean cut)."""
    with meshed("box_with_hole", h=h) as gmsh:
        return write_and_read(gmsh, "box_with_hole", folder)


def _build_box_with_hole(gmsh: Any, h: float) -> None:
    _sizes(gmsh, h)
    occ = gmsh.model.occ
    box = occ.addBox(0.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    hole = occ.addCylinder(0.5, 0.5, -0.1, 0.0, 0.0, 1.2, 0.25)
    occ.cut([(3, box)], [(3, hole)])
    occ.synchronize()
    gmsh.model.mesh.generate(3)


def extruded_cylinder(h: float = 0.15, layers: int = 6, folder: Folder = None) -> Mesh:
    """A cylinder (radius 0.5, height 1): its disk meshed in recombined quads, extruded in
    ``layers`` layers into hexahedra (gmsh 4.15.2 recombines the whole disk)."""
    with meshed("extruded_cylinder", h=h, layers=layers) as gmsh:
        return write_and_read(gmsh, "extruded_cylinder", folder)


def _build_extruded_cylinder(gmsh: Any, h: float, layers: int = 6) -> None:
    _sizes(gmsh, h)
    occ = gmsh.model.occ
    disk = occ.addDisk(0.0, 0.0, 0.0, 0.5, 0.5)
    occ.extrude([(2, disk)], 0.0, 0.0, 1.0, numElements=[int(layers)], recombine=True)
    occ.synchronize()
    gmsh.model.mesh.setRecombine(2, disk)
    gmsh.model.mesh.generate(3)


def two_boxes(h: float = 0.15, folder: Folder = None) -> Mesh:
    """Two unit cubes meeting at x = 1 (``[0, 2] × [0, 1]²``, OCC fragment: the interface
    is one shared surface) in tets, with physical groups: volume 1 (x < 1), volume 2
    (x > 1), and the interface triangles as surface group 3. Read back, the cells carry
    ``gmsh:physical`` (1 or 2 on the tets, 3 on the interface triangles)."""
    with meshed("two_boxes", h=h) as gmsh:
        return write_and_read(gmsh, "two_boxes", folder)


def _build_two_boxes(gmsh: Any, h: float) -> None:
    _two_unit_cubes(gmsh, h)
    left, right = sorted(
        (tag for _, tag in gmsh.model.getEntities(3)),
        key=lambda t: gmsh.model.occ.getCenterOfMass(3, t)[0],
    )
    gmsh.model.addPhysicalGroup(3, [left], 1)
    gmsh.model.addPhysicalGroup(3, [right], 2)
    shared = [
        tag
        for _, tag in gmsh.model.getEntities(2)
        if abs(gmsh.model.occ.getCenterOfMass(2, tag)[0] - 1.0) < 1e-9
    ]
    gmsh.model.addPhysicalGroup(2, shared, 3)
    gmsh.model.mesh.generate(3)


def sphere_in_box(h: float = 0.25, folder: Folder = None) -> Mesh:
    """The box ``[-1, 1]³`` minus a ball of radius 0.35 at the origin, in tets of size ``h``
    (the ball's surface twice as fine): a body in a flow domain, for morphing (move or turn
    the body's surface, the box stays). h = 0.25: about 3 300 tets."""
    with meshed("sphere_in_box", h=h) as gmsh:
        return write_and_read(gmsh, "sphere_in_box", folder)


def _build_sphere_in_box(gmsh: Any, h: float) -> None:
    _sizes(gmsh, h / 2)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    occ = gmsh.model.occ
    box = occ.addBox(-1.0, -1.0, -1.0, 2.0, 2.0, 2.0)
    ball = occ.addSphere(0.0, 0.0, 0.0, 0.35)
    occ.cut([(3, box)], [(3, ball)])
    occ.synchronize()
    near = gmsh.model.getBoundary([(3, box)], combined=False, oriented=False)
    sphere = [t for d, t in near if d == 2 and abs(gmsh.model.occ.getMass(2, t) - 24.0) > 1.0]
    points = gmsh.model.getBoundary([(2, t) for t in sphere], recursive=True)
    gmsh.model.mesh.setSize([p for p in points if p[0] == 0], h / 2)
    gmsh.model.mesh.generate(3)


def nested_spheres(h: float = 0.3, folder: Folder = None) -> Mesh:
    """A ball of radius 0.5 inside a ball of radius 1 (OCC fragment: the interface is one
    shared sphere), both at the origin, in tets of size ``h``, with physical groups: volume
    1 (the inner ball), volume 2 (the shell), so the cells carry ``gmsh:physical``. Curved
    boundary and interface: what sliding changes the regions' volumes on. h = 0.3: about
    1 500 tets."""
    with meshed("nested_spheres", h=h) as gmsh:
        return write_and_read(gmsh, "nested_spheres", folder)


def _build_nested_spheres(gmsh: Any, h: float) -> None:
    _sizes(gmsh, h)
    occ = gmsh.model.occ
    outer = occ.addSphere(0.0, 0.0, 0.0, 1.0)
    inner = occ.addSphere(0.0, 0.0, 0.0, 0.5)
    occ.fragment([(3, outer)], [(3, inner)])
    occ.synchronize()
    small, big = sorted((t for _, t in gmsh.model.getEntities(3)),
                        key=lambda t: gmsh.model.occ.getMass(3, t))  # fmt: skip
    gmsh.model.addPhysicalGroup(3, [small], 1)
    gmsh.model.addPhysicalGroup(3, [big], 2)
    gmsh.model.mesh.generate(3)


#: The refined region of :func:`graded_cube`'s box field, and the edge its distance field
#: measures from (the cube's edge x = y = 0).
GRADED_BOX = ((0.3, 0.6), (0.3, 0.6), (0.3, 0.6))


def graded_cube(
    h_fine: float = 0.04,
    h_coarse: float | None = None,
    field: str = "box",
    folder: Folder = None,
) -> Mesh:
    """The unit cube (OCC) in tets graded by a gmsh size field, ``h_coarse`` = 10 ``h_fine``
    unless given (the sizes come from the field alone: no size from points, curvature or
    the boundary).

    ``field="box"``: a Box field, ``h_fine`` inside ``[0.3, 0.6]³`` (:data:`GRADED_BOX`),
    ``h_coarse`` outside, over a transition of 0.3. h_fine = 0.045: 2 447 tets (451 nodes);
    0.04: 3 329 (595 nodes); 0.035: 4 970; 0.03: 7 737 (1 335 nodes). At 0.05 (0.5 outside)
    gmsh puts no node inside the box (100 tets): the coarse cells never sample the field.
    ``field="distance"``: a Distance field from the cube's edge x = y = 0 (one of its
    curves, 100 samples) through a Threshold: ``h_fine`` up to distance 0.05, ``h_coarse``
    from 0.6 on, linear between. h_fine = 0.04: 957 tets (331 nodes); 0.03: 1 891 (574).
    What gmsh makes of the 10:1 field (h_fine = 0.04): fine tets of median edge 0.053,
    coarse ones 0.33 (3 per cube edge), so the median edge of the fine region against the
    far one is 6.1:1 (box) and 7.5:1 (distance), the median volume 211:1 and 393:1; the
    largest tet is 1 242 times the smallest (box)."""
    params = dict(h_fine=h_fine, h_coarse=h_coarse, field=field)
    with meshed("graded_cube", **params) as gmsh:
        return write_and_read(gmsh, "graded_cube", folder)


def _build_graded_cube(
    gmsh: Any, h_fine: float, h_coarse: float | None = None, field: str = "box"
) -> None:
    h_coarse = 10.0 * h_fine if h_coarse is None else h_coarse
    if not 0 < h_fine < h_coarse:
        raise ValueError(f"need 0 < h_fine < h_coarse, got {h_fine!r}, {h_coarse!r}")
    if field not in ("box", "distance"):
        raise ValueError(f"field must be 'box' or 'distance', got {field!r}")
    gmsh.option.setNumber("Mesh.MeshSizeMin", h_fine)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h_coarse)
    for name in ("ExtendFromBoundary", "FromPoints", "FromCurvature"):
        gmsh.option.setNumber(f"Mesh.MeshSize{name}", 0)
    occ = gmsh.model.occ
    occ.addBox(0.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    occ.synchronize()
    f = gmsh.model.mesh.field
    if field == "box":
        tag = f.add("Box")
        f.setNumber(tag, "VIn", h_fine)
        f.setNumber(tag, "VOut", h_coarse)
        for axis, (lo, hi) in zip("XYZ", GRADED_BOX, strict=True):
            f.setNumber(tag, f"{axis}Min", lo)
            f.setNumber(tag, f"{axis}Max", hi)
        f.setNumber(tag, "Thickness", 0.3)
    else:
        edge = next(
            c
            for _, c in gmsh.model.getEntities(1)
            if np.allclose(occ.getCenterOfMass(1, c), (0.0, 0.0, 0.5))
        )
        dist = f.add("Distance")
        f.setNumbers(dist, "CurvesList", [edge])
        f.setNumber(dist, "Sampling", 100)
        tag = f.add("Threshold")
        f.setNumber(tag, "InField", dist)
        f.setNumber(tag, "SizeMin", h_fine)
        f.setNumber(tag, "SizeMax", h_coarse)
        f.setNumber(tag, "DistMin", 0.05)
        f.setNumber(tag, "DistMax", 0.6)
    f.setAsBackgroundMesh(tag)
    gmsh.model.mesh.generate(3)


def extruded_cylinder_layers(
    h: float = 0.25,
    layers: int = 5,
    thickness: float = 0.1,
    growth: float = 1.3,
    radius: float = 0.5,
    length: float = 1.0,
    folder: Folder = None,
) -> Mesh:
    """A pipe (radius ``radius`` about the z axis, z in ``[0, length]``): ``layers`` wedge
    layers of total ``thickness`` grown inward from its wall, a tet core inside.

    The wall (geo kernel: four circle arcs extruded along z) is meshed in triangles of
    size ``h``, then ``gmsh.model.geo.extrudeBoundaryLayer`` extrudes it along the mesh's
    normals, one element per layer at the cumulative heights of :func:`layer_heights`
    (as gmsh's ``examples/api/aneurysm.py``); the holes of the offset tube are closed by
    plane discs and the core meshed in tets. Every wedge's nodes 3-5 are nodes 0-2 moved
    by that layer's height along one unit normal per wall node (the column), nodes 0-2
    on the wall side; the pipe's ends are the layers' quads and the core's triangles.
    Defaults (h = 0.25, 5 layers, 0.1, growth 1.3): 880 wedges, 470 tets (688 nodes);
    h = 0.2, 8 layers: 1 728 wedges, 599 tets; h = 0.15, 5 layers: 2 160 wedges, 1 494
    tets (1 634 nodes). The normals are averaged over the wall's facets, so not quite
    radial at the pipe's ends: the core reaches r = 0.40004 for a wall at 0.5 - 0.1."""
    params = dict(h=h, layers=layers, thickness=thickness, growth=growth, radius=radius,
                  length=length)  # fmt: skip
    with meshed("extruded_cylinder_layers", **params) as gmsh:
        return write_and_read(gmsh, "extruded_cylinder_layers", folder)


def _check_layers(layers: int, thickness: float, growth: float, depth: float) -> None:
    if isinstance(layers, bool) or int(layers) != layers or layers < 1:
        raise ValueError(f"layers must be a positive integer, got {layers!r}")
    if not 0 < thickness < depth:
        raise ValueError(f"thickness must lie in (0, {depth:g}), got {thickness!r}")
    if not growth > 0:
        raise ValueError(f"growth must be positive, got {growth!r}")


def _build_extruded_cylinder_layers(
    gmsh: Any,
    h: float,
    layers: int = 5,
    thickness: float = 0.1,
    growth: float = 1.3,
    radius: float = 0.5,
    length: float = 1.0,
) -> None:
    import math

    _check_layers(layers, thickness, growth, radius)
    _sizes(gmsh, h)
    g = gmsh.model.geo
    centre = g.addPoint(0.0, 0.0, 0.0, h)
    angles = (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi)
    rim = [g.addPoint(radius * math.cos(a), radius * math.sin(a), 0.0, h) for a in angles]
    arcs = [g.addCircleArc(rim[i], centre, rim[(i + 1) % 4]) for i in range(4)]
    walls = [g.extrude([(1, a)], 0.0, 0.0, length)[1] for a in arcs]
    g.synchronize()
    gmsh.option.setNumber("Geometry.ExtrudeReturnLateralEntities", 0)
    heights = np.cumsum(layer_heights(int(layers), thickness, growth))
    # the wall's normals point out of the pipe: negative heights grow the layers inward
    out = g.extrudeBoundaryLayer(walls, [1] * int(layers), [-float(t) for t in heights], True)
    gmsh.option.setNumber("Geometry.ExtrudeReturnLateralEntities", 1)
    tops = [e for e in out if e[0] == 2]
    g.synchronize()
    rims = [c for _, c in gmsh.model.getBoundary(tops)]
    surfaces = [t for _, t in tops]
    surfaces += [g.addPlaneSurface([loop]) for loop in g.addCurveLoops(rims)]
    g.addVolume([g.addSurfaceLoop(surfaces)])
    g.synchronize()
    gmsh.model.mesh.generate(3)
    # the arcs' centres (z = 0 and z = length) are points of the model, not of the mesh
    axis = [(0, t) for _, t in gmsh.model.getEntities(0)
            if np.hypot(*gmsh.model.getValue(0, t, [])[:2]) < 1e-12]  # fmt: skip
    gmsh.model.mesh.clear(axis)


def hex_layer_box(
    h: float = 0.2,
    layers: int = 6,
    thickness: float = 0.3,
    growth: float = 1.3,
    folder: Folder = None,
) -> Mesh:
    """The unit cube in hexahedra only: ``layers`` graded layers up to z = ``thickness``,
    uniform hexahedra above.

    The unit square (geo kernel, transfinite, ``round(1 / h)`` quads per edge, recombined)
    is extruded by ``thickness`` in ``layers`` sub-layers of :func:`layer_heights` (layer
    ``k`` ``growth`` times as high as layer ``k - 1``, as :func:`extruded_tet_wedge`), its
    top face again up to z = 1 in ``round((1 - thickness) / h)`` uniform layers, all
    recombined: every hexahedron's nodes 4-7 are nodes 0-3 moved up in z. h = 0.2, 6
    layers: 25 × (6 + 3) = 225 hexahedra (360 nodes); h = 0.1, 12 layers: 100 × 19 =
    1 900 hexahedra."""
    params = dict(h=h, layers=layers, thickness=thickness, growth=growth)
    with meshed("hex_layer_box", **params) as gmsh:
        return write_and_read(gmsh, "hex_layer_box", folder)


def _layered_floor(
    gmsh: Any, surfaces: list[int], layers: int, thickness: float, growth: float
) -> list[tuple[int, int]]:
    """Extrude the floor ``surfaces`` (z = 0) by ``thickness`` in graded sub-layers,
    recombined; returns the top surfaces."""
    top = np.cumsum(layer_heights(int(layers), thickness, growth)) / thickness
    out = gmsh.model.geo.extrude(
        [(2, s) for s in surfaces], 0.0, 0.0, thickness, numElements=[1] * int(layers),
        heights=[float(t) for t in top], recombine=True,
    )  # fmt: skip
    return [out[i - 1] for i, e in enumerate(out) if e[0] == 3]


def _square(g: Any, h: float, x0: float, x1: float) -> tuple[int, list[int], list[int]]:
    """The floor rectangle ``[x0, x1] × [0, 1]`` (geo kernel): its surface, its lines
    (bottom, right, top, left) and its corners (counter-clockwise from ``(x0, 0)``)."""
    corners = [g.addPoint(x, y, 0.0, h) for x, y in ((x0, 0), (x1, 0), (x1, 1), (x0, 1))]
    lines = [g.addLine(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    return g.addPlaneSurface([g.addCurveLoop(lines)]), lines, corners


def _build_hex_layer_box(
    gmsh: Any, h: float, layers: int = 6, thickness: float = 0.3, growth: float = 1.3
) -> None:
    _check_layers(layers, thickness, growth, 1.0)
    _sizes(gmsh, h)
    g = gmsh.model.geo
    square, lines, _ = _square(g, h, 0.0, 1.0)
    for line in lines:
        g.mesh.setTransfiniteCurve(line, max(1, round(1.0 / h)) + 1)
    g.mesh.setTransfiniteSurface(square)
    g.mesh.setRecombine(2, square)
    tops = _layered_floor(gmsh, [square], layers, thickness, growth)
    core = max(1, round((1.0 - thickness) / h))
    g.extrude(tops, 0.0, 0.0, 1.0 - thickness, numElements=[core], recombine=True)
    g.synchronize()
    gmsh.model.mesh.generate(3)


def layered_hybrid_box(
    h: float = 0.25,
    layers: int = 6,
    thickness: float = 0.3,
    growth: float = 1.3,
    folder: Folder = None,
) -> Mesh:
    """The unit cube: ``layers`` graded layers up to z = ``thickness``, hexahedra on
    x < 0.5 and wedges on x > 0.5, a tet core above, pyramids on the hexahedra's top quads.

    The floor is two rectangles (geo kernel): ``[0, 0.5] × [0, 1]`` transfinite and
    recombined (quads), ``[0.5, 1] × [0, 1]`` in triangles of size ``h``; both are
    extruded together as :func:`hex_layer_box`'s floor (hexahedra and wedges, sharing
    quads at x = 0.5), their top faces up to z = 1 without layers: gmsh fills that
    volume with tets and puts a pyramid on every quad of the hexahedra's top. h = 0.25,
    6 layers: 48 hexahedra, 132 wedges, 8 pyramids, 407 tets (309 nodes); h = 0.2: 60,
    228, 10, 685 (467 nodes). At h = 0.15 (168 + 544 + 21 + 1 760) gmsh 4.15.2 leaves one
    cell valid by itself but folded onto a neighbour (``smooth_mesh``: "1 cell has a
    mirrored node order"); not looked into."""
    params = dict(h=h, layers=layers, thickness=thickness, growth=growth)
    with meshed("layered_hybrid_box", **params) as gmsh:
        return write_and_read(gmsh, "layered_hybrid_box", folder)


def _build_layered_hybrid_box(
    gmsh: Any, h: float, layers: int = 6, thickness: float = 0.3, growth: float = 1.3
) -> None:
    _check_layers(layers, thickness, growth, 1.0)
    _sizes(gmsh, h)
    g = gmsh.model.geo
    quads, (bottom, middle, top, left), (_, b0, b1, _) = _square(g, h, 0.0, 0.5)
    c1, c2 = g.addPoint(1.0, 0.0, 0.0, h), g.addPoint(1.0, 1.0, 0.0, h)
    rest = [g.addLine(b0, c1), g.addLine(c1, c2), g.addLine(c2, b1)]
    triangles = g.addPlaneSurface([g.addCurveLoop([*rest, -middle])])
    for line in (bottom, top):
        g.mesh.setTransfiniteCurve(line, max(1, round(0.5 / h)) + 1)
    for line in (middle, left):
        g.mesh.setTransfiniteCurve(line, max(1, round(1.0 / h)) + 1)
    g.mesh.setTransfiniteSurface(quads)
    g.mesh.setRecombine(2, quads)
    tops = _layered_floor(gmsh, [quads, triangles], layers, thickness, growth)
    g.extrude(tops, 0.0, 0.0, 1.0 - thickness)
    g.synchronize()
    gmsh.model.mesh.generate(3)


_BUILDERS = {
    "graded_cube": _build_graded_cube,
    "extruded_cylinder_layers": _build_extruded_cylinder_layers,
    "hex_layer_box": _build_hex_layer_box,
    "layered_hybrid_box": _build_layered_hybrid_box,
    "sphere_in_box": _build_sphere_in_box,
    "hex_sphere": _build_hex_sphere,
    "hybrid_box": _build_hybrid_box,
    "extruded_tet_wedge": _build_extruded_tet_wedge,
    "tet_sphere": _build_tet_sphere,
    "torus": _build_torus,
    "box_with_hole": _build_box_with_hole,
    "extruded_cylinder": _build_extruded_cylinder,
    "two_boxes": _build_two_boxes,
    "nested_spheres": _build_nested_spheres,
}

#: The generators by name.
GENERATORS = {
    "graded_cube": graded_cube,
    "extruded_cylinder_layers": extruded_cylinder_layers,
    "hex_layer_box": hex_layer_box,
    "layered_hybrid_box": layered_hybrid_box,
    "sphere_in_box": sphere_in_box,
    "hex_sphere": hex_sphere,
    "hybrid_box": hybrid_box,
    "extruded_tet_wedge": extruded_tet_wedge,
    "tet_sphere": tet_sphere,
    "torus": torus,
    "box_with_hole": box_with_hole,
    "extruded_cylinder": extruded_cylinder,
    "two_boxes": two_boxes,
    "nested_spheres": nested_spheres,
}


# -- 2-D meshes: planar polygons and 3-D surfaces (issue 28) ---------------------------------

#: The circular holes ``(x, y, radius)`` of :func:`plate_with_holes_2d`'s plate
#: ``[0, 2] × [0, 1]`` (the first in the left half, two in the right half).
PLATE_HOLES = ((0.5, 0.5, 0.22), (1.45, 0.3, 0.13), (1.5, 0.72, 0.15))
#: The torus of :func:`surface_mesh` (radii about the z axis) and the CAD part: a box
#: ``PART_BOX`` (x0, y0, z0, dx, dy, dz) with its four vertical edges filleted by
#: ``PART_FILLET`` and a vertical through hole ``PART_HOLE`` (x, y, radius).
TORUS_RADII = (1.0, 0.4)
PART_BOX = (0.0, 0.0, 0.0, 2.0, 1.2, 0.5)
PART_FILLET = 0.25
PART_HOLE = (1.0, 0.6, 0.3)
SURFACE_SHAPES = ("sphere", "torus", "part")
PLANAR_KINDS = ("triangle", "quad", "mixed")


def _element_nodes_2d(gmsh: Any) -> list[np.ndarray]:
    """The model's 2-D elements as node-tag arrays ``(M, k)``, one per element type."""
    out = []
    for etype, _, nodes in zip(*gmsh.model.mesh.getElements(2), strict=True):
        k = gmsh.model.mesh.getElementProperties(etype)[3]
        out.append(np.asarray(nodes, dtype=np.int64).reshape(-1, k))
    return out


def _node_coordinates(gmsh: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(tags, xyz)`` of every node of the mesh (tags sorted)."""
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    tags = np.asarray(tags, dtype=np.int64)
    order = np.argsort(tags)
    return tags[order], np.asarray(xyz, dtype=float).reshape(-1, 3)[order]


def polygon_edge_lengths(gmsh: Any) -> dict[int, float]:
    """The shortest edge of a 2-D element at each node, ``{node tag: length}``."""
    tags, xyz = _node_coordinates(gmsh)
    shortest = np.full(len(tags), np.inf)
    for cells in _element_nodes_2d(gmsh):
        k = cells.shape[1]
        a = np.searchsorted(tags, cells)
        b = np.roll(a, -1, axis=1)
        length = np.linalg.norm(xyz[a] - xyz[b], axis=2)
        for i in range(k):
            np.minimum.at(shortest, a[:, i], length[:, i])
            np.minimum.at(shortest, b[:, i], length[:, i])
    return dict(zip(tags.tolist(), shortest.tolist(), strict=True))


def _disk_offsets(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` points uniform in the unit disk, ``(n, 2)``."""
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    radius = np.sqrt(rng.uniform(0.0, 1.0, n))
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])


def _jitter_planar(gmsh: Any, jitter: float, seed: int) -> None:
    """Move every node inside a surface (not on a curve or point) by up to ``jitter`` × its
    shortest element edge, uniformly in the disk of that radius in the plane z = 0."""
    if jitter == 0:
        return
    rng = np.random.default_rng(seed)
    shortest = polygon_edge_lengths(gmsh)
    for _, surface in sorted(gmsh.model.getEntities(2)):
        tags, xyz, _ = gmsh.model.mesh.getNodes(2, surface, includeBoundary=False)
        xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
        step = jitter * np.array([shortest[int(t)] for t in tags])
        xyz[:, :2] += step[:, None] * _disk_offsets(rng, len(tags))
        for t, p in zip(tags, xyz, strict=True):
            gmsh.model.mesh.setNode(int(t), [p[0], p[1], 0.0], [])


def _tangle_planar(gmsh: Any, count: int, seed: int) -> None:
    """Fold ``count`` interior nodes over a neighbour: node ``p`` moves to ``q + (q - p) / 2``
    for an edge ``pq`` (``q`` interior too), the chosen nodes at least 4 edges apart. The
    cells around ``p`` turn inside out."""
    if count == 0:
        return
    rng = np.random.default_rng(seed)
    tags, xyz = _node_coordinates(gmsh)
    inner = set()
    for _, surface in gmsh.model.getEntities(2):
        inner.update(int(t) for t in gmsh.model.mesh.getNodes(2, surface, False)[0])
    neighbours: dict[int, set[int]] = {}
    for cells in _element_nodes_2d(gmsh):
        for a, b in zip(cells.ravel(), np.roll(cells, -1, axis=1).ravel(), strict=True):
            neighbours.setdefault(int(a), set()).add(int(b))
            neighbours.setdefault(int(b), set()).add(int(a))
    blocked: set[int] = set()
    moved = 0
    for p in rng.permutation(sorted(inner)).tolist():
        if moved == count:
            break
        if p in blocked:
            continue
        choices = sorted(q for q in neighbours[p] if q in inner)
        if not choices:
            continue
        q = choices[int(rng.integers(len(choices)))]
        xp, xq = xyz[np.searchsorted(tags, p)], xyz[np.searchsorted(tags, q)]
        target = xq + 0.5 * (xq - xp)
        gmsh.model.mesh.setNode(p, [target[0], target[1], 0.0], [])
        ring = {p}
        for _ in range(4):  # no other fold within 4 edges
            ring |= {n for r in ring for n in neighbours[r]}
        blocked |= ring
        moved += 1
    if moved < count:
        raise ValueError(f"could fold only {moved} of {count} interior nodes apart; refine h")


def planar_signed_areas(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Each polygon's corner areas in the plane z = 0, ``(M, k)``: ``½ (x_{i+1} - x_i) ×
    (x_{i-1} - x_i)`` (counter-clockwise seen from +z: positive). A cell is valid when all
    are positive."""
    x = points[cells][..., :2]
    a, b = np.roll(x, -1, axis=1) - x, np.roll(x, 1, axis=1) - x
    return 0.5 * (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])


def plate_with_holes_2d(
    kind: str = "triangle",
    h: float = 0.1,
    jitter: float = 0.0,
    seed: int = 0,
    tangle: int = 0,
    folder: Folder = None,
) -> Mesh:
    """A plate ``[0, 2] × [0, 1]`` (z = 0) with the three circular holes of
    :data:`PLATE_HOLES` (OCC rectangle minus disks), in 2-D cells only.

    ``kind``: ``"triangle"`` (Frontal-Delaunay, ``Mesh.Algorithm = 6``), ``"quad"`` (the
    whole plate recombined: ``Mesh.RecombineAll = 1``, Blossom, ``Mesh.Algorithm = 8``;
    gmsh 4.15.2 gives quads only) or ``"mixed"`` (the plate is two OCC faces, x < 1 and
    x > 1, fragmented; only the right one recombined: triangles on the left, quads on the
    right, sharing the nodes of x = 1). ``jitter``: every node inside the plate (not on a
    hole, the rim or x = 1) moves by up to ``jitter`` × its shortest edge, uniformly in the
    disk of that radius, the boundary kept; beyond about 0.3 some cells may turn over.
    ``tangle``: that many interior nodes, at least 4 edges apart, folded over a neighbour
    (:func:`_tangle_planar`): a deliberately tangled mesh with a few inverted cells (after
    ``jitter``). Cell orientation: counter-clockwise seen from +z
    (:func:`planar_signed_areas` positive).

    The mesh is what gmsh wrote (``.msh`` 4.1 with a physical group of the plate's faces,
    so only its 2-D elements and their nodes), read back by :func:`hepsmooth.read`:
    ``point_data["gmsh:dim_tags"]`` gives each node's model entity (dimension 2: inside).
    h = 0.1 (gmsh 4.15.2): triangle 461 triangles (275 nodes); quad 204 quads (249 nodes);
    mixed 218 triangles and 133 quads (287 nodes); ``tangle=4`` inverts 8 cells of each
    kind. Halving h gives about 4× as many cells.
    """
    if kind not in PLANAR_KINDS:
        raise ValueError(f"kind must be one of {PLANAR_KINDS}, got {kind!r}")
    if not jitter >= 0:
        raise ValueError(f"jitter must be >= 0, got {jitter!r}")
    with gmsh_model("plate_with_holes_2d") as gmsh:
        _sizes(gmsh, h)
        occ = gmsh.model.occ
        if kind == "mixed":
            left, right = occ.addRectangle(0, 0, 0, 1, 1), occ.addRectangle(1, 0, 0, 1, 1)
            occ.fragment([(2, left)], [(2, right)])
            plate = [(2, left), (2, right)]
        else:
            plate = [(2, occ.addRectangle(0.0, 0.0, 0.0, 2.0, 1.0))]
        holes = [(2, occ.addDisk(x, y, 0.0, r, r)) for x, y, r in PLATE_HOLES]
        occ.cut(plate, holes)
        occ.synchronize()
        faces = sorted(t for _, t in gmsh.model.getEntities(2))
        if kind == "quad":
            gmsh.option.setNumber("Mesh.RecombineAll", 1)
            gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 1)  # Blossom
            gmsh.option.setNumber("Mesh.Algorithm", 8)
        else:
            gmsh.option.setNumber("Mesh.Algorithm", 6)
        if kind == "mixed":
            east = max(faces, key=lambda t: occ.getCenterOfMass(2, t)[0])
            gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 1)
            gmsh.model.mesh.setRecombine(2, east)
        gmsh.model.mesh.generate(2)
        _jitter_planar(gmsh, jitter, seed)
        _tangle_planar(gmsh, int(tangle), seed + 1)
        mesh = _finish_2d(gmsh, f"plate_with_holes_2d_{kind}", faces, folder)
    _check_2d(mesh, {"triangle": {"triangle"}, "quad": {"quad"}, "mixed": {"triangle", "quad"}}
              [kind], planar=True, valid=jitter == 0 and not tangle)  # fmt: skip
    return mesh


def random_quad_square(
    n: int = 10, amplitude: float = 0.4, seed: int = 0, folder: Folder = None
) -> Mesh:
    """Mesquite's randomized quad square rebuilt: the square ``[-n/2, n/2]²`` (z = 0) in
    ``n × n`` unit quads (gmsh: transfinite, recombined), every interior node moved by
    ``U(-amplitude, amplitude)`` in x and in y. Mesquite's own ``square_quad_10_rand.vtk``
    (``meshFiles/2D/vtk/quads/untangled``, z = 5) is ``n = 10`` with offsets up to 0.42;
    the optimum is the unperturbed grid (inverse mean ratio 1 in every cell). Its LaplacianWrapper
    gives IMR max 1.00001 there (``testSuite/benchmark_tests/benchmark_tests_results.txt``)."""
    if isinstance(n, bool) or int(n) != n or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    if not 0 <= amplitude < 0.5:
        raise ValueError(f"amplitude must lie in [0, 0.5), got {amplitude!r}")
    with gmsh_model("random_quad_square") as gmsh:
        half = n / 2.0
        occ = gmsh.model.occ
        square = occ.addRectangle(-half, -half, 0.0, float(n), float(n))
        occ.synchronize()
        for _, curve in gmsh.model.getEntities(1):
            gmsh.model.mesh.setTransfiniteCurve(curve, int(n) + 1)
        gmsh.model.mesh.setTransfiniteSurface(square)
        gmsh.model.mesh.setRecombine(2, square)
        gmsh.model.mesh.generate(2)
        rng = np.random.default_rng(seed)
        tags, xyz, _ = gmsh.model.mesh.getNodes(2, square, includeBoundary=False)
        order = np.argsort(tags)
        tags = np.asarray(tags)[order]
        xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)[order]
        xyz[:, :2] += rng.uniform(-amplitude, amplitude, (len(tags), 2))
        for t, p in zip(tags, xyz, strict=True):
            gmsh.model.mesh.setNode(int(t), [p[0], p[1], 0.0], [])
        mesh = _finish_2d(gmsh, "random_quad_square", [square], folder)
    _check_2d(mesh, {"quad"}, planar=True, valid=_PENDING_OPTIMIZE.get() is None)
    return mesh


#: The gmsh optimizer :func:`gmsh_optimized` asks the next 2-D builder to run, and the
#: seconds it took (set by the builder).
_PENDING_OPTIMIZE: contextvars.ContextVar[dict[str, Any] | None] = contextvars.ContextVar(
    "hepsmooth_gmsh_optimize", default=None
)


def _finish_2d(gmsh: Any, name: str, faces: list[int], folder: Folder) -> Mesh:
    """Run the optimizer :func:`gmsh_optimized` asked for (if any, timed), then write the
    model's 2-D mesh (a physical group of ``faces``: their elements and nodes only) and read
    it back."""
    pending = _PENDING_OPTIMIZE.get()
    if pending is not None:
        t0 = time.perf_counter()
        gmsh.model.mesh.optimize(pending["method"], niter=pending["niter"])
        pending["seconds"] = time.perf_counter() - t0
    gmsh.model.addPhysicalGroup(2, faces, 1)
    return write_and_read(gmsh, name, folder, check=False)


def gmsh_optimized(
    generator: str, method: str, niter: int = 1, **params: Any
) -> tuple[Mesh, float]:
    """The 2-D mesh of ``GENERATORS_2D[generator](**params)`` after
    ``gmsh.model.mesh.optimize(method, niter=niter)`` in the builder's own model (after its
    jitter or tangle, so on the same mesh the builder returns; the model's CAD entities
    are there, so gmsh moves nodes within them), and the seconds of that call.
    ``method``: a gmsh 2-D optimizer, ``"Laplace2D"`` or ``"Relocate2D"`` (gmsh 4.15.2;
    ``"UntangleMeshGeometry"`` too)."""
    if generator not in GENERATORS_2D:
        raise ValueError(f"unknown 2-D generator {generator!r}; choose from "
                         f"{', '.join(GENERATORS_2D)}")  # fmt: skip
    pending = {"method": method, "niter": int(niter), "seconds": math.nan}
    token = _PENDING_OPTIMIZE.set(pending)
    try:
        mesh = GENERATORS_2D[generator](**params)
    finally:
        _PENDING_OPTIMIZE.reset(token)
    return mesh, pending["seconds"]


def _check_2d(mesh: Mesh, types: set[str], planar: bool, valid: bool) -> None:
    got = set(mesh.cell_types)
    if not got or not got <= types:
        raise RuntimeError(f"gmsh gave the cell types {sorted(got)}, not {sorted(types)}")
    if planar and np.abs(mesh.points[:, 2]).max(initial=0.0) != 0.0:
        raise RuntimeError("a planar mesh has a node off z = 0")
    if planar and valid:
        for b in mesh.blocks:
            bad = int((planar_signed_areas(mesh.points, b.cells) <= 0).any(axis=1).sum())
            if bad:
                raise RuntimeError(f"gmsh's {b.type} cells: {bad} of {len(b)} not valid")


# -- 3-D surfaces ------------------------------------------------------------------------------


def _add_shape(gmsh: Any, shape: str) -> None:
    """The OCC solid of ``shape`` (synchronized)."""
    occ = gmsh.model.occ
    if shape == "sphere":
        occ.addSphere(0.0, 0.0, 0.0, 1.0)
    elif shape == "torus":
        occ.addTorus(0.0, 0.0, 0.0, *TORUS_RADII)
    elif shape == "part":
        x0, y0, z0, dx, dy, dz = PART_BOX
        box = occ.addBox(x0, y0, z0, dx, dy, dz)
        occ.synchronize()
        extent = {c: np.subtract(*np.reshape(gmsh.model.getBoundingBox(1, c), (2, 3))[::-1])
                  for _, c in gmsh.model.getEntities(1)}  # fmt: skip
        vertical = [c for c, e in extent.items() if e[2] > 0.5 * dz and max(e[:2]) < 1e-3 * dz]
        (_, solid), *_ = occ.fillet([box], vertical, [PART_FILLET])
        hx, hy, r = PART_HOLE
        hole = occ.addCylinder(hx, hy, z0 - 0.1, 0.0, 0.0, dz + 0.2, r)
        occ.cut([(3, solid)], [(3, hole)])
    else:
        raise ValueError(f"shape must be one of {SURFACE_SHAPES}, got {shape!r}")
    occ.synchronize()


def _jitter_surface(gmsh: Any, jitter: float, seed: int) -> None:
    """Move every node inside a model surface by up to ``jitter`` × its shortest edge in the
    surface's tangent plane (uniform in the disk), then onto the surface by
    ``gmsh.model.getClosestPoint``; nodes on curves and points stay."""
    if jitter == 0:
        return
    rng = np.random.default_rng(seed)
    shortest = polygon_edge_lengths(gmsh)
    for _, surface in sorted(gmsh.model.getEntities(2)):
        tags, xyz, uv = gmsh.model.mesh.getNodes(2, surface, includeBoundary=False,
                                                 returnParametricCoord=True)  # fmt: skip
        if len(tags) == 0:
            continue
        xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
        normal = np.asarray(gmsh.model.getNormal(surface, uv), dtype=float).reshape(-1, 3)
        # a tangent frame: e1 = normal × (the axis least aligned with it), e2 = normal × e1
        axis = np.eye(3)[np.argmin(np.abs(normal), axis=1)]
        e1 = np.cross(normal, axis)
        e1 /= np.linalg.norm(e1, axis=1)[:, None]
        e2 = np.cross(normal, e1)
        step = jitter * np.array([shortest[int(t)] for t in tags])
        d = step[:, None] * _disk_offsets(rng, len(tags))
        moved = xyz + d[:, :1] * e1 + d[:, 1:] * e2
        on, uv_on = gmsh.model.getClosestPoint(2, surface, moved.ravel().tolist())
        on = np.asarray(on).reshape(-1, 3)
        uv_on = np.asarray(uv_on).reshape(-1, 2)
        for t, p, q in zip(tags, on, uv_on, strict=True):
            gmsh.model.mesh.setNode(int(t), p.tolist(), q.tolist())


def surface_mesh(
    shape: str = "sphere",
    h: float = 0.1,
    jitter: float = 0.0,
    seed: int = 0,
    quads: bool = False,
    folder: Folder = None,
) -> Mesh:
    """The surface mesh (2-D cells only, no volume) of an OCC solid: ``"sphere"`` (unit
    sphere at the origin), ``"torus"`` (radii :data:`TORUS_RADII` about z) or ``"part"``
    (a CAD part: the box :data:`PART_BOX` with its four vertical edges filleted by
    :data:`PART_FILLET`, minus the vertical through hole :data:`PART_HOLE`).

    gmsh meshes the surfaces (``generate(2)``, ``Mesh.Algorithm = 6``, size ``h``);
    ``quads``: recombined (``Mesh.RecombineAll``, Blossom; quads with a few triangles
    where Blossom leaves them). ``jitter``: every node inside a model surface moves by up
    to ``jitter`` × its shortest edge in the tangent plane, then back onto the exact
    surface (``gmsh.model.getClosestPoint``); nodes on the model's curves (the part's
    sharp edges and fillet boundaries, the sphere's and torus's seams) and points stay.
    Triangles (and quads) are oriented with the outward normal. Read back as
    :func:`plate_with_holes_2d` (``point_data["gmsh:dim_tags"]``: dimension 2 inside a
    surface). :func:`cad_distance` gives the exact distance of points from the surface.
    """
    if shape not in SURFACE_SHAPES:
        raise ValueError(f"shape must be one of {SURFACE_SHAPES}, got {shape!r}")
    if not jitter >= 0:
        raise ValueError(f"jitter must be >= 0, got {jitter!r}")
    with gmsh_model(f"surface_{shape}") as gmsh:
        _sizes(gmsh, h)
        _add_shape(gmsh, shape)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        if quads:
            gmsh.option.setNumber("Mesh.RecombineAll", 1)
            gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 1)
        gmsh.model.mesh.generate(2)
        _jitter_surface(gmsh, jitter, seed)
        faces = [t for _, t in gmsh.model.getEntities(2)]
        mesh = _finish_2d(gmsh, f"surface_{shape}", faces, folder)
    _check_2d(mesh, {"triangle", "quad"} if quads else {"triangle"}, planar=False,
              valid=False)  # fmt: skip
    return mesh


def cad_distance(shape: str, points: np.ndarray) -> np.ndarray:
    """The distance of each point ``(P, 3)`` from the exact surface of :func:`surface_mesh`'s
    ``shape``: closed form for the sphere and the torus, ``gmsh.model.getClosestPoint`` on
    every face of the rebuilt OCC part (the nearest face's) for the part."""
    p = np.asarray(points, dtype=float)
    if shape == "sphere":
        return np.abs(np.linalg.norm(p, axis=1) - 1.0)
    if shape == "torus":
        big, small = TORUS_RADII
        return np.abs(np.hypot(np.hypot(p[:, 0], p[:, 1]) - big, p[:, 2]) - small)
    with gmsh_model("cad_distance") as gmsh:
        _add_shape(gmsh, shape)
        best = np.full(len(p), np.inf)
        flat = p.ravel().tolist()
        for _, face in gmsh.model.getEntities(2):
            on = np.asarray(gmsh.model.getClosestPoint(2, face, flat)[0]).reshape(-1, 3)
            best = np.minimum(best, np.linalg.norm(on - p, axis=1))
    return best


#: The 2-D generators by name (surface meshes and planar polygon meshes; issue 28).
GENERATORS_2D = {
    "plate_with_holes_2d": plate_with_holes_2d,
    "random_quad_square": random_quad_square,
    "surface_mesh": surface_mesh,
}


__all__ = [
    "CELL_TYPES_OF",
    "GENERATORS",
    "GENERATORS_2D",
    "cad_distance",
    "extruded_cylinder_layers",
    "extruded_tet_wedge",
    "gmsh_model",
    "gmsh_optimized",
    "graded_cube",
    "hex_layer_box",
    "hex_sphere",
    "hybrid_box",
    "layer_heights",
    "layered_hybrid_box",
    "meshed",
    "nested_spheres",
    "planar_signed_areas",
    "plate_with_holes_2d",
    "random_quad_square",
    "shortest_edges",
    "surface_mesh",
    "tet_sphere",
    "write_and_read",
]
