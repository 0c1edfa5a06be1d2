"""What mesh smoothing and mesh quality report: per-type statistics, history, the run's info.

Plain records (dataclasses), no computation beyond summary statistics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: A progress callback: ``progress(iteration, mean_quality, min_quality)``.
Progress = Callable[[int, float, float], object]


@dataclass
class MeshHistory:
    """Quality after every iteration (simultaneous, Laplacian) or sequential cycle.

    Entry 0 is the start mesh (phase ``"start"``); ``step`` counts iterations
    within the phase (sequential: steps, one cycle = 100 steps). ``kept``: the entry whose
    mesh the run kept and returned, which need not be the last: every phase leaves its
    best state (untangling: the fewest invalid cells; simultaneous and Laplacian: the best
    mean; sequential: the best minimum), so combined GETMe ends at its best sequential
    cycle, not its last. None when the kept state has no entry (a distributed run's
    sequential phase inside the parts, which records none). :attr:`MeshInfo.history`.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> mesh = hs.honeycomb(2, 2, 2, distort=0.3)
    >>> _, info = hs.smooth_mesh(mesh, "getme-simultaneous", return_info=True)
    >>> h = info.history
    >>> h.phase[0], h.phase[-1], h.step[0], h.step[1]
    ('start', 'simultaneous', 0, 1)
    >>> bool(h.mean[h.kept] > h.mean[0])  # the kept state is better than the start
    True
    """

    phase: list[str] = field(default_factory=list)
    step: list[int] = field(default_factory=list)
    mean: list[float] = field(default_factory=list)
    min: list[float] = field(default_factory=list)
    kept: int | None = 0

    def add(self, phase: str, step: int, mean: float, minimum: float) -> None:
        self.phase.append(phase)
        self.step.append(int(step))
        self.mean.append(float(mean))
        self.min.append(float(minimum))

    def keep(self) -> None:
        """Mark the last entry as the state kept so far (the phase's new best)."""
        self.kept = len(self.phase) - 1


@dataclass(frozen=True)
class TypeStats:
    """Statistics of the cells of one type (or ``"all"``).

    ``min``/``mean``/``max``: normalized quality; ``energy_*``: mean tet energy
    (only from :meth:`CellQuality.stats` with energies). NaN where not available
    or for an empty type. :attr:`MeshInfo.before` and ``after`` hold one per type.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> s = hs.cell_quality(hs.honeycomb(2, 2, 1))["pyramid"].stats()
    >>> s.count, s.invalid, round(s.mean, 4), round(s.energy_mean, 4)
    (24, 0, 0.8618, 0.7227)
    """

    count: int
    invalid: int
    min: float
    mean: float
    max: float
    energy_min: float = np.nan
    energy_mean: float = np.nan
    energy_max: float = np.nan

    @classmethod
    def of(cls, q: np.ndarray, valid: np.ndarray, energy: np.ndarray | None = None) -> TypeStats:
        if len(q) == 0:
            return cls(0, 0, np.nan, np.nan, np.nan)
        e = (np.nan,) * 3 if energy is None else (energy.min(), energy.mean(), energy.max())
        return cls(
            len(q),
            int((~valid).sum()),
            float(q.min()),
            float(q.mean()),
            float(q.max()),
            *(float(x) for x in e),
        )


@dataclass(frozen=True, eq=False)
class CellQuality:
    """Per-cell measures of the cells of one type, in the order of their index in the mesh.

    ``quality (M,)``: normalized quality (docs/spec.md §4.2; dimensionless, 1 = the type's
    ideal cell): for square pyramids, wedges, hexahedra, pentagonal prisms and hexagonal
    prisms (``CORNER_QUALITY_TYPES``) the corner quality (harmonic mean over the corners of
    the mean ratio against the regular cell's corner; 0 when a corner is folded), for
    tetrahedra, heptahedra and pentagonal pyramids the mean ratio over the decomposition
    tets / ``q_max``. ``valid (M,)`` bool: every corner and every decomposition tet
    positive (§4.1). ``energy (M,)``: mean tet energy over the decomposition tets
    (§2.2; for tetra, pyramid and heptahedron the BDAMe energy of :func:`hepsmooth.energy`;
    1/3 for the regular tet, lower is better); ``None`` unless requested. ``cells (M,)``:
    each cell's index among all the mesh's cells. These are the cells of the blocks of this
    type, plus the collapsed cells of other blocks that really are of this type (a
    hexahedron with repeated nodes that forms a wedge counts as a wedge, §4.4).
    :func:`hepsmooth.cell_quality` returns one per type.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> q = hs.cell_quality(hs.honeycomb(2, 2, 2, distort=0.3))["heptahedron"]
    >>> q.cells  # the heptahedra are the mesh's first eight cells
    array([0, 1, 2, 3, 4, 5, 6, 7])
    >>> bool(q.valid.all()), bool((q.quality > 0.95).all())
    (True, True)
    >>> q.stats().count
    8
    """

    quality: np.ndarray
    valid: np.ndarray
    energy: np.ndarray | None
    cells: np.ndarray

    def stats(self) -> TypeStats:
        return TypeStats.of(self.quality, self.valid, self.energy)


def stats_by_type(
    q: np.ndarray, valid: np.ndarray, ranges: dict[str, tuple[int, int]]
) -> dict[str, TypeStats]:
    """Statistics of the cells ``ranges[type] = (c0, c1)`` of each type, and of ``"all"``."""
    out = {name: TypeStats.of(q[a:b], valid[a:b]) for name, (a, b) in ranges.items()}
    out["all"] = TypeStats.of(q, valid)
    return out


@dataclass
class UntangleResult:
    """What the untangling phase did: ``invalid_before``/``invalid_after`` cells,
    ``rounds`` of ``UntangleParameters.sweeps`` sweeps, ``kicks`` (basic-GETMe pushes out
    of a stall), ``moved_nodes``, ``seconds``, ``cells``: the global ids (index in the
    file) of the cells invalid at the start, ``invalid_by_type``: the cells of each type
    still invalid after untangling, and ``remaining``: the internal indices of the cells
    still invalid (empty on success)."""

    invalid_before: int = 0
    invalid_after: int = 0
    rounds: int = 0
    kicks: int = 0
    moved_nodes: int = 0
    seconds: float = 0.0
    remaining: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    cells: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    invalid_by_type: dict[str, int] = field(default_factory=dict)

    @property
    def ran(self) -> bool:
        return self.invalid_before > 0


@dataclass
class MeshInfo:
    """What :func:`~hepsmooth.smooth_mesh` did (``return_info=True``).

    ``iterations``: simultaneous (or Laplacian) iterations; ``sequential_steps``:
    GETMe-sequential steps (cells picked). ``converged``: the last phase stopped by
    its own criterion (mean improvement ``<= tol``; sequential: 20 cycles without
    a better minimum), not by its iteration limit. ``before``/``after``: per cell
    type and ``"all"``. ``history``: mean/min normalized quality after each
    iteration or sequential cycle (its ``min`` for sequential cycles is over cells
    with a free node, the quantity that phase maximizes). ``seconds``: wall time.
    ``reset_nodes``: node resets of the invalid-cell reset (docs/spec.md §4 step 3), summed.
    ``reoriented_cells``: cells of left-handed blocks flipped by ``reorient=True``.
    ``held``: held nodes by reason (``user``, ``unsupported``, ``boundary``, ``interface``,
    ``tagged``, ``corner``; a node counts for its first reason), ``parts``: the parts a
    partitioned run (``hepsmooth.dask.smooth_mesh``) split the mesh into and
    ``exchanged_bytes`` the node sums that travelled between them per simultaneous
    iteration (both ways), ``setup_seconds`` how long its setup took (preparation, split,
    the parts on their workers) of ``seconds``, ``region_array``: the
    cell-data array taken as regions (None: one region). ``slid_nodes``/``max_slide``:
    sliding nodes and the largest distance one moved (length units). Unless the boundary
    is fixed: ``boundary_displacement``, the largest distance a boundary node moved, and
    ``volume_change``, (volume after) / (volume before) - 1. When nodes slide or the
    boundary is not fixed: ``region_volume_change``, the same per region (``{region value:
    change}``, ``"all"`` for one region); a polygon run (docs/spec.md §4.12) has
    ``area_change``, its polygons' total area after / before - 1, and for a closed surface
    ``volume_change``, the enclosed volume's; with ``preserve_volume`` also
    ``region_volume_corrected``, each region's change before the correction. ``untangle``: what the
    untangling phase did (docs/spec.md §4.8; ``untangle.ran`` is False for a valid start).
    ``morph`` (with ``displace=``, §4.9): ``steps``, ``steps_done``, ``prescribed_nodes``,
    ``extended_nodes``, ``max_displacement`` and ``invalid_after_displacement`` (invalid
    cells after each increment, before its untangling); ``before``/``after`` are then the
    last increment's. ``layers`` (docs/spec.md §4.10): ``mode`` and the boundary layers
    ``before``/``after`` (``columns``, ``count``, ``first_height`` median/min/max, ``growth``
    per level); None when they were not looked for (``layers="free"``). ``target``: what the
    qualities are measured against (docs/spec.md §4.11: ``"regular"``, ``"initial-size"``,
    ``"initial"`` or ``"field"``; ``"auto"`` resolved), ``target_reason`` why ``"auto"`` took
    the initial target (None otherwise). ``objective`` (``smooth_mesh(objective=...)``,
    docs/spec.md §9.5): ``name`` (the objective's metrics, comma-separated), ``metrics``
    (per metric: ``name``, ``better``, ``worst_before``/``worst_after`` and
    ``mean_before``/``mean_after`` around the phase; the first metric's also at the top
    level), ``rounds``, ``moves`` (nodes moved), ``evaluations`` (metric evaluations) and
    ``seconds``; None without it.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> mesh = hs.honeycomb(2, 2, 2, distort=0.3)
    >>> smoothed, info = hs.smooth_mesh(mesh, return_info=True)
    >>> info.method, info.converged, info.fixed_nodes, info.held["boundary"]
    ('getme', True, 46, 46)
    >>> b, a = info.before["all"], info.after["all"]
    >>> round(b.min, 3), bool(a.min > b.min), bool(a.mean > b.mean)
    (0.636, True, True)
    >>> print(info.table())  # doctest: +ELLIPSIS
                         |            before            |            after
    cell type      count | invalid    min   mean    max | invalid    min   mean    max
    ...
    all               56 |       0  0.636 0.8564  0.997 |       0 ...
    getme: ... iterations, ... sequential steps, ... s, 46 fixed nodes
    held nodes: 46 boundary
    """

    method: str
    iterations: int
    sequential_steps: int
    converged: bool
    before: dict[str, TypeStats]
    after: dict[str, TypeStats]
    history: MeshHistory
    seconds: float
    fixed_nodes: int
    reset_nodes: int
    reoriented_cells: int = 0
    parameters: dict[str, Any] = field(default_factory=dict)
    held: dict[str, int] = field(default_factory=dict)
    region_array: str | None = None
    slid_nodes: int = 0
    max_slide: float = 0.0
    boundary_displacement: float | None = None
    volume_change: float | None = None
    region_volume_change: dict[str, float] | None = None
    region_volume_corrected: dict[str, float] | None = None
    area_change: float | None = None
    parts: int = 1
    exchanged_bytes: int = 0
    setup_seconds: float = 0.0
    untangle: UntangleResult = field(default_factory=lambda: UntangleResult())
    morph: dict[str, Any] | None = None
    layers: dict[str, Any] | None = None
    target: str = "regular"
    target_reason: str | None = None
    objective: dict[str, Any] | None = None

    def table(self) -> str:
        """Before/after table of normalized quality per cell type (plain text)."""
        w = max(12, *(len(name) for name in self.before))
        cols = f"{'invalid':>7} {'min':>6} {'mean':>6} {'max':>6}"
        head = f"{'cell type':<{w}} {'count':>7} | {cols} | {cols}"
        top = f"{'':<{w}} {'':>7} | {'before':^28} | {'after':^28}"
        lines = [top, head, "-" * len(head)]
        for name, b in self.before.items():
            a = self.after[name]
            if name == "all":
                lines.append("-" * len(head))
            lines.append(f"{name:<{w}} {b.count:>7} | {_cols(b)} | {_cols(a)}")
        steps = f"{self.iterations} iterations"
        if self.sequential_steps:
            steps += f", {self.sequential_steps} sequential steps"
        lines.append(
            f"{self.method}: {steps}, {self.seconds:.2f} s, {self.fixed_nodes} fixed nodes"
            + ("" if self.converged else " (stopped at the iteration limit)")
        )
        if self.target != "regular":
            why = f" (auto: {self.target_reason})" if self.target_reason else ""
            lines.append(f"quality measured against the {self.target} target of each cell{why}")
        if self.reoriented_cells:
            lines.append(f"reoriented {self.reoriented_cells} cells of left-handed blocks")
        if self.untangle.ran:
            u = self.untangle
            lines.append(
                f"untangled: {u.invalid_before} invalid cells -> {u.invalid_after} in {u.rounds}"
                f" rounds, {u.moved_nodes} nodes moved, {u.seconds:.2f} s"
                + ("" if not u.invalid_after else " (still invalid: not smoothed)")
            )
        if self.parts > 1:
            lines.append(f"in {self.parts} parts on Dask: {self.exchanged_bytes} bytes of shared"
                         " node sums exchanged per simultaneous iteration")  # fmt: skip
        if self.morph is not None:
            m = self.morph
            lines.append(
                f"morphed in {m['steps_done']} of {m['steps']} steps ({m['prescribed_nodes']} "
                f"nodes prescribed, {m['extended_nodes']} extended); invalid cells after each"
                f" displacement: {', '.join(map(str, m['invalid_after_displacement']))}"
            )
        if self.layers is not None and self.layers["before"]["count"]:
            from .layers import layer_line

            lay = self.layers
            lines.append(layer_line(lay["before"], lay["after"], lay["mode"]))
        if self.objective is not None:
            o = self.objective
            for i, m in enumerate(o.get("metrics", [o])):
                run = f"; {o['rounds']} rounds, {o['moves']} moves, {o['seconds']:.2f} s"
                lines.append(
                    f"objective {m['name']}: worst {m['worst_before']:.4g} -> "
                    f"{m['worst_after']:.4g}, mean {m['mean_before']:.4g} -> "
                    f"{m['mean_after']:.4g} ({m['better']} is better{run if i == 0 else ''})"
                )
        lines += self._node_lines()
        return "\n".join(lines)

    def _node_lines(self) -> list[str]:
        held = ", ".join(f"{n} {reason}" for reason, n in self.held.items() if n)
        lines = [f"held nodes: {held}"] if held else []
        if self.region_array:
            lines[-1:] = [*lines[-1:], f"regions: cell data {self.region_array!r}"]
        if self.slid_nodes:
            lines.append(f"{self.slid_nodes} sliding nodes, moved up to {self.max_slide:.3g}")
        if self.region_volume_change:
            lines.append(region_volume_line(self.region_volume_change,
                                            self.region_volume_corrected))  # fmt: skip
        if self.area_change is not None:
            enclosed = (
                ""
                if self.volume_change is None
                else f", enclosed volume {round(100 * self.volume_change, 4) + 0.0:+.4f} %"
            )
            if self.region_volume_corrected:
                before = round(100 * self.region_volume_corrected["all"], 4) + 0.0
                enclosed += f" (before the volume correction: {before:+.4f} %)"
            lines.append(f"area change: {round(100 * self.area_change, 4) + 0.0:+.4f} %{enclosed}")
        elif self.volume_change is not None:
            volume = (
                ""
                if self.region_volume_change
                else (f" the volume changed by {round(100 * self.volume_change, 3) + 0.0:+.3f} %,")
            )
            lines.append(f"boundary not fixed:{volume} boundary nodes moved up to "
                         f"{self.boundary_displacement:.3g}")  # fmt: skip
        return lines


def region_volume_line(change: dict[str, float], before: dict[str, float] | None) -> str:
    """``volume change: region 1 -0.012 %, region 2 +0.003 %`` (and what a correction undid)."""

    def pct(d: dict[str, float]) -> str:
        return ", ".join(f"{'' if r == 'all' else f'region {r} '}{round(100 * c, 3) + 0.0:+.3f} %"
                         for r, c in d.items())  # fmt: skip

    line = f"volume change: {pct(change)}"
    return line + (f" (before the volume correction: {pct(before)})" if before else "")


def _cols(s: TypeStats) -> str:
    # + 0.0 turns -0.0 (the quality of a cell with a zero-volume corner) into 0.0
    return f"{s.invalid:>7} {s.min + 0.0:6.3f} {s.mean + 0.0:6.4f} {s.max + 0.0:6.3f}"
