"""How a file was written (:class:`FileInfo`) and how to write one (:class:`WriteOptions`).

Format knowledge that rides along with a mesh: the readers put a :class:`FileInfo` on
``Mesh.file_info`` (the mesh model only carries it), and :func:`hepsmooth.io.write` fills
the gaps of its :class:`WriteOptions` from it. The registry and every format module import
these from here (none imports the registry for them, so the registry can import the
format modules without an import cycle).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class FileInfo:
    """How the file a mesh was read from was written, so that writing the same format
    keeps it (``hepsmooth.io.write``). ``format``: the registry's format name (``"vtu"``,
    ``"vtk"``, ``"meshio:gmsh"``, ...); ``version``: the format's version as written in the
    file (``"2.2"``, ``"4.1"``, ``"4.2"``, ``"5.1"``, ``"0.1"``, ...), None if unknown;
    ``binary``: ASCII (False) or binary (True), None if unknown; ``points_dtype``: the
    file's coordinate type (``"float32"``, ``"float64"``); ``voxel_blocks``: the blocks that
    were VTK voxels (read as hexahedra; written back as voxels while still axis-aligned);
    ``pieces``: how many ``.vtu`` pieces a ``.pvtu`` had; ``point_dim``: 2 when the file's
    points had two coordinates (the mesh holds them with ``z = 0``; writing the same format
    writes two again); ``dataset``: the VTK data set a ``.vtk`` file held (``"polydata"`` for
    a legacy POLYDATA file, written back as one while it holds only vertices, lines and
    faces), None for an unstructured grid; ``extra``: what a format needs
    beyond these to write the file back (an OpenFOAM case: its polyMesh files), or None."""

    format: str
    version: str | None = None
    binary: bool | None = None
    points_dtype: str = "float64"
    voxel_blocks: tuple[int, ...] = ()  # blocks read from VTK voxels (now hexahedra)
    pieces: int = 0  # a .pvtu's number of pieces (0: not a partitioned file)
    point_dim: int = 3  # 2: the file's points were (P, 2)
    dataset: str | None = None  # "polydata": a legacy VTK POLYDATA file
    extra: Any = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class WriteOptions:
    """How to encode an output, each None = as the input file had it (``Mesh.file_info``,
    when the output has the input's format), else the format's default.

    ``version``: the format version (gmsh ``"2.2"``/``"4.1"``, legacy VTK ``"4.2"``/``"5.1"``);
    ``binary``: binary (True) or ASCII (False); ``points_dtype``: ``"float32"``/``"float64"``;
    ``pieces``: the pieces of a ``.pvtu`` (None: as the input, else one per core);
    ``point_dim``: 2 to write ``(P, 2)`` points (as the input of the same format had them),
    None for three; ``dataset``: ``"polydata"`` to write a legacy VTK POLYDATA file.
    """

    version: str | None = None
    binary: bool | None = None
    points_dtype: str | None = None
    pieces: int | None = None
    point_dim: int | None = None
    dataset: str | None = None

    def resolved(self, fmt_name: str, info: FileInfo | None) -> WriteOptions:
        """These options with the gaps filled from ``info`` (a :class:`FileInfo`) when the file
        was of format ``fmt_name``; the dtype is kept across formats too."""
        same = info is not None and info.format == fmt_name
        return WriteOptions(
            self.version if self.version is not None else (info.version if same else None),
            self.binary if self.binary is not None else (info.binary if same else None),
            self.points_dtype
            if self.points_dtype is not None
            else (info.points_dtype if info is not None else None),
            self.pieces,
            self.point_dim if self.point_dim is not None else (info.point_dim if same else None),
            self.dataset if self.dataset is not None else (info.dataset if same else None),
        )
