"""The simulation engine: one compiled loop over the whole fleet.

Two solvers integrate the same vector field (:class:`shoal.sim.system.ClosedLoop`):

* ``"rk4"``: fixed-step classical Runge-Kutta as one ``jax.lax.scan`` over log
  intervals, each an inner loop of ``log_every`` steps, so memory grows with the
  number of logged samples, not of steps.
* ``"kvaerno5"``: diffrax's L-stable implicit (ESDIRK) Kvaerno 5(4) method with a PID
  step-size controller at ``rtol``/``atol``; for stiff transients such as the paper's
  start, where forces near 10^6 N make explicit RK4 at dt = 0.01 s diverge. It saves
  at the same log times as RK4 would.

Both watch every step for divergence: a non-finite state, a position or velocity
beyond ``divergence_bound``, or pitch at the Euler-angle singularity. The first
offence stops the run with a :class:`DivergenceError` naming the time, the vehicle
and what to change; no result is produced from a diverged run.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from shoal.errors import DivergenceError, ParameterError
from shoal.kinematics import PITCH_SINGULARITY_COS
from shoal.sim.integrators import rk4_step

jax.config.update("jax_enable_x64", True)

SOLVERS = ("rk4", "kvaerno5")

#: Status codes carried through the loop.
OK, NONFINITE, OUT_OF_BOUND, PITCH_SINGULAR, SOLVER_FAILED = 0, 1, 2, 3, 4


@dataclasses.dataclass(frozen=True)
class SolverSettings:
    """How to integrate.

    Attributes:
        duration: simulated time span in s (> 0).
        dt: RK4 step in s (> 0); for ``kvaerno5`` the initial step guess.
        log_every: keep every k-th RK4 step; the log interval is ``dt * log_every``
            for both solvers.
        solver: ``"rk4"`` or ``"kvaerno5"``.
        rtol, atol: tolerances of the adaptive solver.
        max_steps: step budget of the adaptive solver.
        divergence_bound: largest |position| (m) or |velocity| (m/s, rad/s) accepted.
    """

    duration: float = 1000.0
    dt: float = 0.01
    log_every: int = 10
    solver: str = "rk4"
    rtol: float = 1e-8
    atol: float = 1e-8
    max_steps: int = 2_000_000
    divergence_bound: float = 1e6

    def __post_init__(self):
        for key in ("duration", "dt", "rtol", "atol", "divergence_bound"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"simulation.{key} must be a finite number > 0, got {v!r}")
        if self.solver not in SOLVERS:
            from shoal.errors import did_you_mean

            raise ParameterError(
                f"simulation.solver '{self.solver}' is unknown{did_you_mean(self.solver, SOLVERS)}; "
                f"choose one of {', '.join(SOLVERS)}"
            )
        if not isinstance(self.log_every, int) or self.log_every < 1:
            raise ParameterError(f"simulation.log_every must be an integer >= 1, got {self.log_every!r}")
        if not isinstance(self.max_steps, int) or self.max_steps < 1:
            raise ParameterError(f"simulation.max_steps must be an integer >= 1, got {self.max_steps!r}")
        if self.dt > self.duration:
            raise ParameterError(f"simulation.dt = {self.dt} s is longer than the duration {self.duration} s")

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


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Logged states of one run: ``t`` (T,) in s and ``x`` (dict of (T, N, ...) arrays)."""

    t: np.ndarray
    x: dict
    steps: int
    wall_time_s: float
    compile_time_s: float
    solver: str


def _status(x, bound):
    """Per-vehicle status code (N,) for state ``x``."""
    finite = jnp.all(jnp.isfinite(x["eta"]), -1) & jnp.all(jnp.isfinite(x["nu"]), -1)
    for name, leaf in x.items():
        if name not in ("eta", "nu"):
            finite &= jnp.all(jnp.isfinite(jnp.reshape(leaf, (leaf.shape[0], -1))), -1)
    big = (jnp.max(jnp.abs(x["eta"][:, :3]), -1) > bound) | (jnp.max(jnp.abs(x["nu"]), -1) > bound)
    pitch = jnp.abs(jnp.cos(x["eta"][:, 4])) < PITCH_SINGULARITY_COS
    code = jnp.where(~finite, NONFINITE, jnp.where(big, OUT_OF_BOUND, jnp.where(pitch, PITCH_SINGULAR, OK)))
    return code.astype(jnp.int64)


def _bounded_mask(x):
    """1 on the state entries ``divergence_bound`` applies to (positions, velocities), else 0."""
    mask = jax.tree_util.tree_map(jnp.zeros_like, x)
    mask["eta"] = mask["eta"].at[:, :3].set(1.0)
    mask["nu"] = jnp.ones_like(x["nu"])
    return mask


class _FlatState:
    """Packs the state pytree (leaves ``(N, k)``) into one flat vector, component-major.

    Each leaf is stored transposed, so a state component across the fleet (``eta[:, 3]``)
    is a contiguous run; XLA then slices it for free instead of copying it, and fuses the
    RK4 stage updates into a few kernels. On a 2-core CPU this makes the paper scenario's
    RK4 loop about 2.5x faster than a dict of row-major leaves.
    """

    def __init__(self, x):
        self.treedef = jax.tree_util.tree_structure(x)
        self.shapes = [jnp.shape(leaf) for leaf in jax.tree_util.tree_leaves(x)]

    def pack(self, x):
        leaves = jax.tree_util.tree_leaves(x)
        return jnp.concatenate([jnp.reshape(jnp.swapaxes(jnp.asarray(a), 0, -1), (-1,)) for a in leaves])

    def unpack(self, z):
        leaves, offset = [], 0
        for shape in self.shapes:
            size = math.prod(shape)
            swapped = (shape[-1], *shape[1:-1], shape[0]) if len(shape) > 1 else shape
            leaves.append(jnp.swapaxes(jnp.reshape(z[offset : offset + size], swapped), 0, -1))
            offset += size
        return jax.tree_util.tree_unflatten(self.treedef, leaves)


def make_rk4_runner(
    vector_field: Callable,
    settings: SolverSettings,
    t0: float = 0.0,
    progress: Callable | None = None,
    plan: Callable | None = None,
):
    """Build the compiled RK4 loop ``run(x0, args) -> (xs_logged, code, step, vehicle)``.

    ``vector_field(t, x, args)``; ``args`` is any pytree (parameters), so a batch of
    runs is ``jax.vmap(run)``. With ``plan`` (a function of time only, such as
    :meth:`ClosedLoop.plan`), each step evaluates it once, vectorised over its three
    stage times, and calls ``vector_field(t, x, args, plan(t))``: the same numbers, with
    fewer kernels in the loop than evaluating it inside every stage.
    """
    dt, k, n = settings.dt, settings.log_every, settings.n_steps
    n_logs, bound = settings.n_logs, settings.divergence_bound
    stride = max(1, n_logs // 100)

    def run(x0, args):
        # The loop carries the state as one flat, component-major vector (see _FlatState).
        flat = _FlatState(x0)
        z0, unravel = flat.pack(x0), flat.unpack

        def f(t, z, p=None):
            x = unravel(z)
            return flat.pack(vector_field(t, x, args) if plan is None else vector_field(t, x, args, p))

        def rk4(t, z):
            if plan is None:
                return rk4_step(f, t, z, dt)
            p = jax.vmap(plan)(jnp.stack([t, t + 0.5 * dt, t + dt]))  # the three stage times at once
            stage = [jax.tree_util.tree_map(lambda leaf, s=s: leaf[s], p) for s in range(3)]
            return rk4_step(f, t, z, dt, stage_args=stage)

        weight = flat.pack(_bounded_mask(x0))

        def healthy(z):
            # One fused reduction per step: a non-finite entry, a bounded entry beyond the
            # bound, or |cos(theta)| below the singularity threshold all exceed `bound`.
            magnitude = jnp.where(jnp.isfinite(z), jnp.abs(z) * weight, jnp.inf)
            cos_theta = jnp.abs(jnp.cos(unravel(z)["eta"][:, 4]))
            pitch = bound * PITCH_SINGULARITY_COS / jnp.maximum(cos_theta, 1e-300)
            return jnp.max(jnp.concatenate([magnitude, pitch])) <= bound

        def step(i, carry):
            z, bad_step = carry
            live = (i < n) & (bad_step < 0)
            z_new = jnp.where(live, rk4(t0 + i * dt, z), z)
            # On the first offence the offending state is kept (frozen) for the report.
            bad_step = jnp.where(live & ~healthy(z_new), i + 1, bad_step)
            return z_new, bad_step

        def chunk(carry, j):
            carry = jax.lax.fori_loop(0, k, lambda ii, c: step(j * k + ii, c), carry)
            if progress is not None:
                jax.lax.cond(
                    (j + 1) % stride == 0,
                    lambda: jax.debug.callback(progress, jnp.minimum((j + 1) * k, n) / n),
                    lambda: None,
                )
            return carry, carry[0]

        bad0 = jnp.where(healthy(z0), -1, 0).astype(jnp.int64)
        (z_last, bad_step), zs = jax.lax.scan(chunk, (z0, bad0), jnp.arange(n_logs))
        status = _status(unravel(z_last), bound)
        vehicle = jnp.argmax(status != OK)  # the first offending vehicle, and its own offence
        code = jnp.where(bad_step >= 0, status[vehicle], OK)
        xs = jax.vmap(unravel)(jnp.concatenate([z0[None], zs], 0))
        return xs, code, jnp.maximum(bad_step, 0), vehicle

    return jax.jit(run)


def _progress_meter(progress: Callable | None):
    """A diffrax progress meter that calls ``progress(fraction)`` about 100 times per solve."""
    import diffrax
    import equinox as eqx

    if progress is None:
        return diffrax.NoProgressMeter()

    class _CallbackMeter(diffrax.AbstractProgressMeter):
        callback: Callable = eqx.field(static=True)

        def init(self):
            return jnp.asarray(0.0)

        def step(self, state, fraction):
            due = fraction >= state + 0.01
            jax.lax.cond(due, lambda: jax.debug.callback(self.callback, fraction), lambda: None)
            return jnp.where(due, fraction, state)

        def close(self, state):
            del state

    return _CallbackMeter(progress)


def _dynamics_norm(scaled_error) -> jax.Array:
    """RMS of the scaled error over the dynamic state only.

    The running ``effort`` integral is a pure quadrature (nothing depends on it): it is
    integrated at the steps the dynamics need, at the same order, and left out of step-size
    control, so it does not force smaller steps on the stiff transient.
    """
    leaves = [leaf for key, leaf in scaled_error.items() if key != "effort"]
    flat = jnp.concatenate([jnp.ravel(leaf) for leaf in leaves])
    return jnp.sqrt(jnp.mean(flat * flat))


def make_kvaerno5_runner(vector_field: Callable, settings: SolverSettings, t0: float = 0.0, progress=None):
    """Build the compiled adaptive implicit solve ``run(x0, args) -> (xs, code, step, vehicle, n_steps)``."""
    import diffrax

    ts = jnp.asarray(settings.log_times(t0))
    bound = settings.divergence_bound

    def run(x0, args):
        term = diffrax.ODETerm(lambda t, x, a: vector_field(t, x, a))
        sol = diffrax.diffeqsolve(
            term,
            diffrax.Kvaerno5(),
            t0=ts[0],
            t1=ts[-1],
            dt0=settings.dt,
            y0=x0,
            args=args,
            saveat=diffrax.SaveAt(ts=ts),
            stepsize_controller=diffrax.PIDController(rtol=settings.rtol, atol=settings.atol, norm=_dynamics_norm),
            max_steps=settings.max_steps,
            progress_meter=_progress_meter(progress),
            throw=False,
        )
        xs = sol.ys
        status = jax.vmap(lambda x: _status(x, bound))(xs)  # (T, N)
        bad_t = jnp.any(status != OK, axis=1)
        first_t = jnp.argmax(bad_t)
        veh = jnp.argmax(status[first_t] != OK)
        # A solver that stops early (step too small, max_steps) leaves the unreached saves
        # as inf: that is a solver failure at the first unreached time, not a NaN state.
        failed = sol.result != diffrax.RESULTS.successful
        code = jnp.where(failed, SOLVER_FAILED, jnp.where(jnp.any(bad_t), status[first_t, veh], OK))
        first_t = jnp.where(jnp.any(bad_t), first_t, len(ts) - 1)
        n_steps = sol.stats["num_accepted_steps"]
        return xs, code, first_t, veh, n_steps

    return jax.jit(run)


def _raise_divergence(code, when, vehicle, names, settings, bound):
    who = names[vehicle] if names is not None else f"vehicle {vehicle}"
    if settings.solver == "rk4":
        fix = (
            f'use a smaller dt (now {settings.dt:g} s), the stiff solver (solver = "kvaerno5"), '
            "gentler gains, or actuator limits"
        )
    else:
        fix = "loosen rtol/atol, raise max_steps, use gentler gains, or actuator limits"
    if code == SOLVER_FAILED:
        raise DivergenceError(
            f"kvaerno5 failed before t = {when:.4g} s (step size too small or max_steps = {settings.max_steps} "
            f"reached); {fix}"
        )
    what = {
        NONFINITE: "the state became NaN/inf",
        OUT_OF_BOUND: f"a position or velocity exceeded divergence_bound = {bound:g}",
        PITCH_SINGULAR: "pitch reached +-90 deg, where the Euler-angle kinematics (eq 7) are singular",
    }[code]
    raise DivergenceError(f"{settings.solver} diverged at t = {when:.4g} s, {who}: {what}; {fix}")


def simulate(
    vector_field, x0, args, settings: SolverSettings, *, t0: float = 0.0, names=None, progress=None, plan=None
) -> Trajectory:
    """Integrate ``x_dot = vector_field(t, x, args)`` from ``x0`` and return the logged trajectory.

    Raises :class:`DivergenceError` (one line: time, vehicle, remedy) if the run diverges.
    ``progress(fraction)`` (fraction of the span done, 0..1) is called from inside the
    compiled loop about 100 times; leave it ``None`` for the fastest run. ``plan``: the
    time-only part of the vector field, for the RK4 loop (see :func:`make_rk4_runner`).
    """
    x0 = jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype=jnp.float64), x0)
    if settings.solver == "rk4":
        runner = make_rk4_runner(vector_field, settings, t0, progress, plan)
    else:
        runner = make_kvaerno5_runner(vector_field, settings, t0, progress)
    start = _time.perf_counter()
    compiled = runner.lower(x0, args).compile()
    compile_time = _time.perf_counter() - start
    start = _time.perf_counter()
    out = jax.block_until_ready(compiled(x0, args))
    wall = _time.perf_counter() - start
    ts = settings.log_times(t0)
    if settings.solver == "rk4":
        xs, code, bad_step, bad_veh = out
        steps = settings.n_steps
        when = t0 + int(bad_step) * settings.dt
    else:
        xs, code, bad_t, bad_veh, steps = out
        steps = int(steps)
        when = float(ts[int(bad_t)])
    code = int(code)
    if code != OK:
        _raise_divergence(code, when, int(bad_veh), names, settings, settings.divergence_bound)
    xs = jax.tree_util.tree_map(np.asarray, xs)
    return Trajectory(t=ts, x=xs, steps=steps, wall_time_s=wall, compile_time_s=compile_time, solver=settings.solver)
