"""VTK's parallel unstructured format: a ``.pvtu`` summary and one ``.vtu`` per piece.

Written as ParaView writes it: ``name.pvtu`` beside a folder ``name/`` holding
``name_0.vtu`` … ``name_{k-1}.vtu``. The pieces are cut by recursive coordinate bisection
(:mod:`hepsmooth.mesh.partition`); each carries the point-data array ``GlobalNodeIds`` and
the cell-data array ``GlobalCellIds`` (its points' and cells' indices in the whole mesh),
so that reading the pieces back gives the whole mesh exactly: shared points once, cells
in their order. Pieces without those arrays (other writers) are joined by merging points
with equal coordinates. Each piece goes through VTK's own VTU writer and reader; the
summary lists the pieces' arrays as VTK's ``vtkXMLPUnstructuredGridReader`` expects.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import shutil
import tempfile
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..mesh.model import Mesh
from ..mesh.partition import Piece, cell_centroids, merge, piece, rcb
from .errors import MeshFileError
from .options import WriteOptions

NODE_IDS, CELL_IDS = "GlobalNodeIds", "GlobalCellIds"

#: VTK XML type names by NumPy dtype code (kind + bytes).
_XML_TYPES = {
    **{f"f{n}": f"Float{8 * n}" for n in (4, 8)},
    **{f"i{n}": f"Int{8 * n}" for n in (1, 2, 4, 8)},
    **{f"u{n}": f"UInt{8 * n}" for n in (1, 2, 4, 8)},
}


def default_pieces(mesh: Mesh) -> int:
    """The pieces a ``.pvtu`` is written in unless asked: as many as the file it was read
    from had, else one per CPU core."""
    info = mesh.file_info
    if info is not None and info.format == "pvtu" and info.pieces:
        return info.pieces
    return os.cpu_count() or 1


def write_pvtu(tmp: Path, target: Path, mesh: Mesh, options: WriteOptions) -> None:
    """Write the pieces into a private folder, the summary into ``tmp``, then move the folder
    into place as ``<stem>/`` (the caller renames ``tmp`` to ``target`` last)."""
    asked = options.pieces or default_pieces(mesh)
    k = max(1, min(asked, mesh.num_cells))
    if options.pieces and options.pieces > k:
        warnings.warn(f"{target}: {options.pieces} pieces asked for, {k} written: the mesh has"
                      f" {mesh.num_cells} cells", RuntimeWarning, stacklevel=3)  # fmt: skip
    part = rcb(cell_centroids(mesh), k)
    folder = Path(tempfile.mkdtemp(prefix=f".{target.stem}.", dir=target.parent))
    folder.chmod(0o777 & ~_umask())  # mkdtemp's 0700, as a plain mkdir would make it
    try:
        described = [write_piece(folder / f"{target.stem}_{p}.vtu", target, piece(mesh, part, p),
                                 options) for p in range(k)]  # fmt: skip
        write_summary(tmp, target.stem, described[0], k)
        move_folder(folder, target)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _umask() -> int:
    """The process's umask (read by setting it, then putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def move_folder(folder: Path, target: Path) -> None:
    """Put the pieces' folder in place as ``target``'s ``<stem>/`` (replacing an old one)."""
    final = target.parent / target.stem
    if final.exists():
        shutil.rmtree(final)
    os.replace(folder, final)


def write_piece(path: Path, target: Path, pc: Piece, options: WriteOptions) -> tuple:
    """Write one piece, with its global ids, through VTK's VTU writer; returns its arrays'
    descriptions for the summary (:func:`write_summary`)."""
    from .vtk import mesh_to_grid, write_grid

    sub = pc.mesh
    sub.point_data = {**sub.point_data, NODE_IDS: pc.node_ids}
    sizes = np.cumsum([0] + [len(b) for b in sub.blocks])
    ids = [pc.cell_ids[a:b] for a, b in itertools.pairwise(sizes)]
    sub.cell_data = {**sub.cell_data, CELL_IDS: ids}
    grid = mesh_to_grid(sub, options.points_dtype)
    write_grid(path, target, grid, False, options)
    return _describe(grid)


def _describe(grid) -> tuple[list[dict], list[dict], str]:
    """``(point arrays, cell arrays, points type)`` as PDataArray attributes."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    def arrays(data) -> list[dict]:
        out = []
        for i in range(data.GetNumberOfArrays()):
            a = data.GetAbstractArray(i)
            kind = _XML_TYPES.get(vtk_to_numpy(a).dtype.str[1:], "Float64")
            out.append({"type": kind, "Name": a.GetName(),
                        "NumberOfComponents": str(a.GetNumberOfComponents())})  # fmt: skip
        return out

    points = _XML_TYPES[vtk_to_numpy(grid.GetPoints().GetData()).dtype.str[1:]]
    return arrays(grid.GetPointData()), arrays(grid.GetCellData()), points


def write_summary(tmp: Path, stem: str, described: tuple, k: int) -> None:
    """The ``.pvtu`` summary of ``k`` pieces ``<stem>/<stem>_<i>.vtu`` whose arrays are
    ``described`` (:func:`write_piece`)."""
    point_arrays, cell_arrays, points_type = described
    root = ET.Element("VTKFile", type="PUnstructuredGrid", version="1.0",
                      byte_order="LittleEndian", header_type="UInt64")  # fmt: skip
    body = ET.SubElement(root, "PUnstructuredGrid", GhostLevel="0")
    ET.SubElement(body, "PPointData").extend(ET.Element("PDataArray", a) for a in point_arrays)
    ET.SubElement(body, "PCellData").extend(ET.Element("PDataArray", a) for a in cell_arrays)
    points = ET.SubElement(body, "PPoints")
    ET.SubElement(points, "PDataArray", type=points_type, Name="Points", NumberOfComponents="3")
    for p in range(k):
        ET.SubElement(body, "Piece", Source=f"{stem}/{stem}_{p}.vtu")
    ET.indent(root)
    tmp.write_bytes(b'<?xml version="1.0"?>\n' + ET.tostring(root) + b"\n")


def piece_paths(path: Path) -> list[Path]:
    """The ``.vtu`` files a ``.pvtu`` summary lists, in order."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise MeshFileError(f"cannot read {path} as a PVTU file: {exc}") from exc
    body = root.find("PUnstructuredGrid")
    if root.get("type") != "PUnstructuredGrid" or body is None:
        raise MeshFileError(f"cannot read {path}: not a PVTU file (no PUnstructuredGrid)")
    sources = [p.get("Source") for p in body.findall("Piece")]
    if not sources or any(s is None for s in sources):
        raise MeshFileError(f"cannot read {path}: it lists no pieces")
    out = [path.parent / s for s in sources]  # type: ignore[operator]
    missing = [str(p) for p in out if not p.is_file()]
    if missing:
        raise MeshFileError(f"cannot read {path}: missing piece(s) {', '.join(missing[:3])}")
    return out


def read_piece(path: Path) -> Piece:
    """One ``.vtu`` piece with its global ids (``-1`` arrays when it carries none)."""
    from .vtk import read_vtk

    mesh = read_vtk(path, legacy=False)
    node_ids = mesh.point_data.pop(NODE_IDS, None)
    cell_ids = mesh.cell_data.pop(CELL_IDS, None)
    nodes = np.full(mesh.num_points, -1) if node_ids is None else np.asarray(node_ids, np.int64)
    cells = np.concatenate(cell_ids).astype(np.int64) if cell_ids else np.full(mesh.num_cells, -1)
    return Piece(mesh, nodes.reshape(-1), cells.reshape(-1))


def read_pvtu(path: Path) -> Mesh:
    """The whole mesh of a ``.pvtu`` (its pieces joined, see the module docstring)."""
    paths = piece_paths(path)
    pieces = [read_piece(p) for p in paths]
    if any((pc.node_ids < 0).any() or (pc.cell_ids < 0).any() for pc in pieces):
        pieces = _by_coordinates(pieces)
    mesh = merge(pieces)
    info = pieces[0].mesh.file_info
    mesh.file_info = dataclasses.replace(info, format="pvtu", pieces=len(paths)) if info else None
    return mesh


def _by_coordinates(pieces: list[Piece]) -> list[Piece]:
    """Global ids for pieces without them: points equal in every coordinate are one point,
    cells are numbered piece after piece."""
    X = np.concatenate([pc.mesh.points for pc in pieces])
    _, inverse = np.unique(X, axis=0, return_inverse=True)
    out, start, cell = [], 0, 0
    for pc in pieces:
        n, c = pc.mesh.num_points, pc.mesh.num_cells
        out.append(
            Piece(pc.mesh, inverse.reshape(-1)[start : start + n], np.arange(cell, cell + c))
        )
        start, cell = start + n, cell + c
    return out
