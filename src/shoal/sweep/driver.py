"""A whole sweep, from its file to its table: expand, validate and batch the runs, skip the ones
already recorded, execute the rest, merge the table. The command (``shoal sweep``) adds the
progress bar, Ctrl-C and the report; this module prints nothing.

:func:`plan_sweep` does everything that can fail on bad input (expanding the sweep, validating
and building every run still to do) and only reads the output folder; :func:`run_sweep` then
creates and writes it. The command writes ``sweep.toml`` between the two, so that a sweep with a
bad run leaves its ``--out`` exactly as it was (or absent)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from shoal.sweep.batch import plan_batches
from shoal.sweep.execute import execute
from shoal.sweep.spec import SweepSpec, expand, n_runs
from shoal.sweep.store import Store

#: Runs per vmapped batch, unless told otherwise.
DEFAULT_BATCH_SIZE = 32


@dataclasses.dataclass
class Outcome:
    """What a sweep did: counts, the merged table, and the batches that were lost."""

    total: int
    skipped: int
    table: object = None
    lost: list = dataclasses.field(default_factory=list)  # (number of runs, reason)
    counts: dict = dataclasses.field(default_factory=dict)  # {status: runs} in the table
    damaged: list = dataclasses.field(default_factory=list)  # (where an unreadable part is now, why)

    @property
    def lost_runs(self) -> int:
        return sum(n for n, _ in self.lost)


def items_of(runs) -> list[dict]:
    keys = ("index", "design", "replicate", "values", "document", "sha")
    return [{k: getattr(r, k) for k in keys} for r in runs]


@dataclasses.dataclass(frozen=True)
class Plan:
    """A validated sweep: its runs, the ones already recorded in ``out``, and the batches of the rest."""

    spec: SweepSpec
    out: Path
    runs: list
    done: frozenset
    batches: list


#: Most runs one sweep plans at once. Planning holds every run's document and validates and builds
#: each (a few ms a run): a 10^6-run sweep took minutes and gigabytes before its first run.
#: ``SHOAL_MAX_SWEEP_RUNS`` raises it (to at most spec.MAX_RUNS).
MAX_PLANNED_RUNS = 100_000


def max_planned_runs() -> int:
    """:data:`MAX_PLANNED_RUNS`, or ``$SHOAL_MAX_SWEEP_RUNS`` where it is set to a whole number."""
    import os

    text = os.environ.get("SHOAL_MAX_SWEEP_RUNS", "").strip()
    return int(text) if text.isdigit() and int(text) > 0 else MAX_PLANNED_RUNS


def _refuse_large(spec: SweepSpec, n: int, limit: int) -> None:
    """A one-line refusal of a sweep of ``n`` runs, with what planning and the table would take.

    The times and sizes are measured on the sweep's first run: validating and building it
    (planning does it for every run), and the pre-flight estimate of its Result (what
    ``--netcdf`` would write per run). Nothing else is expanded.
    """
    import time

    from shoal.errors import ScenarioError, one_line
    from shoal.scenario.preflight import estimate

    first = _first_run(spec)
    times = []
    for _ in range(2):  # the second is what every other run costs (the first also sets up the process)
        start = time.perf_counter()
        plan_batches(items_of([first]), spec.source, 1)
        times.append(time.perf_counter() - start)
    per_run = times[-1]
    from shoal.scenario import validate

    netcdf = estimate(validate(first.document, spec.source))["log_bytes"]
    table = 8 * (len(spec.swept_keys) + 64)  # a row: the swept values and about 64 metric columns
    raise ScenarioError(
        one_line(
            f"{spec.source}: the sweep has {n:,} runs, more than the {limit:,} Shoal plans at once: planning alone "
            f"(validating and building every run, {per_run * 1e3:.0f} ms each here) would take about "
            f"{_duration(n * per_run)} before the first run, and the results table about {_size(n * table)} "
            f"({_size(n * netcdf)} more with --netcdf); split it into sweeps of at most {limit:,} runs (fewer "
            "grid values, or one sweep per value of a key with [set]), or raise SHOAL_MAX_SWEEP_RUNS"
        )
    )


def _first_run(spec: SweepSpec):
    """The sweep's first run alone (its first grid point, design sample and replicate)."""
    first = dataclasses.replace(
        spec,
        grid={k: v[:1] for k, v in spec.grid.items()},
        sample=None if spec.sample is None else dataclasses.replace(spec.sample, count=1),
        monte_carlo=None if spec.monte_carlo is None else dataclasses.replace(spec.monte_carlo, count=1),
    )
    return expand(first)[0]


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _size(n_bytes: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.1f} {unit}"
    return f"{n_bytes:.0f} B"


def plan_sweep(spec: SweepSpec, out: Path, *, batch_size: int = DEFAULT_BATCH_SIZE, poll=None) -> Plan:
    """Expand ``spec``, find the runs ``out`` already records, and validate, build and batch the others.

    A bad value raises a one-line ScenarioError naming the run and the key. Nothing is created or
    written: ``out`` is only read (it need not exist). A sweep of more than :func:`max_planned_runs`
    runs is refused before anything is expanded, with what planning it would take. ``poll()`` is
    called between runs while they are planned (it may raise to stop: Ctrl-C).
    """
    n, limit = n_runs(spec), max_planned_runs()
    if n > limit:
        _refuse_large(spec, n, limit)
    runs = expand(spec)
    done = Store(out, spec.swept_keys).done(runs)
    todo = [r for r in runs if r.index not in done]
    batches = plan_batches(items_of(todo), spec.source, batch_size, poll=poll)
    return Plan(spec=spec, out=Path(out), runs=runs, done=frozenset(done), batches=batches)


def run_sweep(spec: SweepSpec, out: Path, *, batch_size: int = DEFAULT_BATCH_SIZE, workers: int | None = None,
              scheduler: str | None = None, netcdf: bool = False, on_start=None, on_progress=None, poll=None,
              plan: Plan | None = None, on_note=None) -> Outcome:
    """Run ``spec`` into the folder ``out`` (layout in :mod:`shoal.sweep.store`).

    ``on_note(text)`` for each thing the user should know that does not stop the sweep (a part that
    could not be read, moved aside); ``on_start(total, skipped)`` once the runs are planned; ``on_progress(runs)`` after each
    batch is recorded; ``poll()`` often (it may raise to stop: Ctrl-C). Every run is validated
    before anything runs or is written (:func:`plan_sweep`; pass its ``plan`` to skip doing it
    again): a bad value raises a one-line ScenarioError naming the run and the key.
    """
    if plan is None:
        plan = plan_sweep(spec, out, batch_size=batch_size)
    elif plan.spec is not spec or plan.out != Path(out):
        raise ValueError("run_sweep: the plan is of another sweep or folder")
    runs, done, batches = plan.runs, plan.done, plan.batches
    store = Store(out, spec.swept_keys)
    store.open()
    outcome = Outcome(total=len(runs), skipped=len(done))
    outcome.damaged = store.set_aside_damaged()  # (the plan did not count their runs as done)
    for moved, why in outcome.damaged if on_note is not None else ():
        on_note(f"{store.parts / moved.name} could not be read ({why}); moved to {moved}, its runs run again")
    if on_start is not None:
        on_start(len(runs), len(done))

    def on_done(batch, result):
        for run_id, data in result["netcdf"].items():
            store.write_netcdf(run_id, data)
        store.write_part(result["rows"])
        if on_progress is not None:
            on_progress(len(batch.items))

    def on_lost(batch, reason):
        outcome.lost.append((len(batch.items), reason))
        if on_progress is not None:
            on_progress(0)

    execute(batches, source=spec.source, netcdf=netcdf, workers=workers, scheduler=scheduler, on_done=on_done,
            on_lost=on_lost, poll=poll)
    if poll is not None:
        poll()
    outcome.table = store.merge(runs)
    statuses = outcome.table.column("status").to_pylist()
    outcome.counts = {s: statuses.count(s) for s in sorted(set(statuses))}
    return outcome


__all__ = ["DEFAULT_BATCH_SIZE", "Outcome", "Plan", "plan_sweep", "run_sweep"]
