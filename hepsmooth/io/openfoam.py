"""OpenFOAM cases: a ``constant/polyMesh`` read into a :class:`Mesh` and written back
(docs/spec.md §10).

A path is an OpenFOAM case when it is a directory holding ``constant/polyMesh``, a
``polyMesh`` directory itself, or a ``*.foam`` file (ParaView's convention: an empty file
in the case directory). Reading: ``points``, ``faces`` (``faceList`` or
``faceCompactList``), ``owner``, ``neighbour``, ``boundary`` and the optional
``cellZones``, ``faceZones``, ``pointZones``, ASCII or binary, each possibly ``.gz``.

The mapping (names in :data:`PATCH_ARRAY`):

* every cell becomes a polyhedron with its faces (owner faces as stored, neighbour faces
  reversed: outward), split into blocks by :func:`~hepsmooth.io.polyhedra.polyhedron_blocks`
  as VTK polyhedra are (heptahedra recognised; hexahedra, wedges, ... are recognised by the
  kernels' arrays and smooth with their kernels). Cells are grouped by their number of
  nodes (a stable sort: file order within a group, identity for single-type meshes);
* boundary patches become surface cells (``triangle``, ``quad``, ``polygon``) with cell
  data ``CellEntityIds`` = patch index + 1, named in ``field_data`` as ``[id, 2]`` (gmsh's
  convention), so that ``--boundary slide`` keeps the patches' borders;
* cell zones: the volume cells' ``CellEntityIds`` = zone index + 1 (0: in no zone), named
  as ``[id, 3]``; different zones are regions (their interfaces are held or slide);
* point zones become ``point_sets``; face zones stay in the files only.

Writing a mesh read from a polyMesh (unchanged files, same points and cells) copies every
file but ``points`` byte for byte and rewrites ``points`` in the input's encoding; any other
mesh is written from :func:`~hepsmooth.mesh.facetable.face_table`.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..elements.cells import is_volume
from ..mesh.constraints import TAG_ARRAYS, region_array
from ..mesh.model import CellBlock, Mesh
from ..mesh.polyfaces import PolyFaces, offsets_from_sizes, ragged_take
from ..mesh.topology import unique_rows_count
from . import foamfile as ff
from .atomic import atomic_directory, atomic_output, probe_writable
from .errors import MeshFileError
from .options import FileInfo, WriteOptions
from .polyhedra import polyhedron_blocks

FORMAT = "openfoam"
#: The cell-data array of patch ids (surface cells) and zone ids (volume cells).
PATCH_ARRAY = "CellEntityIds"
REQUIRED = ("points", "faces", "owner", "neighbour", "boundary")
ZONES = ("cellZones", "faceZones", "pointZones")
#: The patch of boundary faces no tagged surface cell names (fresh writes).
DEFAULT_PATCH = ("defaultFaces", "wall")

CONTROL_DICT = """application     hepsmooth;
startFrom       startTime;
startTime       0;
stopAt          endTime;
endTime         0;
deltaT          1;
writeControl    timeStep;
writeInterval   1;
writeFormat     {fmt};
writePrecision  17;
writeCompression off;
timeFormat      general;
timePrecision   6;
runTimeModifiable false;
"""


# --- paths ---------------------------------------------------------------------------


def _is_case_dir(p: Path) -> bool:
    return (p / "constant" / "polyMesh").is_dir()


def claims(path: str, write: bool) -> bool:
    """Whether ``path`` (as typed) names an OpenFOAM case, for the format registry: a
    ``*.foam`` file, a ``polyMesh`` directory, a directory holding ``constant/polyMesh``
    and, to write, also one holding ``constant`` or ``system``, or a path typed with a
    trailing ``/`` (a new case, or an existing directory to put one in)."""
    p = Path(path)
    if p.name.lower().endswith(".foam") or p.name == "polyMesh":
        return True
    slash = str(path).endswith(("/", os.sep))
    if p.is_dir():
        if _is_case_dir(p):
            return True
        return write and (slash or (p / "constant").is_dir() or (p / "system").is_dir())
    return write and slash and not p.exists()


def polymesh_dir(path: Path) -> Path:
    """The ``polyMesh`` directory a case path (to read) names, or ``MeshFileError``."""
    if path.name.lower().endswith(".foam"):
        if not path.exists():
            raise FileNotFoundError(f"cannot read {path}: no such file")
        case = path.parent if str(path.parent) else Path(".")
    elif path.name == "polyMesh":
        if not path.is_dir():
            raise FileNotFoundError(f"cannot read {path}: no such directory")
        return path
    else:
        case = path
    poly = case / "constant" / "polyMesh"
    if not poly.is_dir():
        raise MeshFileError(
            f"cannot read {path}: it is a directory but not an OpenFOAM case "
            f"(no {poly})" if path.is_dir() else
            f"cannot read {path}: no OpenFOAM case there (no {poly})"
        )  # fmt: skip
    return poly


def target_dirs(path: Path) -> tuple[Path | None, Path, str | None]:
    """``(case directory or None, polyMesh directory, .foam file name or None)`` of an
    output path."""
    if path.name.lower().endswith(".foam"):
        case = path.parent if str(path.parent) else Path(".")
        return case, case / "constant" / "polyMesh", path.name
    if path.name == "polyMesh":
        return None, path, None
    return path, path / "constant" / "polyMesh", f"{path.resolve().name}.foam"


def same_polymesh(src: str, dst: str) -> bool:
    """Whether writing the case ``dst`` would replace the polyMesh of the case ``src``."""
    try:
        a = polymesh_dir(Path(src)).resolve()
    except (OSError, MeshFileError):
        return False
    b = target_dirs(Path(dst))[1]
    return b.exists() and b.resolve() == a


def check_target(path: Path) -> None:
    """The errors writing to ``path`` would raise, before any work (a probe file is
    created and removed in the nearest existing directory)."""
    case, poly, _ = target_dirs(path)
    if case is None and not poly.parent.is_dir():
        raise FileNotFoundError(f"cannot write {path}: directory {poly.parent} does not exist")
    if case is not None and case.exists() and not case.is_dir():
        raise MeshFileError(f"cannot write {path}: {case} is a file, not a case directory")
    base = poly
    while not base.exists():
        base = base.parent
    if not base.is_dir():
        raise MeshFileError(f"cannot write {path}: {base} is not a directory")
    if case is not None and not case.exists() and not case.parent.is_dir():
        raise FileNotFoundError(f"cannot write {path}: directory {case.parent} does not exist")
    probe_writable(base, path)


def _find(poly: Path, name: str) -> Path | None:
    for candidate in (poly / name, poly / f"{name}.gz"):
        if candidate.is_file():
            return candidate
    return None


# --- reading -------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FoamSource:
    """What :func:`write_openfoam` needs to write a mesh back over its polyMesh files."""

    polymesh: Path
    stamps: tuple[tuple[str, int, int], ...]  # (file name, size, mtime_ns) of every file
    points_name: str
    points_header: dict[str, str]
    num_points: int
    num_cells: int
    patch_types: dict[str, str] = field(default_factory=dict)

    def unchanged(self) -> bool:
        try:
            return _stamps(self.polymesh) == self.stamps
        except OSError:
            return False


def _stamps(poly: Path) -> tuple[tuple[str, int, int], ...]:
    out = []
    for entry in sorted(os.scandir(poly), key=lambda e: e.name):
        if entry.is_file():
            st = entry.stat()
            out.append((entry.name, st.st_size, st.st_mtime_ns))
    return tuple(out)


class _Reader:
    def __init__(self, poly: Path) -> None:
        self.poly = poly

    def open(self, name: str, required: bool = True) -> tuple[Path, ff.FoamFile] | None:
        path = _find(self.poly, name)
        if path is None:
            if not required:
                return None
            raise MeshFileError(
                f"cannot read {self.poly / name}: no such file (a polyMesh needs "
                f"{', '.join(REQUIRED)})"
            )
        try:
            return path, ff.read_file(path)
        except ValueError as exc:
            raise MeshFileError(f"cannot read {path}: {exc}") from None

    def parse(self, path: Path, fn, *args):
        try:
            return fn(*args)
        except ValueError as exc:
            raise MeshFileError(f"cannot read {path}: {exc}") from None


def _fail(path: Path, text: str) -> MeshFileError:
    return MeshFileError(f"cannot read {path}: {text}")


def read_openfoam(path: Path) -> Mesh:
    """The mesh of the OpenFOAM case ``path`` (see the module docstring)."""
    poly = polymesh_dir(path)
    r = _Reader(poly)
    stamps = _stamps(poly)
    p_path, p_file = r.open("points")
    f_path, f_file = r.open("faces")
    o_path, o_file = r.open("owner")
    n_path, n_file = r.open("neighbour")
    b_path, b_file = r.open("boundary")
    points, _ = r.parse(p_path, ff.read_list, p_file, p_file.start, "scalar", "points", 3)
    offsets, nodes, _ = r.parse(f_path, ff.read_face_list, f_file, f_file.start)
    owner, _ = r.parse(o_path, ff.read_list, o_file, o_file.start, "label", "owner labels")
    neighbour, _ = r.parse(n_path, ff.read_list, n_file, n_file.start, "label", "neighbour labels")
    P, F = len(points), len(offsets) - 1
    if len(owner) != F:
        raise _fail(o_path, f"has {len(owner)} owners for the {F} faces of {f_path.name}")
    if len(neighbour) > F:
        raise _fail(n_path, f"has {len(neighbour)} neighbours for only {F} faces")
    if len(neighbour) and (neighbour < 0).any():  # old format: padded with -1 to nFaces
        first = int(np.argmax(neighbour < 0))
        if (neighbour[first:] >= 0).any():
            raise _fail(n_path, "has negative cell labels between internal faces")
        neighbour = neighbour[:first]
    Fi = len(neighbour)
    if len(nodes) and (nodes.min() < 0 or nodes.max() >= P):
        bad = int(np.flatnonzero((nodes < 0) | (nodes >= P))[0])
        face = int(np.searchsorted(offsets, bad, side="right") - 1)
        raise _fail(f_path, f"face {face} refers to point {nodes[bad]}; {p_path.name} has {P}")
    if F and (np.diff(offsets) < 3).any():
        face = int(np.flatnonzero(np.diff(offsets) < 3)[0])
        raise _fail(f_path, f"face {face} has {np.diff(offsets)[face]} nodes (at least 3)")
    if F and owner.min() < 0:
        raise _fail(o_path, f"face {int(np.argmin(owner))} has a negative owner")
    C = int(owner.max()) + 1 if F else 0
    if Fi and neighbour.max() >= C:
        C = int(neighbour.max()) + 1
    note = o_file.header.get("note", "")
    declared = dict(part.split(":", 1) for part in note.split() if ":" in part)
    if "nCells" in declared and declared["nCells"].isdigit() and int(declared["nCells"]) != C:
        raise _fail(o_path, f"its note says {declared['nCells']} cells but the labels give {C}")
    if Fi and (neighbour <= owner[:Fi]).any():
        face = int(np.flatnonzero(neighbour <= owner[:Fi])[0])
        raise _fail(
            n_path, f"internal face {face}: neighbour {neighbour[face]} is not above its "
            f"owner {owner[face]} (OpenFOAM needs owner < neighbour)"
        )  # fmt: skip
    entries = r.parse(b_path, ff.read_dict_list, b_file, "patches")
    patches = []
    expected = Fi
    for name, values, _ in entries:
        try:
            n, start = int(str(values["nFaces"])), int(str(values["startFace"]))
        except (KeyError, ValueError):
            raise _fail(
                b_path, f"patch {name!r} needs whole numbers nFaces and startFace"
            ) from None
        if start != expected or n < 0:
            raise _fail(
                b_path, f"patch {name!r} starts at face {start}, expected {expected} "
                f"(patches follow the {Fi} internal faces one after the other)"
            )  # fmt: skip
        expected += n
        patches.append((name, str(values.get("type", "patch")), start, n))
    if expected != F:
        raise _fail(b_path, f"the patches end at face {expected}; {f_path.name} has {F} faces")
    cell_faces = _cell_faces(offsets, nodes, owner, neighbour, C, o_path)
    zones = {}
    for zone_file in ZONES:
        opened = r.open(zone_file, required=False)
        if opened is not None:
            z_path, z_file = opened
            zones[zone_file] = (z_path, r.parse(z_path, ff.read_dict_list, z_file, "zones"))
    info_header = dict(p_file.header)
    mesh = _assemble(points, cell_faces, offsets, nodes, patches, Fi, zones, C, F, P)
    mesh.file_info = FileInfo(
        FORMAT,
        p_file.header.get("version"),
        p_file.binary,
        "float32" if points.dtype == np.float32 else "float64",
        extra=FoamSource(
            poly, stamps, p_path.name, info_header, P, C, {n: t for n, t, _, _ in patches}
        ),
    )
    return mesh


def _cell_faces(offsets, nodes, owner, neighbour, C: int, o_path: Path) -> PolyFaces:
    """Every cell's faces, outward: its owned faces as stored, its neighboured ones
    reversed (first node kept); faces in file order."""
    F, Fi = len(owner), len(neighbour)
    cell = np.concatenate([owner, neighbour])
    face = np.concatenate([np.arange(F), np.arange(Fi)])
    flip = np.concatenate([np.zeros(F, dtype=bool), np.ones(Fi, dtype=bool)])
    order = np.argsort(cell * np.int64(max(F, 1)) + face)  # by cell, then face (lexsort: slower)
    cell, face, flip = cell[order], face[order], flip[order]
    counts = np.bincount(cell, minlength=C)
    if (counts < 4).any():
        bad = int(np.flatnonzero(counts < 4)[0])
        raise _fail(o_path, f"cell {bad} has {counts[bad]} faces (a cell needs at least 4)")
    sizes = np.diff(offsets)[face]
    new_offsets = offsets_from_sizes(sizes)
    rank = np.arange(new_offsets[-1]) - np.repeat(new_offsets[:-1], sizes)
    s = np.repeat(sizes, sizes)
    rank = np.where(np.repeat(flip, sizes), (s - rank) % s, rank)
    pos = np.repeat(offsets[face], sizes) + rank
    return PolyFaces(offsets_from_sizes(counts), new_offsets, nodes[pos])


def _assemble(points, cell_faces, offsets, nodes, patches, Fi, zones, C, F, P) -> Mesh:
    node_off, node_ids = cell_faces.unique_nodes()
    k = np.diff(node_off)
    order = None
    if len(k) > 1 and (np.diff(k) < 0).any():  # group cells by node count (stable)
        order = np.argsort(k, kind="stable")
        cell_faces = cell_faces.take(order)
        node_off, node_ids = ragged_take(node_off, node_ids, order)
    blocks, data = [], []
    region = np.zeros(C, dtype=np.int64)
    field_data: dict[str, np.ndarray] = {}
    point_sets: dict[str, np.ndarray] = {}
    for name, (z_path, entries) in zones.items():
        key = {"cellZones": "cellLabels", "faceZones": "faceLabels", "pointZones": "pointLabels"}
        limit = {"cellZones": C, "faceZones": F, "pointZones": P}[name]
        for z, (zone, values, _) in enumerate(entries):
            labels = values.get(key[name])
            if not isinstance(labels, np.ndarray):
                raise _fail(z_path, f"zone {zone!r} has no {key[name]} list")
            if len(labels) and (labels.min() < 0 or labels.max() >= limit):
                raise _fail(
                    z_path, f"zone {zone!r} has label {int(labels.max())} outside 0..{limit - 1}"
                )
            if name == "cellZones":
                region[labels] = z + 1
                field_data[zone] = np.array([z + 1, 3])
            elif name == "pointZones":
                point_sets[zone] = np.asarray(labels, dtype=np.int64)
    if order is not None:
        region = region[order]
    for start, stop, block in polyhedron_blocks(points, cell_faces, node_off, node_ids):
        blocks.append(block)
        data.append(region[start:stop])
    patch_of = np.zeros(F - Fi, dtype=np.int64)
    for i, (name, _, start, n) in enumerate(patches):
        patch_of[start - Fi : start - Fi + n] = i + 1
        if name in field_data:  # a zone of the same name: the patch keeps it
            field_data[f"{name} (zone)"] = field_data.pop(name)
        field_data[name] = np.array([i + 1, 2])
    sizes = np.diff(offsets)[Fi:]
    for s in np.unique(sizes):
        sel = np.flatnonzero(sizes == s)
        cells = nodes[offsets[Fi + sel][:, None] + np.arange(s)]
        kind = {3: "triangle", 4: "quad"}.get(int(s), "polygon")
        blocks.append(CellBlock(kind, cells))
        data.append(patch_of[sel])
    return Mesh(
        points,
        blocks,
        cell_data={PATCH_ARRAY: data},
        field_data=field_data,
        point_sets=point_sets,
    )


# --- writing -------------------------------------------------------------------------


def write_openfoam(tmp: Path, target: Path, mesh: Mesh, options: WriteOptions) -> None:
    """Write ``mesh`` as the polyMesh of the case ``target`` (atomically: the polyMesh
    directory, or a new case directory, appears complete or not at all)."""
    del tmp  # a directory format: the temporary directory is made here
    case, poly, foam_name = target_dirs(target)
    source = mesh.file_info.extra if mesh.file_info is not None else None
    info = mesh.file_info
    volume = sum(len(b) for b in mesh.blocks if is_volume(b.type))
    back = (
        isinstance(source, FoamSource)
        and info.format == FORMAT
        and source.num_points == mesh.num_points
        and source.num_cells == volume
        and source.unchanged()
    )
    binary = options.binary if options.binary is not None else (info.binary if back else True)
    dtype = options.points_dtype or ("float32" if mesh.points.dtype == np.float32 else "float64")
    scalar = 4 if dtype == "float32" else 8

    def fill(folder: Path) -> None:
        if back:
            _write_back(folder, mesh, source, bool(binary), scalar)
        else:
            _write_fresh(folder, target, mesh, bool(binary), scalar, source)

    if case is not None and not case.exists():  # a new case: built whole, then renamed
        with atomic_directory(case) as new_case:
            fill_dir = new_case / "constant" / "polyMesh"
            fill_dir.mkdir(parents=True)
            fill(fill_dir)
            _case_files(new_case, foam_name, binary)
        return
    if case is not None:
        (case / "constant").mkdir(exist_ok=True)
    with atomic_directory(poly) as folder:
        fill(folder)
    if case is not None:
        _case_files(case, foam_name, binary, only_missing=True)


def _case_files(case: Path, foam_name: str | None, binary, only_missing: bool = False) -> None:
    """``system/controlDict`` (so that VTK's and OpenFOAM's readers take the case) and the
    empty ``.foam`` file ParaView opens, where they are missing."""
    control = case / "system" / "controlDict"
    if not (only_missing and control.exists()):
        control.parent.mkdir(exist_ok=True)
        text = ff.header("dictionary", "controlDict", False, location="system")
        body = CONTROL_DICT.format(fmt="binary" if binary else "ascii") + ff.FOOTER
        if only_missing:
            with atomic_output(control) as t:
                t.write_bytes(text + body.encode())
        else:
            control.write_bytes(text + body.encode())
    if foam_name is not None and not (case / foam_name).exists():
        (case / foam_name).write_bytes(b"")


def _write_points(folder: Path, name: str, points, binary: bool, scalar: int, label: int = 4):
    head = ff.header("vectorField", "points", binary, label, scalar)
    payload = ff.vector_list(points, binary, scalar)
    _write(folder / name, head + payload + ff.FOOTER.encode())


def _write(path: Path, content: bytes) -> None:
    if path.name.endswith(".gz"):
        import gzip

        with gzip.open(path, "wb", compresslevel=6) as fh:
            fh.write(content)
    else:
        path.write_bytes(content)


def _write_back(folder: Path, mesh: Mesh, source: FoamSource, binary: bool, scalar: int) -> None:
    """Every file of the source polyMesh byte for byte, but ``points``; topology files
    re-encoded only where the encoding asked for differs from the input's."""
    src_binary = source.points_header.get("format", "ascii") == "binary"
    label = _label_bytes(source.points_header)
    for name, _, _ in source.stamps:
        base = name.removesuffix(".gz")
        if name == source.points_name:
            continue
        if base in ("faces", "owner", "neighbour") and binary != src_binary:
            _reencode(folder, source.polymesh / name, name, binary)
            continue
        shutil.copyfile(source.polymesh / name, folder / name)
    _write_points(folder, source.points_name, mesh.points, binary, scalar, label)


def _label_bytes(header: dict[str, str]) -> int:
    return ff.FoamFile(b"", header, 0).arch()[1]


def _reencode(folder: Path, src: Path, name: str, binary: bool) -> None:
    """``faces``, ``owner`` or ``neighbour`` rewritten in the other encoding (same labels)."""
    f = ff.read_file(src)
    _, label, scalar = f.arch()
    cls = f.header.get("class", "labelList")
    if name.startswith("faces"):
        offsets, nodes, _ = ff.read_face_list(f, f.start)
        cls = "faceCompactList" if binary else "faceList"
        payload = ff.face_list(offsets, nodes, binary, label)
    else:
        values, _ = ff.read_list(f, f.start, "label", "labels")
        payload = ff.label_list(values, binary, label)
    base = name.removesuffix(".gz")
    head = ff.header(cls, base, binary, label, scalar, f.header.get("note"))
    _write(folder / name, head + payload + ff.FOOTER.encode())


def _write_fresh(folder: Path, target: Path, mesh: Mesh, binary: bool, scalar: int, source):
    from ..mesh.facetable import face_table

    offsets_b = mesh.block_offsets()
    volume_ids = np.concatenate(
        [np.arange(offsets_b[i], offsets_b[i + 1]) for i, b in enumerate(mesh.blocks)
         if is_volume(b.type)] or [np.zeros(0, dtype=np.int64)]
    )  # fmt: skip
    if not len(volume_ids):
        raise MeshFileError(f"cannot write {target}: the mesh has no volume cells")
    try:
        table = face_table(mesh)
    except ValueError as exc:
        raise MeshFileError(f"cannot write {target}: {exc}") from None
    owner = np.searchsorted(volume_ids, table.owner)
    neighbour = np.where(table.neighbour >= 0, np.searchsorted(volume_ids, table.neighbour), -1)
    Fi = table.num_internal
    C, P = len(volume_ids), mesh.num_points
    label = 8 if max(C, table.num_faces, P, len(table.nodes)) >= 2**31 - 1 else 4
    sizes = table.sizes()
    patch, names = _patches(mesh, table, Fi)
    types = dict(source.patch_types) if isinstance(source, FoamSource) else {}
    order_b = np.lexsort((np.arange(table.num_faces - Fi), patch))
    face_order = np.concatenate([np.arange(Fi), Fi + order_b])
    fo = offsets_from_sizes(sizes[face_order])
    starts = table.offsets[face_order]
    pos = np.repeat(starts - fo[:-1], sizes[face_order]) + np.arange(fo[-1])
    nodes = table.nodes[pos]
    owner = owner[face_order]
    note = f"nPoints:{P}  nCells:{C}  nFaces:{table.num_faces}  nInternalFaces:{Fi}"
    _write_points(folder, "points", mesh.points, binary, scalar, label)
    cls = "faceCompactList" if binary else "faceList"
    _write(folder / "faces", ff.header(cls, "faces", binary, label, scalar)
           + ff.face_list(fo, nodes, binary, label) + ff.FOOTER.encode())  # fmt: skip
    for name, values in (("owner", owner), ("neighbour", neighbour[:Fi])):
        _write(folder / name, ff.header("labelList", name, binary, label, scalar, note)
               + ff.label_list(values, binary, label) + ff.FOOTER.encode())  # fmt: skip
    patch_sorted = patch[order_b]
    lines = [f"{len(names)}", "("]
    start = Fi
    for value, name in names:
        n = int(np.count_nonzero(patch_sorted == value))
        kind = types.get(name, DEFAULT_PATCH[1] if value == np.iinfo(np.int64).max else "patch")
        lines += [f"    {name}", "    {", f"        type            {kind};"]
        if kind == "wall":
            lines.append("        inGroups        1(wall);")
        lines += [f"        nFaces          {n};", f"        startFace       {start};", "    }"]
        start += n
    lines.append(")")
    _write(folder / "boundary", ff.header("polyBoundaryMesh", "boundary", False, label, scalar)
           + "\n".join(lines).encode() + ff.FOOTER.encode())  # fmt: skip
    _write_zones(folder, mesh, volume_ids, binary, label, scalar)


def _patches(mesh: Mesh, table, Fi: int) -> tuple[np.ndarray, list[tuple[int, str]]]:
    """The patch key of every boundary face (the tag of the surface cell on it; the largest
    int64 for the rest) and ``[(key, name), ...]`` in patch order."""
    none = np.iinfo(np.int64).max
    nb = table.num_faces - Fi
    patch = np.full(nb, none, dtype=np.int64)
    sizes = table.sizes()[Fi:]
    tag_array = next((n for n in TAG_ARRAYS if n in mesh.cell_data), None)
    for s in np.unique(sizes):
        sel = np.flatnonzero(sizes == s)
        faces = table.nodes[table.offsets[Fi + sel][:, None] + np.arange(s)]
        tagged, tags = [], []
        for i, b in enumerate(mesh.blocks):
            if b.type in ("triangle", "quad", "polygon") and b.cells.shape[1] == s and len(b):
                tagged.append(b.cells)
                value = (np.asarray(mesh.cell_data[tag_array][i]).reshape(len(b), -1)[:, 0]
                         if tag_array else np.zeros(len(b)))  # fmt: skip
                tags.append(value.astype(np.int64))
        if not tagged:
            continue
        surf, tag = np.concatenate(tagged), np.concatenate(tags)
        both = np.sort(np.concatenate([faces, surf]), axis=1)
        _, inverse, _ = unique_rows_count(both)
        by_group = np.full(inverse.max() + 1, none, dtype=np.int64)
        by_group[inverse[len(faces) :][::-1]] = tag[::-1]  # the first surface cell's tag
        patch[sel] = by_group[inverse[: len(faces)]]
    names_by_id = {}
    for name, value in mesh.field_data.items():
        v = np.asarray(value).ravel()
        if len(v) >= 2 and int(v[1]) == 2:
            names_by_id.setdefault(int(v[0]), name)
    out = []
    for value in np.unique(patch):
        if value == none:
            out.append((int(value), DEFAULT_PATCH[0]))
        else:
            out.append((int(value), _word(names_by_id.get(int(value), f"patch{value}"))))
    return patch, out


def _word(name: str) -> str:
    """An OpenFOAM word: no spaces, quotes, braces or semicolons."""
    cleaned = "".join(c if c.isalnum() or c in "_-.:" else "_" for c in name.strip())
    return cleaned or "unnamed"


def _write_zones(folder: Path, mesh: Mesh, volume_ids, binary: bool, label: int, scalar: int):
    name = region_array(mesh, None)
    if name is None and PATCH_ARRAY in mesh.cell_data:
        name = PATCH_ARRAY
    zones = []
    if name is not None:
        values = np.concatenate(
            [np.asarray(a).reshape(len(b), -1)[:, 0] for a, b in
             zip(mesh.cell_data[name], mesh.blocks, strict=True) if is_volume(b.type)]
        ).astype(np.int64)  # fmt: skip
        names = {}
        for key, value in mesh.field_data.items():
            v = np.asarray(value).ravel()
            if len(v) >= 2 and int(v[1]) == 3:
                names.setdefault(int(v[0]), key.removesuffix(" (zone)"))
        for value in np.unique(values):
            if value != 0:
                zones.append((_word(names.get(int(value), f"region{value}")),
                              np.flatnonzero(values == value)))  # fmt: skip
    _zone_file(folder, "cellZones", "cellZone", "cellLabels", zones, binary, label, scalar)
    points = [(_word(k), np.asarray(v, dtype=np.int64)) for k, v in mesh.point_sets.items()]
    _zone_file(folder, "pointZones", "pointZone", "pointLabels", points, binary, label, scalar)


def _zone_file(folder, obj, kind, key, zones, binary, label, scalar) -> None:
    if not zones:
        return
    parts = [ff.header("regIOobject", obj, binary, label, scalar), f"{len(zones)}\n(\n".encode()]
    for zone, labels in zones:
        parts.append(f"{zone}\n{{\n    type {kind};\n{key}      List<label> ".encode())
        parts.append(ff.label_list(labels, binary, label))
        parts.append(b";\n}\n")
    parts.append(b")\n" + ff.FOOTER.encode())
    _write(folder / obj, b"".join(parts))
