"""Text output of the command line: tables, histograms, progress (no computation of its own)."""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from ..elements.cells import CORNER_QUALITY_TYPES, DECOMPOSITION_QUALITY_TYPES
from ..errors import InputError
from . import signals


def paper_examples_table(path: str | None, method: str, sigma: float, orientation: str) -> str:
    """Energy and mean ratio of the paper's example heptahedra: input, one step, ``smooth``.

    ``path``: an examples JSON file; ``None``: the one shipped with hepsmooth.
    """
    import hepsmooth as hs

    names, H = paper_heptahedra(path)
    T = hs.transform(H, method, sigma=sigma, orientation=orientation)
    S, info = hs.smooth(H, return_info=True)
    cols = [
        ("energy", hs.energy(H)),
        ("q", hs.mean_ratio(H)),
        ("energy 1 step", hs.energy(T)),
        ("q 1 step", hs.mean_ratio(T)),
        ("energy smooth", hs.energy(S)),
        ("q smooth", hs.mean_ratio(S)),
    ]
    out = [f"{'element':<8}" + "".join(f"{c:>15}" for c, _ in cols) + f"{'iterations':>12}"]
    for i, name in enumerate(names):
        vals = "".join(f"{col[i]:>15.4f}" for _, col in cols)
        out.append(f"{name:<8}{vals}{info.iterations[i]:>12d}")
    out.append(
        f"1 step = one step of {method!r} (sigma {sigma}, {orientation} orientation); "
        f"smooth = hepsmooth.smooth(H): {info.summary()}"
    )
    return "\n".join(out)


def paper_heptahedra(path: str | None = None) -> tuple[list[str], np.ndarray]:
    """The paper's example heptahedra ``(names, H (N, 7, 3))``: from ``path``, or the package
    data when ``path`` is None."""
    import json
    from importlib import resources

    label = path or "hepsmooth/data/paper_examples.json"
    try:
        if path is None:
            text = resources.files("hepsmooth.data").joinpath("paper_examples.json").read_text()
        else:
            with open(path, encoding="utf-8") as fh:
                text = fh.read()
        data = json.loads(text)["heptahedra"]
        names = list(data)
        H = np.stack([np.asarray(data[k], dtype=np.float64) for k in names])
    except FileNotFoundError:
        raise FileNotFoundError(f"{label}: no such file") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{label}: not a paper examples file ({exc})") from None
    return names, H


def _count(n: int, noun: str) -> str:
    """``1 point``, ``2 points``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def info(obj: Any, path: str) -> str:
    """Points, cell blocks and data arrays of a mesh, or the shape of an element batch."""
    if not hasattr(obj, "points"):  # a batch: a NumPy array, or a dask array of a .zarr
        chunks = getattr(obj, "chunksize", None)
        stored = f", chunks {tuple(chunks)}" if chunks is not None else ""
        return f"{path}: element batch, shape {tuple(obj.shape)}, dtype {obj.dtype}{stored}"
    lo, hi = obj.points.min(axis=0), obj.points.max(axis=0)
    totals: dict[str, int] = {}
    for b in obj.blocks:
        totals[b.type] = totals.get(b.type, 0) + len(b)
    runs = f" (in {len(obj.blocks)} blocks)" if len(obj.blocks) > len(totals) else ""
    lines = [
        f"{path}: {_count(obj.num_points, 'point')}, {_count(obj.num_cells, 'cell')}",
        f"  bounding box {np.array2string(lo, precision=4)} .. {np.array2string(hi, precision=4)}",
    ]
    if obj.file_info is not None:
        lines.append(f"  written as {written_as(obj.file_info)}")
    lines.append(f"  cell types{runs}:")
    lines += [f"    {name:<14} {n:>10d}" for name, n in totals.items()]
    for kind, data in (("point_data", obj.point_data), ("field_data", obj.field_data)):
        for name, arr in data.items():
            a = np.asarray(arr)
            lines.append(f"  {kind} {name!r}: shape {a.shape}, dtype {a.dtype}")
    for name, arrs in obj.cell_data.items():
        shapes = ", ".join(str(np.asarray(a).shape) for a in arrs)
        lines.append(f"  cell_data {name!r}: per block {shapes}")
    return "\n".join(lines)


def written_as(info: Any) -> str:
    """How a file was written (``FileInfo``): format, version, encoding, coordinate type."""
    parts = [info.format + (f" {info.version}" if info.version else "")]
    if info.binary is not None:
        parts.append("binary" if info.binary else "ASCII")
    parts.append(f"{info.points_dtype} points")
    if info.pieces:
        parts.append(f"{info.pieces} pieces")
    if info.voxel_blocks:
        parts.append(f"{len(info.voxel_blocks)} voxel blocks")
    return ", ".join(parts)


class ProgressLine:
    """Progress callback for long smoothing runs: a line on stderr at most every 0.5 s.

    Called as ``progress(count, mean_quality, min_quality)``: iterations of the
    simultaneous and Laplacian phases, steps of the sequential phase (the driver calls
    :meth:`phase` when one starts). On a terminal the line is redrawn in place.
    """

    def __init__(self, label: str, stream=None, interval: float = 0.5) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self._last = 0.0
        self._start = time.perf_counter()
        self._shown = False
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._unit = "iteration"
        self._phase = ""
        self._width = 0

    def phase(self, name: str) -> None:
        """A new phase starts: sequential GETMe counts steps, the others iterations."""
        self._unit = {"sequential": "step", "untangle": "round"}.get(name, "iteration")
        self._phase = f" ({name})"

    def __call__(self, iteration: int, mean_quality: float, min_quality: float) -> None:
        signals.check()  # the run's safe point for a signal that C code swallowed
        now = time.perf_counter()
        if now - self._last < self.interval:
            return
        self._last = now
        text = (
            f"{self.label}{self._phase}: {self._unit} {iteration}, mean quality "
            f"{mean_quality + 0.0:.4f}, min {min_quality + 0.0:.4f}, {now - self._start:.1f} s"
        )  # + 0.0: no "-0.0000"
        # On a terminal the line is redrawn in place: pad it over a longer previous one.
        padded = text.ljust(self._width)
        self._width = len(text)
        self.stream.write(("\r" + padded) if self._tty else (text + "\n"))
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown and self._tty:
            self.stream.write("\n")
            self.stream.flush()


def quality_text(data: dict[str, Any]) -> str:
    """The text table of :func:`hepsmooth.mesh.summary.quality_summary`."""
    w = max(12, *(len(name) for name in data["types"]))
    surface = data.get("surface")
    head = (
        f"{'cell type':<{w}} {'count':>8} {'invalid':>8} {'q min':>7} {'q mean':>7}"
        f" {'q max':>7}" + ("" if surface else f" {'e min':>7} {'e mean':>7} {'e max':>7}")
    )
    lines = [head, "-" * len(head)]
    for name, s in data["types"].items():
        energy = (f" {s['energy_min']:>7.4f} {s['energy_mean']:>7.4f} {s['energy_max']:>7.4f}"
                  if not surface else "")  # fmt: skip
        lines.append(
            f"{name:<{w}} {s['count']:>8d} {s['invalid']:>8d} {s['min']:>7.4f}"
            f" {s['mean']:>7.4f} {s['max']:>7.4f}{energy}"
        )
    if surface:
        lines.append(
            "q: 1 = ideal; the harmonic mean over the corners of their mean ratio against the"
            " regular polygon's corner (the terms of GETMe book eq. 2.6), 0 for a polygon with"
            " a corner turned over"
        )
    else:
        lines.append(
            f"q: 1 = ideal; {', '.join(CORNER_QUALITY_TYPES)}: corner mean ratios (harmonic"
            f" mean), {', '.join(DECOMPOSITION_QUALITY_TYPES)}: mean ratio / best of its type;"
            " e: BDAMe / decomposition energy"
        )
    if data.get("target", "regular") != "regular":
        lines.append(f"q measured against the {data['target']} target of each cell")
    for name, s in data["types"].items():
        lines += ["", f"normalized quality histogram, {name}:", _bars(s["histogram"])]
    for lh in data["left_handed_blocks"]:
        block = f"block {lh['block']} ({lh['cells']} {lh['type']} cells)"
        lines += ["", f"{block} is left-handed: every cell is inverted;"
                  " 'hepsmooth smooth --reorient' flips its node order"]  # fmt: skip
    if data["not_measured"]:
        lines += ["", f"not measured (passed through): {', '.join(data['not_measured'])}"]
    if data.get("degenerate"):
        note = " (counted in the table above; a collapse, not a tangle: re-mesh or remove them)"
        lines += ["", data["degenerate"]["text"] + note]
    if surface:
        shape = ("planar" if surface["planar"] else "closed surface" if surface["closed"]
                 else "open surface")  # fmt: skip
        rim = f", {surface['rim_edges']} rim edges" if surface["rim_edges"] else ""
        volume = ("" if surface["enclosed_volume"] is None
                  else f", enclosed volume {surface['enclosed_volume']:.6g}")  # fmt: skip
        lines += ["", f"polygon mesh: {shape}{rim}; area {surface['area']:.6g}{volume}"]
    c = data["conformity"]
    if c is not None:
        lines += [
            "",
            f"boundary surface watertight: {c['watertight']}; enclosed volume "
            f"{c['surface_volume']:.6g}, sum of cell volumes {c['cell_volume']:.6g} (relative "
            f"difference {c['relative_difference']:.1e}: "
            f"{'conforming' if c['conforming'] else 'GAPS OR OVERLAPS'})",
        ]
    return "\n".join(lines)


def _bars(h: dict[str, list], width: int = 40, fmt=None) -> str:
    """Text bars of a histogram ``{"edges", "counts"}`` (as :func:`histogram` prints);
    ``fmt(edge)``: how the edges are written (default ``0.25``)."""
    counts, edges = h["counts"], h["edges"]
    peak = max(max(counts, default=0), 1)
    text = [f"{e:4.2f}" for e in edges] if fmt is None else [fmt(e) for e in edges]
    if fmt is not None:  # aligned: the widest edge sets the column
        text = [t.rjust(max(map(len, text))) for t in text]
    lines = []
    for i, c in enumerate(counts):
        bar = "#" * round(width * c / peak)
        close = "]" if i == len(counts) - 1 else ")"
        lines.append(f"  [{text[i]}, {text[i + 1]}{close} {c:>9d} {bar}")
    return "\n".join(lines)


def _g(x: float | None) -> str:
    """A metric value in 4 significant digits; ``–`` for None or NaN."""
    return "–" if x is None or x != x else f"{x + 0.0:.4g}"  # + 0.0: no "-0"


def metric_heading(name: str, m: dict[str, Any]) -> str:
    """``scaled-jacobian: scaled Jacobian (higher is better, ideal 1)``; the unit in brackets."""
    unit = f" [{m['unit']}]" if m["unit"] else ""
    ideal = "" if m["ideal"] is None else f", ideal {_g(m['ideal'])}"
    return f"{name}: {m['title']}{unit} ({m['better']} is better{ideal})"


def metrics_text(data: dict[str, Any]) -> str:
    """The tables and histograms of :func:`hepsmooth.mesh.summary.metric_summary`: per
    metric and cell type the cells, those where it is defined, min / mean / max of the
    finite values ("not defined" for a type it does not apply to), then the histograms."""
    lines: list[str] = []
    for name, m in data["metrics"].items():
        w = max(12, *(len(t) for t in m["types"]))
        head = (f"{'cell type':<{w}} {'cells':>8} {'defined':>8} {'min':>10} {'mean':>10}"
                f" {'max':>10}")  # fmt: skip
        lines += ["" if lines else None, metric_heading(name, m), head, "-" * len(head)]
        notes = []
        for t, s in m["types"].items():
            row = f"{t:<{w}} {s['cells']:>8d} {s['count']:>8d}"
            if not s["count"]:
                lines.append(f"{row}  not defined")
                continue
            lines.append(f"{row} {_g(s['min']):>10} {_g(s['mean']):>10} {_g(s['max']):>10}")
            if s["infinite"]:
                infinite = _count(s["infinite"], "cell")
                notes.append(f"{t}: {infinite} infinite (not in min/mean/max)")
        lines += notes
        for t, s in m["types"].items():
            if s["histogram"] is not None:
                lines += ["", f"{name} histogram, {t}:", _bars(s["histogram"], fmt=_g)]
    return "\n".join(line for line in lines if line is not None)


def requirements_text(results: list[dict[str, Any]], of: str = "") -> str:
    """One line per result of :func:`hepsmooth.mesh.summary.requirement_result`: holds, or
    how many cells fail it, the worst value and its cell, the first failing cell ids
    (``of``: after the requirement, which mesh it was checked on)."""
    lines = []
    for r in results:
        r = {**r, "requirement": r["requirement"] + of}
        if not r["defined"]:
            lines.append(f"requirement {r['requirement']}: holds (no cell defines {r['metric']})")
            continue
        worst = f"worst {_g(r['worst'])} at cell {r['worst_cell']}"
        if r["ok"]:
            lines.append(f"requirement {r['requirement']}: holds ({worst})")
            continue
        first = ", ".join(map(str, r["cells"]))
        which = "failing cells" if len(r["cells"]) == r["failing"] else (
            f"first {len(r['cells'])} failing cells")  # fmt: skip
        lines.append(f"requirement {r['requirement']}: FAILS in {r['failing']} of {r['defined']}"
                     f" cells ({worst}); {which}: {first}")  # fmt: skip
    return "\n".join(lines)


def metrics_change_text(before: dict[str, Any], after: dict[str, Any]) -> str:
    """Per metric and cell type min / mean / max before -> after (the ``"metrics"`` of two
    :func:`~hepsmooth.mesh.summary.metric_summary` results of the same cells)."""
    lines: list[str] = []
    for name, m in before.items():
        types = m["types"]
        w = max(12, *(len(t) for t in types))
        head = f"{'cell type':<{w}} {'cells':>8}" + "".join(
            f" {k + ' before':>11} -> {'after':<11}" for k in ("min", "mean", "max")
        )
        head = head.rstrip()
        lines += ["" if lines else None, metric_heading(name, m), head, "-" * len(head)]
        for t, b in types.items():
            a = after[name]["types"][t]
            row = f"{t:<{w}} {b['cells']:>8d}"
            if not b["count"] and not a["count"]:
                lines.append(f"{row}  not defined")
                continue
            pairs = [f"{_g(b[k]):>11} -> {_g(a[k]):<11}" for k in ("min", "mean", "max")]
            lines.append(f"{row} " + " ".join(pairs).rstrip())
    return "\n".join(line for line in lines if line is not None)
