"""``.vtu`` and legacy ``.vtk`` files through VTK's own readers and writers.

meshio cannot handle VTU files that mix polyhedra with other cells, nor VTU 2.x
(docs/spec.md §4), so these formats go through ``vtkXMLUnstructuredGridReader/Writer``
and ``vtkUnstructuredGridReader/Writer``. Arrays move with
``vtkmodules.util.numpy_support``; cells and polyhedron faces move as
``vtkCellArray`` offsets/connectivity (VTK ≥ 9.4 face arrays), never cell by cell.
VTK is imported inside the functions: ``import hepsmooth`` stays VTK-free.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import re
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..mesh.model import CellBlock, Mesh, coordinates
from ..mesh.polyfaces import PolyFaces, offsets_from_sizes, ragged_take
from ..mesh.quality import left_handed_blocks, mirror_blocks
from ..mesh.topology import runs
from .errors import MeshFileError
from .options import FileInfo, WriteOptions
from .polyhedra import polyhedron_blocks
from .vtk_types import VTK_POLYHEDRON, name_of_vtk_id, vtk_id_of

_KEY_SHIFT = np.int64(1) << 32  # key = type * 2^32 + nodes per cell


# -- error capture ------------------------------------------------------------------------


class _Messages:
    """VTK errors and warnings raised while a reader or writer ran."""

    def __init__(self, window: Any) -> None:
        self._window = window
        self.events: list[str] = []

    def observe(self, obj: Any) -> None:
        """Record ``obj``'s ErrorEvent/WarningEvent (an observer also stops VTK printing them)."""
        from vtkmodules.vtkCommonCore import VTK_STRING

        def callback(_obj: Any, event: str, message: Any = None) -> None:
            self.events.append(f"{event}: {message}")

        callback.CallDataType = VTK_STRING  # hand the message text to the callback
        obj.AddObserver("ErrorEvent", callback)
        obj.AddObserver("WarningEvent", callback)

    def _classified(self) -> tuple[list[str], list[str]]:
        """``(failures, notes)``: every error and the warnings that speak of one; other warnings.

        VTK formats a message as a header ("ERROR: In file.cxx, line N" or
        "Warning: ...") and the text on the next line; messages end with a blank line.
        """
        # The output window first: it has the root cause (e.g. the XML parser's message).
        texts = [self._window.GetOutput() or "", *self.events]
        failures, notes = [], []
        for chunk in "\n\n".join(texts).split("\n\n"):
            lines = [ln.strip() for ln in chunk.strip().splitlines() if ln.strip()]
            if not lines:
                continue
            header, body = lines[0], _strip_object(lines[1] if len(lines) > 1 else lines[0])
            if "InformationKey" in body:
                # Array metadata only (e.g. a range of inf written for infinite values): the
                # data themselves are read; the mesh checks judge them.
                continue
            if "ERROR" in header or ("Warning" in header and "error" in body.lower()):
                failures.append(body)
            elif "Warning" in header:
                notes.append(body)
        return failures, notes

    def first_problem(self) -> str | None:
        """The first failure message, or None if all went well."""
        failures, _ = self._classified()
        return failures[0] if failures else None

    def notes(self) -> list[str]:
        """Warnings that do not report a failure (passed on as Python warnings)."""
        return self._classified()[1]


def _strip_object(line: str) -> str:
    """``"vtkXMLReader (0x55..): message"`` -> ``"message"``."""
    if "): " in line:
        return line.split("): ", 1)[1]
    return line


@contextlib.contextmanager
def _captured() -> Iterator[_Messages]:
    """Route VTK's messages into a string for the duration (restoring the global state)."""
    from vtkmodules.vtkCommonCore import vtkLogger, vtkOutputWindow, vtkStringOutputWindow

    previous = vtkOutputWindow.GetInstance()
    verbosity = vtkLogger.GetCurrentVerbosityCutoff()
    window = vtkStringOutputWindow()
    vtkOutputWindow.SetInstance(window)
    # VTK also logs every error to stderr through vtkLogger; the message is ours to report.
    # (The cutoff read back is the loudest sink's, i.e. stderr's unless a log file is open.)
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    try:
        yield _Messages(window)
    finally:
        vtkOutputWindow.SetInstance(previous)
        vtkLogger.SetStderrVerbosity(verbosity)


# -- numpy <-> VTK arrays -----------------------------------------------------------------


def _to_numpy(array: Any) -> np.ndarray | None:
    """A VTK abstract array as a NumPy copy (``(n,)`` or ``(n, c)``); None if unsupported."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkDataArray, vtkStringArray

    if isinstance(array, vtkDataArray):
        try:
            out = np.array(vtk_to_numpy(array))
        except (TypeError, ValueError, KeyError):
            return None
        return out.reshape(len(out)) if out.ndim == 2 and out.shape[1] == 1 else out
    if isinstance(array, vtkStringArray):
        # String arrays are small metadata (field data); VTK offers no bulk accessor.
        return np.array([array.GetValue(i) for i in range(array.GetNumberOfValues())], dtype=str)
    return None


def _arrays_from(data: Any) -> dict[str, np.ndarray]:
    """All arrays of a vtkFieldData/vtkDataSetAttributes by name."""
    out: dict[str, np.ndarray] = {}
    for i in range(data.GetNumberOfArrays()):
        array = data.GetAbstractArray(i)
        name = array.GetName() or f"array{i}"
        values = _to_numpy(array)
        if values is None:
            warnings.warn(
                f"skipped VTK array {name!r} of unsupported type {array.GetClassName()}",
                stacklevel=4,
            )
            continue
        out[name] = values
    return out


def _to_vtk(name: str, values: Any, count: int | None, what: str) -> Any:
    """A NumPy array as a named VTK array (deep copy); ``count``: required length or None."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkStringArray

    a = np.asarray(values)
    if a.ndim == 0:
        a = a.reshape(1)
    if count is not None and len(a) != count:
        raise MeshFileError(f"{what} {name!r} has {len(a)} entries, expected {count}")
    if a.dtype.kind in "US":
        out = vtkStringArray()
        out.SetNumberOfValues(len(a.ravel()))
        for i, s in enumerate(a.ravel().tolist()):
            out.SetValue(i, str(s))
    else:
        if a.dtype == np.bool_:
            a = a.astype(np.uint8)  # VTK has no numpy-compatible boolean array
        if a.dtype.kind not in "iuf":
            raise MeshFileError(
                f"{what} {name!r} of dtype {a.dtype} cannot be stored in a VTK file"
            )
        a = np.ascontiguousarray(a.reshape(len(a), -1) if a.ndim > 2 else a)
        out = numpy_to_vtk(a, deep=True)
    out.SetName(name)
    return out


def _id_array(a: np.ndarray) -> Any:
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import VTK_ID_TYPE

    return numpy_to_vtk(np.ascontiguousarray(a, dtype=np.int64), deep=True, array_type=VTK_ID_TYPE)


def _cell_array(offsets: np.ndarray, connectivity: np.ndarray) -> Any:
    from vtkmodules.vtkCommonDataModel import vtkCellArray

    ca = vtkCellArray()
    ca.SetData(_id_array(offsets), _id_array(connectivity))
    return ca


def _csr(ca: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(offsets, connectivity)`` int64 of a vtkCellArray."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    return (
        vtk_to_numpy(ca.GetOffsetsArray()).astype(np.int64),
        vtk_to_numpy(ca.GetConnectivityArray()).astype(np.int64),
    )


def _cell_types(grid: Any) -> np.ndarray:
    """The per-cell VTK type ids, ``(C,)`` uint8."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkUnsignedCharArray, vtkVersion

    # GetCellTypesArray() was renamed GetCellTypes() in VTK 9.6.
    major, minor = vtkVersion.GetVTKMajorVersion(), vtkVersion.GetVTKMinorVersion()
    types = grid.GetCellTypes() if (major, minor) >= (9, 6) else grid.GetCellTypesArray()
    if types is None:
        return np.zeros(0, dtype=np.uint8)
    if not isinstance(types, vtkUnsignedCharArray):
        # Single-type grids may hold an implicit (constant) array: make it a plain one.
        plain = vtkUnsignedCharArray()
        plain.DeepCopy(types)
        types = plain
    return vtk_to_numpy(types).astype(np.uint8)


# -- grid -> Mesh ----------------------------------------------------------------------


def _polyfaces(grid: Any, poly: np.ndarray) -> PolyFaces:
    """Faces of the polyhedral cells ``poly`` (global cell indices) from VTK ≥ 9.4 arrays."""
    locations, faces = grid.GetPolyhedronFaceLocations(), grid.GetPolyhedronFaces()
    if locations is None or faces is None:
        raise MeshFileError("it has polyhedron cells without face lists")
    loc_off, loc_ids = _csr(locations)
    face_off, face_nodes = _csr(faces)
    cell_off, face_ids = ragged_take(loc_off, loc_ids, poly)
    if len(face_ids) == len(face_off) - 1 and np.array_equal(face_ids, np.arange(len(face_ids))):
        # VTK's usual layout: every face once, in cell order. Nothing to gather.
        return PolyFaces(cell_off, face_off, face_nodes)
    face_off, nodes = ragged_take(face_off, face_nodes, face_ids)
    return PolyFaces(cell_off, face_off, nodes)


#: VTK cells read as a table type in its node order: a voxel (ImageData cells, cast to an
#: unstructured grid) is a hexahedron whose nodes run x fastest, then y, then z. Smoothed,
#: it is no longer axis-aligned, so it is written back as a hexahedron.
AS_TABLE_TYPE = {"voxel": ("hexahedron", (0, 1, 3, 2, 4, 5, 7, 6))}


def grid_to_mesh(grid: Any) -> Mesh:
    """A ``vtkUnstructuredGrid`` as a :class:`Mesh` (heptahedra recognised, voxels as
    hexahedra, data kept)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    vpts = grid.GetPoints()
    points = np.zeros((0, 3))
    if vpts is not None:  # float32 coordinates stay float32 (Mesh), others become float64
        points = coordinates(vtk_to_numpy(vpts.GetData()), copy=True)
    types = _cell_types(grid)
    if len(types):
        offsets, conn = _csr(grid.GetCells())
    else:
        offsets, conn = np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    sizes = np.diff(offsets)
    # Runs of one type and size; polyhedra form runs of their own, split further below.
    is_poly = types == VTK_POLYHEDRON
    keys = types.astype(np.int64) * _KEY_SHIFT + np.where(is_poly, 0, sizes)
    poly = np.flatnonzero(is_poly)
    faces = _polyfaces(grid, poly) if len(poly) else None
    blocks, bounds, voxels = [], [0], []
    for start, stop in runs(keys):
        if types[start] == VTK_POLYHEDRON:
            a, b = np.searchsorted(poly, [start, stop])
            run_faces = faces if (a, b) == (0, len(poly)) else faces.slice(a, b)
            node_ids = conn[offsets[start] : offsets[stop]]  # a run is contiguous: slice it
            node_off = offsets[start : stop + 1] - offsets[start]
            for _, sub_stop, block in polyhedron_blocks(points, run_faces, node_off, node_ids):
                blocks.append(block)
                bounds.append(start + sub_stop)
            continue
        m, k = stop - start, int(sizes[start])
        cells = conn[offsets[start] : offsets[stop]].reshape(m, k)
        name = name_of_vtk_id(int(types[start]))
        if name in AS_TABLE_TYPE:  # voxels: hexahedra in another node order
            name, order = AS_TABLE_TYPE[name]
            cells = cells[:, order]
            voxels.append(len(blocks))
        blocks.append(CellBlock(name, cells))
        bounds.append(stop)
    cell_data = {
        name: [values[a:b] for a, b in itertools.pairwise(bounds)]
        for name, values in _arrays_from(grid.GetCellData()).items()
    }
    return Mesh(
        points,
        blocks,
        point_data=_arrays_from(grid.GetPointData()),
        cell_data=cell_data,
        field_data=_arrays_from(grid.GetFieldData()),
        file_info=FileInfo("vtk-grid", voxel_blocks=tuple(voxels)) if voxels else None,
    )


# -- Mesh -> grid ----------------------------------------------------------------------


def _faces_for_vtk(mesh: Mesh) -> tuple[np.ndarray, PolyFaces] | None:
    """Per-cell face counts ``(C,)`` (0 for non-polyhedra) and the polyhedra's faces."""
    parts, counts = [], []
    for b in mesh.blocks:
        pf = b.polyfaces() if vtk_id_of(b.type) == VTK_POLYHEDRON else None
        if pf is None:
            counts.append(np.zeros(len(b), dtype=np.int64))
        else:
            parts.append(pf)
            counts.append(pf.faces_per_cell())
    if not parts:
        return None
    return np.concatenate(counts), PolyFaces.concatenate(parts)


#: VTK_VOXEL and VTK_HEXAHEDRON.
_VOXEL, _HEXAHEDRON = 11, 12


def _voxels_back(mesh: Mesh) -> tuple[list[CellBlock], list[int]]:
    """The blocks to write and their VTK ids: blocks read from voxels go back as voxels
    while every cell is still an axis-aligned box in voxel order, else as hexahedra with a
    warning (a smoothed voxel is no longer axis-aligned)."""
    blocks = list(mesh.blocks)
    ids = [vtk_id_of(b.type) for b in blocks]
    voxel_blocks = mesh.file_info.voxel_blocks if mesh.file_info else ()
    order = AS_TABLE_TYPE["voxel"][1]  # its own inverse
    for i in voxel_blocks:
        if i >= len(blocks) or blocks[i].type != "hexahedron":
            continue
        cells = blocks[i].cells[:, order]
        if _axis_aligned(mesh.points[cells]):
            blocks[i], ids[i] = CellBlock("voxel", cells), _VOXEL
        else:
            warnings.warn(
                f"{len(cells)} cells read as VTK voxels are written as hexahedra: their nodes"
                " moved, so they are no longer axis-aligned boxes",
                stacklevel=4,
            )
    return blocks, ids


def _axis_aligned(X: np.ndarray) -> bool:
    """Whether every cell ``X (M, 8, 3)`` in voxel order is an axis-aligned box."""
    bits = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=bool)
    lo, hi = X[:, 0], X[:, 7]
    expected = np.where(bits[None], hi[:, None, :], lo[:, None, :])
    return bool(np.array_equal(X, expected))


def mesh_to_grid(mesh: Mesh, points_dtype: str | None = None) -> Any:
    """A :class:`Mesh` as a ``vtkUnstructuredGrid`` (heptahedra as VTK polyhedra); points in
    ``points_dtype`` (``"float32"``/``"float64"``; None: the mesh's own)."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import VTK_UNSIGNED_CHAR, vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid

    grid = vtkUnstructuredGrid()
    points = vtkPoints()
    coordinates = mesh.points if points_dtype is None else mesh.points.astype(points_dtype)
    points.SetData(numpy_to_vtk(coordinates, deep=True))
    grid.SetPoints(points)
    blocks, ids = _voxels_back(mesh)
    types = np.concatenate(
        [np.full(len(b), i, dtype=np.uint8) for b, i in zip(blocks, ids, strict=True)]
        or [np.zeros(0)]
    ).astype(np.uint8)
    sizes = np.concatenate(
        [np.full(len(b), b.cells.shape[1], dtype=np.int64) for b in blocks] or [np.zeros(0)]
    ).astype(np.int64)
    conn = np.concatenate([b.cells.ravel() for b in blocks] or [np.zeros(0, dtype=np.int64)])
    cells = _cell_array(offsets_from_sizes(sizes), conn)
    vtypes = numpy_to_vtk(types, deep=True, array_type=VTK_UNSIGNED_CHAR)
    polyhedra = _faces_for_vtk(mesh)
    if polyhedra is None:
        grid.SetCells(vtypes, cells)
    else:
        counts, pf = polyhedra
        # Faces are stored cell after cell, so cell c's face ids are a consecutive range.
        locations = _cell_array(offsets_from_sizes(counts), np.arange(pf.num_faces))
        faces = _cell_array(pf.face_offsets, pf.nodes)
        grid.SetPolyhedralCells(vtypes, cells, locations, faces)
    for name, values in mesh.point_data.items():
        grid.GetPointData().AddArray(_to_vtk(name, values, mesh.num_points, "point_data"))
    for name, arrays in mesh.cell_data.items():
        values = np.concatenate([np.asarray(a) for a in arrays]) if arrays else np.zeros(0)
        grid.GetCellData().AddArray(_to_vtk(name, values, mesh.num_cells, "cell_data"))
    for name, values in mesh.field_data.items():
        grid.GetFieldData().AddArray(_to_vtk(name, values, None, "field_data"))
    return grid


# -- files ------------------------------------------------------------------------------


def _reading_all(r: Any) -> Any:
    """A legacy reader ``r`` set to read every array: it keeps only the first array of each
    kind unless told otherwise."""
    for flag in (
        "ReadAllScalarsOn",
        "ReadAllVectorsOn",
        "ReadAllNormalsOn",
        "ReadAllTensorsOn",
        "ReadAllColorScalarsOn",
        "ReadAllTCoordsOn",
        "ReadAllFieldsOn",
    ):
        getattr(r, flag)()
    return r


def _reader(legacy: bool) -> Any:
    if legacy:
        from vtkmodules.vtkIOLegacy import vtkUnstructuredGridReader

        return _reading_all(vtkUnstructuredGridReader())
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    return vtkXMLUnstructuredGridReader()


def _legacy_dataset(path: Path) -> str | None:
    """The ``DATASET`` of a legacy VTK file, lower case (``"polydata"``), from its header."""
    with open(path, "rb") as f:
        head = f.read(1024)
    found = re.search(rb"^DATASET\s+(\w+)", head, re.MULTILINE | re.IGNORECASE)
    return found.group(1).decode("ascii").lower() if found else None


def _polydata_reader(legacy: bool) -> Any:
    if legacy:
        from vtkmodules.vtkIOLegacy import vtkPolyDataReader

        return _reading_all(vtkPolyDataReader())
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    return vtkXMLPolyDataReader()


def _as_grid(polydata: Any) -> Any:
    """A ``vtkPolyData`` as a ``vtkUnstructuredGrid`` (cells in the polydata's order: vertices,
    lines, polygons, strips; every point and array kept, nothing merged)."""
    from vtkmodules.vtkFiltersCore import vtkAppendFilter

    append = vtkAppendFilter()
    append.MergePointsOff()
    append.AddInputData(polydata)
    append.Update()
    grid = append.GetOutput()
    grid.GetFieldData().ShallowCopy(polydata.GetFieldData())
    return grid


def read_grid(path: Path, legacy: bool, polydata: bool = False) -> Any:
    """Read a ``vtkUnstructuredGrid`` (``polydata``: a ``.vtp`` file, or a legacy file's
    POLYDATA, as one); raises :class:`MeshFileError` if VTK reports a problem."""
    polydata = polydata or (legacy and _legacy_dataset(path) == "polydata")
    reader = _polydata_reader(legacy) if polydata else _reader(legacy)
    with _captured() as messages:
        messages.observe(reader)
        reader.SetFileName(str(path))
        reader.Update()
        problem = messages.first_problem()
    for note in messages.notes():
        warnings.warn(f"{path}: VTK: {note}", stacklevel=4)
    if problem is None and reader.GetErrorCode() != 0:
        problem = _error_text(reader.GetErrorCode())
    kind = "legacy VTK" if legacy else ("VTP" if polydata else "VTU")
    if problem == "UnrecognizedFileTypeError":  # VTK's name for a file without the header
        raise MeshFileError(
            f"cannot read {path}: not a legacy VTK file (its first line is not"
            " '# vtk DataFile Version ...')"
        )
    if problem is not None:
        raise MeshFileError(f"cannot read {path} as a {kind} file: {problem}")
    grid = reader.GetOutput()
    if grid is None:
        raise MeshFileError(f"cannot read {path} as a {kind} file: no unstructured grid in it")
    return _as_grid(grid) if polydata else grid


def _error_text(code: int) -> str:
    """VTK's text for an error code (``vtkErrorCode`` is in vtkCommonMisc since VTK 9.x;
    importing it from vtkCommonCore fails with an ImportError on VTK 9.7)."""
    from vtkmodules.vtkCommonMisc import vtkErrorCode

    return vtkErrorCode.GetStringFromErrorCode(code)


def read_vtk(path: Path, legacy: bool, polydata: bool = False) -> Mesh:
    """Read a ``.vtu`` (``legacy=False``), ``.vtp`` (``polydata=True``) or legacy ``.vtk``
    file (an unstructured grid or POLYDATA) as a :class:`Mesh`.

    Files of writers that list some cell types in the mirrored node order
    (:data:`MIRRORING_WRITERS`) are put back in VTK's order (:func:`_unmirror`).
    """
    is_polydata = polydata or (legacy and _legacy_dataset(path) == "polydata")
    grid = read_grid(path, legacy, polydata)
    try:
        mesh = grid_to_mesh(grid)
    except MeshFileError as exc:
        raise MeshFileError(f"cannot read {path}: {exc}") from exc
    voxels = mesh.file_info.voxel_blocks if mesh.file_info else ()
    mesh.file_info = dataclasses.replace(
        _file_info(path, grid, legacy, "vtp" if polydata else None),
        voxel_blocks=voxels,
        dataset="polydata" if is_polydata else None,
    )
    writer = _writer(path)
    return mesh if writer is None else _unmirror(mesh, path, writer)


def _file_info(path: Path, grid: Any, legacy: bool, name: str | None = None) -> FileInfo:
    """Version, encoding and point type of a VTK file, from its header and its points."""
    from vtkmodules.vtkCommonCore import VTK_FLOAT

    with open(path, "rb") as f:
        head = f.read(4096)
    points = grid.GetPoints()
    dtype = "float32" if points is not None and points.GetDataType() == VTK_FLOAT else "float64"
    if legacy:
        lines = head.split(b"\n")
        version = re.search(rb"Version\s+([0-9.]+)", lines[0]) if lines else None
        binary = len(lines) > 2 and lines[2].strip().upper().startswith(b"BINARY")
    else:
        version = re.search(rb'<VTKFile[^>]*\sversion="([0-9.]+)"', head)
        binary = b'format="ascii"' not in head
    return FileInfo(
        name or ("vtk" if legacy else "vtu"),
        version.group(1).decode() if version else None,
        binary,
        dtype,
    )


#: Writers whose VTK files list cells of these types in the mirrored (left-handed) node
#: order, by the marker their files carry near the start. Measured (docs/decisions.md):
#: gmsh 4.15's ``.vtk`` export writes its prisms, and meshio 5.3.5's VTU writer the wedges
#: of a mesh it did not read from VTK, as ``(0, 2, 1, 3, 5, 4)`` of VTK's order.
MIRRORING_WRITERS = {b"Created by Gmsh": ("gmsh", ("wedge",)),
                     b"created by meshio": ("meshio", ("wedge",))}  # fmt: skip


def _writer(path: Path) -> tuple[str, tuple[str, ...]] | None:
    """The mirroring writer that made ``path`` (from its first 2 kB), if any."""
    with open(path, "rb") as f:
        head = f.read(2048)
    return next((w for marker, w in MIRRORING_WRITERS.items() if marker in head), None)


def _unmirror(mesh: Mesh, path: Path, writer: tuple[str, tuple[str, ...]]) -> Mesh:
    """Flip the blocks of the writer's mirrored types in which every cell is inverted.

    Only whole left-handed blocks: meshio writes a mesh it read from a VTU back in VTK's
    order, so its files can hold either; a block with any positive cell is kept.
    """
    name, types = writer
    candidates = [i for i, b in enumerate(mesh.blocks) if b.type in types]
    left = left_handed_blocks(mesh, candidates)
    flipped = sum(len(mesh.blocks[i]) for i in left)
    if not flipped:
        return mesh
    warnings.warn(
        f"{path}: {flipped} cells written by {name} in its mirrored node order were read "
        "in VTK's order",
        stacklevel=4,
    )
    return mirror_blocks(mesh, left)


def write_grid(
    tmp: Path, target: Path, grid: Any, legacy: bool, options: WriteOptions | None = None
) -> None:
    """Write ``grid`` (a ``vtkUnstructuredGrid``, or a ``vtkPolyData``) to ``tmp`` (the
    temporary file for ``target``, named in errors).

    Binary by default; ``options.binary is False``: ASCII. Legacy files: version 5.1 unless
    ``options.version`` is below 5 (then 4.2, which older readers and meshio take).
    """
    options = options or WriteOptions()
    polydata = bool(grid.IsA("vtkPolyData"))
    if legacy:
        from vtkmodules.vtkIOLegacy import vtkPolyDataWriter, vtkUnstructuredGridWriter

        writer = vtkPolyDataWriter() if polydata else vtkUnstructuredGridWriter()
        if options.binary is False:
            writer.SetFileTypeToASCII()
        else:
            writer.SetFileTypeToBinary()
        if options.version is not None and _major(options.version) < 5:
            writer.SetFileVersion(42)
    else:
        from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter, vtkXMLUnstructuredGridWriter

        writer = vtkXMLPolyDataWriter() if polydata else vtkXMLUnstructuredGridWriter()
        if options.binary is False:
            writer.SetDataModeToAscii()
        else:
            # Still standard zlib (every VTK reader takes it), but level 1 writes a 10^6-cell
            # honeycomb ~3x faster than VTK's default level 5 for a file 1-2 % larger.
            writer.SetCompressorTypeToZLib()
            writer.SetCompressionLevel(1)
    writer.SetFileName(str(tmp))
    writer.SetInputData(grid)
    with _captured() as messages:
        messages.observe(writer)
        ok = writer.Write()
        problem = messages.first_problem()
    if problem is None and (ok != 1 or writer.GetErrorCode() != 0):
        problem = _error_text(writer.GetErrorCode()) or "write failed"
    if problem is not None:
        raise OSError(f"cannot write {target}: {problem}")


def _major(version: str) -> int:
    try:
        return int(version.split(".")[0])
    except ValueError:
        return 5


def write_vtk(
    tmp: Path,
    target: Path,
    mesh: Mesh,
    options: WriteOptions,
    legacy: bool,
    polydata: bool = False,
) -> None:
    """Write ``mesh`` as ``.vtu``, ``.vtp`` (``polydata``) or legacy ``.vtk`` into ``tmp``
    (renamed by the caller), encoded as ``options`` say (:func:`write_grid`; float32 points
    if asked). A legacy file is POLYDATA when ``options.dataset`` says so (the file read was)
    and the mesh has only vertices, lines and faces, else an unstructured grid."""
    user_sets = [n for n in mesh.cell_sets if not n.startswith("gmsh:")]  # gmsh entity info
    if mesh.point_sets or user_sets:
        warnings.warn(
            f"{target}: VTK files cannot store point_sets/cell_sets; they are not written",
            stacklevel=3,
        )
    grid = mesh_to_grid(mesh, options.points_dtype)
    if polydata or (
        legacy and options.dataset == "polydata" and set(mesh.cell_types) <= set(POLYDATA_KIND)
    ):
        check_polydata(target, mesh)
        grid = _as_polydata(target, mesh, grid)
    write_grid(tmp, target, grid, legacy, options)


#: Block types a ``vtkPolyData`` holds, and which of its cell arrays holds them.
POLYDATA_KIND = {
    "vertex": 0,
    "poly_vertex": 0,
    "line": 1,
    "poly_line": 1,
    "triangle": 2,
    "quad": 2,
    "polygon": 2,
    "triangle_strip": 3,
}


def check_polydata(target: Path, mesh: Mesh) -> None:
    """``MeshFileError`` unless ``mesh`` has only cells a ``vtkPolyData`` holds."""
    other = [t for t in mesh.cell_types if t not in POLYDATA_KIND]
    if other:
        raise MeshFileError(
            f"cannot write {target}: VTK polydata holds vertices, lines and faces only, and the"
            f" mesh has {', '.join(other)} cells; write .vtu or .vtk"
        )


def _as_polydata(target: Path, mesh: Mesh, grid: Any) -> Any:
    """``mesh`` (converted to ``grid``) as a ``vtkPolyData``. Its cells go into the polydata's
    vertex, line, polygon and strip arrays; VTK numbers them in that order, so cells of a mesh
    in another order are reordered (cell data with them), with a warning."""
    from vtkmodules.vtkCommonDataModel import vtkPolyData

    kind = np.concatenate(
        [np.full(len(b), POLYDATA_KIND[b.type], dtype=np.int64) for b in mesh.blocks]
    )
    order = np.argsort(kind, kind="stable")
    if not np.array_equal(order, np.arange(len(order))):
        warnings.warn(
            f"{target}: VTK polydata lists vertices, then lines, then faces: the mesh's cells"
            " are written in that order",
            stacklevel=4,
        )
    offsets, conn = _csr(grid.GetCells())
    pd = vtkPolyData()
    pd.SetPoints(grid.GetPoints())
    setters = (pd.SetVerts, pd.SetLines, pd.SetPolys, pd.SetStrips)
    for k, setter in enumerate(setters):
        ids = order[kind[order] == k]
        if len(ids):
            off, nodes = ragged_take(offsets, conn, ids)
            setter(_cell_array(off, nodes))
    pd.GetPointData().ShallowCopy(grid.GetPointData())
    pd.GetFieldData().ShallowCopy(grid.GetFieldData())
    cells = grid.GetCellData()
    for i in range(cells.GetNumberOfArrays()):
        array = cells.GetAbstractArray(i)
        values = _to_numpy(array)
        if values is None:
            continue
        pd.GetCellData().AddArray(_to_vtk(array.GetName(), values[order], None, "cell_data"))
    return pd
