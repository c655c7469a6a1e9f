"""The reports of a comparison (``shoal compare``) and of a sweep (``shoal sweep``): plotly figures as data.

Each page carries a list of plotly figures (``{"id", "data", "layout"}``) whose trace fields may name an
array (``{"$a": key}``) sent as base64 (:func:`shoal.report.page._b64`); ``charts.js`` (beside this
module) decodes them and draws every figure. plotly.js is inlined as in a run's report, so the page opens
with the network off.

- A comparison (:func:`comparison_payload`): the metrics table of ``compare.csv`` and each of its metrics
  as bars side by side; the runs' traces overlaid, one colour per run (controller or strategy): largest
  tracking error, formation error over the edges, force and moment over the fleet against time, and the
  trajectories seen from above.
- A sweep (:mod:`shoal.report.sweep`).
"""

from __future__ import annotations

import datetime as _dt
import html
from functools import lru_cache
from pathlib import Path

import numpy as np

from shoal.report.data import _Arrays, evenly_spaced, every_kth

#: Colours of the variants (plotly's default cycle), in the order of the comparison's columns.
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
           "#17becf")
#: Most samples of one trace curve; a longer run's curves go through their envelope (first, last, smallest
#: and largest sample of each of TRACE_POINTS / 4 time bins).
TRACE_POINTS = 4000
#: Most points of one vehicle's trajectory seen from above (every k-th sample).
PATH_POINTS = 1500
#: Most vehicles of one run whose trajectories are drawn (evenly spaced in index order).
PATH_VEHICLES = 20
#: Columns of a grid of small plots (the metrics' bars, a sweep's panels).
GRID_COLUMNS = 3


@lru_cache(maxsize=1)
def _charts_js() -> str:
    return Path(__file__).with_name("charts.js").read_text(encoding="utf-8")


def ref(arrays: _Arrays, values, dtype="<f4") -> dict:
    """A trace field that names ``values`` (sent as base64)."""
    return {"$a": arrays.add(values, dtype)}


def wrap_label(text: str, width: int = 42) -> str:
    """``text`` broken into lines of about ``width`` characters (``<br>``), at spaces."""
    lines, line = [], ""
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    return "<br>".join([*lines, line] if line else lines)


def grid_layout(titles: list[str], *, cell_height: int = 260, columns: int = GRID_COLUMNS, title: str = "") -> tuple:
    """A layout of ``len(titles)`` small plots in a grid, each titled above; returns ``(layout, axes)`` with
    ``axes[k] = (xaxis, yaxis)`` names of plot ``k`` for its traces (``"x2"``, ``"y2"``)."""
    n = max(len(titles), 1)
    cols = min(columns, n)
    rows = -(-n // cols)
    gx, gy = 0.08, 0.5 / rows if rows > 1 else 0.0
    w = (1 - gx * (cols - 1)) / cols
    h = (1 - gy * (rows - 1)) / rows
    layout = {"title": {"text": title}, "height": cell_height * rows + 120, "showlegend": False,
              "margin": {"l": 60, "r": 20, "t": 110, "b": 60}, "annotations": []}
    axes = []
    for k, text in enumerate(titles):
        r, c = divmod(k, cols)
        x0, top = c * (w + gx), 1 - r * (h + gy)
        suffix = "" if k == 0 else str(k + 1)
        layout[f"xaxis{suffix}"] = {"domain": [x0, x0 + w], "anchor": f"y{suffix}", "automargin": True}
        layout[f"yaxis{suffix}"] = {"domain": [top - h, top], "anchor": f"x{suffix}", "automargin": True}
        layout["annotations"].append({"text": wrap_label(text), "x": x0 + w / 2, "y": top, "xref": "paper",
                                      "yref": "paper", "xanchor": "center", "yanchor": "bottom",
                                      "showarrow": False, "font": {"size": 11}})
        axes.append((f"x{suffix}", f"y{suffix}"))
    return layout, axes


def decimated(time: np.ndarray, values: np.ndarray, most: int = TRACE_POINTS) -> np.ndarray:
    """Indices of the samples of the curve ``(time, values)`` to draw: all of them if at most ``most``,
    else its envelope over ``most // 4`` bins (:func:`shoal.plots.paper.envelope_indices`)."""
    from shoal.plots.paper import envelope_indices

    if time.size <= most:
        return np.arange(time.size)
    return envelope_indices(time, values, max(most // 4, 16))


# --- a comparison ---------------------------------------------------------------------------------------


def cell_value(cell: str) -> float | None:
    """A cell of ``compare.csv`` as a number (None for "-", "never" or text)."""
    try:
        value = float(cell)
    except ValueError:
        return None
    return value if np.isfinite(value) else None


def comparison_traces(ds) -> dict[str, np.ndarray]:
    """A run's traces as the comparison draws them, before the floor: ``{"time", "error", "formation",
    "force", "moment"}`` (``formation`` absent without edges)."""
    from shoal.metrics import edge_pairs, formation_error, position_error

    tau = np.asarray(ds["tau"].values)
    out = {
        "time": np.asarray(ds["time"].values, dtype=float),
        "error": np.max(position_error(ds), axis=1),
        "force": np.max(np.linalg.norm(tau[..., :3], axis=-1), axis=1),
        "moment": np.max(np.linalg.norm(tau[..., 3:], axis=-1), axis=1),
    }
    if edge_pairs(ds):
        out["formation"] = np.asarray(formation_error(ds)[1], dtype=float)
    return out


#: The rows of the traces figure: (key of :func:`comparison_traces`, y label).
TRACE_ROWS = (
    ("error", "tracking error, largest over the fleet (m)"),
    ("formation", "formation error over the edges, largest (m)"),
    ("force", "||(X, Y, Z)||, largest over the fleet (N)"),
    ("moment", "||(K, M, N)||, largest over the fleet (N m)"),
)


def comparison_payload(rows: list[list[str]], results: list, labels: list[str]) -> dict:
    """The payload of a comparison's report from its table (``compare.csv``'s rows, header first) and the
    runs' Results in the table's column order. Returns ``{"figures", "arrays", "notes"}``."""
    from shoal.plots.compare import TRACE_FLOOR

    arrays = _Arrays()
    notes: list[str] = []
    colour = {label: COLOURS[k % len(COLOURS)] for k, label in enumerate(labels)}
    figures = []

    # each metric side by side
    metric_rows = [r for r in rows[1:] if any(cell_value(c) is not None for c in r[1:])]
    layout, axes = grid_layout([r[0] for r in metric_rows], cell_height=220,
                               title="Each metric, one bar per run (compare.csv)")
    data = []
    for row, (xa, ya) in zip(metric_rows, axes, strict=True):
        values = [cell_value(c) for c in row[1:]]
        data.append({"type": "bar", "x": labels, "y": values, "xaxis": xa, "yaxis": ya, "name": row[0],
                     "marker": {"color": [colour[label] for label in labels]},
                     "hovertemplate": "%{x}: %{y:.4g}<extra>" + html.escape(row[0]) + "</extra>"})
    for xa, _ in axes:
        layout["xaxis" + xa[1:]]["showticklabels"] = len(labels) <= 6
    figures.append({"id": "fig-metrics", "title": "metrics", "data": data, "layout": layout})

    # the traces overlaid
    traces = [comparison_traces(ds) for ds in results]
    n_rows = len(TRACE_ROWS)
    gap = 0.05
    h = (1 - gap * (n_rows - 1)) / n_rows
    layout = {"title": {"text": f"Traces, one colour per run; log axes, values below {TRACE_FLOOR:g} drawn at it"},
              "height": 230 * n_rows + 150, "hovermode": "closest", "margin": {"l": 90, "r": 20, "t": 70, "b": 50},
              "legend": {"orientation": "h", "x": 0, "y": -0.06}}
    data = []
    decimated_any = False
    for r, (key, ylabel) in enumerate(TRACE_ROWS):
        suffix = "" if r == 0 else str(r + 1)
        top = 1 - r * (h + gap)
        layout[f"yaxis{suffix}"] = {"title": {"text": wrap_label(ylabel, 28)}, "type": "log",
                                    "domain": [top - h, top], "anchor": "x"}
        for label, tr in zip(labels, traces, strict=True):
            if key not in tr:
                continue
            values = np.maximum(tr[key], TRACE_FLOOR)
            idx = decimated(tr["time"], values)
            decimated_any |= idx.size < tr["time"].size
            data.append({"type": "scatter", "mode": "lines", "name": label, "legendgroup": label,
                         "showlegend": r == 0, "x": ref(arrays, tr["time"][idx], "<f8"),
                         "y": ref(arrays, values[idx]), "xaxis": "x", "yaxis": f"y{suffix}",
                         "line": {"color": colour[label], "width": 1.3}, "meta": f"{key}:{label}"})
    layout["xaxis"] = {"title": {"text": "time (s)"}, "anchor": f"y{n_rows}", "showspikes": True}
    missing = [label for label, tr in zip(labels, traces, strict=True) if "formation" not in tr]
    if missing:
        notes.append(f"No formation error for {', '.join(missing)}: no formation edges.")
    if decimated_any:
        notes.append(
            f"Traces: each curve longer than {TRACE_POINTS} samples through its envelope: the first, last, "
            f"smallest and largest sample of each of {TRACE_POINTS // 4} equal time bins."
        )
    figures.append({"id": "fig-traces", "title": "traces", "data": data, "layout": layout})

    # the trajectories seen from above
    data = []
    for label, ds in zip(labels, results, strict=True):
        eta = np.asarray(ds["eta"].values)
        n_t, n = eta.shape[:2]
        frames = every_kth(n_t, PATH_POINTS)
        drawn = evenly_spaced(n, PATH_VEHICLES)
        if frames.size < n_t or drawn.size < n:
            notes.append(f"Trajectories of {label}: {drawn.size} of its {n} vehicles, {frames.size} of its {n_t} "
                         "samples (every k-th and the last).")
        for j, v in enumerate(drawn):
            data.append({"type": "scatter", "mode": "lines", "name": label, "legendgroup": label,
                         "showlegend": j == 0, "x": ref(arrays, eta[frames, v, 1]), "y": ref(arrays, eta[frames, v, 0]),
                         "line": {"color": colour[label], "width": 1.2}})
    layout = {"title": {"text": "Trajectories seen from above, one colour per run"}, "height": 620,
              "xaxis": {"title": {"text": "y, east (m)"}}, "legend": {"orientation": "h"},
              "yaxis": {"title": {"text": "x, north (m)"}, "scaleanchor": "x", "scaleratio": 1}}
    figures.append({"id": "fig-paths", "title": "trajectories", "data": data, "layout": layout})
    return {"figures": figures, "arrays": arrays.values, "notes": notes}


def chart_page(*, title: str, meta: str, sections: str, payload: dict) -> str:
    """The HTML of a chart report: ``sections`` (HTML) above the figures; ``payload`` from a ``*_payload``."""
    import shoal
    from shoal.report.page import _b64, _json_for_script, page_head, plotly_js

    version = getattr(shoal, "__version__", "unknown")
    e = html.escape
    block = {"figures": [{"id": f["id"], "data": f["data"], "layout": f["layout"]} for f in payload["figures"]],
             "arrays": {k: _b64(v) for k, v in payload["arrays"].items()}, "title": title}
    divs = "\n".join(f'<section class="figure"><div id="{f["id"]}" class="plot" data-figure="{e(f["title"])}"></div>'
                     "</section>" for f in payload["figures"])
    notes = payload["notes"] or ["None: every run and every logged sample is drawn."]
    return page_head(title, version) + f"""
<p class="meta" id="provenance">Shoal {e(version)} · {meta}</p>
<h2>Decimation</h2>
<ul id="decimation">{"".join(f"<li>{e(n)}</li>" for n in notes)}</ul>
{sections}
<h2>Figures</h2>
{divs}
<script>{plotly_js()}</script>
<script type="application/json" id="shoal-data">{_json_for_script(block)}</script>
<script>{_charts_js()}</script>
</body>
</html>
"""


def table_html(rows: list[list[str]], table_id: str) -> str:
    """``rows`` (header first) as an HTML table."""
    e = html.escape
    head = "".join(f"<th>{e(c)}</th>" for c in rows[0])
    body = "\n".join("<tr><th>" + e(r[0]) + "</th>" + "".join(f"<td>{e(c)}</td>" for c in r[1:]) + "</tr>"
                     for r in rows[1:])
    return f'<table id="{table_id}"><thead><tr>{head}</tr></thead><tbody>\n{body}\n</tbody></table>'


def render_comparison(rows: list[list[str]], results: list, labels: list[str], scenarios: list[str], *,
                      run_date: _dt.datetime | None = None) -> str:
    """The report of a comparison as HTML text: its table (``compare.csv``'s rows), the runs' Results and
    scenario texts, in the table's column order."""
    from shoal.report.page import _date

    payload = comparison_payload(rows, results, labels)
    e = html.escape
    details = "\n".join(f'<details><summary>{e(label)}</summary><pre class="scenario">{e(text)}</pre></details>'
                        for label, text in zip(labels, scenarios, strict=True))
    sections = (
        f"<h2>Metrics</h2>\n{table_html(rows, 'metrics')}\n<h2>Scenarios</h2>\n{details}"
    )
    meta = f"comparison of {e(_date(run_date))} · {len(labels)} runs: {e(', '.join(labels))}"
    return chart_page(title="comparison of " + ", ".join(labels), meta=meta, sections=sections, payload=payload)
