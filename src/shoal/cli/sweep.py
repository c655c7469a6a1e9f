"""``shoal sweep``."""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Annotated

import typer

from shoal.cli.common import _say, app
from shoal.cli.interrupts import _checkpoint, _deferred, _guard, _import_heavy, _sigint_held
from shoal.cli.output import _note, slug
from shoal.cli.progress import _sweep_progress
from shoal.errors import OutputError, ShoalError, one_line

#: What ``shoal sweep`` writes besides its parts and runs (``shoal.sweep.store``).
SWEEP_FILES = ("sweep.toml", "results.parquet", "report.html", "report/")


def _refuse_other_sweep(out: Path, name: str, force: bool) -> None:
    """Refuse an --out that holds another sweep (by name), or something that is not a sweep, unless --force."""
    if force or not out.exists():
        return
    if not out.is_dir():
        raise OutputError(f"--out {out}: exists and is not a folder; choose a folder path")
    previous = out / "sweep.toml"
    if not previous.exists():
        if any(out.iterdir()):
            raise OutputError(f"--out {out} is not empty and holds no sweep; give another --out or pass --force")
        return
    try:
        other = tomllib.loads(previous.read_text(encoding="utf-8")).get("name")
    except (OSError, ValueError):
        other = None
    if other != name:
        raise OutputError(
            one_line(f"--out {out} holds sweep {other!r}, not {name!r}; give another --out or pass --force")
        )


def _missing_folders(out: Path) -> list[Path]:
    """``out`` and those of its parents that do not exist yet, deepest first."""
    missing, p = [], Path(os.path.abspath(out))
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    return missing


def _discard_new_sweep(out: Path, created: list[Path]) -> None:
    """Remove a sweep folder this command created (``created``: it and its new parents, deepest
    first) if the sweep failed or was interrupted before it recorded anything: only ``sweep.toml``
    and an empty ``parts/`` are there. A folder holding anything else (a finished batch) is kept."""
    if not created:
        return
    with _deferred():
        folder = created[0]
        try:
            if folder.is_dir():
                if not set(os.listdir(folder)) <= {"sweep.toml", "parts"}:
                    return
                parts = folder / "parts"
                if parts.is_dir():
                    if any(parts.iterdir()):
                        return
                    parts.rmdir()
                (folder / "sweep.toml").unlink(missing_ok=True)
            for d in created:
                if d.exists():  # (mkdir may have failed part of the way down)
                    d.rmdir()  # only if empty
        except OSError:
            pass


@app.command()
def sweep(
    spec: Annotated[str, typer.Argument(help="A sweep file (.toml): base scenario and the keys to vary (README).")],
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Output folder (default: runs/<sweep name>).")] = None,
    workers: Annotated[
        int | None, typer.Option(min=0, help="Worker processes of the embedded Dask cluster (default: one per core); 0 runs in this process.")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="Use an existing Dask cluster, e.g. tcp://HOST:8786 (its workers need Shoal).")
    ] = None,
    batch_size: Annotated[int, typer.Option(min=1, help="Most runs in one vmapped batch.")] = 32,
    netcdf: Annotated[bool, typer.Option(help="Also write each run's result.nc under OUT/runs/<run id>/.")] = False,
    report: Annotated[
        bool, typer.Option(help="Write OUT/report.html (interactive, see `shoal report`) and OUT/report/ (figures, summary.md).")
    ] = True,
    progress: Annotated[bool, typer.Option(help="Show a progress bar (runs, runs/s, ETA).")] = True,
    force: Annotated[bool, typer.Option(help="Use an --out that holds another sweep.")] = False,
):
    """Run a sweep or Monte Carlo study: one Parquet table with a row per run, and a report.

    Runs that share a compiled program go in one vmapped batch; batches run on an embedded Dask
    cluster (or --scheduler's). Rerunning the same command skips runs already recorded.
    """
    # XLA logs a benign "algebraic simplifier is likely stuck" error line per vmapped adaptive-solver
    # compile; it would bury the progress bar. Set before jaxlib loads (the embedded workers inherit it);
    # a value the user set wins, and real failures still raise.
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
    with _guard():
        _import_heavy(figures=report)
        with _sigint_held():
            import pyarrow.parquet  # noqa: F401

            if workers != 0 or scheduler is not None:
                import distributed  # noqa: F401
        _checkpoint()
        from shoal.scenario.loader import read_source
        from shoal.sim.result import write_atomic
        from shoal.sweep.driver import plan_sweep, run_sweep
        from shoal.sweep.spec import load_spec

        sw = load_spec(spec)
        out_dir = out if out is not None else Path("runs") / slug(sw.name)
        _refuse_other_sweep(out_dir, sw.name, force)
        text = read_source(Path(spec))[0]
        header = f"# The sweep that wrote this folder (from {one_line(spec, limit=200)}).\n"
        body = text if "name" in tomllib.loads(text) else f"name = {json.dumps(sw.name)}\n" + text
        # Everything that bad input can fail is checked (every run still to do validated and built)
        # before --out is created or written: a sweep that fails here leaves it as it was.
        plan = plan_sweep(sw, out_dir, batch_size=batch_size, poll=_checkpoint)  # Ctrl-C heard while planning
        _checkpoint()
        created = _missing_folders(out_dir)
        try:
            try:
                out_dir.mkdir(parents=True, exist_ok=True)
                with _deferred():
                    write_atomic(out_dir / "sweep.toml", lambda p: p.write_text(header + body, encoding="utf-8"))
            except OSError as exc:
                raise OutputError(
                    f"--out {out_dir}: cannot write there ({exc.strerror or exc}); choose a writable folder"
                ) from None
            _checkpoint()
            on_start, on_progress, close = _sweep_progress(progress)
            try:
                outcome = run_sweep(
                    sw, out_dir, batch_size=batch_size, workers=workers, scheduler=scheduler, netcdf=netcdf,
                    on_start=on_start, on_progress=on_progress, poll=_checkpoint, plan=plan, on_note=_note,
                )
            finally:
                close()
        except BaseException:
            _discard_new_sweep(out_dir, created)
            raise
        files = []
        if report:
            from shoal.report.page import REPORT_FILE, write_text_atomic
            from shoal.report.sweep import render_sweep
            from shoal.sweep.report import write_report

            page = render_sweep(outcome.table, sw.swept_keys, sw.name, header + body)
            with _deferred():
                files = write_report(outcome.table, sw.swept_keys, sw.name, out_dir / "report")
                write_text_atomic(out_dir / REPORT_FILE, page)
            _checkpoint()
        elif (out_dir / "report.html").is_file():
            # an older report.html would show fewer runs than the table now holds
            with _deferred():
                (out_dir / "report.html").unlink(missing_ok=True)
            _say(f"removed {out_dir / 'report.html'} (--no-report)")
        counts = ", ".join(f"{n} {s}" for s, n in outcome.counts.items()) or "none"
        skipped = f" ({outcome.skipped} already recorded, skipped)" if outcome.skipped else ""
        _say(f"{outcome.total} runs: {counts}{skipped}; table {out_dir / 'results.parquet'}")
        if files:
            _say(f"report: {out_dir / 'report.html'}, {out_dir / 'report' / 'summary.md'} and {len(files) - 1} figures")
        if outcome.lost:
            raise ShoalError(
                one_line(
                    f"{outcome.lost_runs} runs were not finished ({outcome.lost[0][1]}); rerun the same command "
                    "to complete them (finished runs are kept)"
                )
            )
