"""Surface mesh files: ``.stl``, ``.obj``, ``.ply``, ``.off`` (docs/spec.md §4, "Surface
files"; docs/decisions.md, "Surface mesh files").

A surface file becomes a :class:`~hepsmooth.mesh.model.Mesh` whose cells are faces, in
file order, as consecutive blocks of one size: ``triangle`` (3 nodes), ``quad`` (4) and
``polygon`` (5 or more; one block per run of one size), the names VTK_POLYGON cells,
meshio and the OpenFOAM reader use.

* ``.stl`` (triangles only, every facet with its own three vertices) is read by trimesh;
  exactly coincident vertices are merged, in order of first appearance, so the faces keep
  their winding and the vertex order is that of the file.
* ``.obj`` and ``.ply`` are read by meshio, which keeps quads and polygons (trimesh's
  loaders triangulate them); PLY vertex properties become point data. A binary PLY whose
  faces carry further properties (colours), which meshio cannot read, is read here
  (scalar properties as point and cell data).
* ``.off`` is read and written here: trimesh triangulates its polygons and meshio's reader
  takes every face for a triangle.

Writing keeps quads and polygons in OBJ, PLY and OFF. STL holds triangles only: quads
and polygons are written as fans of triangles from their first node (their winding kept)
with a warning. Data a format cannot hold is named in one warning and left out.
Files without faces, with faces that refer to missing vertices, and non-finite coordinates
are
refused with a one-line :class:`~hepsmooth.io.MeshFileError`.
"""

from __future__ import annotations

import contextlib
import io
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..mesh.model import CellBlock, Mesh, coordinates
from .errors import MeshFileError
from .options import FileInfo, WriteOptions

#: Block types a surface file holds.
FACE_TYPES = ("triangle", "quad", "polygon")

#: Surface file extensions read and written here (the registry's ``stl``/``obj``/``ply``/
#: ``off`` formats).
EXTENSIONS = {"stl": ".stl", "obj": ".obj", "ply": ".ply", "off": ".off"}


def face_type(size: int) -> str:
    """The block type of a face of ``size`` nodes: triangle, quad, else polygon."""
    return {3: "triangle", 4: "quad"}.get(int(size), "polygon")


def face_blocks(sizes: np.ndarray, nodes: np.ndarray) -> list[CellBlock]:
    """Faces given as ``sizes (F,)`` and the concatenated ``nodes`` as blocks: one per run
    of faces of one size, in order."""
    sizes = np.asarray(sizes, dtype=np.int64)
    nodes = np.asarray(nodes, dtype=np.int64)
    blocks = []
    if not len(sizes):
        return blocks
    cut = np.flatnonzero(np.diff(sizes)) + 1
    starts = np.concatenate([[0], cut])
    stops = np.concatenate([cut, [len(sizes)]])
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    for a, b in zip(starts, stops, strict=True):
        k = int(sizes[a])
        blocks.append(CellBlock(face_type(k), nodes[offsets[a] : offsets[b]].reshape(b - a, k)))
    return blocks


# -- checks ----------------------------------------------------------------------------


def check_surface(path: Path, mesh: Mesh) -> Mesh:
    """``mesh`` if it is a sound surface, else a one-line :class:`MeshFileError` naming
    ``path``: no faces, cells other than faces, faces with fewer than three nodes, or
    non-finite coordinates. Faces that repeat a vertex (zero-area STL facets) and edges of
    more than two faces (T-junctions) are read, with a warning: a file is not bad for
    holding them, and smoothing deals with them (it refuses degenerate faces by name, and
    keeps non-manifold edges as feature curves)."""
    faces = [b for b in mesh.blocks if b.type in FACE_TYPES]
    if not faces or not sum(len(b) for b in faces):
        what = f"{mesh.num_points} vertices" if mesh.num_points else "nothing"
        raise MeshFileError(f"cannot read {path}: it has no faces (it holds {what})")
    if not np.isfinite(mesh.points).all():
        bad = int(np.flatnonzero(~np.isfinite(mesh.points).all(axis=1))[0])
        raise MeshFileError(f"cannot read {path}: vertex {bad} has non-finite coordinates")
    edges = []
    offset = 0
    for b in mesh.blocks:
        if b.type not in FACE_TYPES:
            offset += len(b)
            continue
        if b.cells.shape[1] < 3:
            raise MeshFileError(
                f"cannot read {path}: a face has {b.cells.shape[1]} nodes (at least 3 needed)"
            )
        s = np.sort(b.cells, axis=1)
        repeated = np.flatnonzero((s[:, 1:] == s[:, :-1]).any(axis=1))
        if len(repeated):  # a zero-area facet: common in STL files, and no reason to refuse one
            first = offset + int(repeated[0])
            warnings.warn(
                f"{path}: {len(repeated)} faces repeat a vertex (face {first}: "
                f"{b.cells[repeated[0]].tolist()}); they have no area, and smoothing refuses them",
                RuntimeWarning,
                stacklevel=4,
            )
        edges.append(np.stack([b.cells, np.roll(b.cells, -1, axis=1)], axis=-1).reshape(-1, 2))
        offset += len(b)
    e = np.sort(np.concatenate(edges), axis=1)
    keys, counts = np.unique(e[:, 0] * np.int64(mesh.num_points) + e[:, 1], return_counts=True)
    if counts.max() > 2:  # T-junctions: read (smoothing keeps such edges as feature curves)
        worst = int(np.argmax(counts))
        edge = divmod(int(keys[worst]), mesh.num_points)
        n = int((counts > 2).sum())
        warnings.warn(
            f"{path}: not a manifold surface: {n} edges are shared by more than two faces"
            f" (edge {list(edge)} by {int(counts[worst])}); smoothing keeps them as feature edges",
            RuntimeWarning,
            stacklevel=4,
        )
    return mesh


def merge_coincident(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge exactly equal points: ``(unique points, faces on them)``, the points in order of
    first appearance (deterministic, the file's order); ``faces`` keep their node order."""
    if not len(points):
        return points, faces
    # Rows compared as bytes (fast); + 0.0 makes -0.0 the same bytes as 0.0, an equal point.
    rows = np.ascontiguousarray(points + points.dtype.type(0.0))
    key = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")  # unique rows by first appearance
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return points[first[order]], rank[inverse.ravel()][faces]


# -- reading ---------------------------------------------------------------------------


def read_stl(path: Path) -> Mesh:
    """An STL file through trimesh, exactly coincident vertices merged (see the module)."""
    import trimesh

    binary = _stl_is_binary(path)
    try:
        with _quiet():
            loaded = trimesh.load_mesh(str(path), file_type="stl", process=False)
    except MemoryError:
        raise
    except Exception as exc:
        raise MeshFileError(f"cannot read {path} as STL: {_first_line(exc)}") from exc
    vertices = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))))
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
    if binary:  # a binary STL stores float32: keep it so (coordinates stay as in the file)
        vertices = vertices.astype(np.float32)
    points, faces = merge_coincident(coordinates(vertices), faces.reshape(-1, 3))
    info = FileInfo("stl", None, binary, str(points.dtype))
    mesh = Mesh(points, face_blocks(np.full(len(faces), 3), faces.ravel()), file_info=info)
    return check_surface(path, mesh)


def _stl_is_binary(path: Path) -> bool:
    """A binary STL's size is 84 + 50 × its triangle count (an ASCII one starts "solid",
    but so do some binary headers)."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(84)
    if len(head) == 84:
        count = int(np.frombuffer(head[80:84], dtype="<u4")[0])
        if 84 + 50 * count == size:
            return True
    return not head.lstrip().lower().startswith(b"solid")


def read_meshio_surface(path: Path, fmt: str) -> Mesh:
    """An OBJ or PLY file through meshio (quads and polygons kept), checked."""
    from .meshio import read_meshio

    if fmt == "obj":
        _check_obj_indices(path)
    else:
        _check_ply_header(path)
    try:
        mesh = read_meshio(path, fmt)
    except MeshFileError:
        # meshio 5.3.5 cannot read binary PLY faces followed by other properties (colours:
        # "buffer size must be a multiple of element size"): read it here.
        mesh = _read_binary_ply(path) if fmt == "ply" else None
        if mesh is None:
            raise
    groups = mesh.cell_data.get("obj:group_ids")
    if groups is not None and all((np.asarray(g) == -1).all() for g in groups):
        del mesh.cell_data["obj:group_ids"]  # meshio's "no group statements": nothing to keep
    binary = _ply_is_binary(path) if fmt == "ply" else False
    dim = mesh.file_info.point_dim if mesh.file_info is not None else 3
    mesh.file_info = FileInfo(fmt, None, binary, str(mesh.points.dtype), point_dim=dim)
    return check_surface(path, mesh)


_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip


def _read_binary_ply(path: Path) -> Mesh | None:
    """A binary PLY whose elements have list properties besides the face list (colours after
    it), which meshio 5.3.5 cannot read ("buffer size must be a multiple of element size")
    and VTK's PLY reader crashes on when the file is cut short (a segmentation fault,
    measured). Walks the body by the header; None if the file is not such a PLY. Vertex
    and face scalar properties become point and cell data."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        return None
    body_start = data.index(b"\n", end) + 1
    lines = data[:end].decode("ascii", "replace").splitlines()
    fmt = next((ln.split()[1] for ln in lines if ln.startswith("format")), "")
    if not fmt.startswith("binary"):
        return None
    order = "<" if fmt == "binary_little_endian" else ">"
    elements: list[tuple[str, int, list[tuple[str, str, str | None]]]] = []
    for ln in lines:
        w = ln.split()
        if w[:1] == ["element"] and len(w) == 3:
            elements.append((w[1], int(w[2]), []))
        elif w[:1] == ["property"] and elements:
            if w[1] == "list" and len(w) == 5:
                elements[-1][2].append((w[4], order + _PLY_TYPES[w[2]], order + _PLY_TYPES[w[3]]))
            elif len(w) == 3:
                elements[-1][2].append((w[2], order + _PLY_TYPES[w[1]], None))
    pos, out = body_start, {}
    for name, count, props in elements:
        if all(t is None for _, _, t in props):  # scalars only: one structured array
            dtype = np.dtype([(n, t) for n, t, _ in props])
            if pos + count * dtype.itemsize > len(data):
                raise MeshFileError(f"cannot read {path}: the PLY file is cut short in {name}")
            out[name] = (np.frombuffer(data, dtype, count, pos), {})
            pos += count * dtype.itemsize
            continue
        uniform = _uniform_rows(data, pos, count, props)
        if uniform is not None:  # every list of one length: one structured array
            rows, dtype = uniform
            scalars_u = {n: np.array(rows[n]) for n, _, t in props if t is None}
            lists_u = {n: list(rows[f"{n}:items"]) for n, _, t in props if t is not None}
            out[name] = (scalars_u, lists_u)
            pos += count * dtype.itemsize
            continue
        scalars: dict[str, list[Any]] = {n: [] for n, _, t in props if t is None}
        lists: dict[str, list[np.ndarray]] = {n: [] for n, _, t in props if t is not None}
        try:
            for _ in range(count):
                for n, t, item in props:
                    size = np.dtype(t).itemsize
                    value = np.frombuffer(data, t, 1, pos)[0]
                    pos += size
                    if item is None:
                        scalars[n].append(value)
                        continue
                    k = int(value)
                    lists[n].append(np.frombuffer(data, item, k, pos))
                    pos += k * np.dtype(item).itemsize
        except ValueError:
            short = f"cannot read {path}: the PLY file is cut short in {name}"
            raise MeshFileError(short) from None
        out[name] = ({n: np.array(v) for n, v in scalars.items()}, lists)
    if "vertex" not in out or "face" not in out:
        return None
    vertex = out["vertex"][0]
    points = np.column_stack([vertex[c] for c in ("x", "y", "z") if c in vertex.dtype.names])
    point_data = {n: np.array(vertex[n]) for n in vertex.dtype.names if n not in ("x", "y", "z")}
    face_scalars, face_lists = out["face"]
    key = next((n for n in ("vertex_indices", "vertex_index") if n in face_lists), None)
    if key is None:
        return None
    faces = face_lists[key]
    sizes = np.array([len(f) for f in faces], dtype=np.int64)
    nodes = np.concatenate(faces).astype(np.int64) if faces else np.zeros(0, np.int64)
    if len(nodes) and (nodes.min() < 0 or nodes.max() >= len(points)):
        raise MeshFileError(
            f"cannot read {path}: a face refers to vertex {int(nodes.max())}, and the file"
            f" has {len(points)} vertices"
        )
    blocks = face_blocks(sizes, nodes)
    cuts = np.cumsum([len(b) for b in blocks])[:-1]
    cell_data = {n: np.split(v, cuts) for n, v in face_scalars.items()}
    info = FileInfo("ply", None, True, str(coordinates(points).dtype))
    return Mesh(points, blocks, point_data=point_data, cell_data=cell_data, file_info=info)


def _uniform_rows(data: bytes, pos: int, count: int, props: list) -> tuple[Any, Any] | None:
    """The rows of a PLY element with list properties as one structured array when every
    list has the length of the first row's (checked), else None."""
    fields, at = [], pos
    for n, t, item in props:
        if item is None:
            fields.append((n, t))
            at += np.dtype(t).itemsize
            continue
        if at + np.dtype(t).itemsize > len(data) or not count:
            return None
        k = int(np.frombuffer(data, t, 1, at)[0])
        fields += [(f"{n}:count", t), (f"{n}:items", item, (k,))]
        at += np.dtype(t).itemsize + k * np.dtype(item).itemsize
    dtype = np.dtype(fields)
    if pos + count * dtype.itemsize > len(data):
        return None
    rows = np.frombuffer(data, dtype, count, pos)
    for n, _, item in props:
        if (
            item is not None
            and not (rows[f"{n}:count"] == rows.dtype[f"{n}:items"].shape[0]).all()
        ):
            return None
    return rows, dtype


def _check_ply_header(path: Path) -> None:
    """A PLY header must end in ``end_header``: meshio 5.3.5's reader loops forever at the
    end of a file whose header is cut short (measured)."""
    with open(path, "rb") as f:
        first = f.readline()
        if first.strip() != b"ply":
            raise MeshFileError(f"cannot read {path}: not a PLY file (no 'ply' first line)")
        for line in f:
            if line.strip() == b"end_header":
                return
    raise MeshFileError(f"cannot read {path}: the PLY header has no end_header line")


def _check_obj_indices(path: Path) -> None:
    """meshio takes OBJ's relative (negative) face indices for absolute ones: refuse them."""
    with open(path, "rb") as f:
        data = f.read()
    found = re.search(rb"^f[ \t][^\n]*[ \t]-[0-9]", data, re.MULTILINE)
    if found:
        number = data.count(b"\n", 0, found.start()) + 1
        raise MeshFileError(
            f"cannot read {path}: line {number}: relative (negative) face indices"
            " are not supported; write absolute (1-based) indices"
        )


def _ply_is_binary(path: Path) -> bool:
    with open(path, "rb") as f:
        head = f.read(512)
    return b"format ascii" not in head


def read_off(path: Path) -> Mesh:
    """An OFF file (``OFF``/``COFF``/``NOFF`` headers, ``#`` comments, ASCII): vertices,
    faces of any size in file order; extra vertex or face columns (colours) become point or
    cell data ``"color"``."""
    with open(path, "rb") as f:
        raw = f.read()
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        raise MeshFileError(f"cannot read {path}: not an ASCII OFF file") from None
    if "#" in text:
        lines = [ln.split("#", 1)[0].split() for ln in text.splitlines()]
    else:
        lines = [ln.split() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines:
        raise MeshFileError(f"cannot read {path}: the file holds no OFF data")
    header = lines[0][0].upper() if lines[0][0][:1].isalpha() else None
    if header is not None:
        if not header.endswith("OFF"):
            raise MeshFileError(
                f"cannot read {path}: not an OFF file (its first word is {lines[0][0]!r}, not OFF)"
            )
        if len(lines[0]) > 1 and lines[0][1].upper() == "BINARY":
            raise MeshFileError(f"cannot read {path}: binary OFF files are not supported")
        rest = lines[0][1:]
        lines = ([rest] if rest else []) + lines[1:]
    try:
        nv, nf = int(lines[0][0]), int(lines[0][1])
    except (IndexError, ValueError):
        raise MeshFileError(
            f"cannot read {path}: no 'vertices faces edges' count line after the header"
        ) from None
    if nv < 0 or nf < 0 or len(lines) < 1 + nv + nf:
        raise MeshFileError(
            f"cannot read {path}: it announces {nv} vertices and {nf} faces but has"
            f" {max(len(lines) - 1, 0)} data lines"
        )
    vrows, frows = lines[1 : 1 + nv], lines[1 + nv : 1 + nv + nf]
    try:
        vwidth = set(map(len, vrows))
        if vwidth == {3}:
            vertices = np.array(vrows, dtype=np.float64).reshape(nv, 3)
        else:
            vertices = np.array([r[:3] for r in vrows], dtype=np.float64).reshape(nv, 3)
        fwidth = set(map(len, frows))
        table = np.array(frows) if len(fwidth) == 1 else None  # one face size: one array
        sizes = (
            table[:, 0].astype(np.int64)
            if table is not None
            else np.array([int(r[0]) for r in frows], dtype=np.int64)
        )
        if table is not None and (sizes == table.shape[1] - 1).all():
            nodes = table[:, 1:].astype(np.int64).ravel()
        else:
            if (sizes < 0).any() or any(len(r) < 1 + s for r, s in zip(frows, sizes, strict=True)):
                raise ValueError("a face line has fewer vertex ids than its count")
            nodes = np.array(
                [int(i) for r, s in zip(frows, sizes, strict=True) for i in r[1 : 1 + s]],
                dtype=np.int64,
            )
    except ValueError as exc:
        raise MeshFileError(f"cannot read {path}: {_first_line(exc)}") from exc
    if len(nodes) and (nodes.min() < 0 or nodes.max() >= nv):
        raise MeshFileError(
            f"cannot read {path}: a face refers to vertex {int(nodes.max())}, and the file"
            f" has {nv} vertices (ids 0..{nv - 1})"
        )
    point_data: dict[str, np.ndarray] = {}
    if len(vwidth) == 1 and vwidth.pop() > 3:
        point_data["color"] = np.array([r[3:] for r in vrows], dtype=np.float64)
    blocks = face_blocks(sizes, nodes)
    cell_data: dict[str, list[np.ndarray]] = {}
    extra = {len(r) - 1 - s for r, s in zip(frows, sizes, strict=True)}
    if len(frows) and extra and min(extra) > 0 and len(extra) == 1:
        colors = np.array([r[1 + s :] for r, s in zip(frows, sizes, strict=True)], dtype=float)
        cuts = np.cumsum([len(b) for b in blocks])[:-1]
        cell_data["color"] = np.split(colors, cuts)
    info = FileInfo("off", None, False, "float64")
    mesh = Mesh(vertices, blocks, point_data=point_data, cell_data=cell_data, file_info=info)
    return check_surface(path, mesh)


# -- writing ---------------------------------------------------------------------------


#: Lower-dimensional cells (gmsh writes them for CAD points and curves) that a surface
#: file leaves out, with a warning, rather than refusing the mesh.
LOWER_TYPES = ("vertex", "line", "line3", "poly_vertex", "poly_line")


def check_writable(target: Path, mesh: Mesh, fmt: str, notes: list[str]) -> Mesh:
    """``mesh``'s faces, ready for a surface file: vertex and line cells left out (a line
    for ``notes``); ``MeshFileError`` for any other cell that is not a face, or no faces."""
    other = [t for t in mesh.cell_types if t not in FACE_TYPES and t not in LOWER_TYPES]
    if other:
        raise MeshFileError(
            f"cannot write {target}: {fmt.upper()} files hold triangles, quads and polygons"
            f" only, and the mesh has {', '.join(other)} cells"
        )
    keep = [i for i, b in enumerate(mesh.blocks) if b.type in FACE_TYPES]
    if not keep:
        raise MeshFileError(f"cannot write {target}: the mesh has no faces")
    if len(keep) == len(mesh.blocks):
        return mesh
    left = {b.type: 0 for b in mesh.blocks if b.type not in FACE_TYPES}
    for b in mesh.blocks:
        if b.type in left:
            left[b.type] += len(b)
    notes.append(
        "faces only: " + ", ".join(f"{n} {t}" for t, n in left.items()) + " cells left out"
    )
    return Mesh(
        mesh.points,
        [mesh.blocks[i] for i in keep],
        point_data=mesh.point_data,
        cell_data={k: [v[i] for i in keep] for k, v in mesh.cell_data.items()},
        field_data=mesh.field_data,
        point_sets=mesh.point_sets,
        cell_sets={k: [v[i] for i in keep] for k, v in mesh.cell_sets.items()},
        file_info=mesh.file_info,
    )


def _dropped(mesh: Mesh, kept_point: tuple[str, ...] = ()) -> list[str]:
    """The note naming the point/cell/field data and sets a surface format drops, if any."""
    lost = [f"point_data {k!r}" for k in mesh.point_data if k not in kept_point]
    lost += [f"cell_data {k!r}" for k in mesh.cell_data]
    lost += [f"field_data {k!r}" for k in mesh.field_data]
    lost += [f"point_sets {k!r}" for k in mesh.point_sets]
    lost += [f"cell_sets {k!r}" for k in mesh.cell_sets if not k.startswith("gmsh:")]
    return [f"no {', '.join(lost)} (not written)"] if lost else []


def _warn(target: Path, fmt: str, notes: list[str]) -> None:
    """One warning for everything a surface file leaves out or changes."""
    if notes:
        warnings.warn(f"{target}: {fmt.upper()} files hold {'; '.join(notes)}", stacklevel=5)


def triangles(mesh: Mesh) -> np.ndarray:
    """Every face as triangles ``(T, 3)``, in order: quads and polygons as fans from their
    first node (the winding kept)."""
    parts = []
    for b in mesh.blocks:
        k = b.cells.shape[1]
        if k == 3:
            parts.append(b.cells)
            continue
        fan = np.stack([np.zeros(k - 2, int), np.arange(1, k - 1), np.arange(2, k)], axis=1)
        parts.append(b.cells[:, fan].reshape(-1, 3))
    return np.concatenate(parts)


def write_stl(tmp: Path, target: Path, mesh: Mesh, options: WriteOptions) -> None:
    """Binary STL (ASCII if ``options.binary is False``) through trimesh; quads and polygons
    as triangle fans, with a warning."""
    import trimesh

    notes: list[str] = []
    mesh = check_writable(target, mesh, "stl", notes)
    polygons = [t for t in mesh.cell_types if t != "triangle"]
    if polygons:
        n = sum(len(b) for b in mesh.blocks if b.type != "triangle")
        notes.append(
            f"triangles only: {n} {' and '.join(polygons)} cells written as fans of triangles"
            " from their first node"
        )
    _warn(target, "stl", notes + _dropped(mesh))
    surface = trimesh.Trimesh(mesh.points.astype(np.float64), triangles(mesh), process=False)
    file_type = "stl_ascii" if options.binary is False else "stl"
    with _quiet():
        surface.export(str(tmp), file_type=file_type)


def write_meshio_surface(tmp: Path, target: Path, mesh: Mesh, fmt: str, options: WriteOptions):
    """OBJ or PLY through meshio: quads and polygons kept. PLY keeps 1-D numeric point data
    (vertex properties); OBJ keeps ``obj:vn``/``obj:vt``."""
    from .meshio import write_meshio

    notes: list[str] = []
    mesh = check_writable(target, mesh, fmt, notes)
    if fmt == "ply":
        kept = tuple(
            k
            for k, v in mesh.point_data.items()
            if np.asarray(v).ndim == 1 and np.asarray(v).dtype.kind in "iuf" and k.isidentifier()
        )
    else:
        kept = tuple(k for k in ("obj:vn", "obj:vt") if k in mesh.point_data)
    _warn(target, fmt, notes + _dropped(mesh, kept))
    bare = Mesh(
        mesh.points,
        mesh.blocks,
        point_data={k: _ply_scalar(mesh.point_data[k]) for k in kept},
        file_info=mesh.file_info,
    )
    write_meshio(tmp, target, bare, fmt, options)


def _ply_scalar(values: Any) -> np.ndarray:
    a = np.asarray(values)
    return a.astype(np.int32) if a.dtype == np.int64 else a  # PLY has no 64-bit integers


def write_off(tmp: Path, target: Path, mesh: Mesh, options: WriteOptions) -> None:
    """ASCII OFF: ``OFF``, the counts, the vertices (``repr`` precision, so float64 round
    trips exactly), then each face as its size and its node ids, in block order."""
    notes: list[str] = []
    mesh = check_writable(target, mesh, "off", notes)
    kept = ("color",) if _off_colors(mesh) is not None else ()
    _warn(target, "off", notes + _dropped(mesh, kept))
    points = mesh.points
    if options.points_dtype is not None:
        points = points.astype(options.points_dtype)
    colors = _off_colors(mesh)
    with open(tmp, "w", encoding="ascii", newline="\n") as f:
        f.write("COFF\n" if colors is not None else "OFF\n")
        f.write(f"{mesh.num_points} {mesh.num_cells} 0\n")
        rows = points.tolist() if colors is None else np.column_stack([points, colors]).tolist()
        f.writelines(" ".join(map(repr, r)) + "\n" for r in rows)
        for b in mesh.blocks:
            k = b.cells.shape[1]
            f.writelines(f"{k} {' '.join(map(str, row))}\n" for row in b.cells.tolist())


def _off_colors(mesh: Mesh) -> np.ndarray | None:
    c = mesh.point_data.get("color")
    if c is None:
        return None
    c = np.asarray(c)
    return c if c.ndim == 2 and c.shape[1] in (3, 4) and c.dtype.kind in "iuf" else None


# -- helpers ---------------------------------------------------------------------------


@contextlib.contextmanager
def _quiet():
    """Keep trimesh's and meshio's prints and log lines out of the user's terminal."""
    import logging

    logger = logging.getLogger("trimesh")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            yield
    finally:
        logger.setLevel(level)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
