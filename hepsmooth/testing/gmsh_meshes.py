"""Meshes made by gmsh, written by gmsh as ``.msh`` 4.1 and read back with :func:`hepsmooth.read`.

External inputs of every fixed-node cell type, for tests and benchmarks: the cells,
their node orders and the file all come from gmsh, and the reading path is the one
users take (meshio, then hepsmooth's node-order mapping to VTK's):

* :func:`hex_sphere`: hexahedra only (an OCC sphere of tets, each split into 4 hexahedra);
* :func:`hybrid_box`: hexahedra, pyramids and tets (a transfinite hex box glued to a tet box);
* :func:`extruded_tet_wedge`: wedges and tets (prism layers under a tet box, gmsh's t3);
* :func:`tet_sphere`: tets only (an OCC sphere), for the tet-only peers (Mmg).

Every generator checks that all volume cells are valid by the NumPy reference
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
import os
import tempfile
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
    "sphere_in_box": ("tetra",),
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


_BUILDERS = {
    "sphere_in_box": _build_sphere_in_box,
    "hex_sphere": _build_hex_sphere,
    "hybrid_box": _build_hybrid_box,
    "extruded_tet_wedge": _build_extruded_tet_wedge,
    "tet_sphere": _build_tet_sphere,
    "torus": _build_torus,
    "box_with_hole": _build_box_with_hole,
    "extruded_cylinder": _build_extruded_cylinder,
    "two_boxes": _build_two_boxes,
}

#: The generators by name.
GENERATORS = {
    "sphere_in_box": sphere_in_box,
    "hex_sphere": hex_sphere,
    "hybrid_box": hybrid_box,
    "extruded_tet_wedge": extruded_tet_wedge,
    "tet_sphere": tet_sphere,
    "torus": torus,
    "box_with_hole": box_with_hole,
    "extruded_cylinder": extruded_cylinder,
    "two_boxes": two_boxes,
}


__all__ = [
    "CELL_TYPES_OF",
    "GENERATORS",
    "extruded_tet_wedge",
    "gmsh_model",
    "hex_sphere",
    "hybrid_box",
    "meshed",
    "shortest_edges",
    "tet_sphere",
    "write_and_read",
]
