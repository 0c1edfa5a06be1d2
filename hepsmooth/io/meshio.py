"""Every other mesh format, through meshio (``meshio.read`` / ``meshio.write``), and
``meshio.Mesh`` interop (:func:`from_meshio`, :func:`to_meshio`)."""

from __future__ import annotations

import contextlib
import io
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..elements.cells import CELL_TYPES, is_polyhedron, polyhedron_name
from ..mesh.model import CellBlock, Mesh, coordinates
from ..mesh.polyfaces import PolyFaces
from .errors import MeshFileError
from .options import FileInfo, WriteOptions
from .polyhedra import polyhedron_blocks

#: Extensions that VTK's own reader and writer handle (``hepsmooth.io.vtk``), never meshio.
VTK_EXTENSIONS = (".vtu", ".vtk")

# meshio lists ".msh" for ansys first; gmsh is what ".msh" almost always means.
_PREFERRED = {".msh": "gmsh"}
# Formats that meshio spreads over several files cannot be renamed into place atomically.
_MULTI_FILE = ("tetgen",)
#: meshio formats that hold surfaces only: a volume mesh written there would lose its cells.
SURFACE_ONLY = ("stl", "obj", "ply", "off", "wkt", "svg")


def meshio_extensions(write: bool) -> dict[str, str]:
    """Extension -> meshio format name for the formats meshio reads (or writes)."""
    import meshio

    out = {}
    for ext, formats in meshio.extension_to_filetypes.items():
        if ext in VTK_EXTENSIONS:
            continue
        fmt = _PREFERRED.get(ext, formats[0])
        if write and fmt in _MULTI_FILE:
            continue
        out[ext] = fmt
    return out


def read_meshio(path: Path, fmt: str) -> Mesh:
    """Read ``path`` with meshio as ``fmt``; corrupt files raise :class:`MeshFileError`."""
    import meshio

    fmt = _sniffed(path, fmt)
    _precheck(path, fmt)
    chatter = io.StringIO()
    try:
        # meshio prints its ReadErrors and then calls sys.exit(1): keep both in here.
        with (
            contextlib.redirect_stdout(chatter),
            contextlib.redirect_stderr(chatter),
            _gmsh22_element_data_fix(fmt),
        ):
            m = meshio.read(path, file_format=fmt)
    except MemoryError:
        raise
    except OSError as exc:  # h5py and friends: "file signature not found", without the path
        if isinstance(exc, FileNotFoundError) and not Path(path).exists():
            raise
        raise MeshFileError(f"cannot read {path} as {fmt}: {_explain(exc)}") from exc
    except SystemExit as exc:
        lines = [ln.strip() for ln in chatter.getvalue().splitlines() if ln.strip()]
        reason = lines[0] if lines else "meshio could not parse it"
        raise MeshFileError(f"cannot read {path} as {fmt}: {reason}") from exc
    except Exception as exc:  # meshio's readers raise anything from ReadError to IndexError
        reason = _unknown_gmsh_type(exc, fmt) or _explain(exc)
        raise MeshFileError(f"cannot read {path} as {fmt}: {reason}") from exc
    version, binary = _gmsh_header(path) if fmt == "gmsh" else (None, None)
    if fmt == "xdmf":
        binary = _xdmf_heavy_data(path)
    points = np.asarray(m.points)
    dim = 2 if points.ndim == 2 and points.shape[1] == 2 else 3
    info = FileInfo(f"meshio:{fmt}", version, binary, str(points.dtype), point_dim=dim)
    return from_meshio(m, info)


@contextlib.contextmanager
def _gmsh22_element_data_fix(fmt: str):
    """meshio 5.3.5's msh 2.2 reader splits ``$ElementData`` by ``len((type, array))`` = 2
    instead of the block sizes ("Incompatible cell data" for any file with element data
    and more than one block). Swap in the correct split while reading gmsh files."""
    module = None
    if fmt == "gmsh":
        with contextlib.suppress(ImportError):
            from meshio.gmsh import _gmsh22 as module
    original = getattr(module, "cell_data_from_raw", None)
    if original is None:
        yield
        return

    def split_by_blocks(cells, raw):
        sizes = [len(c[1]) if isinstance(c, tuple) else len(c) for c in cells]
        cuts = np.cumsum(sizes)[:-1]
        return {name: np.split(d, cuts) for name, d in raw.items()}

    module.cell_data_from_raw = split_by_blocks
    try:
        yield
    finally:
        module.cell_data_from_raw = original


def _sniffed(path: Path, fmt: str) -> str:
    """The format by content where an extension is shared: ``.inp`` is Abaqus (keyword lines
    start with ``*``) or AVS UCD (a line of counts)."""
    if fmt != "abaqus":
        return fmt
    with open(path, "rb") as f:
        for raw in f:
            line = raw.strip()
            if line and not line.startswith(b"#"):
                return "abaqus" if line.startswith(b"*") else "avsucd"
    return fmt


def _precheck(path: Path, fmt: str) -> None:
    """Refuse files that make a meshio reader hang: TetGen with a missing or empty ``.ele``
    or ``.node`` (meshio 5.3.5 loops forever on an empty ``.ele``)."""
    if fmt != "tetgen":
        return
    for ext in (".node", ".ele"):
        part = Path(path).with_suffix(ext)
        if not part.exists():
            raise MeshFileError(f"cannot read {path} as tetgen: {part.name} is missing")
        with open(part, "rb") as f:
            header = next((ln for ln in f if ln.strip() and not ln.lstrip().startswith(b"#")), b"")
        fields = header.split()
        if not fields or not fields[0].isdigit() or int(fields[0]) == 0:
            raise MeshFileError(
                f"cannot read {path} as tetgen: {part.name} has no {ext[1:]} count line"
                " (empty or not a TetGen file)"
            )


def _gmsh_header(path: Path) -> tuple[str | None, bool | None]:
    """``(version, binary)`` from a ``.msh`` file's ``$MeshFormat`` line."""
    with open(path, "rb") as f:
        head = f.read(256).split(b"\n")
    for i, line in enumerate(head[:-1]):
        if line.strip() == b"$MeshFormat":
            fields = head[i + 1].split()
            if len(fields) >= 2:
                return fields[0].decode("ascii", "replace"), fields[1] == b"1"
    return None, None


def write_meshio(tmp: Path, target: Path, mesh: Mesh, fmt: str, options: WriteOptions) -> None:
    """Write ``mesh`` to ``tmp`` with meshio as ``fmt`` (``target`` names it in errors),
    encoded as ``options`` say (version, ASCII/binary, point dtype) where the format can."""
    import meshio

    kwargs: dict[str, Any] = {}
    m = to_meshio(mesh)
    if options.points_dtype is not None:
        m.points = m.points.astype(options.points_dtype)
    if options.point_dim == 2:
        m.points = _planar(target, m.points)
    if fmt == "gmsh":
        fmt, kwargs = _gmsh_writer(target, m, options)
    elif fmt == "xdmf" and options.binary:  # heavy data in HDF5, as the input had it
        _write_xdmf_hdf5(tmp, target, m)
        return
    elif fmt == "xdmf":
        kwargs["data_format"] = "XML"  # inline data: one file, renamed into place atomically
    elif options.binary is not None and fmt in _BINARY_SWITCH:
        kwargs["binary"] = options.binary
    try:
        # meshio prints notes such as "Appending zeros to replace the missing physical tag
        # data" (msh 2.2 without tags, which is what gmsh itself writes then): keep them in.
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            meshio.write(tmp, m, file_format=fmt, **kwargs)
    except (OSError, MemoryError):
        raise
    except Exception as exc:
        raise MeshFileError(f"cannot write {target} as {fmt}: {_explain(exc, mesh)}") from exc


def _planar(target: Path, points: np.ndarray) -> np.ndarray:
    """``(P, 2)`` points for a file read with two coordinates, while every ``z`` is 0;
    else ``points`` unchanged, with a warning (the mesh left its plane)."""
    z = points[:, 2]
    if not np.any(z):
        return np.ascontiguousarray(points[:, :2])
    warnings.warn(
        f"{target}: written with three coordinates, not two as it was read: "
        f"{int(np.count_nonzero(z))} points have z != 0",
        stacklevel=5,
    )
    return points


def _write_xdmf_hdf5(tmp: Path, target: Path, m: Any) -> None:
    """XDMF with its heavy data in ``<target stem>.h5`` beside it (meshio's ``HDF`` layout).

    The ``.xdmf`` names its ``.h5`` by basename, so both are written under their final
    names in a private folder next to the target: the ``.h5`` is renamed into place first,
    then the ``.xdmf`` goes to ``tmp``, which the caller renames over ``target``. A reader
    never sees a partial file; only a crash between the two renames leaves a new ``.h5``
    beside the old ``.xdmf``.
    """
    import shutil
    import tempfile

    import meshio

    folder = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        staged = folder / target.name
        try:
            with (
                contextlib.redirect_stdout(io.StringIO()),
                contextlib.redirect_stderr(io.StringIO()),
            ):
                meshio.write(staged, m, file_format="xdmf", data_format="HDF")
        except (OSError, MemoryError):
            raise
        except Exception as exc:
            raise MeshFileError(f"cannot write {target} as xdmf: {_explain(exc)}") from exc
        for heavy in folder.glob("*.h5"):
            os.replace(heavy, target.parent / heavy.name)
        os.replace(staged, tmp)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _xdmf_heavy_data(path: Path) -> bool:
    """Whether an XDMF file keeps its data in HDF5 (``Format="HDF"``) rather than inline."""
    with open(path, "rb") as f:
        return b'Format="HDF"' in f.read(1 << 16)


#: meshio writers that take ``binary=`` (besides gmsh's).
_BINARY_SWITCH = ("ply", "stl", "flac3d")  # (.vtu/.vtk never go through meshio)


def _gmsh_writer(target: Path, m: Any, options: WriteOptions) -> tuple[str, dict[str, Any]]:
    """meshio's gmsh writer and arguments: msh 4.1 only with gmsh's entity information
    (``gmsh:dim_tags`` and ``gmsh:physical`` on every block, as gmsh writes 4.1 files with
    physical groups), else msh 2.2, which needs none; ASCII unless asked or read binary."""
    binary = bool(options.binary)
    has_entities = "gmsh:dim_tags" in m.point_data and "gmsh:physical" in m.cell_data
    version = options.version or ("4.1" if has_entities else "2.2")
    if version.startswith("4") and not has_entities:
        missing = (
            "gmsh:dim_tags point data"
            if "gmsh:dim_tags" not in m.point_data
            else ("gmsh:physical cell data (physical groups)")
        )
        warnings.warn(
            f"{target}: written as msh 2.2, not {version}: msh 4 needs gmsh's entity"
            f" information, and this mesh has no {missing}",
            stacklevel=5,
        )
        version = "2.2"
    if not binary:  # meshio 5.3.5 writes ASCII data with repr(): "np.float64(0.5)" on NumPy 2
        m.point_data = {
            k: v if k.startswith("gmsh:") else _python_scalars(v) for k, v in m.point_data.items()
        }
        m.cell_data = {
            k: v if k.startswith("gmsh:") else [_python_scalars(a) for a in v]
            for k, v in m.cell_data.items()
        }
    if version.startswith("4"):
        return "gmsh", {"binary": binary}
    # msh 2.2 tags every element with a physical and a geometrical entity. Missing ones get
    # 0 (no physical group) and one geometrical entity per block, as gmsh itself writes:
    # meshio's own fill-in makes its reader mis-split cell data ("Incompatible cell data").
    for name, value in (("gmsh:physical", lambda i: 0), ("gmsh:geometrical", lambda i: i + 1)):
        if name not in m.cell_data:
            m.cell_data[name] = [
                np.full(len(c.data), value(i), dtype=np.int64) for i, c in enumerate(m.cells)
            ]
    return "gmsh22", {"binary": binary}


def _python_scalars(a: Any) -> np.ndarray:
    """``a`` as an object array of Python numbers (their repr is plain: ``0.5``, ``3``)."""
    a = np.asarray(a)
    out = np.empty(a.shape, dtype=object)
    out[...] = a.tolist() if a.ndim else a.item()
    return out


def _unknown_gmsh_type(exc: Exception, fmt: str) -> str | None:
    """The reason for meshio's gmsh readers' bare ``KeyError: 200``: an element type number
    meshio has no cell type for (None for any other failure)."""
    if fmt != "gmsh" or not isinstance(exc, KeyError) or len(exc.args) != 1:
        return None
    key = exc.args[0]
    if isinstance(key, bool) or not isinstance(key, (int, np.integer)):
        return None
    try:
        from meshio.gmsh.common import _gmsh_to_meshio_type as known
    except ImportError:  # pragma: no cover - depends on the meshio version
        known = {}
    if int(key) in known:
        return None
    return f"unsupported gmsh element type {int(key)}"


def _explain(exc: Exception, mesh: Mesh | None = None) -> str:
    """A one-line reason for a meshio failure."""
    if isinstance(exc, ModuleNotFoundError):
        return f"this format needs the optional package {exc.name!r} (pip install {exc.name})"
    if (
        isinstance(exc, KeyError)
        and mesh is not None
        and exc.args
        and exc.args[0] in mesh.cell_types
    ):
        return f"the format cannot store {exc.args[0]} cells"
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


# -- meshio.Mesh <-> Mesh --------------------------------------------------------------


def from_meshio(m: Any, file_info: FileInfo | None = None) -> Mesh:
    """From a ``meshio.Mesh``. ``polyhedron7`` cells that are hexagonal pyramids become
    canonical heptahedra (a block splits where they alternate with other polyhedra,
    its cell data and sets split with it); 2D points get ``z = 0``.

    Node orders are taken one to one. For wedges meshio follows gmsh, whose
    positive prism is VTK 9.7's positive wedge in the same order; meshio's own
    VTU/VTK writers swap nodes 1/2 and 4/5 (and so invert wedges), which is
    why ``.vtu``/``.vtk`` files never go through meshio here.
    """
    pts = coordinates(m.points)  # float32 stays float32 (Mesh), anything else becomes float64
    if pts.ndim == 2 and pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts), dtype=pts.dtype)])
    pieces: list[tuple[int, int, int, CellBlock]] = []  # (meshio block, start, stop, block)
    for j, cb in enumerate(m.cells):
        if is_polyhedron(cb.type):
            pf = PolyFaces.from_lists(cb.data)
            for start, stop, block in polyhedron_blocks(pts, pf):
                pieces.append((j, start, stop, block))
        else:
            data = np.asarray(cb.data)
            pieces.append((j, 0, len(data), CellBlock(cb.type, data)))
    cell_data = {
        name: [np.asarray(arrays[j])[a:b] for j, a, b, _ in pieces]
        for name, arrays in m.cell_data.items()
    }
    cell_sets = {
        # gmsh:bounding_entities holds signed entity tags per block, not cell ids
        name: [sets[j] if _opaque(name) else _local_set(sets[j], a, b) for j, a, b, _ in pieces]
        for name, sets in m.cell_sets.items()
    }
    return Mesh(
        pts,
        [p[3] for p in pieces],
        point_data={k: np.asarray(v) for k, v in m.point_data.items()},
        cell_data=cell_data,
        field_data=dict(m.field_data),
        point_sets={k: np.asarray(v) for k, v in m.point_sets.items()},
        cell_sets=cell_sets,
        file_info=file_info,
    )


def to_meshio(mesh: Mesh) -> Any:
    """A ``meshio.Mesh``; the polyhedral table types become ``polyhedron<k>`` cells with
    the table's outward faces (a heptahedron: ``polyhedron7``, the hexagon and six
    triangles), other polyhedra their stored face lists."""
    import meshio

    cells = []
    for b in mesh.blocks:
        if b.type in CELL_TYPES and CELL_TYPES[b.type].polyhedral:
            # a table type with no fixed-node cell (heptahedron, pentagonal pyramid): its
            # outward faces from the table, as meshio's polyhedron<k> cells
            cells.append((polyhedron_name(b.cells.shape[1]), b.polyfaces().to_lists()))
        elif b.faces is not None:
            cells.append((b.type, b.faces.to_lists()))
        else:
            cells.append((b.type, b.cells))
    return meshio.Mesh(
        mesh.points,
        cells,
        point_data=dict(mesh.point_data),
        cell_data={k: list(v) for k, v in mesh.cell_data.items()},
        field_data=dict(mesh.field_data),
        point_sets=dict(mesh.point_sets),
        cell_sets={k: list(v) for k, v in mesh.cell_sets.items()},
    )


def _opaque(set_name: str) -> bool:
    """Cell sets that are not cell ids (meshio keeps gmsh's entity information there)."""
    return set_name.startswith("gmsh:")


def _local_set(ids: Any, start: int, stop: int) -> Any:
    """The part of a block-local cell set that falls in cells ``start .. stop-1``, rebased."""
    if ids is None:
        return None
    ids = np.asarray(ids)
    return ids[(ids >= start) & (ids < stop)] - start
