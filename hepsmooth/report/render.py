"""Off-screen pictures of a mesh: cells coloured by normalised quality, clips, the worst cells.

pyvista (the ``[plot]`` extra) is imported inside the functions that draw, so importing
hepsmooth stays cheap. Heptahedra and other polyhedra are VTK polyhedra
(:func:`hepsmooth.io.vtk.mesh_to_grid`); only volume cells are drawn (a mesh without any:
its polygons).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..elements.cells import is_volume
from ..errors import InputError
from ..mesh.model import Mesh
from ..mesh.polygonal import is_polygon_block
from .extras import require

#: Camera directions of :func:`render`: isometric, or looking down the x, y or z axis.
CAMERAS = ("iso", "x", "y", "z")
#: Colour map of quality (0 worst .. 1 ideal) and of ``scalars`` arrays.
CMAP = "viridis"
#: Cells that are invalid (an inverted corner or decomposition tet): not in the colour map.
INVALID_COLOR = "#ff00cc"
#: Cells of types that are not measured (and NaN values of an array).
OTHER_COLOR = "#b4b4b4"
#: The scalar bar, in normalised window coordinates (right side, vertical).
BAR = {"position_x": 0.87, "position_y": 0.12, "width": 0.07, "height": 0.72}
#: Above this many drawn cells, cell edges are not drawn (they would turn the picture dark).
EDGE_CELLS = 20_000
QUALITY = "quality"
#: Mostly ambient light: a face's colour stays close to its colour-bar colour.
LIGHTING = {"ambient": 0.45, "diffuse": 0.6, "specular": 0.0}


@dataclass(frozen=True, eq=False)
class Picture:
    """What :func:`render` drew.

    ``cells``: volume cells drawn; ``coloured``: those drawn from the colour map (the rest
    are ``invalid``, in :data:`INVALID_COLOR`, or ``grey``: unmeasured types / NaN values);
    ``boundary_faces``: faces of the whole mesh's boundary surface (a clip that shows more
    cells than this shows interior cells). ``clip``: ``(axis, value)`` of the cut plane;
    ``range``: the values at the two ends of the colour bar; ``ids``: the drawn cells'
    indices in the mesh.
    """

    path: Path | None
    width: int
    height: int
    scalars: str
    cells: int
    coloured: int
    invalid: int
    grey: int
    boundary_faces: int
    clip: tuple[str, float] | None
    range: tuple[float, float]
    ids: np.ndarray


def parse_size(text: str) -> tuple[int, int]:
    """``"800x600"`` -> ``(800, 600)``."""
    parts = text.lower().split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise InputError(f"size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 800x600") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(f"size {text!r}: width and height must lie in 16..8192 pixels")
    return w, h


def parse_clip(text: str) -> tuple[str, float | None]:
    """``"x"`` -> ``("x", None)`` (through the middle), ``"z=1.5"`` -> ``("z", 1.5)``."""
    axis, _, value = text.partition("=")
    axis = axis.strip().lower()
    if axis not in ("x", "y", "z"):
        raise InputError(f"clip {text!r}: expected x, y or z, optionally =VALUE (e.g. z=1.5)")
    if not value:
        return axis, None
    try:
        return axis, float(value)
    except ValueError:
        raise InputError(f"clip {text!r}: {value!r} is not a number") from None


def render(
    mesh: Mesh | str | os.PathLike[str],
    path: str | os.PathLike[str] | None,
    *,
    scalars: str | None = None,
    clip: str | tuple[str, float | None] | None = None,
    worst: int | None = None,
    size: tuple[int, int] | str = (800, 600),
    camera: str = "iso",
    title: str | None = None,
    label: str | None = None,
) -> Picture:
    """Draw ``mesh`` off screen into the PNG ``path`` (written atomically; None: none).

    Cells are coloured by normalised quality (:func:`hepsmooth.cell_quality`; 0 .. 1, a
    colour bar on the right), invalid cells in :data:`INVALID_COLOR` drawn on top of the
    others (so that one inside the mesh shows), cells of unmeasured types grey.
    ``scalars``: the name of a cell or point array of the mesh to colour by instead
    (vectors by their magnitude). ``clip``: ``"x"``, ``"y"``, ``"z"`` (through the middle)
    or ``"z=1.5"`` / ``("z", 1.5)``: keep the cells on the low side of that plane and the
    cells it cuts, whole, so the interior shows. ``worst=K``: only the ``K`` worst
    cells by quality (invalid ones first) over a faint outline of the boundary.
    ``size``: ``(width, height)`` or ``"WxH"``; ``camera``: ``"iso"``, or along ``"x"``,
    ``"y"``, ``"z"``. ``title`` replaces the title line; ``label`` (a file name,
    ``"before"``) is put before it. Needs pyvista (the ``[plot]`` extra).

    Parameters
    ----------
    mesh : Mesh, or the path of a mesh file
    path : str or os.PathLike or None
        The PNG to write; None draws without writing.
    scalars, clip, worst, size, camera, title, label
        As above.

    Returns
    -------
    Picture
        What was drawn: ``path``, ``width``, ``height``, ``scalars``, cell counts
        (``cells``, ``coloured``, ``invalid``, ``grey``), ``boundary_faces``, ``clip``,
        the colour bar's ``range`` and the drawn cells' ``ids``.

    Raises
    ------
    InputError
        ``size``, ``clip``, ``camera`` or ``worst`` is out of range, ``scalars`` names no
        array of the mesh, or ``mesh`` is a file of an element batch.
    MissingExtraError
        pyvista is not installed (an ``ImportError``).

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> import hepsmooth as hs
    >>> mesh = hs.honeycomb(2, 2, 1)
    >>> p = hs.render(mesh, None, size=(64, 48), clip="z")  # nothing written
    >>> p.width, p.height, p.cells, p.invalid, p.range
    (64, 48, 28, 0, (0.0, 1.0))
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     p = hs.render(mesh, os.path.join(folder, "worst.png"), size="64x48", worst=3)
    ...     print(p.path.name, p.cells, p.path.stat().st_size > 0)
    worst.png 3 True
    """
    image, picture = render_image(
        mesh, scalars=scalars, clip=clip, worst=worst, size=size, camera=camera, title=title,
        label=label,
    )  # fmt: skip
    if path is None:
        return picture
    path = Path(path)
    write_png(path, image)
    return Picture(path, *_fields(picture)[1:])


def _fields(p: Picture) -> tuple:
    return tuple(getattr(p, f) for f in p.__dataclass_fields__)


def write_png(path: Path, image: np.ndarray) -> None:
    """An ``(h, w, 3)`` uint8 image as a PNG file, atomically."""
    from ..io.atomic import atomic_output

    with atomic_output(Path(path)) as tmp:
        tmp.write_bytes(png_bytes(image))


def png_bytes(image: np.ndarray) -> bytes:
    """An ``(h, w, 3|4)`` uint8 image as PNG bytes (Pillow, which pyvista and matplotlib
    depend on)."""
    import io

    PIL = require("PIL.Image", "writing a PNG")
    buffer = io.BytesIO()
    PIL.fromarray(np.ascontiguousarray(image)).save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def render_image(
    mesh: Mesh | str | os.PathLike[str],
    *,
    scalars: str | None = None,
    clip: str | tuple[str, float | None] | None = None,
    worst: int | None = None,
    size: tuple[int, int] | str = (800, 600),
    camera: str = "iso",
    title: str | None = None,
    label: str | None = None,
) -> tuple[np.ndarray, Picture]:
    """:func:`render`'s picture as an ``(height, width, 3)`` uint8 array, and what it drew;
    ``label``: a word put before the default title (``"before"``)."""
    pv = require("pyvista", "rendering a mesh")
    _headless()
    if not isinstance(mesh, Mesh):
        from ..io import read

        mesh = read(mesh)
        if not isinstance(mesh, Mesh):
            raise InputError("render needs a mesh, not an element batch")
    width, height = parse_size(size) if isinstance(size, str) else (int(size[0]), int(size[1]))
    if camera not in CAMERAS:
        raise InputError(f"camera {camera!r}: expected one of {', '.join(CAMERAS)}")
    if worst is not None and worst < 1:
        raise InputError(f"worst must be a whole number >= 1, got {worst}")
    clip = parse_clip(clip) if isinstance(clip, str) else clip

    grid, name, point_values = _volume_grid(pv, mesh, scalars)
    boundary = _surface(grid)
    shown, cut = _clipped(grid, clip)
    if worst is not None:
        shown = _worst(shown, worst)
    values = shown.point_data[name] if point_values else shown.cell_data[name]
    if name == QUALITY:
        low, high = 0.0, 1.0
    else:
        every = grid.point_data[name] if point_values else grid.cell_data[name]
        finite = every[np.isfinite(every)]
        low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        if high <= low:
            low, high = low - 0.5, high + 0.5
    invalid = ~shown.cell_data["valid"].astype(bool)
    grey = ~invalid & (~np.isfinite(shown.cell_data[QUALITY]) if name == QUALITY else False)
    if name != QUALITY and not point_values:
        grey = ~invalid & ~np.isfinite(values)

    plotter = pv.Plotter(off_screen=True, window_size=(width, height))
    try:
        plotter.set_background("white")
        edges = shown.n_cells <= EDGE_CELLS
        if worst is not None or shown.n_cells == 0:
            _outline(plotter, boundary)
        good = shown.extract_cells(np.flatnonzero(~invalid)) if invalid.any() else shown
        if good.n_cells:
            plotter.add_mesh(
                good,
                scalars=name,
                preference="point" if point_values else "cell",
                cmap=CMAP,
                clim=(low, high),
                nan_color=OTHER_COLOR,
                show_edges=edges,
                edge_color="#303030",
                line_width=0.5,
                **LIGHTING,
                scalar_bar_args={
                    "title": _bar_title(name),
                    "vertical": True,
                    **BAR,
                    "color": "black",
                    "n_labels": 6,
                    "fmt": "%.2f" if name == QUALITY else "%.3g",
                    "title_font_size": 16,
                    "label_font_size": 14,
                },
            )
        if invalid.any():
            actor = plotter.add_mesh(
                shown.extract_cells(np.flatnonzero(invalid)),
                color=INVALID_COLOR,
                show_edges=True,
                edge_color="#303030",
                line_width=0.5,
                **LIGHTING,
            )
            _on_top(plotter, actor)
        _place_camera(plotter, grid if worst is not None else shown, camera)
        plotter.add_text(
            title if title is not None else _title(grid, name, shown.n_cells, cut, worst, label),
            position="upper_left",
            font_size=14,
            color="black",
        )
        legend = _legend(int(invalid.sum()), int(np.count_nonzero(grey)), name)
        if legend:
            plotter.add_text(legend, position="lower_left", font_size=12, color="black")
        image = plotter.screenshot(None, return_img=True)
    finally:
        plotter.close()
    image = np.asarray(image)[:, :, :3]
    picture = Picture(
        None,
        int(image.shape[1]),
        int(image.shape[0]),
        name,
        int(shown.n_cells),
        int(shown.n_cells - invalid.sum() - np.count_nonzero(grey)),
        int(invalid.sum()),
        int(np.count_nonzero(grey)),
        int(boundary.n_cells),
        cut,
        (low, high),
        np.asarray(shown.cell_data["hepsmooth:cell"], dtype=np.int64),
    )
    return image, picture


def _outline(plotter: Any, boundary: Any) -> None:
    """A faint boundary surface and its feature edges (a smooth body, a sphere, has none:
    pyvista refuses to draw an empty mesh)."""
    plotter.add_mesh(boundary, color="#c8c8c8", opacity=0.12, lighting=False)
    features = boundary.extract_feature_edges()
    if features.n_cells:
        plotter.add_mesh(features, color="#9a9a9a", line_width=1, lighting=False)


def _on_top(plotter: Any, actor: Any) -> None:
    """Move ``actor`` to a renderer layer drawn over the main one with the same camera:
    invalid cells are mostly inside the mesh, where the cells around them hide them."""
    from vtkmodules.vtkRenderingCore import vtkRenderer

    main = plotter.renderer
    top = vtkRenderer()
    top.SetLayer(1)
    top.SetActiveCamera(main.GetActiveCamera())
    top.InteractiveOff()
    window = plotter.render_window
    window.SetNumberOfLayers(max(2, window.GetNumberOfLayers()))
    window.AddRenderer(top)
    main.RemoveActor(actor)
    top.AddActor(actor)


def _headless() -> None:
    """Without a display, go straight to EGL (VTK tries X first and warns that it failed)."""
    import ctypes.util

    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    if "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ and ctypes.util.find_library("EGL"):
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"


def cell_arrays(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Normalised quality (NaN: not measured) and validity (True: not measured) of every
    cell, indexed like the mesh's cells."""
    from ..mesh.quality import cell_quality

    q = np.full(mesh.num_cells, np.nan)
    valid = np.ones(mesh.num_cells, dtype=bool)
    for c in cell_quality(mesh, energy=False).values():
        q[c.cells] = c.quality
        valid[c.cells] = c.valid
    return q, valid


def _volume_grid(pv: Any, mesh: Mesh, scalars: str | None) -> tuple[Any, str, bool]:
    """The volume cells of ``mesh`` (a mesh without any: its polygons) as a pyvista grid
    with cell arrays ``quality``, ``valid`` and ``hepsmooth:cell`` (the index in the mesh);
    the array to colour by and whether it is a point array."""
    from ..io.vtk import mesh_to_grid

    grid = pv.wrap(mesh_to_grid(mesh))
    q, valid = cell_arrays(mesh)
    name, point_values = QUALITY, False
    if scalars is not None and scalars != QUALITY:
        name = scalars
        if scalars in grid.cell_data:
            point_values = False
        elif scalars in grid.point_data:
            point_values = True
        else:
            known = sorted({*grid.cell_data.keys(), *grid.point_data.keys()})
            raise InputError(
                f"no cell or point array {scalars!r} (the mesh has "
                f"{', '.join(known) or 'none'}; or 'quality')"
            )
        data = grid.point_data if point_values else grid.cell_data
        values = np.asarray(data[name], dtype=np.float64)
        if values.ndim > 1:  # vectors and tensors: their magnitude
            values = np.linalg.norm(values.reshape(len(values), -1), axis=1)
        data[name] = values
    if name != QUALITY and QUALITY in grid.cell_data:  # keep the file's own "quality"
        grid.cell_data[f"file:{QUALITY}"] = grid.cell_data[QUALITY]
    grid.cell_data[QUALITY] = q
    grid.cell_data["valid"] = valid.astype(np.uint8)
    grid.cell_data["hepsmooth:cell"] = np.arange(mesh.num_cells)
    volume = np.concatenate(
        [np.full(len(b), is_volume(b.type)) for b in mesh.blocks] or [np.zeros(0, dtype=bool)]
    )
    if not volume.any():  # a planar or surface mesh (docs/spec.md §4.12): its polygons
        volume = np.concatenate(
            [np.full(len(b), is_polygon_block(b.type)) for b in mesh.blocks]
            or [np.zeros(0, dtype=bool)]
        )
    if not volume.any():
        raise InputError("the mesh has no volume or polygon cells to draw")
    if not volume.all():
        grid = grid.extract_cells(np.flatnonzero(volume))
    return grid, name, point_values


def _surface(grid: Any) -> Any:
    """The boundary surface (pyvista >= 0.49 asks for the algorithm; older ones have one)."""
    try:
        return grid.extract_surface(algorithm="dataset_surface")
    except TypeError:
        return grid.extract_surface()


def _clipped(grid: Any, clip: tuple[str, float | None] | None) -> tuple[Any, tuple | None]:
    """The cells on the low side of the plane and those it cuts (whole cells)."""
    if clip is None:
        return grid, None
    axis, value = clip
    k = "xyz".index(axis)
    lo, hi = grid.bounds[2 * k], grid.bounds[2 * k + 1]
    value = 0.5 * (lo + hi) if value is None else float(value)
    if not lo <= value <= hi:
        raise InputError(f"clip plane {axis}={value:g} misses the mesh ({axis} in {lo:g}..{hi:g})")
    origin = list(grid.center)
    origin[k] = value
    shown = grid.clip(normal=axis, origin=origin, crinkle=True)
    return shown, (axis, value)


def _worst(grid: Any, k: int) -> Any:
    """The ``k`` worst cells of ``grid`` by quality, invalid cells first (unmeasured never)."""
    q = np.asarray(grid.cell_data[QUALITY])
    valid = np.asarray(grid.cell_data["valid"]).astype(bool)
    measured = np.flatnonzero(np.isfinite(q))
    order = measured[np.lexsort((q[measured], valid[measured]))]
    return grid.extract_cells(order[:k])


def _place_camera(plotter: Any, grid: Any, camera: str) -> None:
    {"iso": plotter.view_isometric, "x": plotter.view_yz, "y": plotter.view_xz,
     "z": plotter.view_xy}[camera]()  # fmt: skip
    plotter.reset_camera(bounds=grid.bounds)
    if camera != "iso":  # along an axis the bounding sphere leaves the mesh small: fit it
        view = {"x": "yz", "y": "xz", "z": "xy"}[camera]
        plotter.camera.tight(padding=0.12, adjust_render_window=False, view=view)
    # Leave the right-hand side to the colour bar: shift the picture left a little.
    plotter.camera.SetWindowCenter(0.12, 0.0)
    plotter.camera.zoom(0.92 if camera == "iso" else 0.8)


def _bar_title(name: str) -> str:
    return "quality" if name == QUALITY else name


def _title(
    grid: Any, name: str, cells: int, cut: tuple | None, worst: int | None, label: str | None
) -> str:
    what = "normalised quality" if name == QUALITY else name
    text = f"{label + ': ' if label else ''}{what}, {cells} of {grid.n_cells} cells"
    if worst is not None:
        text += f" (the {cells} worst)"
    if cut is not None:
        text += f", clipped at {cut[0]} = {cut[1]:.4g}"
    return text


def _legend(invalid: int, grey: int, name: str) -> str:
    lines = []
    if invalid:
        lines.append(f"magenta: {invalid} invalid cell{'s' if invalid != 1 else ''}"
                     " (drawn on top of the others)")  # fmt: skip
    if grey:
        what = "not measured" if name == QUALITY else "no value"
        lines.append(f"grey: {grey} cell{'s' if grey != 1 else ''} {what}")
    return "\n".join(lines)
