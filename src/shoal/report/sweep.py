"""The report of a sweep (``shoal sweep``), from its results table (``results.parquet``) alone.

The page draws the fleet-level metrics that vary over the finished runs (status ``ok``; at most
:data:`shoal.sweep.report.MAX_PANELS`, as ``OUT/report/``'s figures):

- each metric against each swept key (:func:`shoal.sweep.report.swept_axes`: a list value split into the
  entries that vary, ``key[i]``): a box plot per value, every run drawn beside it, where the key takes at
  most :data:`BOX_VALUES` values and one of them is run more than once (a grid, or a Monte Carlo at each
  design point); a scatter otherwise (sampled values). Text and other values are categories;
- each metric's distribution over the finished runs (a histogram);
- the runs by status, and per metric its count, mean, minimum, median and maximum.

The swept keys are the table's columns between the base columns (:data:`shoal.sweep.batch.BASE_COLUMNS`)
and the metrics (``metric.*``), as :func:`shoal.sweep.store.to_table` writes them.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
from pathlib import Path

import numpy as np

from shoal.errors import ParameterError
from shoal.report.charts import chart_page, grid_layout, ref, table_html
from shoal.report.data import _Arrays

#: Most values of a swept key drawn as one box each (more: a scatter).
BOX_VALUES = 12


def swept_keys(table) -> list[str]:
    """The swept keys of a results table: its columns that are neither base columns nor metrics."""
    from shoal.sweep.batch import BASE_COLUMNS, METRIC_PREFIX

    return [c for c in table.column_names if c not in BASE_COLUMNS and not c.startswith(METRIC_PREFIX)]


def read_sweep(folder) -> tuple:
    """``(table, swept keys, name, sweep file text, date)`` of a ``shoal sweep`` output folder; the date is
    when ``results.parquet`` was written. Raises :class:`~shoal.errors.ParameterError` naming the problem."""
    import tomllib

    import pyarrow.parquet as pq

    from shoal.report.page import SWEEP_TABLE

    folder = Path(folder)
    path = folder / SWEEP_TABLE
    try:
        table = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001 - whatever pyarrow says: it cannot be read
        raise ParameterError(f"cannot read {path}: {exc.__class__.__name__}: {exc}") from None
    missing = [c for c in ("run_id", "status") if c not in table.column_names]
    if missing:
        raise ParameterError(f"{path} has no column {', '.join(missing)}: not a table of `shoal sweep`; run it again")
    text, name = "", folder.name
    try:
        text = (folder / "sweep.toml").read_text(encoding="utf-8")
        given = tomllib.loads(text).get("name")
        name = given if isinstance(given, str) and given else name
    except (OSError, ValueError):
        pass
    when = _dt.datetime.fromtimestamp(path.stat().st_mtime, _dt.UTC)
    return table, swept_keys(table), name, text, when


def _short(name: str) -> str:
    from shoal.sweep.batch import METRIC_PREFIX

    return name.removeprefix(METRIC_PREFIX)


def _numbers(values) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values], dtype=float)


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def sweep_payload(table, keys: list[str]) -> dict:
    """The payload of a sweep's report (``{"figures", "arrays", "notes"}``, as
    :func:`shoal.report.charts.comparison_payload`'s); figure ``fig-vs-<k>`` is the ``k``-th swept axis."""
    from shoal.sweep.report import MAX_PANELS, fleet_metrics, swept_axes

    arrays = _Arrays()
    notes: list[str] = []
    statuses = table.column("status").to_pylist()
    ok = np.array([s == "ok" for s in statuses], dtype=bool)
    every = fleet_metrics(table)
    metrics = every[:MAX_PANELS]
    if len(every) > len(metrics):
        notes.append(f"The first {len(metrics)} of the {len(every)} metrics that vary are drawn.")
    if ok.sum() < len(statuses):
        notes.append(f"{int(ok.sum())} of the {len(statuses)} runs finished (status ok); only they are drawn.")
    values = {m: _numbers(table.column(m).to_pylist()) for m in metrics}
    figures = []
    for k, (label, raw) in enumerate(swept_axes(table, keys)):
        if not metrics or not ok.any():
            break
        kept = [v for v, good in zip(raw, ok, strict=True) if good]
        numeric = all(_is_number(v) for v in kept if v is not None)
        x = _numbers(kept) if numeric else [json.dumps(v, sort_keys=True) for v in kept]
        distinct = {json.dumps(v, sort_keys=True) for v in kept}
        boxes = len(distinct) <= BOX_VALUES and len(distinct) < len(kept)
        layout, axes = grid_layout([_short(m) for m in metrics],
                                   title=f"Each metric against {label}" + (": a box per value, every run beside it"
                                                                           if boxes else ""))
        data = []
        for m, (xa, ya) in zip(metrics, axes, strict=True):
            xs = ref(arrays, x, "<f8") if numeric else x
            y = ref(arrays, values[m][ok], "<f8")
            trace = {"x": xs, "y": y, "xaxis": xa, "yaxis": ya, "name": _short(m), "marker": {"color": "#1f77b4"}}
            if boxes:
                trace.update(type="box", boxpoints="all", jitter=0.3, pointpos=0)
            else:
                trace.update(type="scatter", mode="markers", marker={"color": "#1f77b4", "size": 5, "opacity": 0.7})
            data.append(trace)
            layout["xaxis" + xa[1:]]["title"] = {"text": label, "font": {"size": 10}}
            if not numeric or boxes:
                layout["xaxis" + xa[1:]]["type"] = "category"
        figures.append({"id": f"fig-vs-{k}", "title": f"metrics against {label}", "data": data, "layout": layout,
                        "axis": label, "boxes": boxes})
    if metrics and ok.any():
        layout, axes = grid_layout([_short(m) for m in metrics],
                                   title=f"Each metric's distribution over the {int(ok.sum())} finished runs")
        data = []
        for m, (xa, ya) in zip(metrics, axes, strict=True):
            v = values[m][ok]
            data.append({"type": "histogram", "x": ref(arrays, v[np.isfinite(v)], "<f8"), "xaxis": xa, "yaxis": ya,
                         "name": _short(m), "marker": {"color": "#1f77b4"}, "opacity": 0.85})
            layout["yaxis" + ya[1:]]["title"] = {"text": "runs", "font": {"size": 10}}
        figures.append({"id": "fig-distributions", "title": "distributions", "data": data, "layout": layout})
    return {"figures": figures, "arrays": arrays.values, "notes": notes}


def statistics_rows(table) -> list[list[str]]:
    """Per fleet-level metric of the finished runs: count, mean, minimum, median and maximum (header first)."""
    from shoal.sweep.batch import METRIC_PREFIX
    from shoal.sweep.report import _PER_ITEM

    ok = np.array([s == "ok" for s in table.column("status").to_pylist()], dtype=bool)
    rows = [["metric", "runs", "mean", "min", "median", "max"]]
    for m in table.column_names:
        if not m.startswith(METRIC_PREFIX) or m.startswith(_PER_ITEM):
            continue
        v = _numbers(table.column(m).to_pylist())[ok]
        v = v[np.isfinite(v)]
        stats = [v.mean(), v.min(), np.median(v), v.max()] if v.size else []
        rows.append([_short(m), str(v.size), *([f"{s:.6g}" for s in stats] or ["—"] * 4)])
    return rows


def render_sweep(table, keys: list[str], name: str, sweep_text: str = "", run_date: _dt.datetime | None = None) -> str:
    """The report of a sweep as HTML text (see the module docstring)."""
    from shoal.report.page import _date

    payload = sweep_payload(table, keys)
    statuses = table.column("status").to_pylist()
    counts = ", ".join(f"{statuses.count(s)} {s}" for s in sorted(set(statuses), key=str))
    e = html.escape
    sections = (
        f'<h2>Runs</h2>\n<p id="runs">{len(statuses)} runs: {e(counts)}. Swept keys: '
        f"{e(', '.join(keys) or 'none')}.</p>\n<h2>Metrics</h2>\n{table_html(statistics_rows(table), 'metrics')}\n"
        f'<h2>Sweep</h2>\n<pre id="scenario">{e(sweep_text)}</pre>'
    )
    meta = f"sweep of {e(_date(run_date))} · {len(statuses)} runs"
    return chart_page(title=f"sweep {name}", meta=meta, sections=sections, payload=payload)
