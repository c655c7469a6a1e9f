"""Batches: runs that share a compiled program, integrated in one ``jax.vmap`` over the engine's ``solve``.

Which runs may share a batch is decided by comparing what was built, not by guessing from
the sweep's keys. A built closed loop is a pytree (:mod:`shoal.pytree`): every number it holds
(gains, the model's parameters, the path, the formation's slots, the current, the noise levels,
the links' rates, the divergence bound) is a leaf, and everything else (names, flags, counts,
the structure of each component) is its static part. :func:`shape_key` is that structure, the
leaves' shapes and dtypes, the same for the initial state ``x0``, and the solver settings'
fingerprint. The compiled program takes the loop's leaves and ``x0`` as arguments, so two runs
with equal keys compute the same function of their numbers, whatever keys the sweep varies, and
``jax.vmap`` over those runs runs them both. A number that decides the program's shape (a sample
period in steps, the legs of a lawnmower, whether a lag is on) is static, so runs that differ in
it are compiled apart, never merged.

:func:`run_batch` is what a worker runs: it validates and builds each run again, checks the
keys once more (a batch whose runs differ is split, never merged), stacks ``x0`` and the loops,
pads the batch to the size the driver chose (the last run repeated, so that every batch of a
group has one compiled shape), integrates, and returns one row per run: its metrics
(:func:`shoal.metrics.compute` on the Result :func:`shoal.runner.make_result` builds), or its
status and one-line error when it diverged.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import math
import os
import socket
import time

import numpy as np

from shoal import pytree
from shoal.pytree import fingerprint

#: Row columns every sweep table has, before the swept values and the metrics.
BASE_COLUMNS = (
    "run_id",
    "design",
    "replicate",
    "seed",
    "status",
    "error",
    "scenario_sha",
    "batch",
    "batch_size",
    "compile_time_s",
    "wall_time_s",
    "worker",
)
#: Columns that depend on the machine and the batching, not on the run (left out when tables are compared).
TIMING_COLUMNS = ("batch", "batch_size", "compile_time_s", "wall_time_s", "worker")
#: A run's final statuses; a rerun skips runs recorded with one of them and retries the others.
FINAL_STATUSES = ("ok", "diverged")
METRIC_PREFIX = "metric."


# -- the structure of a run ------------------------------------------------------------------------


def shape_key(built):
    """The key under which runs share a compiled program (module docstring): the pytree structure
    of the built closed loop and of its initial state (their static parts and their leaves' shapes
    and dtypes, :func:`shoal.pytree.structure`), and the solver settings' fingerprint."""
    return (
        pytree.structure(built.system),
        pytree.structure(built.x0),
        fingerprint(built.settings),
    )


def key_digest(key) -> str:
    """A short, stable-within-a-process label of a shape key (for batch names)."""
    return hashlib.sha1(repr(key).encode("utf-8", "backslashreplace")).hexdigest()[:10]


# -- a worker's batch -------------------------------------------------------------------------------


def _scenario(item: dict, source: str):
    from shoal.scenario import validate
    from shoal.scenario.preflight import preflight

    sc = validate(item["document"], f"{source}: run {item['index']}")
    preflight(sc)
    return sc


#: Compiled batch programs of this process, by (shape key, batch size); the last few are kept.
_COMPILED: collections.OrderedDict = collections.OrderedDict()
_COMPILED_LIMIT = 8


def _programs(rep, key, size: int, x0, params, spread: bool = False):
    """The compiled vmapped solve and outputs of ``rep``'s shape at batch ``size`` (split over the
    devices with ``spread``); compile time (s)."""
    import jax
    import jax.numpy as jnp

    from shoal.sim.engine import batch_sharding, solve, solve_batch

    cache_key = (key, size, spread)
    if cache_key in _COMPILED:
        _COMPILED.move_to_end(cache_key)
        return (*_COMPILED[cache_key], 0.0)
    system, settings = rep.system, rep.settings
    ts = jnp.asarray(settings.log_times())
    start = time.perf_counter()
    sharding = batch_sharding(size) if spread else None
    if sharding is None:
        run = jax.jit(jax.vmap(lambda x, p: solve(system, x, p, settings))).lower(x0, params).compile()  # p: a loop
    else:
        run = solve_batch(system, x0, params, settings, compile_only=True)
    xs_shape = jax.eval_shape(jax.vmap(lambda x, p: solve(system, x, p, settings).xs), x0, params)
    out_fn = jax.vmap(lambda xs, p: system.outputs_over_time(ts, xs, p))
    out_jit = jax.jit(out_fn) if sharding is None else jax.jit(out_fn, in_shardings=(sharding, sharding))
    outputs = out_jit.lower(xs_shape, params).compile()
    compile_time = time.perf_counter() - start
    _COMPILED[cache_key] = (run, outputs)
    while len(_COMPILED) > _COMPILED_LIMIT:
        _COMPILED.popitem(last=False)
    return run, outputs, compile_time


def _stack(trees, size: int, dtype=np.float64):
    """Stack pytrees along a new leading axis, padded to ``size`` with the last one repeated; every
    leaf cast to ``dtype`` (``None``: each leaf keeps its own, a Python float becoming float64)."""
    import jax

    trees = list(trees) + [trees[-1]] * (size - len(trees))
    return jax.tree_util.tree_map(lambda *leaves: np.stack([np.asarray(v, dtype=dtype) for v in leaves]), *trees)


def flat_metrics(metrics: dict, prefix: str = METRIC_PREFIX) -> dict:
    """The numeric entries of a metrics dict as ``{"metric.a.b": value}`` (text entries left out;
    the timings are the row's own columns)."""
    out = {}
    for k, v in metrics.items():
        if k in ("wall_time_s", "compile_time_s"):
            continue
        if isinstance(v, dict):
            out.update(flat_metrics(v, f"{prefix}{k}."))
        elif v is None or isinstance(v, bool | int | float):
            out[f"{prefix}{k}"] = v
    return out


def _base_row(item: dict) -> dict:
    fleet = item["document"].get("fleet")
    return {
        "run_id": item["index"],
        "design": item["design"],
        "replicate": item["replicate"],
        "seed": fleet.get("seed") if isinstance(fleet, dict) else None,
        "scenario_sha": item["sha"],
        "values": item["values"],
    }


def run_batch(items: list[dict], *, source: str = "sweep", pad_to: int | None = None, netcdf: bool = False,
              poll=None, spread: bool = True) -> dict:
    """Run ``items`` (one dict per run: index, design, replicate, values, document, sha) as vmapped
    batches; return ``{"rows": [...], "netcdf": {run_id: bytes}}``.

    ``pad_to``: the batch size to compile for (the driver's, so that every batch of a group has
    one shape). ``poll()`` is called while the batch integrates (an exception it raises stops the
    wait: the in-process executor's Ctrl-C). A run that diverges is a row with status
    ``diverged`` and the engine's one-line message; a run whose result cannot be made is a row
    with status ``error``.

    ``spread``: split each batch over this process's devices (every core of a CPU, every GPU;
    :func:`shoal.sim.engine.batch_sharding`), padding it to a multiple of their number. Off where
    several worker processes already share the machine's cores.
    """
    from shoal.errors import ShoalError, one_line
    from shoal.scenario import build
    from shoal.sim.engine import batch_devices

    rows, files = [], {}
    groups: dict = {}
    for item in items:
        try:
            sc = _scenario(item, source)
            b = build(sc)
        except ShoalError as exc:
            rows.append({**_base_row(item), "status": "invalid", "error": one_line(str(exc))})
            continue
        groups.setdefault(shape_key(b), []).append((item, sc, b))
    devices = batch_devices() if spread else 1
    for key, members in groups.items():
        size = max(pad_to or 0, len(members)) if len(groups) == 1 else len(members)
        padded = -(-size // devices) * devices  # padded runs repeat the last one and are dropped
        split = devices > 1 and padded <= 2 * size  # never more than double a batch's memory
        rows += _run_group(key, members, padded if split else size, netcdf, files, poll, split)
    return {"rows": rows, "netcdf": files}


def _run_group(key, members, size: int, netcdf: bool, files: dict, poll, spread: bool = False) -> list[dict]:
    import jax

    from shoal import metrics as metrics_mod
    from shoal.errors import one_line
    from shoal.runner import make_result
    from shoal.sim.engine import RawSolution, _interruptible, status_message

    rep = members[0][2]
    x0 = _stack([b.x0 for _, _, b in members], size)
    params = _stack([b.system for _, _, b in members], size, dtype=None)  # every number of each run's loop
    compile_all = lambda: _programs(rep, key, size, x0, params, spread)
    # Compiling a vmapped adaptive solver takes seconds inside XLA: wait for it where Ctrl-C gets through.
    run, outputs, compile_time = _interruptible(compile_all, poll=poll) if poll is not None else compile_all()
    start = time.perf_counter()

    def integrate():
        raw = run(x0, params)
        outs = outputs(raw.xs, params)
        return jax.tree_util.tree_map(np.asarray, raw), jax.tree_util.tree_map(np.asarray, outs)

    raw, outs = _interruptible(integrate, poll=poll) if poll is not None else integrate()
    wall = time.perf_counter() - start
    worker = f"{socket.gethostname()}:{os.getpid()}"
    rows = []
    for i, (item, sc, b) in enumerate(members):
        row = {
            **_base_row(item),
            "batch": key_digest(key),
            "batch_size": len(members),
            "compile_time_s": compile_time,
            "wall_time_s": wall / len(members),
            "worker": worker,
        }
        one = RawSolution(*(jax.tree_util.tree_map(lambda a, i=i: a[i], part) for part in raw))
        message = status_message(b.system, b.settings, one, names=b.names)
        if message:
            rows.append({**row, "status": "diverged", "error": one_line(message)})
            continue
        try:
            xs = one.xs
            out_i = jax.tree_util.tree_map(lambda a, i=i: a[i], outs)
            ds = make_result(
                sc, b, xs, out_i, solver=b.settings.solver, steps=int(one.steps), rejected=int(one.rejected),
                wall_time_s=wall / len(members), compile_time_s=compile_time,
            )
            metrics = metrics_mod.compute(ds)
            if netcdf:
                files[item["index"]] = _netcdf_bytes(ds)
        except Exception as exc:  # noqa: BLE001 - recorded in the run's row, the sweep goes on
            rows.append({**row, "status": "error", "error": one_line(f"{exc.__class__.__name__}: {exc}")})
            continue
        rows.append({**row, "status": "ok", "error": None, **flat_metrics(metrics)})
    return rows


def _netcdf_bytes(ds) -> bytes:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "result.nc")
        ds.to_netcdf(path, engine="h5netcdf")
        with open(path, "rb") as fh:
            return fh.read()


# -- the driver's grouping ----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Batch:
    """Runs that share a compiled program, and the size it is compiled for."""

    items: tuple  # the run dicts run_batch takes
    pad_to: int
    group: str  # the shape key's digest


def plan_batches(runs, source: str, batch_size: int, validated: dict | None = None, poll=None) -> list[Batch]:
    """Validate and build every run (a bad value names the run and the key), group the runs by
    :func:`shape_key` and cut each group into batches of at most ``batch_size`` of one size
    (balanced, the last padded), in the order of the runs. A batch is also kept small enough that
    its logs (the pre-flight's estimate per run) take at most a quarter of this machine's memory.
    ``poll()``, where given, is called before each run (it may raise to stop: Ctrl-C)."""
    from shoal.scenario import build
    from shoal.scenario.preflight import estimate, memory_budget_bytes

    groups: dict = {}
    log_bytes: dict = {}
    for item in runs:
        if poll is not None:
            poll()
        sc = _scenario(item, source)
        key = shape_key(build(sc))
        groups.setdefault(key, []).append(item)
        log_bytes.setdefault(key, estimate(sc)["log_bytes"])
    budget = memory_budget_bytes() // 2  # a batch's logs: at most a quarter of this machine's memory
    out = []
    for key, members in groups.items():
        fits = max(1, int(budget // max(log_bytes[key], 1.0)))
        n_batches = math.ceil(len(members) / min(batch_size, fits))
        size = math.ceil(len(members) / n_batches)
        for k in range(n_batches):
            chunk = members[k * size : (k + 1) * size]
            out.append(Batch(items=tuple(chunk), pad_to=size, group=key_digest(key)))
    out.sort(key=lambda b: b.items[0]["index"])
    return out


__all__ = [
    "BASE_COLUMNS",
    "FINAL_STATUSES",
    "TIMING_COLUMNS",
    "Batch",
    "fingerprint",
    "flat_metrics",
    "plan_batches",
    "run_batch",
    "shape_key",
]
