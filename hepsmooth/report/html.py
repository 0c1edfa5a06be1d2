"""One self-contained HTML report of a mesh's quality, and of what smoothing did to it.

Everything is in the one file: the images are PNGs in ``data:`` URIs, the style is
inline, nothing is fetched from the network. The report of a smoothing run has the
before/after table, the quality histograms before/after per cell type, the convergence
history, before/after renders clipped through the middle, the worst cells by id and the
held nodes; the report of a mesh alone (``hepsmooth quality --report``) has the before
half.
"""

from __future__ import annotations

import base64
import os
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

from ..mesh.model import Mesh
from ..mesh.results import CellQuality, MeshInfo, TypeStats
from .extras import require_plot

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
th { background: #f0f0f0; } td.name, th.name { text-align: left; }
td.bad { color: #b00; font-weight: bold; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
figure { display: inline-block; margin: 0.4em; vertical-align: top; }
figcaption { font-size: 0.9em; color: #555; text-align: center; }
img { max-width: 100%; height: auto; border: 1px solid #ddd; }
"""


def write_report(
    path: str | os.PathLike[str],
    mesh: Mesh,
    smoothed: Mesh | None = None,
    info: MeshInfo | None = None,
    *,
    source: str | None = None,
    output: str | None = None,
    worst: int = 10,
    clip: str = "x",
    size: tuple[int, int] = (560, 420),
    bins: int = 20,
    summary: dict | None = None,
    metrics: dict | None = None,
) -> Path:
    """Write the HTML report of ``mesh`` (before) and, with ``smoothed`` and ``info`` (from
    ``smooth_mesh(..., return_info=True)``), of the smoothing run, atomically to ``path``.

    ``source`` / ``output``: file names shown in the report; ``worst``: how many of the
    worst cells to list; ``clip``: the axis of the renders' cut through the middle of the
    mesh; ``size``: render size in pixels; ``bins``: histogram bins over 0..1;
    ``summary``: the mesh's :func:`~hepsmooth.mesh.summary.quality_summary`, whose energy
    columns and watertight/volume check the report then shows too, and its solver metrics
    and requirements when it has them (``hepsmooth quality --metric/--require``);
    ``metrics``: of a smoothing run, ``{"before", "after", "requirements"}`` (the
    ``"metrics"`` of :func:`~hepsmooth.mesh.summary.metric_summary` of ``mesh`` and
    ``smoothed``, and its ``"requirements"`` of ``smoothed``). Needs the
    ``[plot]`` extra (matplotlib and pyvista). Returns the path.
    """
    from ..io.atomic import atomic_output

    if (smoothed is None) != (info is None):
        raise ValueError("write_report needs both smoothed and info, or neither")
    require_plot("the HTML report")
    text = report_html(
        mesh, smoothed, info, source=source, output=output, worst=worst, clip=clip, size=size,
        bins=bins, summary=summary, metrics=metrics,
    )  # fmt: skip
    path = Path(path)
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def report_html(
    mesh: Mesh,
    smoothed: Mesh | None = None,
    info: MeshInfo | None = None,
    *,
    source: str | None = None,
    output: str | None = None,
    worst: int = 10,
    clip: str = "x",
    size: tuple[int, int] = (560, 420),
    bins: int = 20,
    summary: dict | None = None,
    metrics: dict | None = None,
) -> str:
    """:func:`write_report`'s HTML as a string (``summary``: the mesh's
    :func:`~hepsmooth.mesh.summary.quality_summary`, for its energy columns and the
    watertight/volume check, as ``hepsmooth quality`` prints them, and its metrics;
    ``metrics``: a smoothing run's metrics before/after, see :func:`write_report`)."""
    from ..mesh.quality import cell_quality
    from . import plots
    from .render import parse_clip, png_bytes, render_image

    before = cell_quality(mesh, energy=False)
    after = None if smoothed is None else cell_quality(smoothed, energy=False)
    name = escape(source or "mesh")
    heading = f"hepsmooth report: {name}"
    if info is not None:
        heading += f" smoothed with {escape(info.method)}"
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{heading}</title><style>{STYLE}</style></head><body>",
        f"<h1>{heading}</h1>",
        _summary(mesh, info, source, output),
        '<section id="table"><h2>Quality per cell type</h2>',
        _stats_table(info.before if info else _stats(before), info.after if info else None),
    ]
    if info is not None:
        parts.append(f"<pre>{escape(info.table())}</pre>")
    if summary is not None:
        parts.append(_energy_and_conformity(summary))
    parts.append("</section>")

    if metrics is None and summary is not None and "metrics" in summary:
        metrics = {"before": summary["metrics"], "after": None,
                   "requirements": summary.get("requirements", [])}  # fmt: skip
    if metrics is not None:
        parts.append(metrics_html(metrics["before"], metrics["after"], metrics["requirements"]))

    parts.append('<section id="histograms"><h2>Quality histograms</h2>')
    caption = "before (filled) and after (outline), same bins" if after else "normalised quality"
    parts.append(_figure(plots.histograms(before, after, bins), "quality histograms", caption))
    parts.append("</section>")

    if info is not None and len(info.history.mean) > 1:
        parts.append('<section id="convergence"><h2>Convergence</h2>')
        parts.append(
            _figure(
                plots.convergence(info.history),
                "convergence history",
                "mean and minimum normalised quality after each iteration / sequential cycle",
            )
        )
        parts.append("</section>")

    parts.append('<section id="renders"><h2>Cells, clipped through the middle</h2>')
    axis, value = parse_clip(clip)
    image, pic = render_image(mesh, clip=(axis, value), size=size, label="before")
    parts.append(_figure(png_bytes(image), "render before", _render_caption("before", pic)))
    if smoothed is not None:
        image, pic2 = render_image(smoothed, clip=pic.clip, size=size, label="after")
        parts.append(_figure(png_bytes(image), "render after", _render_caption("after", pic2)))
    parts.append("</section>")

    if info is not None and info.untangle.ran:
        parts.append('<section id="untangling"><h2>Untangling</h2>')
        parts.append(_untangling(mesh, info, after, worst))
        parts.append("</section>")

    parts.append('<section id="worst"><h2>Worst cells</h2>')
    parts.append(_worst_tables(mesh, before, after, worst))
    parts.append("</section>")

    if info is not None:
        parts.append('<section id="held"><h2>Held nodes and run</h2>')
        parts.append(_held(info))
        parts.append("</section>")
    parts.append(f"<p><small>{escape(_version())}</small></p></body></html>")
    return "\n".join(parts) + "\n"


def _energy_and_conformity(summary: dict) -> str:
    """The energy per cell type and the watertight/volume check of a quality summary."""
    rows = "".join(
        f'<tr><td class="name">{escape(name)}</td><td>{_num(t["energy_min"])}</td>'
        f"<td>{_num(t['energy_mean'])}</td><td>{_num(t['energy_max'])}</td></tr>"
        for name, t in summary["types"].items()
    )
    out = ('<h3>Energy</h3><table><tr><th class="name">cell type</th><th>e min</th>'
           f"<th>e mean</th><th>e max</th></tr>{rows}</table>"
           "<p>e: BDAMe / decomposition energy (0 = ideal).</p>")  # fmt: skip
    c = summary.get("conformity")
    if c is not None:
        verdict = "conforming" if c["conforming"] else "GAPS OR OVERLAPS"
        out += (
            f"<p>Boundary surface watertight: {c['watertight']}; enclosed volume "
            f"{c['surface_volume']:.6g}, sum of cell volumes {c['cell_volume']:.6g} "
            f"(relative difference {c['relative_difference']:.1e}: {verdict}).</p>"
        )
    return out


def _metric_value(x: float | None) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x + 0.0:.4g}"


def metrics_html(before: dict, after: dict | None = None, requirements: list | None = None) -> str:
    """The solver-metrics section: per metric (``before``/``after``: the ``"metrics"`` of
    :func:`~hepsmooth.mesh.summary.metric_summary`) a table per cell type, min / mean / max
    (before and after a smoothing run), "not defined" where the metric does not apply, the
    histograms of a mesh alone; then the requirements' results, failing cells by id."""
    out = ['<section id="metrics"><h2>Solver metrics</h2>']
    stats = ("min", "mean", "max")
    for name, m in before.items():
        unit = f" [{escape(m['unit'])}]" if m["unit"] else ""
        ideal = "" if m["ideal"] is None else f", ideal {_metric_value(m['ideal'])}"
        out.append(f'<h3 id="metric-{escape(name)}">{escape(name)}: {escape(m["title"])}{unit}'
                   f" ({escape(m['better'])} is better{ideal})</h3>")  # fmt: skip
        whens = ("before", "after") if after is not None else (None,)
        head = '<tr><th class="name">cell type</th><th>cells</th>'
        for when in whens:
            label = "" if when is None else f"{when}: "
            head += f"<th>{label}defined</th>" + "".join(f"<th>{label}{k}</th>" for k in stats)
        rows = []
        for t, b in m["types"].items():
            row = f'<td class="name">{escape(t)}</td><td>{b["cells"]}</td>'
            for s in (b,) if after is None else (b, after[name]["types"][t]):
                if not s["count"]:
                    row += f'<td>0</td><td colspan="{len(stats)}">not defined</td>'
                    continue
                row += f"<td>{s['count']}</td>" + "".join(
                    f"<td>{_metric_value(s[k])}</td>" for k in stats
                )
            rows.append(f"<tr>{row}</tr>")
        out.append(f'<table class="metric">{head}</tr>{"".join(rows)}</table>')
        if after is None:
            out += [_bins_html(name, t, s["histogram"]) for t, s in m["types"].items()
                    if s["histogram"] is not None]  # fmt: skip
    if requirements:
        out.append(_requirements_html(requirements, smoothed=after is not None))
    out.append("</section>")
    return "\n".join(out)


def _bins_html(name: str, cell_type: str, h: dict) -> str:
    """A histogram as a table of bins with bars (no picture: any range and unit)."""
    edges, counts = h["edges"], h["counts"]
    peak = max(max(counts, default=0), 1)
    rows = "".join(
        f"<tr><td>[{_metric_value(a)}, {_metric_value(b)}{']' if i == len(counts) - 1 else ')'}"
        f'</td><td>{c}</td><td class="name"><span style="display:inline-block;height:0.8em;'
        f'background:#4a7ab0;width:{round(200 * c / peak)}px"></span></td></tr>'
        for i, (c, a, b) in enumerate(zip(counts, edges[:-1], edges[1:], strict=True))
    )
    return (f'<table class="histogram"><caption>{escape(name)}, {escape(cell_type)}</caption>'
            f"<tr><th>bin</th><th>cells</th><th></th></tr>{rows}</table>")  # fmt: skip


def _requirements_html(results: list, smoothed: bool) -> str:
    head = (
        '<tr><th class="name">requirement</th><th>result</th><th>failing cells</th>'
        '<th>worst</th><th>at cell</th><th class="name">first failing cells</th></tr>'
    )
    rows = []
    for r in results:
        verdict = "holds" if r["ok"] else "FAILS"
        bad = "" if r["ok"] else ' class="bad"'
        cell = "–" if r["worst_cell"] is None else str(r["worst_cell"])
        rows.append(
            f'<tr><td class="name">{escape(r["requirement"])}</td><td{bad}>{verdict}</td>'
            f"<td>{r['failing']} of {r['defined']}</td><td>{_metric_value(r['worst'])}</td>"
            f'<td>{cell}</td><td class="name">{", ".join(map(str, r["cells"]))}</td></tr>'
        )
    title = "Requirements on the smoothed mesh" if smoothed else "Requirements"
    return (f'<h3 id="requirements">{title}</h3><table class="requirements">{head}'
            f"{''.join(rows)}</table><p>Cell ids: the index in the file.</p>")  # fmt: skip


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"written by hepsmooth {version('hepsmooth')}"
    except PackageNotFoundError:
        return "written by hepsmooth"


def data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _figure(png: bytes, alt: str, caption: str) -> str:
    return (
        f'<figure><img alt="{escape(alt)}" src="{data_uri(png)}">'
        f"<figcaption>{escape(caption)}</figcaption></figure>"
    )


def _render_caption(when: str, pic) -> str:
    axis, value = pic.clip
    text = f"{when}: {pic.cells} cells on the low side of {axis} = {value:.4g} or cut by it"
    if pic.invalid:
        text += f"; {pic.invalid} invalid (magenta)"
    return text


def _stats(per_type: dict[str, CellQuality]) -> dict[str, TypeStats]:
    out = {name: c.stats() for name, c in per_type.items()}
    if per_type:
        q = np.concatenate([c.quality for c in per_type.values()])
        v = np.concatenate([c.valid for c in per_type.values()])
        out["all"] = TypeStats.of(q, v)
    return out


def _num(x: float, digits: int = 4) -> str:
    return "–" if not np.isfinite(x) else f"{x:.{digits}f}"


def _stats_table(before: dict[str, TypeStats], after: dict[str, TypeStats] | None) -> str:
    cols = ("invalid", "min", "mean", "max")
    head = '<tr><th class="name" rowspan="2">cell type</th><th rowspan="2">count</th>'
    head += f'<th colspan="4">{"before" if after else "quality"}</th>'
    head += '<th colspan="4">after</th></tr>' if after else "</tr>"
    head += "<tr>" + "".join(f"<th>{c}</th>" for c in cols) * (2 if after else 1) + "</tr>"
    rows = []
    for name, b in before.items():
        cells = [f'<td class="name">{escape(name)}</td><td>{b.count}</td>']
        for s in (b, after[name]) if after else (b,):
            bad = ' class="bad"' if s.invalid else ""
            cells.append(
                f"<td{bad}>{s.invalid}</td><td>{_num(s.min, 3)}</td><td>{_num(s.mean)}</td>"
                f"<td>{_num(s.max, 3)}</td>"
            )
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return f'<table class="stats">{head}{"".join(rows)}</table>'


def _summary(mesh: Mesh, info: MeshInfo | None, source: str | None, output: str | None) -> str:
    types = ", ".join(f"{escape(t)} {len(mesh.cell_indices(t))}" for t in mesh.cell_types)
    rows = [("mesh", escape(source or "(in memory)")), ("points", str(mesh.num_points)),
            ("cells", f"{mesh.num_cells} ({types})")]  # fmt: skip
    if info is not None:
        steps = f"{info.iterations} iterations"
        if info.sequential_steps:
            steps += f", {info.sequential_steps} sequential steps"
        rows += [
            ("output", escape(output or "(in memory)")),
            ("method", escape(info.method)),
            ("run", f"{steps}, {info.seconds:.2f} s, "
                    + ("converged" if info.converged else "stopped at the iteration limit")),
        ]  # fmt: skip
    body = "".join(f'<tr><th class="name">{k}</th><td class="name">{v}</td></tr>' for k, v in rows)
    return f'<table class="summary">{body}</table>'


def _cell_types(per_type: dict[str, CellQuality], n: int) -> np.ndarray:
    names = np.full(n, "", dtype=object)
    for name, c in per_type.items():
        names[c.cells] = name
    return names


def _flat(per_type: dict[str, CellQuality], n: int) -> tuple[np.ndarray, np.ndarray]:
    q = np.full(n, np.nan)
    v = np.ones(n, dtype=bool)
    for c in per_type.values():
        q[c.cells] = c.quality
        v[c.cells] = c.valid
    return q, v


def worst_cells(per_type: dict[str, CellQuality], n: int, k: int) -> np.ndarray:
    """Global ids of the ``k`` worst measured cells: invalid first, then lowest quality."""
    q, v = _flat(per_type, n)
    measured = np.flatnonzero(np.isfinite(q))
    return measured[np.lexsort((q[measured], v[measured]))][:k]


def _worst_tables(
    mesh: Mesh, before: dict[str, CellQuality], after: dict[str, CellQuality] | None, k: int
) -> str:
    n = mesh.num_cells
    names = _cell_types(before, n)
    qb, vb = _flat(before, n)
    qa, va = _flat(after, n) if after is not None else (None, None)

    def table(ids: np.ndarray, caption: str) -> str:
        head = '<tr><th>cell id</th><th class="name">type</th>'
        if after is None:
            head += "<th>quality</th><th>valid</th></tr>"
        else:
            head += "<th>before</th><th>valid before</th><th>after</th><th>valid after</th></tr>"
        rows = []
        for c in ids:
            row = f'<td>{c}</td><td class="name">{escape(names[c])}</td><td>{_num(qb[c])}</td>'
            row += f"<td>{'yes' if vb[c] else '<b>no</b>'}</td>"
            if after is not None:
                row += f"<td>{_num(qa[c])}</td><td>{'yes' if va[c] else '<b>no</b>'}</td>"
            rows.append(f"<tr>{row}</tr>")
        return f'<p>{escape(caption)}</p><table class="worst">{head}{"".join(rows)}</table>'

    when = "before smoothing" if after is not None else "of the mesh"
    out = [table(worst_cells(before, n, k), f"The {k} worst cells {when} (ids: cell index in "
                 "the file, invalid cells first):")]  # fmt: skip
    if after is not None:
        out.append(table(worst_cells(after, n, k), f"The {k} worst cells after smoothing:"))
    return "\n".join(out)


def _untangling(mesh: Mesh, info: MeshInfo, after: dict | None, k: int) -> str:
    """Invalid cells per type before, after untangling and after smoothing, and the cells
    that were invalid at the start (docs/spec.md §4.8)."""
    u = info.untangle
    rows = "".join(
        f'<tr><th class="name">{escape(name)}</th><td>{info.before[name].invalid}</td>'
        f"<td>{u.invalid_by_type.get(name, 0)}</td><td>{info.after[name].invalid}</td></tr>"
        for name in info.before
        if name != "all"
    )
    head = ('<tr><th class="name">cell type</th><th>invalid at the start</th>'
            "<th>after untangling</th><th>after smoothing</th></tr>")  # fmt: skip
    text = (
        f"<p>{u.invalid_before} invalid cells at the start, {u.invalid_after} after "
        f"untangling ({u.rounds} rounds, {u.kicks} GETMe kicks, {u.moved_nodes} nodes moved, "
        f"{u.seconds:.2f} s).</p>"
        f'<table class="untangling">{head}{rows}</table>'
    )
    if after is None or not len(u.cells):
        return text
    names = _cell_types(after, mesh.num_cells)
    q, valid = _flat(after, mesh.num_cells)
    shown = u.cells[:k]
    cells = "".join(
        f'<tr><td>{c}</td><td class="name">{escape(names[c])}</td><td>{_num(q[c])}</td>'
        f"<td>{'yes' if valid[c] else '<b>no</b>'}</td></tr>"
        for c in shown
    )
    more = f" (the first {len(shown)} of {len(u.cells)})" if len(u.cells) > len(shown) else ""
    return text + (
        f"<p>The cells that were invalid at the start{more}, after smoothing:</p>"
        '<table class="worst"><tr><th>cell id</th><th class="name">type</th>'
        f"<th>quality</th><th>valid</th></tr>{cells}</table>"
    )


def _held(info: MeshInfo) -> str:
    rows = [(reason, str(n)) for reason, n in info.held.items()]
    rows += [("fixed nodes (total)", str(info.fixed_nodes)),
             ("node resets (invalid-cell reset)", str(info.reset_nodes))]  # fmt: skip
    if info.reoriented_cells:
        rows.append(("reoriented cells", str(info.reoriented_cells)))
    rows.append(("regions", escape(info.region_array) if info.region_array else "one region"))
    if info.slid_nodes:
        rows.append(("sliding nodes", f"{info.slid_nodes}, moved up to {info.max_slide:.3g}"))
    if info.volume_change is not None:
        rows.append(("volume change", f"{100 * info.volume_change:+.3f} %"))
        rows.append(("boundary moved up to", f"{info.boundary_displacement:.3g}"))
    body = "".join(f'<tr><th class="name">{k}</th><td>{v}</td></tr>' for k, v in rows)
    params = "".join(
        f'<tr><th class="name">{escape(str(k))}</th><td>{escape(str(v))}</td></tr>'
        for k, v in info.parameters.items()
    )
    return (
        "<p>Held nodes by reason (a node counts for its first reason):</p>"
        f'<table class="held">{body}</table>'
        f'<p>Parameters:</p><table class="parameters">{params}</table>'
    )


def write_batch_report(
    path: str | os.PathLike[str],
    before: np.ndarray,
    after: np.ndarray,
    history: Any,
    *,
    method: str,
    sigma: float,
    source: str | None = None,
    output: str | None = None,
    bins: int = 20,
) -> Path:
    """The HTML report of ``hepsmooth transform``: an element batch ``(N, n+1, 3)`` before
    and after ``history.step[-1]`` steps of ``method``.

    Mean ratio (paper §4.3, unnormalised) and BDAMe energy statistics before/after, the
    mean ratio histograms on the same axes and their mean and minimum after every step
    (``history``: a :class:`~hepsmooth.mesh.results.MeshHistory` of the mean ratio).
    """
    from ..elements.quality import energy, mean_ratio, valid
    from ..io.atomic import atomic_output
    from . import plots

    require_plot("the HTML report")

    def per_batch(X: np.ndarray) -> dict[str, CellQuality]:
        q = np.asarray(mean_ratio(X), dtype=np.float64).reshape(-1)
        ok = np.asarray(valid(X)).reshape(-1)
        return {f"{X.shape[1] - 1}-gonal pyramid": CellQuality(q, ok, None, np.arange(len(q)))}

    def row(label: str, X: np.ndarray) -> str:
        q, e = np.asarray(mean_ratio(X)), np.asarray(energy(X))
        cells = [f"{x:.4f}" for x in (q.min(), q.mean(), q.max(), e.min(), e.mean(), e.max())]
        tds = "".join(f"<td>{c}</td>" for c in cells)
        return f'<tr><td class="name">{label}</td>{tds}</tr>'

    title = f"hepsmooth transform report: {escape(source or 'batch')}"
    steps = history.step[-1] if history.step else 0
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{title}</title><style>{STYLE}</style></head><body>",
        f"<h1>{title}</h1>",
        f"<p>{len(before)} elements of {before.shape[1]} nodes, {steps} step(s) of "
        f"{escape(method)}, σ = {sigma:g}"
        + (f"; written to {escape(output)}" if output else "")
        + "</p>",
        '<section id="table"><h2>Mean ratio and energy</h2><table>',
        "<tr><th class='name'></th><th>q min</th><th>q mean</th><th>q max</th>"
        "<th>e min</th><th>e mean</th><th>e max</th></tr>",
        row("before", before),
        row("after", after),
        "</table><p>q: mean ratio (1 = regular tet; the best heptahedron 0.8618);"
        " e: BDAMe energy (lower is better).</p></section>",
        '<section id="histograms"><h2>Mean ratio histograms</h2>',
        _figure(plots.histograms(per_batch(before), per_batch(after), bins), "histograms",
                "before (filled) and after (outline), same bins"),
        "</section>",
    ]  # fmt: skip
    if len(history.mean) > 1:
        parts += [
            '<section id="convergence"><h2>Steps</h2>',
            _figure(plots.convergence(history), "steps", "mean and minimum mean ratio per step"),
            "</section>",
        ]
    parts.append(f"<p><small>{escape(_version())}</small></p></body></html>")
    path = Path(path)
    with atomic_output(path) as tmp:
        tmp.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return path
