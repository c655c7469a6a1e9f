"""``shoal compare``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from shoal.cli.common import COMPARE_FILES, _console, app
from shoal.cli.interrupts import _checkpoint, _guard, _import_heavy
from shoal.cli.output import _report, _stage_result, _Staging, slug
from shoal.cli.overrides import SET_HELP, _load
from shoal.cli.progress import _simulate
from shoal.errors import OutputError, ShoalError, one_line


@app.command()
def compare(
    scenarios: Annotated[list[str], typer.Argument(help="Scenario names or .toml files to compare.")],
    strategy: Annotated[
        list[str] | None,
        typer.Option("--strategy", "-s", help="Run each scenario under this formation strategy (repeatable)."),
    ] = None,
    controller: Annotated[
        list[str] | None,
        typer.Option(
            "--controller",
            "-c",
            help="Run each scenario under this controller (repeatable): NAME or NAME:key=value,key=value.",
        ),
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("runs/compare"),
    duration: Annotated[float | None, typer.Option(help="Override simulation.duration (s) of every run.")] = None,
    dt: Annotated[float | None, typer.Option(help="Override simulation.dt (s) of every run.")] = None,
    sets: Annotated[
        list[str] | None, typer.Option("--set", metavar="KEY=VALUE", help=SET_HELP + " Applies to every scenario.")
    ] = None,
    report: Annotated[
        bool, typer.Option(help="Write OUT/report.html: metrics side by side and traces overlaid (see `shoal report`).")
    ] = True,
):
    """Run several scenarios (or one under several strategies or controllers) and compare their metrics.

    Prints the metrics side by side and writes OUT/compare.csv, OUT/compare.md,
    OUT/compare.png (trajectories and formation error overlaid), OUT/compare_traces.png
    (tracking error, force and moment), OUT/compare_estimates.png (parameter estimates, when
    a run has them), OUT/report.html (interactive, unless --no-report) and each run's result.nc,
    metrics.json and scenario.toml under OUT/<run label>/.
    """
    with _guard():
        _import_heavy(figures=True)
        from shoal import compare as cmp
        from shoal import metrics as metrics_mod
        from shoal.scenario import to_toml
        from shoal.scenario.preflight import preflight

        variants = []
        for name in scenarios:
            sc = _load(name, duration, dt, sets)
            by_strategy = [cmp.with_strategy(sc, s) for s in strategy] if strategy else [sc]
            for v in by_strategy:
                for w in [cmp.with_controller(v, c) for c in controller] if controller else [v]:
                    preflight(w)
                    variants.append(w)
        labels = [slug(v.name) for v in variants]
        for k, label in enumerate(labels):
            if label in labels[:k]:
                first = variants[labels.index(label)].name
                raise OutputError(
                    one_line(
                        f"two runs would share the label {label} ('{first}' and '{variants[k].name}', folder "
                        f"{out / label}); compare different scenarios or strategies, or rename one"
                    )
                )
            if label in (*COMPARE_FILES, "report.html"):
                raise OutputError(f"run '{variants[k].name}' would overwrite {out / label}; rename the scenario")
        stage = _Staging(out)
        staging = stage.open()
        try:
            results, all_metrics, files, texts = [], [], [], []
            for k, (sc, label) in enumerate(zip(variants, labels, strict=True)):
                try:
                    ds = _simulate(sc, True)
                    m = metrics_mod.compute(ds)
                    _checkpoint()
                    texts.append(to_toml(sc))
                    files += [f"{label}/{f}" for f in _stage_result(staging / label, sc, ds, m, texts[-1])]
                except ShoalError as exc:
                    raise exc.__class__(
                        f"run '{label}' ({k + 1} of {len(variants)}): {exc}; nothing was written"
                    ) from None
                results.append(ds)
                all_metrics.append(m)
            rows = cmp.table_rows(labels, all_metrics)
            written = _write_comparison(staging, rows, results, labels)
            files += written
            if report:
                files.append(_stage_report(staging, rows, results, labels, texts))
            # an older comparison's report.html goes with it, so a --no-report comparison leaves none that lies
            stale = [f for f in (*COMPARE_FILES, "report.html") if f not in files]
            replaced, removed = stage.publish(files, stale=stale)
        except BaseException:
            stage.discard()
            raise
        from rich.table import Table
        from rich.text import Text

        table = Table(title=Text(f"comparison: results in {out}"))
        for k, head in enumerate(rows[0]):
            table.add_column(Text(head), justify="left" if k == 0 else "right")
        for row in rows[1:]:
            table.add_row(*(Text(cell) for cell in row))
        _console().print(table)
        _report(replaced, removed, out, [])


def _write_comparison(out_dir: Path, rows, results, labels) -> list[str]:
    """Write the comparison's files (:data:`COMPARE_FILES`) into ``out_dir``; return the names written."""
    from shoal import compare as cmp
    from shoal.plots.compare import write_estimates, write_overlay, write_traces
    from shoal.sim.result import write_atomic

    try:
        write_atomic(out_dir / "compare.csv", lambda p: p.write_text(cmp.to_csv(rows), encoding="utf-8"))
        write_atomic(out_dir / "compare.md", lambda p: p.write_text(cmp.to_markdown(rows), encoding="utf-8"))
        write_overlay(results, labels, out_dir / "compare.png")
        write_traces(results, labels, out_dir / "compare_traces.png")
        estimates = write_estimates(results, labels, out_dir / "compare_estimates.png")
    except OSError as exc:
        raise OutputError(f"cannot write the comparison: {exc.strerror or exc}") from None
    _checkpoint()
    return [name for name in COMPARE_FILES if name != "compare_estimates.png" or estimates is not None]


def _stage_report(folder: Path, rows, results, labels, scenarios) -> str:
    """Write the comparison's report.html into the staging ``folder``; returns its name."""
    from shoal.report import REPORT_FILE
    from shoal.report.charts import render_comparison

    try:
        (folder / REPORT_FILE).write_text(render_comparison(rows, results, labels, scenarios), encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"cannot write the report: {exc.strerror or exc}") from None
    _checkpoint()
    return REPORT_FILE
