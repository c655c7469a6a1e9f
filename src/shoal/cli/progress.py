"""Progress bars: a run's (compiling, simulating) and a sweep's (runs, runs/s, ETA)."""

from __future__ import annotations

import time

from shoal.cli.common import _console
from shoal.cli.interrupts import _checkpoint
from shoal.errors import one_line


def _simulate(sc, show_progress: bool):
    from shoal.runner import run as run_scenario

    # The engine calls back while compiling and after every chunk. An interrupt that was recorded
    # but swallowed where it landed (inside a C extension's conversion, or a garbage-collector hook)
    # is raised there, so it stops the run within a chunk instead of at its end.
    if not show_progress:
        ds = run_scenario(sc, progress=lambda fraction: _checkpoint())
        _checkpoint()
        return ds
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (
        TextColumn("{task.description}", markup=False, style="bold"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f}%", markup=False),
        TimeElapsedColumn(),
    )
    name = one_line(sc.name, limit=60)
    with Progress(*columns, console=_console(stderr=True), transient=False) as bar:
        task = bar.add_task(f"compiling and simulating {name} ({sc.simulation.solver})", total=1.0)
        started = time.perf_counter()

        def update(fraction):
            _checkpoint()
            bar.update(task, completed=float(fraction), description=f"simulating {name} ({sc.simulation.solver})")

        ds = run_scenario(sc, progress=update)
        _checkpoint()
        bar.update(task, completed=1.0, description=f"simulated {name} in {time.perf_counter() - started:.1f} s")
    return ds


def _sweep_progress(show: bool):
    """(on_start, on_progress, close) for a bar of runs with runs/s and the time left."""
    if not show:
        return (lambda total, skipped: None), (lambda n: _checkpoint()), (lambda: None)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn
    from rich.text import Text

    def mean_rate(task):
        elapsed = task.finished_time if task.finished else task.elapsed
        return task.completed / elapsed if elapsed and task.completed else None

    class Rate(ProgressColumn):
        def render(self, task):
            rate = mean_rate(task)
            return Text("     - runs/s" if rate is None else f"{rate:6.3g} runs/s")

    class Eta(ProgressColumn):  # from the mean rate so far (batches finish in bursts)
        def render(self, task):
            rate = mean_rate(task)
            if task.finished:
                return Text("ETA 0:00:00")
            if rate is None:
                return Text("ETA -:--:--")
            left = round((task.total - task.completed) / rate)
            return Text(f"ETA {left // 3600}:{left // 60 % 60:02d}:{left % 60:02d}")

    bar = Progress(
        TextColumn("{task.description}", markup=False, style="bold"),
        BarColumn(),
        MofNCompleteColumn(),
        Rate(),
        Eta(),
        console=_console(stderr=True),
        transient=False,
    )
    state = {}

    def on_start(total, skipped):
        bar.start()
        note = f" ({skipped} already recorded)" if skipped else ""
        state["task"] = bar.add_task(f"sweep{note}", total=total - skipped)

    def on_progress(n):
        _checkpoint()
        bar.advance(state["task"], n)

    def close():
        # A bar that never started (a run failed validation, Ctrl-C before the first batch) prints
        # nothing: rich's stop() would still write a newline to a non-terminal, ahead of the error line.
        if "task" in state:
            bar.stop()

    return on_start, on_progress, close
