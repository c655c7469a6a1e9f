"""The HTML of a report: plotly.js and the page's script inlined, the data as base64 typed arrays.

The page has no reference to anything outside itself (no ``src=`` or ``href=`` to another file or
host), so it opens with the network off. Its script (``report.js``, beside this module) reads the
JSON block ``<script id="shoal-data">``, decodes the arrays, draws the 3-D view and the figures, and
sets ``document.body.dataset.ready`` to ``"1"`` when every plot is drawn (``"error"`` and the message
in ``data-error`` if one failed), which the browser tests wait for.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import importlib.util
import json
import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from shoal.errors import OutputError, ParameterError

#: The report's file name in an output folder.
REPORT_FILE = "report.html"
#: What ``shoal report`` reads from an output folder.
RUN_INPUTS = ("result.nc", "metrics.json", "scenario.toml")
#: The file that marks an output folder of ``shoal compare`` (its table; each run in ``<label>/``).
COMPARE_TABLE = "compare.csv"
#: The file that marks an output folder of ``shoal sweep``.
SWEEP_TABLE = "results.parquet"


@lru_cache(maxsize=1)
def plotly_js() -> str:
    """plotly.js, minified, from the installed ``plotly`` package (read, not imported: the Python package
    is not needed)."""
    spec = importlib.util.find_spec("plotly")
    locations = list(spec.submodule_search_locations or []) if spec is not None else []
    for folder in locations:
        path = Path(folder) / "package_data" / "plotly.min.js"
        if path.is_file():
            text = path.read_text(encoding="utf-8")
            if "</script" in text.lower():  # never seen; it would end the inline script early
                text = text.replace("</script", "<\\/script").replace("</SCRIPT", "<\\/SCRIPT")
            return text
    raise OutputError("cannot write the report: the `plotly` package is not installed (pip install plotly)")


@lru_cache(maxsize=1)
def _page_js() -> str:
    return (Path(__file__).with_name("report.js")).read_text(encoding="utf-8")


def _b64(values: np.ndarray) -> dict:
    dtype = {"<f4": "f4", "<f8": "f8", "<u2": "u2", "<u4": "u4"}[values.dtype.str]
    return {"dtype": dtype, "b64": base64.b64encode(values.tobytes()).decode("ascii")}


def _json_for_script(obj) -> str:
    """JSON that is safe inside ``<script>``: no ``</`` and no ``<!--`` can end or alter the block."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


def curve_count(payload: dict) -> int:
    """Curves of all the payload's figures."""
    return sum(len(r["curves"]) for f in payload["figures"] for r in f["rows"])


def _number(value) -> str:
    if isinstance(value, bool) or value is None:
        return "—" if value is None else str(value).lower()
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    return str(value)


def metric_rows(metrics: dict, prefix: str = "") -> list[tuple[str, str]]:
    """``metrics.json`` as ``(key path, value)`` rows: nested keys joined with " / ", lists of numbers
    written out, floats to 6 significant digits, ``null`` as "—"."""
    rows = []
    for key, value in metrics.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            rows += metric_rows(value, path + " / ") if value else [(path, "{}")]
        elif isinstance(value, list):
            rows.append((path, "[" + ", ".join(_number(v) for v in value) + "]"))
        else:
            rows.append((path, _number(value)))
    return rows


def _date(run_date: _dt.datetime | None) -> str:
    when = run_date or _dt.datetime.now(_dt.UTC)
    return when.astimezone(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")


def page_head(title: str, version: str, extra_css: str = "") -> str:
    """The start of every report page, up to and including its ``<h1>``: the document head with
    the one style sheet (``extra_css`` added, written as in an f-string: ``{{`` for ``{``)."""
    e = html.escape
    css = extra_css.replace("{{", "{").replace("}}", "}")
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="Shoal {e(version)}">
<title>Shoal report: {e(title)}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1200px; padding: 0 1em 3em; color: #222; }}
h1 {{ margin-bottom: 0.2em; }}
.meta {{ color: #555; margin-top: 0; }}
{css}
.figure {{ margin: 1.5em 0; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
th, td {{ border-bottom: 1px solid #ddd; padding: 0.15em 0.8em; text-align: left; }}
td {{ font-family: ui-monospace, monospace; text-align: right; }}
pre {{ background: #f6f6f6; padding: 1em; overflow: auto; max-height: 40em; }}
</style>
</head>
<body>
<h1>Shoal report: {e(title)}</h1>"""


def render_run(ds, metrics: dict, scenario_toml: str, *, run_date: _dt.datetime | None = None) -> str:
    """The report of a run as HTML text, from its Result, metrics and scenario text (see :mod:`shoal.report`).

    ``run_date``: when the run was made (default: now).
    """
    import shoal
    from shoal.report.data import run_payload

    payload, arrays = run_payload(ds, metrics)
    name = str(ds.attrs.get("scenario_name") or metrics.get("scenario") or "run")
    description = _description(scenario_toml)
    payload["arrays"] = {k: _b64(v) for k, v in arrays.items()}
    payload["title"] = name
    date = _date(run_date)
    version = getattr(shoal, "__version__", "unknown")
    notes = payload["notes"] or ["None: every vehicle and every logged sample is drawn."]
    rows = "\n".join(
        f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in metric_rows(metrics)
    )
    figure_divs = "\n".join(
        f'<section class="figure"><div id="{f["id"]}" class="plot" data-figure="{html.escape(f["title"])}"></div>'
        "</section>"
        for f in payload["figures"]
    )
    e = html.escape
    return page_head(name, version, extra_css="#view3d {{ height: 640px; }}") + f"""
<p class="meta">{e(description)}</p>
<p class="meta" id="provenance">Shoal {e(version)} · run of {e(date)} · {len(payload["names"])} vehicles ·
{payload["samples"]} logged samples</p>
<h2>Decimation</h2>
<ul id="decimation">{"".join(f"<li>{e(n)}</li>" for n in notes)}</ul>
<h2>The fleet</h2>
<p>Play, pause or drag the slider; drag to turn the view, scroll to zoom; hover over a vehicle to read its
state. {e(payload["view"]["aspect_note"])}</p>
<div id="view3d" class="plot" data-figure="3-D view"></div>
<h2>Figures</h2>
<p>The time axes move together: zoom or pan one and the others follow; double-click resets.</p>
{figure_divs}
<h2>Metrics</h2>
<table id="metrics"><tbody>
{rows}
</tbody></table>
<h2>Scenario</h2>
<pre id="scenario">{e(scenario_toml)}</pre>
<script>{plotly_js()}</script>
<script type="application/json" id="shoal-data">{_json_for_script(payload)}</script>
<script>{_page_js()}</script>
</body>
</html>
"""


def _description(scenario_toml: str) -> str:
    import tomllib

    try:
        value = tomllib.loads(scenario_toml).get("description", "")
    except tomllib.TOMLDecodeError:
        return ""
    return value if isinstance(value, str) else ""


def read_run(folder) -> tuple[object, dict, str, _dt.datetime]:
    """``(Result, metrics, scenario text, run date)`` of a finished ``shoal run`` output folder; the date is
    when ``result.nc`` was written. Raises :class:`~shoal.errors.ParameterError` naming what is missing."""
    from shoal.sim import result as result_mod

    folder = Path(folder)
    if not folder.is_dir():
        raise ParameterError(f"{folder} is not a folder: give the output folder of `shoal run`")
    missing = [n for n in RUN_INPUTS if not (folder / n).is_file()]
    if missing:
        raise ParameterError(
            f"{folder} has no {', '.join(missing)}: not a finished output folder of `shoal run` (nor of "
            f"`shoal compare`, no {COMPARE_TABLE}, nor of `shoal sweep`, no {SWEEP_TABLE})"
        )
    try:
        ds = result_mod.load(folder / "result.nc")
    except (OSError, ValueError) as exc:
        raise ParameterError(f"cannot read {folder / 'result.nc'}: {exc}") from None
    try:
        metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ParameterError(f"cannot read {folder / 'metrics.json'}: {exc}") from None
    if not isinstance(metrics, dict):
        raise ParameterError(f"{folder / 'metrics.json'} is not a JSON object")
    try:
        scenario = (folder / "scenario.toml").read_text(encoding="utf-8")
    except (OSError, ValueError) as exc:
        raise ParameterError(f"cannot read {folder / 'scenario.toml'}: {exc}") from None
    when = _dt.datetime.fromtimestamp((folder / "result.nc").stat().st_mtime, _dt.UTC)
    return ds, metrics, scenario, when


def read_comparison(folder) -> tuple[list[list[str]], list, list[str], list[str], _dt.datetime]:
    """``(table rows, Results, labels, scenario texts, date)`` of a finished ``shoal compare`` output folder:
    the labels are ``compare.csv``'s columns, each run read from ``<label>/``; the date is when
    ``compare.csv`` was written. Raises :class:`~shoal.errors.ParameterError` naming what is missing."""
    import csv

    from shoal.sim import result as result_mod

    folder = Path(folder)
    table = folder / COMPARE_TABLE
    try:
        rows = list(csv.reader(table.read_text(encoding="utf-8").splitlines()))
    except (OSError, ValueError, csv.Error) as exc:
        raise ParameterError(f"cannot read {table}: {exc}") from None
    if len(rows) < 2 or len(rows[0]) < 2 or rows[0][0] != "metric" or any(len(r) != len(rows[0]) for r in rows):
        raise ParameterError(f"{table} is not a table of `shoal compare`: run `shoal compare` again")
    labels = rows[0][1:]
    results, scenarios = [], []
    for label in labels:
        run = folder / label
        if Path(label).name != label or not (run / "result.nc").is_file():
            raise ParameterError(f"{folder} has no {label}/result.nc for the column {label!r} of {COMPARE_TABLE}; "
                                 "run `shoal compare` again")
        try:
            results.append(result_mod.load(run / "result.nc"))
        except (OSError, ValueError) as exc:
            raise ParameterError(f"cannot read {run / 'result.nc'}: {exc}") from None
        try:
            scenarios.append((run / "scenario.toml").read_text(encoding="utf-8"))
        except OSError:
            scenarios.append("")
    when = _dt.datetime.fromtimestamp(table.stat().st_mtime, _dt.UTC)
    return rows, results, labels, scenarios, when


def folder_kind(folder) -> str:
    """``"comparison"``, ``"sweep"`` or ``"run"``: which command wrote the output folder ``folder``."""
    folder = Path(folder)
    if (folder / COMPARE_TABLE).is_file():
        return "comparison"
    if (folder / SWEEP_TABLE).is_file():
        return "sweep"
    return "run"


def render_folder(folder) -> str:
    """The report of the output folder ``folder`` of ``shoal run``, ``shoal compare`` or ``shoal sweep``."""
    kind = folder_kind(folder)
    if kind == "comparison":
        from shoal.report.charts import render_comparison

        rows, results, labels, scenarios, when = read_comparison(folder)
        return render_comparison(rows, results, labels, scenarios, run_date=when)
    if kind == "sweep":
        from shoal.report.sweep import read_sweep, render_sweep

        return render_sweep(*read_sweep(folder))
    ds, metrics, scenario, when = read_run(folder)
    return render_run(ds, metrics, scenario, run_date=when)


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically; a one-line :class:`~shoal.errors.OutputError` if it cannot."""
    from shoal.files import write_atomic

    try:
        write_atomic(path, lambda p: Path(p).write_text(text, encoding="utf-8"))
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def write_report(folder, out=None) -> Path:
    """Write the report of the finished output folder ``folder`` of ``shoal run``, ``shoal compare`` or
    ``shoal sweep`` (:func:`folder_kind`) to ``out`` (default ``folder/report.html``), atomically; returns
    its path."""
    if not Path(folder).is_dir():
        raise ParameterError(f"{folder} is not a folder: give the output folder of `shoal run`, `compare` or `sweep`")
    text = render_folder(folder)
    return write_text_atomic(Path(out) if out is not None else Path(folder) / REPORT_FILE, text)
