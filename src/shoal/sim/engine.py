"""The simulation engine: one compiled chunk function, run on the host chunk by chunk.

:func:`simulate` integrates any system (:mod:`shoal.sim.solvers` says what a system
provides; :class:`shoal.sim.system.ClosedLoop` is the one Shoal builds) with the solver
``settings.solver`` names, and returns a :class:`Trajectory`, or raises a
:class:`~shoal.errors.DivergenceError` naming the time, the vehicle and the remedy. The run
is cut into chunks of log intervals (:func:`shoal.sim.solvers.chunk_logs`), each a call of the
same compiled function, so that memory grows with the log, not with the steps, the progress
bar moves, and Ctrl-C is noticed between chunks (a fraction of a second apart).

:func:`solve` is the same computation as one pure function (a ``lax.scan`` over the chunks):
no host loop, no exceptions, so ``jax.vmap(solve)`` over parameters runs a batch.

JAX's persistent compilation cache is on by default (:func:`configure_compilation_cache`),
so a second run of the same scenario does not compile again.
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading
import time as _time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from pydantic import Field, field_validator, model_validator

from shoal.config import Config, Positive
from shoal.errors import DivergenceError, unknown_message
from shoal.sim import fence
from shoal.sim.solvers import SOLVERS, Carry, Solver, apply_initial_update, bind, chunk_logs

jax.config.update("jax_enable_x64", True)
# Equinox (under diffrax) reports its runtime checks through a host callback by default, and a
# program with a host callback is never written to the persistent compilation cache. The
# engine reads the solver's own status (diffeqsolve(throw=False)) and checks the state for
# NaN itself, so failed checks may just give NaN. Set before equinox is first imported; a
# value the user set wins.
os.environ.setdefault("EQX_ON_ERROR", "nan")


class SolverSettings(Config):
    """[simulation]: how long and how to integrate.

    ``dt`` is the RK4 step, and the first step and log unit of the adaptive solvers: the
    log interval is ``dt * log_every`` for every solver.
    """

    duration: Positive = Field(1000.0, description="simulated time span, s")
    dt: Positive = Field(0.01, description="RK4 step (initial step of the adaptive solvers), s")
    solver: str = Field(
        "rk4",
        description='"rk4" (fixed step), "tsit5" / "dopri5" / "dopri8" (adaptive explicit) or "kvaerno5" '
        "(adaptive implicit, for stiff systems)",
    )
    log_every: int = Field(10, ge=1, description="log every k-th step; the log interval is dt * log_every, s")
    rtol: Positive = Field(
        1e-8, lt=1.0, description="relative tolerance of the adaptive solvers (dimensionless, below 1)"
    )
    atol: Positive = Field(
        1e-8, description="absolute tolerance of the adaptive solvers, in each state entry's units (m, m/s, rad, ...)"
    )
    max_steps: int = Field(2_000_000, ge=1, description="step budget of the adaptive solvers (a count of steps)")
    divergence_bound: Positive = Field(1e6, description="largest |position| (m) or |velocity| (m/s) accepted")

    @field_validator("solver")
    @classmethod
    def _known_solver(cls, v):
        if v not in SOLVERS:
            raise ValueError(unknown_message("solver", v, SOLVERS))
        return v

    @model_validator(mode="after")
    def _dt_within_duration(self):
        if self.dt > self.duration:
            raise ValueError(f"dt = {self.dt} s is longer than duration = {self.duration} s")
        return self

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps: ``ceil(duration / dt)`` (the last one may end past ``duration``)."""
        return max(1, math.ceil(self.duration / self.dt - 1e-9))

    @property
    def n_logs(self) -> int:
        """Number of log intervals (the log holds ``n_logs + 1`` samples, t = 0 included)."""
        return math.ceil(self.n_steps / self.log_every)

    def log_times(self, t0: float = 0.0) -> np.ndarray:
        """Logged times (s): every ``log_every`` steps, and the final step."""
        idx = np.minimum(np.arange(self.n_logs + 1) * self.log_every, self.n_steps)
        return t0 + idx * self.dt

    @property
    def method(self) -> Solver:
        """The solver object ``solver`` names."""
        return SOLVERS[self.solver]()


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Logged states of one run: ``t`` (T,) in s and ``x`` (dict of (T, N, ...) arrays).

    ``steps``: accepted steps; ``rejected``: rejected steps (adaptive solvers); times in s.
    """

    t: np.ndarray
    x: dict
    steps: int
    wall_time_s: float
    compile_time_s: float
    solver: str
    rejected: int = 0


class RawSolution(NamedTuple):
    """What the pure :func:`solve` returns (arrays, so it vmaps).

    ``xs``: logged states (T, N, ...); ``code``: 0, a system status code, or
    ``SOLVER_FAILED`` (-1); ``bad``: where it stopped (see :class:`shoal.sim.solvers.Carry`);
    ``vehicle``: the first offending vehicle; ``steps``, ``rejected``: step counts.
    """

    xs: object
    code: jax.Array
    bad: jax.Array
    vehicle: jax.Array
    steps: jax.Array
    rejected: jax.Array


def _n_vehicles(x0) -> int:
    return int(jnp.shape(jax.tree_util.tree_leaves(x0)[0])[0])


def _plan(system, x0, settings, t0):
    """What :func:`solve` and :func:`simulate` share: the solver, its chunking and ``x0`` in float64."""
    solver = settings.method
    m = chunk_logs(settings, _n_vehicles(x0), solver)
    x0 = jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype=jnp.float64), x0)
    x0 = apply_initial_update(system, x0, t0)  # sensor samples and messages at t0 (if any)
    return solver, m, math.ceil(settings.n_logs / m), solver.make_advance(system, settings, t0, m), x0


def _finish(system, solver, carry):
    """Per-run verdict: (code, vehicle) from the final carry (traceable)."""
    status = system.status(carry.x)
    vehicle = jnp.argmax(status != 0)
    if carry.culprit is not None:  # the vehicle that went bad first (rk4 checks each on its own)
        vehicle = jnp.where(carry.culprit >= 0, carry.culprit, vehicle)
    code = jnp.where(carry.failed, -1, jnp.where(carry.bad >= 0, status[vehicle], 0))
    return code, vehicle


def solve(system, x0, args, settings: SolverSettings, t0: float = 0.0) -> RawSolution:
    """Integrate as one pure function: the chunks of :func:`simulate` in one ``lax.scan``.

    Nothing is raised: inspect ``code`` (0 = success). ``jax.vmap(lambda a: solve(system,
    x0, a, settings))(batch_of_params)`` runs a batch of plants.
    """
    system, args = bind(system, args)  # a loop's numbers come in args: this call's system is made of them
    solver, m, n_chunks, advance, x0 = _plan(system, x0, settings, t0)
    carry0 = solver.init(system, x0, settings)

    def body(carry, c):
        return advance(carry, c * m, args)

    carry, xs = jax.lax.scan(body, carry0, jnp.arange(n_chunks))
    xs = jax.tree_util.tree_map(
        lambda a, a0: jnp.concatenate([a0[None], a.reshape(-1, *a.shape[2:])])[: settings.n_logs + 1], xs, x0
    )
    code, vehicle = _finish(system, solver, carry)
    return RawSolution(xs, code, carry.bad, vehicle, carry.steps, carry.rejected)


def batch_devices() -> int:
    """How many devices a vmapped batch is split over: this process's devices of JAX's default
    backend (one per core on a CPU, as :mod:`shoal` sets up; one per GPU)."""
    return len(jax.local_devices())


def batch_sharding(batch_size: int):
    """The sharding that splits a batch's leading axis over :func:`batch_devices`, or ``None``
    (one device, or a batch that does not divide evenly: pad it to a multiple first).

    The runs of a batch are independent, so each device integrates its share with no
    communication in the loop; on a 2-core CPU a batch runs about 1.9x faster than on one
    device (``benchmarks/README.md``). The numbers agree to round-off (1e-13 relative, tested).
    """
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    devices = jax.local_devices()
    if len(devices) < 2 or batch_size % len(devices):
        return None
    return NamedSharding(Mesh(np.asarray(devices), ("batch",)), PartitionSpec("batch"))


#: A device integrates at most this many vehicles of a batch at once (the batch's runs times their
#: fleet): more runs are taken in blocks, one after the other (``jax.lax.map``), so that a block's
#: working set stays in the core's cache. Measured on the paper's closed loop (benchmarks/README.md,
#: "Column stacks, compute-once fences and blocks": 11 % less CPU time for 1000 runs than all at once).
BATCH_BLOCK_VEHICLES = 192


def _block_runs(runs: int, vehicles_per_run: int) -> int | None:
    """Runs per block for ``runs`` runs of ``vehicles_per_run`` vehicles on one device, or ``None``
    (all at once)."""
    block = max(1, BATCH_BLOCK_VEHICLES // max(1, vehicles_per_run))
    return None if runs <= block else block


def solve_batch(system, x0s, args, settings: SolverSettings, t0: float = 0.0, *, compile_only: bool = False):
    """``jax.vmap`` of :func:`solve` over a batch (leading axis of every leaf of ``x0s`` and
    ``args``), compiled once and split over :func:`batch_devices` when the batch divides evenly.
    Each device integrates its runs in blocks of at most :data:`BATCH_BLOCK_VEHICLES` vehicles.

    Returns the :class:`RawSolution` of the whole batch (leaves with the batch axis first), or
    with ``compile_only`` the compiled function of ``(x0s, args)``.
    """
    first = jax.tree_util.tree_leaves(x0s)[0]
    size = int(np.shape(first)[0])
    vehicles = int(np.shape(first)[1]) if np.ndim(first) > 1 else 1
    sharding = batch_sharding(size)
    devices = 1 if sharding is None else len(sharding.mesh.devices.flat)
    block = _block_runs(size // devices, vehicles)
    one = lambda x, a: solve(system, x, a, settings, t0)

    def local(x, a):  # the runs of one device
        if block is None:
            with fence.batch_of(size // devices):
                return jax.vmap(one)(x, a)
        with fence.batch_of(block):
            return jax.lax.map(lambda xa: one(*xa), (x, a), batch_size=block)

    if sharding is None:
        fn = jax.jit(local)
    else:
        spec = sharding.spec
        fn = jax.jit(jax.shard_map(local, mesh=sharding.mesh, in_specs=(spec, spec), out_specs=spec, check_vma=False))
    compiled = fn.lower(x0s, args).compile()
    return compiled if compile_only else compiled(x0s, args)


#: Fleets of at least this many vehicles are split over the devices (:func:`fleet_shardings`):
#: every even fleet on 2 cores. Measured on RK4 with the paper's model (benchmarks/README.md):
#: 1.9x at 4 vehicles, 1.3-2.0x from 10 to 3000.
FLEET_SPLIT_MIN = 2


def fleet_shardings(trees, n_vehicles: int):
    """Shardings that split every leaf with a leading vehicle axis over this process's devices
    (the rest replicated), one pytree per tree in ``trees``; or ``None`` when the fleet stays on
    one device: one device, fewer than :data:`FLEET_SPLIT_MIN` vehicles, or a fleet that does
    not divide evenly.

    Inside the loop the state is stored vehicle-last (``_FlatState``) and RK4 checks each
    vehicle on its own, so for independent vehicles (a virtual structure:
    :attr:`shoal.sim.system.ClosedLoop.vehicles_independent`, which :func:`simulate` asks) each
    device steps its share with nothing exchanged in the loop: 2.0x on 2 cores at 300 and 3000
    vehicles (``benchmarks/README.md``). A coupled fleet would exchange states every stage (2.8x
    slower at 300 leader-follower vehicles, measured), so it is not split. ``SHOAL_FLEET_SPLIT=0``
    keeps every fleet on one device; ``SHOAL_FORCE_FLEET_SPLIT=1`` splits a coupled fleet too
    (to measure it: ``benchmarks/bench_split.py``).
    """
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    devices = jax.local_devices()
    if (
        len(devices) < 2
        or n_vehicles < FLEET_SPLIT_MIN
        or n_vehicles % len(devices)
        or os.environ.get("SHOAL_FLEET_SPLIT", "").strip() == "0"
    ):
        return None
    mesh = Mesh(np.asarray(devices), ("vehicle",))

    def of(leaf, vehicle_axis):
        shape = np.shape(leaf)
        if len(shape) > vehicle_axis and shape[vehicle_axis] == n_vehicles:
            return NamedSharding(mesh, PartitionSpec(*([None] * vehicle_axis), "vehicle"))
        return NamedSharding(mesh, PartitionSpec())

    return [jax.tree_util.tree_map(lambda leaf, k=k: of(leaf, k), tree) for tree, k in trees]


def _fleet_split(system, settings, trees, n_vehicles):
    """:func:`fleet_shardings` of ``trees`` for a fixed-step run of independent vehicles, else ``None``.

    Only RK4 checks each vehicle on its own; an adaptive solver's step-size control takes a
    norm over the whole fleet every step, which a split fleet would exchange (Tsit5 on 4 split
    vehicles ran 28x slower, and gained nothing at 300)."""
    if settings.method.adaptive:
        return None
    # optional in the engine's protocol (any system may be integrated; solvers.py, "bind")
    if getattr(system, "vehicles_independent", False) or os.environ.get("SHOAL_FORCE_FLEET_SPLIT") == "1":
        return fleet_shardings(trees, n_vehicles)
    return None


def compile_solve(system, x0, args, settings: SolverSettings, t0: float = 0.0):
    """:func:`solve` for one run, compiled: a function of ``(x0, args)`` returning its
    :class:`RawSolution`. A large fleet of independent vehicles is split over the devices as
    :func:`simulate` splits it (the same numbers to round-off)."""
    split = _fleet_split(system, settings, [(x0, 0), (args, 0)], _n_vehicles(x0))
    fn = lambda x, a: solve(system, x, a, settings, t0)
    jitted = jax.jit(fn) if split is None else jax.jit(fn, in_shardings=tuple(split))
    return jitted.lower(x0, args).compile()


def simulate(
    system, x0, args, settings: SolverSettings, *, t0: float = 0.0, names=None, progress: Callable | None = None
) -> Trajectory:
    """Integrate ``system`` from ``x0`` and return the logged trajectory (module docstring).

    ``args``: the parameter pytree passed to ``system.vector_field``. ``progress(fraction)``
    is called with 0.0 every 0.1 s while compiling and after every chunk; an exception it
    raises (a caller's pending interrupt, say) stops the run there. Raises :class:`DivergenceError` (one line: time, vehicle,
    remedy) if the run diverges or the solver gives up; a ``KeyboardInterrupt`` between
    chunks propagates with nothing half-done.
    """
    live = bind(system, args)[0]  # the system made of args' numbers (a loop passes itself as args)
    solver, m, n_chunks, advance, x0 = _plan(live, x0, settings, t0)
    start = _time.perf_counter()
    # one program, not op by op; the numbers are its arguments, so another gain compiles nothing new
    carry = jax.jit(lambda x, a: solver.init(bind(live, a)[0], x, settings))(x0, args)

    k0 = jnp.asarray(0, dtype=jnp.int64)
    n = _n_vehicles(x0)
    split = _fleet_split(system, settings, [(carry, 0), (k0, 0), (args, 0)], n)
    if split is not None:  # each device steps its share of the vehicles
        carry_s, k0_s, args_s = split
        (xs_s,) = fleet_shardings([(jax.eval_shape(advance, carry, k0, args)[1], 1)], n)  # the logs' layout
        carry, args = jax.device_put(carry, carry_s), jax.device_put(args, args_s)

    def compile_all():
        if split is None:
            step = jax.jit(advance).lower(carry, k0, args).compile()
        else:
            step = jax.jit(advance, in_shardings=(carry_s, k0_s, args_s), out_shardings=(carry_s, xs_s))
            step = step.lower(carry, k0, args).compile()
        return step, jax.jit(lambda c, a: _finish(bind(live, a)[0], solver, c)).lower(carry, args).compile()

    step, verdict = _interruptible(compile_all, poll=None if progress is None else lambda: progress(0.0))
    compile_time = _time.perf_counter() - start
    start = _time.perf_counter()
    logs = []
    for c in range(n_chunks):
        carry, xs = step(carry, jnp.asarray(c * m, dtype=jnp.int64), args)
        logs.append(xs)
        stopped = bool(carry.bad >= 0) or bool(carry.failed)
        if progress is not None:
            progress(1.0 if stopped else (c + 1) / n_chunks)
        if stopped:
            break
    code, vehicle = (int(v) for v in verdict(carry, args))
    wall = _time.perf_counter() - start
    if code != 0:
        raise DivergenceError(_divergence_message(live, solver, settings, carry, code, int(vehicle), names, t0))
    xs = jax.tree_util.tree_map(
        lambda a0, *chunks: np.concatenate([np.asarray(a0)[None], *(np.asarray(ch) for ch in chunks)])[
            : settings.n_logs + 1
        ],
        x0,
        *logs,
    )
    return Trajectory(
        t=settings.log_times(t0),
        x=xs,
        steps=int(carry.steps),
        rejected=int(carry.rejected),
        wall_time_s=wall,
        compile_time_s=compile_time,
        solver=settings.solver,
    )


def _interruptible(fn, poll=None):
    """``fn()`` on a worker thread while this thread waits in short slices, calling ``poll()``.

    Compiling a large program takes seconds inside XLA, where Python cannot deliver a
    KeyboardInterrupt; waiting here lets Ctrl-C through within a tenth of a second (the worker
    then finishes on its own, or dies with the process). ``poll`` lets a caller stop the wait
    for an interrupt it recorded but could not raise at the time.
    """
    box: dict = {}

    def work():
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001  (handed to the waiting thread)
            box["error"] = exc

    if poll is not None:
        poll()
    worker = threading.Thread(target=work, name="shoal-compile", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.1)
        if poll is not None:
            poll()
    if "error" in box:
        raise box["error"]
    return box["value"]


def status_message(system, settings: SolverSettings, raw: RawSolution, *, t0: float = 0.0, names=None) -> str:
    """The one-line verdict of a run from :func:`solve` (or one run of a vmapped batch): ``""``
    when it succeeded, else what :func:`simulate` would raise (time, vehicle, remedy)."""
    code = int(raw.code)
    if code == 0:
        return ""
    solver = settings.method
    carry = Carry(None, raw.bad, jnp.asarray(code == -1), raw.steps, raw.rejected, None)
    return _divergence_message(system, solver, settings, carry, code, int(raw.vehicle), names, t0)


def _divergence_message(system, solver, settings, carry, code, vehicle, names, t0) -> str:
    remedy = "; ".join(r for r in (solver.remedy, getattr(system, "remedy", "")) if r)
    if code == -1:
        when = solver.stop_time(carry, settings, t0) if int(carry.bad) >= 0 else float(settings.log_times(t0)[-1])
        return (
            f"{settings.solver} failed before t = {when:.4g} s (step size too small, or max_steps = "
            f"{settings.max_steps} reached); {remedy}"
        )
    who = names[vehicle] if names is not None else f"vehicle {vehicle}"
    what = system.failure_message(code) if hasattr(system, "failure_message") else f"status {code}"
    if int(carry.bad) == 0:
        # Stopped before the first step: the initial state itself is out of range, so no step size
        # (nor gains) would help.
        return (
            f"the initial state of {who} is out of range at t = {t0:.4g} s, before any step: {what}; "
            f"check {who}'s eta0 and nu0, or raise simulation.divergence_bound"
        )
    when = solver.stop_time(carry, settings, t0)
    return f"{settings.solver} diverged at t = {when:.4g} s, {who}: {what}; {remedy}"


_CACHE_CONFIGURED = False


def default_cache_dir() -> Path | None:
    """Where compiled programs are kept: ``$SHOAL_JAX_CACHE_DIR``, else ``$XDG_CACHE_HOME/shoal/jax``
    (``~/.cache/shoal/jax``). ``SHOAL_JAX_CACHE_DIR=0`` (or empty) turns the cache off."""
    env = os.environ.get("SHOAL_JAX_CACHE_DIR")
    if env is not None:
        return None if env.strip() in ("", "0") else Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "shoal" / "jax"


def configure_compilation_cache() -> Path | None:
    """Turn on JAX's persistent compilation cache (once per process) unless already set.

    Called when :mod:`shoal.sim.engine` is imported, before anything compiles (JAX decides at
    its first compilation whether the cache is in use). A cache directory the caller set
    (``jax.config.update("jax_compilation_cache_dir", ...)``) is left alone. A directory that
    cannot be created turns the cache off, silently: the cache only saves time.
    """
    global _CACHE_CONFIGURED
    if _CACHE_CONFIGURED:
        return None
    _CACHE_CONFIGURED = True
    if jax.config.jax_compilation_cache_dir:
        return Path(jax.config.jax_compilation_cache_dir)
    path = default_cache_dir()
    if path is None:
        return None
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", str(path))
    # Every program, however quick to compile: a second run then compiles nothing at all. The small ones
    # (the initial carry, the verdict, the logged signals, a few array conversions) take 0.01-0.05 s
    # each to compile and about 1 ms to read back.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return path


# On by default, before anything compiles: JAX decides once per process, at its first
# compilation, whether the persistent cache is in use.
configure_compilation_cache()

__all__ = [
    "RawSolution",
    "SolverSettings",
    "Trajectory",
    "batch_devices",
    "batch_sharding",
    "compile_solve",
    "configure_compilation_cache",
    "fleet_shardings",
    "simulate",
    "solve",
    "solve_batch",
    "status_message",
]
