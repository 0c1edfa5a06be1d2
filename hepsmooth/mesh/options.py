"""The typed options of a mesh smoothing run, and the one home of every default.

Two kinds (docs/spec.md §4): the *node policy* (:class:`NodePolicy`: which nodes are held,
which slide, which move freely) and each phase's parameters (the frozen dataclasses of
:mod:`hepsmooth.mesh.phases`). :func:`hepsmooth.smooth_mesh` takes them as flat keywords,
the command line builds its flags, choices, defaults and help from the fields here
(:func:`flags`), and the Dask drivers validate their keywords with :func:`run_options`.

One vocabulary for modes: a node set is held (``"hold"``), slides within its surface
(``"slide"``) or moves like an interior node (``"free"``). The old spelling
``boundary="fixed"`` is read as ``"hold"`` until release 0.2 (with a
``DeprecationWarning``).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..elements import validation as v
from ..errors import InputError, input_checks
from ..methods import DEFAULT_UNTANGLE, UNTANGLE_MODES
from .sliding import SURFACES

HOLD, SLIDE, FREE = "hold", "slide", "free"
#: Modes of the boundary, the region interfaces and the file's tagged (0D-2D) cells.
NODE_MODES = (HOLD, SLIDE, FREE)
#: Modes of boundary layers: ``"auto"`` slides them (in Dask parts: holds them).
LAYER_MODES = ("auto", SLIDE, HOLD, FREE)
#: Target kinds (docs/spec.md §4.11, :mod:`hepsmooth.mesh.targets`).
TARGETS = ("auto", "regular", "initial-size", "initial", "field")
#: Old spellings of a mode, accepted until release 0.2: ``{old: new}``.
OLD_MODES = {"fixed": HOLD}


def option(default: Any, help: str, **cli: Any) -> Any:
    """A dataclass field with its command-line help (``cli``: ``choices``, ``metavar``,
    ``flag`` (default ``--name-with-dashes``), ``type``)."""
    return field(default=default, metadata={"help": help, **cli})


def _node_mode(value: Any, name: str, choices: tuple[str, ...]) -> str:
    if isinstance(value, str) and value in OLD_MODES:
        warnings.warn(
            f"{name}={value!r} is now spelled {name}={OLD_MODES[value]!r} "
            "(the old spelling goes in release 0.2)",
            DeprecationWarning,
            stacklevel=5,
        )
        value = OLD_MODES[value]
    return v.as_choice(value, name, choices)


def _flag(value: Any, name: str) -> bool:
    """``value`` if it is True or False (NumPy's too), else ``TypeError``."""
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


@dataclass(frozen=True)
class NodePolicy:
    """Which nodes a smoothing run holds, slides or frees (docs/spec.md §4.3).

    The held nodes of every reason are counted in :attr:`MeshInfo.held`
    (:data:`hepsmooth.mesh.constraints.REASONS`).
    """

    boundary: str = option(
        HOLD,
        "boundary nodes (faces of one volume cell): held, sliding on the boundary surface, "
        "or free (the domain changes); 'fixed' is the old spelling of hold",
        choices=(*NODE_MODES, *OLD_MODES),
    )
    interfaces: str = option(
        HOLD,
        "nodes between regions: held, sliding within their interface, or free (the regions "
        "are ignored)",
        choices=NODE_MODES,
    )
    tagged: str = option(
        HOLD,
        "nodes of the file's surface, line and vertex cells: held, sliding on them, or free",
        choices=NODE_MODES,
    )
    layers: str = option(
        "auto",
        "boundary layers (columns of thin wedges or hexahedra on the boundary): auto and "
        "slide: their nodes slide along their layer, keeping the layer heights and growth "
        "(in --parts: held); hold; free: smoothed like any cell",
        choices=LAYER_MODES,
    )
    feature_angle: float = option(
        30.0,
        "degrees between face normals that make a feature edge when sliding",
        type=float,
    )
    slide_surface: str = option(
        "auto",
        "the surface sliding nodes stay on: smooth, curved through the input's nodes "
        "(Phong's projection on patches, Hermite curves along feature lines: keeps a curved "
        "boundary's volume), faceted, the input's own faces, or auto: smooth for a volume "
        "mesh's boundary, faceted for a surface mesh (its nodes stay on the input surface)",
        choices=("auto", *SURFACES),
    )
    preserve_volume: bool = option(
        False,
        "after smoothing, move the sliding boundary nodes of each region along their normals "
        "so that every region keeps its input volume",
    )
    regions: str | bool | None = option(
        None,
        "cell-data array of region ids; 'none' for one region; by default the first of "
        "gmsh:physical, CellEntityIds, medit:ref, material, MaterialIds, gmsh:geometrical "
        "with more than one value",
        metavar="NAME",
    )
    #: Node ids or a ``(P,)`` mask (the CLI's ``--hold FILE`` and ``--hold-mask NAME``).
    hold: Any = field(default=None, metadata={})

    @classmethod
    @input_checks()
    def of(cls, **given: Any) -> NodePolicy:
        """The validated policy of ``given`` (missing fields: their defaults)."""
        p = cls(**given)
        angle = v.as_nonnegative(p.feature_angle, "feature_angle")
        if angle > 180.0:
            raise InputError(f"feature_angle must lie in [0, 180] degrees, got {angle!r}")
        return dataclasses.replace(
            p,
            boundary=_node_mode(p.boundary, "boundary", NODE_MODES),
            interfaces=_node_mode(p.interfaces, "interfaces", NODE_MODES),
            tagged=_node_mode(p.tagged, "tagged", NODE_MODES),
            layers=v.as_choice(p.layers, "layers", LAYER_MODES),
            feature_angle=angle,
            slide_surface=v.as_choice(p.slide_surface, "slide_surface", ("auto", *SURFACES)),
            preserve_volume=_flag(p.preserve_volume, "preserve_volume"),
        )

    def sliding(self) -> tuple[str, ...]:
        """The node sets set to ``"slide"`` (``"auto"`` layers not counted: the partitioned
        drivers hold them)."""
        names = ("boundary", "interfaces", "tagged", "layers")
        return tuple(n for n in names if getattr(self, n) == SLIDE)

    def roles_keywords(self) -> dict[str, Any]:
        """The keywords of :func:`hepsmooth.mesh.constraints.node_roles` (``"auto"``
        layers slide; free interfaces: no regions)."""
        free_interfaces = self.interfaces == FREE
        return {
            "fixed": self.hold,
            "boundary": self.boundary,
            "interfaces": HOLD if free_interfaces else self.interfaces,
            "regions": False if free_interfaces else self.regions,
            "tagged": self.tagged,
            "feature_angle": self.feature_angle,
            "surface": self.slide_surface,
            "layers": SLIDE if self.layers == "auto" else self.layers,
        }


@dataclass(frozen=True)
class TargetChoice:
    """What each cell is measured against and moved toward (docs/spec.md §4.11)."""

    target: str = option(
        "auto",
        "what quality 1 means per cell: regular (the type's ideal cell at the cell's own "
        "size), initial-size (the ideal shape at the start's size), initial (the start's own "
        "shape and size, averaged over the neighbourhood: keeps stretch and grading), field "
        "(sizes or metric tensors of --target-field); auto: initial for a mesh built with "
        "intent (strongly stretched cells or a graded size), else regular",
        choices=TARGETS,
    )
    target_field: str | None = option(
        None,
        "point- or cell-data array of the field target: sizes (1 value) or metric tensors (6 "
        "or 9 values); implies --target field",
        metavar="NAME",
    )

    @classmethod
    @input_checks()
    def of(cls, **given: Any) -> TargetChoice:
        c = cls(**given)
        return dataclasses.replace(c, target=check_kind(c.target, c.target_field))


@dataclass(frozen=True)
class RunFlags:
    """What a run does around its phases: the start's checks and repairs, and reporting."""

    untangle: str = option(
        DEFAULT_UNTANGLE,
        "auto: move the free nodes near inverted cells until every cell is valid, then "
        "smooth; off: refuse a mesh with inverted cells",
        choices=UNTANGLE_MODES,
    )
    allow_invalid: bool = option(
        False,
        "when untangling cannot make every cell valid, write the best mesh it found (not "
        "smoothed; the command then exits with status 3) instead of refusing",
    )
    reorient: bool = option(
        False, "flip the node order of left-handed blocks (every cell inverted) first"
    )
    surface_only: bool = option(
        False,
        "smooth only the file's triangles, quads and polygons, as a surface mesh whose nodes "
        "slide within it; the volume cells keep their nodes' ids and are checked afterwards",
    )
    progress: Callable | None = field(default=None, metadata={})

    @classmethod
    @input_checks()
    def of(cls, **given: Any) -> RunFlags:
        f = cls(**given)
        if f.progress is not None and not callable(f.progress):
            raise TypeError(f"progress must be callable or None, got {type(f.progress).__name__}")
        for flag in ("reorient", "allow_invalid", "surface_only"):
            _flag(getattr(f, flag), flag)
        v.as_choice(f.untangle, "untangle", UNTANGLE_MODES)
        return f


@dataclass(frozen=True)
class ObjectiveChoice:
    """Smoothing for a solver metric (docs/spec.md §9.5): after the method's phases, a local
    search improves the worst cells by the metric ``objective`` (None: no such phase)."""

    objective: str | None = option(
        None,
        "after the method's phases, improve the worst cells by this metric (any of "
        "'hepsmooth quality --metrics': non-orthogonality, skewness, scaled-jacobian, ...) "
        "or by several, comma-separated (non-orthogonality,skewness: the worst of each "
        "scaled to its value at the start), never lowering a cell's quality below the "
        "mesh's minimum before it",
        metavar="NAME[,NAME...]",
    )
    objective_rounds: int = option(50, "round limit of the --objective phase", type=int)
    objective_fraction: float = option(
        0.02, "--objective: the worst fraction of cells whose nodes may move", type=float
    )
    objective_tol: float = option(
        1e-3,
        "--objective: the least relative improvement a move must bring to a cell's value "
        "(a node without one 3 times in a row is passed over)",
        type=float,
    )

    @classmethod
    @input_checks()
    def of(cls, **given: Any) -> ObjectiveChoice:
        """The validated choice (the metric's name is checked against the registry by
        ``RunOptions.of``: the registry imports this module's users)."""
        c = cls(**given)
        fraction = v.as_fraction(c.objective_fraction, "objective_fraction")
        return dataclasses.replace(
            c,
            objective_rounds=v.as_count(c.objective_rounds, "objective_rounds"),
            objective_fraction=fraction,
            objective_tol=v.as_nonnegative(c.objective_tol, "objective_tol"),
        )


def check_kind(target: object, field: object) -> str:
    """``target`` as one of :data:`TARGETS` (``"field"`` when ``field`` is given with
    ``"auto"``, ``"regular"`` or None; None alone: ``"auto"``); a clear error for an unknown
    kind, a field target without a field, or a field with another kind."""
    if target is None or (target in ("auto", "regular") and field is not None):
        target = "field" if field is not None else "auto"
    if not isinstance(target, str) or target not in TARGETS:
        raise InputError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
    if (target == "field") != (field is not None):
        raise InputError(
            "target='field' needs target_field=NAME (--target-field NAME), a point- or "
            "cell-data array of sizes or metric tensors"
            if target == "field"
            else f"target_field names the field of target='field', not of target={target!r}"
        )
    if field is not None and not isinstance(field, str):
        raise InputError(f"target_field must be a point- or cell-data name, got {field!r}")
    return target


def names(cls: type) -> tuple[str, ...]:
    """The field names of an options dataclass."""
    return tuple(f.name for f in dataclasses.fields(cls))


def defaults(cls: type) -> dict[str, Any]:
    """``{field: default}`` of an options dataclass (the one home of those defaults)."""
    return {f.name: f.default for f in dataclasses.fields(cls)}


def flags(cls: type) -> list[tuple[str, dict[str, Any]]]:
    """``[(flag, argparse keywords)]`` for the fields of ``cls`` that have command-line help:
    choices, type, metavar and the help text with the default, from the field."""
    out = []
    for f in dataclasses.fields(cls):
        meta = dict(f.metadata)
        if "help" not in meta:
            continue
        flag = meta.pop("flag", "--" + f.name.replace("_", "-"))
        text = meta.pop("help")
        if isinstance(f.default, bool):
            out.append((flag, {"action": "store_true", "help": text}))
            continue
        if f.default is not None:
            text = f"{text} (default {shown_default(f.default)})"
        out.append((flag, {"default": f.default, "help": text, **meta}))
    return out


def shown_default(value: Any) -> str:
    """A default as the help shows it: ``10 000``, ``0.0001``, ``30``, ``hold``."""
    if isinstance(value, bool) or isinstance(value, str):
        return str(value)
    if isinstance(value, int):
        return f"{value:_}".replace("_", " ")
    return f"{value:g}"


__all__ = [
    "LAYER_MODES",
    "NODE_MODES",
    "TARGETS",
    "NodePolicy",
    "ObjectiveChoice",
    "RunFlags",
    "TargetChoice",
    "defaults",
    "flags",
    "names",
]
