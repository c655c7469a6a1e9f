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
from shoal.sweep.spec import SweepSpec, expand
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


def plan_sweep(spec: SweepSpec, out: Path, *, batch_size: int = DEFAULT_BATCH_SIZE) -> Plan:
    """Expand ``spec``, find the runs ``out`` already records, and validate, build and batch the others.

    A bad value raises a one-line ScenarioError naming the run and the key. Nothing is created or
    written: ``out`` is only read (it need not exist).
    """
    runs = expand(spec)
    done = Store(out, spec.swept_keys).done(runs)
    todo = [r for r in runs if r.index not in done]
    batches = plan_batches(items_of(todo), spec.source, batch_size)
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
