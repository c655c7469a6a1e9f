"""The sweep report: each metric's distribution, each metric against each swept value, a Markdown summary.

Written into ``OUT/report/`` from the results table alone (so it can be redrawn from
``results.parquet``):

* ``distributions.png``: a histogram of every fleet-level metric that varies, over the runs that
  finished (at most :data:`MAX_PANELS`);
* ``vs_<key>.png``: every fleet-level metric against one swept value (a scatter; a value that is
  a list is plotted against each of its entries that varies, ``key[i]``; text or other values
  are categories);
* ``summary.md``: the runs by status, per metric the count, mean, standard deviation, minimum,
  5 %, 50 % and 95 % quantiles and maximum (every metric, per vehicle and per pair too), the
  runs that did not finish with their errors, and the figures.

Fleet-level metrics are those not per vehicle or per pair (``metric.vehicles.*``,
``metric.neighbour_pairs.*`` are summarised in the table but not drawn).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from shoal.sim.result import write_atomic
from shoal.sweep.batch import METRIC_PREFIX

_PER_ITEM = (f"{METRIC_PREFIX}vehicles.", f"{METRIC_PREFIX}neighbour_pairs.")
#: Most metrics drawn in one figure.
MAX_PANELS = 20


def _numeric(values) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values], dtype=float)


def metric_columns(table) -> list[str]:
    return [c for c in table.column_names if c.startswith(METRIC_PREFIX)]


def fleet_metrics(table) -> list[str]:
    """Fleet-level metrics that vary over the finished runs (a constant, such as the vehicle count
    or the duration, has nothing to show)."""
    ok = np.array([s == "ok" for s in table.column("status").to_pylist()], dtype=bool)
    out = []
    for c in metric_columns(table):
        if c.startswith(_PER_ITEM):
            continue
        v = _numeric(table.column(c).to_pylist())[ok]
        v = v[np.isfinite(v)]
        if v.size and v.max() > v.min():
            out.append(c)
    return out


def swept_axes(table, keys: list[str]) -> list[tuple[str, list]]:
    """``(label, values per row)`` for each swept key: scalars as they are, list values split into
    the entries that vary (``key[i]``), anything else as text categories."""
    axes = []
    for key in keys:
        if key not in table.column_names:
            continue
        vals = table.column(key).to_pylist()
        if vals and all(isinstance(v, list) for v in vals if v is not None):
            width = max((len(v) for v in vals if v is not None), default=0)
            for i in range(width):
                entry = [v[i] if v is not None and i < len(v) else None for v in vals]
                if len({e for e in entry if e is not None}) > 1:
                    axes.append((f"{key}[{i}]", entry))
        elif len({json.dumps(v, sort_keys=True) for v in vals}) > 1:
            axes.append((key, vals))
    return axes


def _short(name: str) -> str:
    return name.removeprefix(METRIC_PREFIX)


def _figure(n_panels: int):
    from matplotlib.figure import Figure

    cols = min(4, max(1, n_panels))
    rows = max(1, int(np.ceil(n_panels / cols)))
    fig = Figure(figsize=(3.6 * cols, 2.8 * rows))
    # A fixed layout: the constrained and tight layouts cost about 2 s per figure of 20 panels.
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1 / rows, top=1 - 0.35 / (2.8 * rows), hspace=0.75, wspace=0.35)
    axes = [fig.add_subplot(rows, cols, k + 1) for k in range(n_panels)]
    return fig, axes


def _save(fig, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    write_atomic(path, lambda p: fig.savefig(p, format="png", dpi=110))


def draw(table, keys: list[str], folder: Path) -> list[str]:
    """Draw the figures into ``folder``; return the file names written."""
    folder.mkdir(parents=True, exist_ok=True)
    ok = np.array([s == "ok" for s in table.column("status").to_pylist()], dtype=bool)
    metrics = fleet_metrics(table)[:MAX_PANELS]
    written = []
    if metrics and ok.any():
        fig, axes = _figure(len(metrics))
        for ax, m in zip(axes, metrics, strict=True):
            v = _numeric(table.column(m).to_pylist())[ok]
            v = v[np.isfinite(v)]
            ax.hist(v, bins=min(30, max(5, int(np.sqrt(v.size)) + 1)), color="tab:blue", alpha=0.8)
            ax.set_title(_short(m), fontsize=8)
            ax.set_ylabel("runs", fontsize=8)
            ax.tick_params(labelsize=7)
        fig.suptitle(f"metric distributions over {int(ok.sum())} finished runs", fontsize=10)
        _save(fig, folder / "distributions.png")
        written.append("distributions.png")
    for k, (label, values) in enumerate(swept_axes(table, keys)):
        if not metrics or not ok.any():
            break
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values if v is not None)
        if numeric:
            x, ticks = _numeric(values), None
        else:
            cats = sorted({json.dumps(v, sort_keys=True) for v in values})
            x = np.array([cats.index(json.dumps(v, sort_keys=True)) for v in values], dtype=float)
            ticks = cats
        fig, axes = _figure(len(metrics))
        for ax, m in zip(axes, metrics, strict=True):
            y = _numeric(table.column(m).to_pylist())
            ax.plot(x[ok], y[ok], "o", ms=3, alpha=0.7, color="tab:blue")
            if ticks is not None:
                ax.set_xticks(range(len(ticks)), [t[:18] for t in ticks], rotation=30, fontsize=6)
            ax.set_xlabel(label, fontsize=8)
            ax.set_title(_short(m), fontsize=8)
            ax.tick_params(labelsize=7)
        fig.suptitle(f"metrics against {label}", fontsize=10)
        name = f"vs_{k:02d}_{_file_part(label)}.png"
        _save(fig, folder / name)
        written.append(name)
    return written


def _file_part(label: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9._-]+", "_", label)[:60]


def _fmt(v: float) -> str:
    return "-" if not np.isfinite(v) else f"{v:.4g}"


def summary_markdown(table, keys: list[str], name: str, figures: list[str]) -> str:
    statuses = table.column("status").to_pylist()
    counts = {s: statuses.count(s) for s in sorted(set(statuses))}
    ok = np.array([s == "ok" for s in statuses], dtype=bool)
    lines = [f"# Sweep `{name}`", "", f"{len(statuses)} runs: " + ", ".join(f"{n} {s}" for s, n in counts.items()) + ".", ""]
    if keys:
        lines += ["Swept keys: " + ", ".join(f"`{k}`" for k in keys) + ".", ""]
    lines += [
        "Statistics over the runs that finished (status `ok`); quantiles by linear interpolation.",
        "",
        "| metric | runs | mean | std | min | 5 % | median | 95 % | max |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for m in metric_columns(table):
        v = _numeric(table.column(m).to_pylist())[ok]
        v = v[np.isfinite(v)]
        if v.size == 0:
            lines.append(f"| {_short(m)} | 0 | - | - | - | - | - | - | - |")
            continue
        q = np.quantile(v, [0.05, 0.5, 0.95])
        stats = [v.mean(), v.std(ddof=1) if v.size > 1 else np.nan, v.min(), *q, v.max()]
        lines.append(f"| {_short(m)} | {v.size} | " + " | ".join(_fmt(s) for s in stats) + " |")
    failed = [(r, s, e) for r, s, e in zip(table.column("run_id").to_pylist(), statuses,
                                            table.column("error").to_pylist(), strict=True) if s != "ok"]
    if failed:
        lines += ["", f"## Runs that did not finish ({len(failed)})", "", "| run | status | error |", "|---|---|---|"]
        for r, s, e in failed[:50]:
            lines.append(f"| {r} | {s} | {(e or '').replace('|', '/')} |")
        if len(failed) > 50:
            lines.append(f"| ... | | {len(failed) - 50} more in results.parquet |")
    if figures:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


#: The file in the report folder that records what the report was drawn from (:func:`write_report`).
DIGEST_FILE = ".drawn-from"


def _digest(table, keys: list[str], name: str) -> str:
    """A content hash of what the report is drawn from: the table (its Arrow stream), the keys, the name."""
    import hashlib

    import pyarrow as pa

    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, table.schema) as writer:
        writer.write_table(table)
    h = hashlib.sha256(sink.getvalue().to_pybytes())
    h.update(json.dumps([keys, name]).encode("utf-8"))
    return h.hexdigest()


def write_report(table, keys: list[str], name: str, folder: Path) -> list[str]:
    """Draw the figures and write ``summary.md`` into ``folder``; return the report's files.

    A report already drawn from the same table, keys and name (a resumed sweep with nothing left
    to run) is kept as it is, if every file it lists is there: drawing the figures again took most
    of such a resume's time.
    """
    digest = _digest(table, keys, name)
    record = folder / DIGEST_FILE
    try:
        drawn = json.loads(record.read_text(encoding="utf-8"))
        if drawn.get("digest") == digest and all((folder / f).is_file() for f in drawn.get("files", [])):
            return list(drawn["files"])
    except (OSError, ValueError, AttributeError, TypeError):
        pass  # no record, or one this code cannot read: draw the report
    figures = draw(table, keys, folder)
    text = summary_markdown(table, keys, name, figures)
    write_atomic(folder / "summary.md", lambda p: p.write_text(text, encoding="utf-8"))
    files = [*figures, "summary.md"]
    write_atomic(record, lambda p: p.write_text(json.dumps({"digest": digest, "files": files}), encoding="utf-8"))
    return files


__all__ = ["draw", "summary_markdown", "write_report"]
