"""``shoal run``."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated

import typer

from shoal.cli import interrupts
from shoal.cli.common import SHOAL_FIGURES, _console, app
from shoal.cli.figures import _draw_figures, _figure_worker
from shoal.cli.interrupts import _checkpoint, _guard, _import_heavy
from shoal.cli.output import _refuse_other_scenario, _report, _stage_result, _Staging, default_out
from shoal.cli.overrides import SET_HELP, _load
from shoal.cli.progress import _simulate


def _summary(metrics: dict, out: Path):
    from rich.table import Table
    from rich.text import Text

    table = Table(title=Text(f"{metrics['scenario']}: results in {out}"), show_lines=False)
    table.add_column("quantity")
    table.add_column("value", justify="right")

    def row(label: str, value: str) -> None:
        table.add_row(Text(label), Text(value))

    if len(metrics["vehicles"]) <= 6:
        for name, v in metrics["vehicles"].items():
            row(f"{name} final position error", f"{v['final_position_error_m']:.4g} m")
        for pair, v in metrics["neighbour_pairs"].items():
            row(f"{pair} final distance (desired {v['desired_distance_m']:.4g} m)", f"{v['final_distance_m']:.6g} m")
    else:
        row(
            f"{len(metrics['vehicles'])} vehicles: largest final position error",
            f"{metrics['tracking_error']['final_max_m']:.4g} m",
        )
    if "distance_difference" in metrics:
        row(
            metrics["distance_difference"]["definition"].split(":")[0] + ", final",
            f"{metrics['distance_difference']['final_m']:.3g} m",
        )
    edges = metrics["formation_error_edges"]
    if edges is not None:
        row(f"formation error over {edges['pairs']} edges: final max", f"{edges['final_max_m']:.4g} m")
    if metrics["min_separation_m"] is not None:
        row("minimum separation", f"{metrics['min_separation_m']:.4g} m")
    ts = metrics["settling_time_s"]
    row(
        f"settling time (all errors within {metrics['settling_tolerance_m']} m)",
        "never" if ts is None else f"{ts:.4g} s",
    )
    row("control effort, all vehicles", f"{metrics['control_effort_total_N2s']:.4g} N^2 s")
    if "actuator_saturation_percent" in metrics:
        row("time with an actuator saturated", f"{metrics['actuator_saturation_percent']:.3g} %")
    row("solver / steps", f"{metrics['solver']} / {metrics['steps']}")
    row("wall time (compile + run)", f"{metrics['compile_time_s']:.2f} s + {metrics['wall_time_s']:.2f} s")
    return table


def _stage_report(folder: Path, ds, metrics: dict, scenario_toml: str) -> str:
    """Write the run's report.html into the staging ``folder``; returns its name."""
    from shoal.errors import OutputError
    from shoal.report import REPORT_FILE, render_run

    try:
        (folder / REPORT_FILE).write_text(render_run(ds, metrics, scenario_toml), encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"cannot write the report: {exc.strerror or exc}") from None
    return REPORT_FILE


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="A built-in scenario name (see `shoal scenarios`) or a .toml file.")],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Output folder (default: runs/<scenario name>, with the overrides in the name)."
        ),
    ] = None,
    duration: Annotated[float | None, typer.Option(help="Override simulation.duration (s).")] = None,
    dt: Annotated[float | None, typer.Option(help="Override simulation.dt (s).")] = None,
    sets: Annotated[list[str] | None, typer.Option("--set", metavar="KEY=VALUE", help=SET_HELP)] = None,
    figures: Annotated[
        bool, typer.Option(help="Draw the paper's Figs 5-13 into OUT/figures (unless outputs.figures = false).")
    ] = True,
    progress: Annotated[bool, typer.Option(help="Show a progress bar while simulating.")] = True,
    force: Annotated[bool, typer.Option(help="Replace the result of a differently named scenario in OUT.")] = False,
    report: Annotated[
        bool, typer.Option(help="Write OUT/report.html, the interactive page of the run (see `shoal report`).")
    ] = True,
):
    """Simulate a scenario; write result.nc, metrics.json, scenario.toml, report.html and figures/ to OUT."""
    with _guard(), contextlib.ExitStack() as cleanup:
        _import_heavy(figures=figures)
        from shoal import metrics as metrics_mod
        from shoal.scenario import to_toml

        sc = _load(scenario, duration, dt, sets)
        worker = cleanup.enter_context(_figure_worker(figures and sc.outputs.figures))
        out_dir = out if out is not None else default_out(sc.name, duration, dt, sets or [])
        _refuse_other_scenario(out_dir, sc.name, force)
        stage = _Staging(out_dir)
        staging = stage.open()
        try:
            ds = _simulate(sc, progress)
            metrics = metrics_mod.compute(ds)
            _checkpoint()
            files, notes = [], []

            def stage_result():
                files[:0] = _stage_result(staging, sc, ds, metrics, to_toml(sc)) + (
                    [_stage_report(staging, ds, metrics, to_toml(sc))] if report else []
                )

            if figures and sc.outputs.figures:
                drawn, note = _draw_figures(ds, staging / "figures", worker, meanwhile=stage_result)
                files += [f"figures/{n}" for n in drawn]
                notes += [note] if note else []
            else:
                stage_result()
            # an older run's report.html goes with its result, so a --no-report run leaves none that lies
            stale = [f"figures/{n}" for n in SHOAL_FIGURES] + ["report.html"]
            replaced, removed = stage.publish(files, stale=stale)
        except BaseException:
            cleanup.close()  # the figure worker stopped before its folder goes
            stage.discard()
            raise
        _console().print(_summary(metrics, out_dir))
        _report(replaced, removed, out_dir, notes)
        interrupts._QUICK_EXIT = True
