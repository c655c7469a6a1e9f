"""The ``shoal`` command. The only module that talks to the user or exits with a code."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from shoal.errors import OutputError, ShoalError

app = typer.Typer(
    help=(
        "Shoal: simulate and control formations of autonomous underwater vehicles.\n\n"
        "Start with `shoal run paper --out runs/paper`, which reproduces Subudhi & Sahu (ACODS-2012): "
        "three AUVs on concentric circles under the adaptive formation law."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
err_console = Console(stderr=True)
console = Console()


def _fail(message: str, code: int = 1):
    err_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def _check_out_dir(out: Path) -> Path:
    """Create ``out`` if needed and prove it writable before any simulation runs."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: exists and is not a folder; choose a folder path")
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".shoal-probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(
            f"--out {out}: cannot write there ({exc.strerror or exc}); choose a writable folder"
        ) from None
    return out


def _publish(staging: Path, out: Path, names: list[str]) -> None:
    """Move finished outputs from ``staging`` into ``out``, replacing older ones entry by entry."""
    for name in names:
        src, dst = staging / name, out / name
        if src.is_dir():
            old = None
            if dst.exists():
                old = out / f".{name}.old-{os.getpid()}"
                os.replace(dst, old)
            os.replace(src, dst)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(src, dst)


def _summary(metrics: dict, out: Path) -> Table:
    table = Table(title=f"{metrics['scenario']}: results in {out}", show_lines=False)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    if len(metrics["vehicles"]) <= 6:
        for name, v in metrics["vehicles"].items():
            table.add_row(f"{name} final position error", f"{v['final_position_error_m']:.4g} m")
        for pair, v in metrics["neighbour_pairs"].items():
            table.add_row(
                f"{pair} final distance (desired {v['desired_distance_m']:.4g} m)", f"{v['final_distance_m']:.6g} m"
            )
    else:
        table.add_row(
            f"{len(metrics['vehicles'])} vehicles: largest final position error",
            f"{metrics['tracking_error']['final_max_m']:.4g} m",
        )
    if "distance_difference" in metrics:
        table.add_row(
            metrics["distance_difference"]["definition"].split(":")[0] + ", final",
            f"{metrics['distance_difference']['final_m']:.3g} m",
        )
    edges = metrics["formation_error_edges"]
    if edges is not None:
        table.add_row(f"formation error over {edges['pairs']} edges: final max", f"{edges['final_max_m']:.4g} m")
    if metrics["min_separation_m"] is not None:
        table.add_row("minimum separation", f"{metrics['min_separation_m']:.4g} m")
    ts = metrics["settling_time_s"]
    table.add_row(
        f"settling time (all errors within {metrics['settling_tolerance_m']} m)",
        "never" if ts is None else f"{ts:.4g} s",
    )
    table.add_row("control effort, all vehicles", f"{metrics['control_effort_total_N2s']:.4g} N^2 s")
    table.add_row("solver / steps", f"{metrics['solver']} / {metrics['steps']}")
    table.add_row("wall time (compile + run)", f"{metrics['compile_time_s']:.2f} s + {metrics['wall_time_s']:.2f} s")
    return table


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="A built-in scenario name (see `shoal scenarios`) or a .toml file.")],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/<scenario name>).")
    ] = None,
    duration: Annotated[float | None, typer.Option(help="Override simulation.duration (s).")] = None,
    dt: Annotated[float | None, typer.Option(help="Override simulation.dt (s).")] = None,
    figures: Annotated[
        bool, typer.Option(help="Draw the paper's Figs 5-13 into OUT/figures (unless outputs.figures = false).")
    ] = True,
    progress: Annotated[bool, typer.Option(help="Show a progress bar while simulating.")] = True,
):
    """Simulate a scenario; write result.nc, metrics.json, scenario.toml and figures/ to OUT."""
    from shoal import metrics as metrics_mod
    from shoal.scenario import load, to_toml, with_overrides

    try:
        sc = load(scenario)
        if duration is not None or dt is not None:
            sc = with_overrides(sc, duration=duration, dt=dt)
        out_dir = _check_out_dir(out if out is not None else Path("runs") / sc.name)
        ds = _simulate(sc, progress)
        metrics = metrics_mod.compute(ds)
        _write_outputs(sc, ds, metrics, out_dir, figures and sc.outputs.figures, to_toml(sc))
    except ShoalError as exc:
        _fail(str(exc))
    console.print(_summary(metrics, out_dir))


def _simulate(sc, show_progress: bool):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from shoal.runner import run as run_scenario

    if not show_progress:
        return run_scenario(sc)
    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f}%"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=err_console, transient=False) as bar:
        task = bar.add_task(f"compiling and simulating {sc.name} ({sc.simulation.solver})", total=1.0)
        started = time.perf_counter()

        def update(fraction):
            bar.update(task, completed=float(fraction), description=f"simulating {sc.name} ({sc.simulation.solver})")

        ds = run_scenario(sc, progress=update)
        bar.update(task, completed=1.0, description=f"simulated {sc.name} in {time.perf_counter() - started:.1f} s")
    return ds


def _write_outputs(sc, ds, metrics, out_dir: Path, figures: bool, scenario_toml: str) -> None:
    from shoal.sim import result as result_mod

    staging = Path(tempfile.mkdtemp(prefix=".shoal-staging-", dir=out_dir))
    try:
        result_mod.save(ds, staging / "result.nc")
        (staging / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
        (staging / "scenario.toml").write_text(scenario_toml, encoding="utf-8")
        names = ["result.nc", "metrics.json", "scenario.toml"]
        if figures and ds.sizes["vehicle"] >= 2:
            from shoal.metrics import edge_pairs
            from shoal.plots.paper import write_paper_figures

            edges = edge_pairs(ds)
            (staging / "figures").mkdir()
            write_paper_figures(
                ds, staging / "figures", pair_a=edges[0], pair_b=edges[1] if len(edges) > 1 else edges[0]
            )
            names.append("figures")
        _publish(staging, out_dir, names)
    except OSError as exc:
        raise OutputError(f"cannot write the outputs to {out_dir}: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@app.command()
def scenarios():
    """List the built-in scenarios, one line each."""
    from shoal.scenario import builtin_names, load

    for name in builtin_names():
        console.print(f"[bold]{name}[/]: {load(name).description}", highlight=False)


@app.command()
def validate(scenario: Annotated[str, typer.Argument(help="A scenario file (.toml) or built-in name.")]):
    """Check a scenario without running it."""
    from shoal.scenario import build, load

    try:
        sc = load(scenario)
        build(sc)
    except ShoalError as exc:
        _fail(str(exc))
    console.print(
        f"{scenario}: valid ({sc.n_vehicles} vehicles, {sc.formation.strategy}, {sc.path.type}, {sc.simulation.duration:g} s, {sc.simulation.solver})"
    )


@app.command()
def new(
    name: Annotated[str, typer.Argument(help="Scenario name; writes NAME.toml (or --out FILE).")],
    out: Annotated[Path | None, typer.Option("--out", "-o", help="File to write (default: NAME.toml).")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite an existing file.")] = False,
):
    """Write a commented scenario template that documents every key, with units."""
    from shoal.scenario.template import template_toml
    from shoal.sim.result import write_atomic

    path = out if out is not None else Path(f"{name}.toml")
    try:
        if path.exists() and not force:
            raise OutputError(f"{path} already exists; choose another name or pass --force")
        text = template_toml(name)
        write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    except ShoalError as exc:  # before OSError: OutputError is both
        _fail(str(exc))
    except OSError as exc:
        _fail(f"cannot write {path}: {exc.strerror or exc}")
    console.print(f"wrote {path}: edit it, then `shoal validate {path}` and `shoal run {path} --out runs/{name}`")


@app.command()
def compare(
    scenarios: Annotated[list[str], typer.Argument(help="Scenario names or .toml files to compare.")],
    strategy: Annotated[
        list[str] | None,
        typer.Option("--strategy", "-s", help="Run each scenario under this formation strategy (repeatable)."),
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("runs/compare"),
    duration: Annotated[float | None, typer.Option(help="Override simulation.duration (s) of every run.")] = None,
    dt: Annotated[float | None, typer.Option(help="Override simulation.dt (s) of every run.")] = None,
):
    """Run several scenarios (or one under several strategies) and compare their metrics.

    Prints the metrics side by side and writes OUT/compare.csv, OUT/compare.md,
    OUT/compare.png (trajectories and formation error overlaid) and each run's
    result.nc, metrics.json and scenario.toml under OUT/<run label>/.
    """
    from shoal import compare as cmp
    from shoal import metrics as metrics_mod
    from shoal.scenario import load, to_toml, with_overrides

    try:
        variants = []
        for name in scenarios:
            sc = load(name)
            if duration is not None or dt is not None:
                sc = with_overrides(sc, duration=duration, dt=dt)
            variants += [cmp.with_strategy(sc, s) for s in strategy] if strategy else [sc]
        labels = [v.name for v in variants]
        dup = sorted({lab for lab in labels if labels.count(lab) > 1})
        if dup:
            raise OutputError(f"two runs would share the label {dup[0]}; compare different scenarios or strategies")
        out_dir = _check_out_dir(out)
        results, all_metrics = [], []
        for sc in variants:
            ds = _simulate(sc, True)
            m = metrics_mod.compute(ds)
            (out_dir / sc.name).mkdir(exist_ok=True)
            _write_outputs(sc, ds, m, out_dir / sc.name, False, to_toml(sc))
            results.append(ds)
            all_metrics.append(m)
        rows = cmp.table_rows(labels, all_metrics)
        _write_comparison(out_dir, rows, results, labels)
    except ShoalError as exc:
        _fail(str(exc))
    table = Table(title=f"comparison: results in {out_dir}")
    for k, head in enumerate(rows[0]):
        table.add_column(head, justify="left" if k == 0 else "right")
    for row in rows[1:]:
        table.add_row(*row)
    console.print(table)


def _write_comparison(out_dir: Path, rows, results, labels) -> None:
    from shoal import compare as cmp
    from shoal.plots.compare import write_overlay
    from shoal.sim.result import write_atomic

    try:
        write_atomic(out_dir / "compare.csv", lambda p: p.write_text(cmp.to_csv(rows), encoding="utf-8"))
        write_atomic(out_dir / "compare.md", lambda p: p.write_text(cmp.to_markdown(rows), encoding="utf-8"))
        write_overlay(results, labels, out_dir / "compare.png")
    except OSError as exc:
        raise OutputError(f"cannot write the comparison to {out_dir}: {exc.strerror or exc}") from None


def main():  # pragma: no cover - the console-script entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
