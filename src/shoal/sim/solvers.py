"""Solvers: how a system's state is advanced over one chunk of the run. One class per family.

The engine (:mod:`shoal.sim.engine`) cuts a run into chunks of log intervals and asks a
solver for ``advance(carry, k0, args) -> (carry, logged states)``: integrate from log
sample ``k0`` over the chunk's ``m`` log intervals. The same ``advance`` serves the host loop
(which notices Ctrl-C and reports progress between chunks) and the pure, vmappable solve (a
``lax.scan`` over the chunks), so both give the same numbers.

A *system* is anything with ``vector_field(t, x, args, inputs=None)``, ``inputs(t)`` (the
time-only part, or ``None``), ``monitor(x)`` (largest entry must stay <= 1 and finite),
``status(x)`` (per-vehicle codes) and ``error_norm(scaled_error)``; the closed loop
(:class:`shoal.sim.system.ClosedLoop`) is one.

* ``rk4``: fixed-step classical Runge-Kutta (order 4), ``log_every`` steps per log interval.
* ``tsit5``, ``dopri5``, ``dopri8``: diffrax's adaptive explicit Runge-Kutta pairs (Tsitouras
  5(4), Dormand-Prince 5(4) and 8(7)) with a PID step-size controller at ``rtol``/``atol``.
* ``kvaerno5``: diffrax's L-stable implicit (ESDIRK) Kvaerno 5(4), for truly stiff systems.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

import jax
import jax.numpy as jnp

from shoal.registry import Registry
from shoal.sim.fence import fences
from shoal.sim.integrators import rk4_step

#: Engine-level failure code (the system's own codes are its per-vehicle status values).
SOLVER_FAILED = -1


class Carry(NamedTuple):
    """What a solver carries from chunk to chunk (a pytree, so it vmaps).

    ``bad``: -1 while healthy, else the index (step for rk4, log sample for adaptive
    solvers) at which the run stopped; ``failed``: the adaptive solver itself gave up
    (step size too small, step budget spent); ``culprit``: the vehicle whose state went bad
    first (rk4, which checks every vehicle on its own), -1 otherwise or ``None``.
    """

    x: object
    bad: jax.Array
    failed: jax.Array
    steps: jax.Array
    rejected: jax.Array
    dt: jax.Array
    culprit: jax.Array | None = None


# The engine integrates any system (shoal.simulate), not only a ClosedLoop: beyond vector_field and
# monitor, the abilities below (bind, monitor_scale, monitor_extra, update_every, inputs,
# constrains) are optional parts of its protocol (shoal.sim.engine's docstring), so the solvers
# ask for them here, each once, where a loop's own methods would otherwise be required of every
# system.


def bind(system, args):
    """``(system, args)`` as a step sees them: a system that takes its numbers as data (it has
    ``bind(args)``, as :class:`shoal.sim.system.ClosedLoop` has) rebuilt from ``args``, which
    then holds every number it uses (``args`` becomes ``None``); any other system as it is."""
    of = getattr(system, "bind", None)
    if of is None:
        return system, args
    return of(args), None


def _healthy(system, x):
    m = system.monitor(x)
    return jnp.max(jnp.where(jnp.isfinite(m), m, jnp.inf)) <= 1.0


class Solver(ABC):
    """A solver family. ``name`` is its scenario name (``[simulation] solver``)."""

    name: ClassVar[str]
    adaptive: ClassVar[bool]
    #: Remedy for a divergence, appended to the engine's message.
    remedy: ClassVar[str] = ""
    #: A fixed-step explicit method's stability polynomial R(z) = sum_k c_k z^k (coefficients
    #: c_0, c_1, ...): :mod:`shoal.sim.stability` refuses a dt that puts a known mode outside
    #: |R| <= 1. ``None`` for the adaptive solvers (their step-size control keeps them stable).
    stability_polynomial: ClassVar[tuple | None] = None

    def init(self, system, x0, settings) -> Carry:
        bad = jnp.where(_healthy(system, x0), -1, 0)
        zero = jnp.asarray(0, dtype=jnp.int64)
        return Carry(x0, bad.astype(jnp.int64), jnp.asarray(False), zero, zero, jnp.asarray(settings.dt))

    @abstractmethod
    def make_advance(self, system, settings, t0: float, m: int):
        """``advance(carry, k0, args) -> (carry, xs)``: ``xs`` the ``m`` logged states after ``k0``."""

    @abstractmethod
    def stop_time(self, carry: Carry, settings, t0: float) -> float:
        """Host side: the simulated time at which a stopped run stopped (s)."""


class _FlatState:
    """Packs a state pytree (leaves ``(N, ...)``, N vehicles) into one ``(entries, N)`` array.

    Each leaf is stored transposed, so a state component across the fleet (``eta[:, 3]``)
    is a contiguous row; XLA then slices it for free instead of copying it, and fuses the
    RK4 stage updates into a few kernels. On a 2-core CPU this makes the paper scenario's
    RK4 loop about 2.5x faster than a dict of row-major leaves. The vehicles are the last
    axis, so a fleet split over devices by vehicle holds whole columns
    (:func:`shoal.sim.engine.fleet_shardings`).
    """

    def __init__(self, x):
        self.treedef = jax.tree_util.tree_structure(x)
        self.shapes = [jnp.shape(leaf) for leaf in jax.tree_util.tree_leaves(x)]
        self.n = self.shapes[0][0]

    def pack(self, x):
        leaves = jax.tree_util.tree_leaves(x)
        return jnp.concatenate([jnp.reshape(jnp.swapaxes(jnp.asarray(a), 0, -1), (-1, self.n)) for a in leaves])

    def unpack(self, z):
        leaves, offset = [], 0
        for shape in self.shapes:
            rows = math.prod(shape[1:])
            swapped = (shape[-1], *shape[1:-1], shape[0]) if len(shape) > 1 else shape
            leaves.append(jnp.swapaxes(jnp.reshape(z[offset : offset + rows], swapped), 0, -1))
            offset += rows
        return jax.tree_util.tree_unflatten(self.treedef, leaves)


def _vehicle_health(system, flat, x_like):
    """``healthy(z) -> (N,)`` on the flat state, vehicle by vehicle (each column on its own): one
    fused product with the system's weights (and its nonlinear extra on the unpacked state)
    instead of unpacking every leaf each step, and nothing a fleet split over devices would
    exchange. ``None`` for a system without ``monitor_scale`` (checked through ``monitor``)."""
    scale_of = getattr(system, "monitor_scale", None)
    if scale_of is None:
        return None
    weights = flat.pack(scale_of(x_like))
    extra_of = getattr(system, "monitor_extra", lambda x: None)

    def healthy(z):
        m = jnp.abs(z) * weights  # (rows, N)
        extra = extra_of(flat.unpack(z))
        if extra is not None:
            m = jnp.concatenate([m, extra[None]])
        return jnp.max(jnp.where(jnp.isfinite(m), m, jnp.inf), axis=0) <= 1.0

    return healthy


def _discrete(system):
    """``(every, update)``: a system's discrete events, every ``every`` steps, or ``(None, None)``.

    A system with a piecewise-constant part (sampled sensors, message links) declares
    ``update_every`` (steps of ``dt``) and ``update(i, t, x)``: the state after the events of
    step ``i`` at time ``t``. The solvers call it at the end of every ``update_every``-th step
    (the engine once at t0), and integrate the continuous part in between.
    """
    every = getattr(system, "update_every", None)
    return (every, system.update) if every else (None, None)


def apply_initial_update(system, x0, t0):
    """``x0`` after the discrete events at t0 (step 0), for a system that has them."""
    every, update = _discrete(system)
    return x0 if every is None else update(0, t0, x0)


class RK4(Solver):
    """Fixed-step classical Runge-Kutta; global error O(dt^4)."""

    name = "rk4"
    adaptive = False
    remedy = 'use a smaller dt, an adaptive solver (solver = "tsit5")'
    stability_polynomial = (1.0, 1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0)  # exp(z) to order 4

    def make_advance(self, system, settings, t0, m):
        dt, k, n = settings.dt, settings.log_every, settings.n_steps
        template = system

        def advance(carry, k0, args):
            system, args = bind(template, args)  # the system whose numbers are this call's arguments
            inputs = getattr(system, "inputs", None)
            every, update = _discrete(system)
            constrains = bool(getattr(system, "constrains", False))
            # Inside the loop the state is one (entries, vehicles) array (see _FlatState).
            flat = _FlatState(carry.x)
            per_vehicle = _vehicle_health(system, flat, carry.x)

            def f(t, z, p=None):
                x = flat.unpack(z)
                with fences(t, flat.n):  # shared terms (the attitude's trig) computed once per stage
                    dx = system.vector_field(t, x, args) if inputs is None else system.vector_field(t, x, args, p)
                return flat.pack(dx)

            def rk4(t, z):
                if inputs is None:
                    z = rk4_step(f, t, z, dt)
                else:
                    p = jax.vmap(inputs)(jnp.stack([t, t + 0.5 * dt, t + dt]))  # the three stage times at once
                    stage = [jax.tree_util.tree_map(lambda leaf, s=s: leaf[s], p) for s in range(3)]
                    z = rk4_step(f, t, z, dt, stage_args=stage)
                # a state kept in a set (projected estimates) is put back into it after the step
                return flat.pack(system.constrain(flat.unpack(z))) if constrains else z

            def discrete(i, z):
                # The discrete events (sensor samples, messages) that fall at the end of step i.
                if every is None:
                    return z
                j = i + 1
                return jax.lax.cond(
                    j % every == 0, lambda zz: flat.pack(update(j, t0 + j * dt, flat.unpack(zz))), lambda zz: zz, z
                )

            if per_vehicle is None:

                def step(i, c):
                    z, bad = c
                    live = (i < n) & (bad < 0)
                    z_new = jnp.where(live, discrete(i, rk4(t0 + i * dt, z)), z)
                    # On the first offence the offending state is kept (frozen) for the report.
                    bad = jnp.where(live & ~_healthy(system, flat.unpack(z_new)), i + 1, bad)
                    return z_new, bad

                bad0 = carry.bad
            else:
                # Each vehicle is checked on its own (no fleet-wide maximum in the loop, which a
                # fleet split over devices would exchange every step): a vehicle is frozen at
                # its first offending state, the others go on to the end of the chunk, and the
                # run stops there at the first offence (the engine reports that vehicle).
                stopped = carry.bad >= 0

                def step(i, c):
                    z, bad = c  # bad: (N,) each vehicle's first offending step, -1 while healthy
                    live = (i < n) & ~stopped & (bad < 0)
                    z_new = jnp.where(live[None, :], discrete(i, rk4(t0 + i * dt, z)), z)
                    bad = jnp.where(live & ~per_vehicle(z_new), i + 1, bad)
                    return z_new, bad

                bad0 = jnp.full((flat.n,), -1, dtype=jnp.int64)

            # Checkpointed: differentiated, the backward pass keeps one state per log interval and
            # recomputes the interval's steps, so its memory grows with the log, not with the steps.
            # Each step checkpointed too: the backward pass then keeps one state per step of the
            # interval it recomputes instead of every intermediate of the vector field (hundreds of
            # small arrays a step), 1.7x faster and a third of the memory on the paper's loop.
            one = jax.checkpoint(step, prevent_cse=False)

            @functools.partial(jax.checkpoint, prevent_cse=False)
            def interval(c, j):
                c = jax.lax.fori_loop(0, k, lambda ii, cc: one(j * k + ii, cc), c)
                return c, c[0]

            (z, bad), zs = jax.lax.scan(interval, (flat.pack(carry.x), bad0), k0 + jnp.arange(m))
            steps = jnp.minimum((k0 + m) * k, n).astype(jnp.int64)
            out = carry._replace(x=flat.unpack(z), steps=steps)
            if per_vehicle is None:
                out = out._replace(bad=bad)
            else:
                first = jnp.min(jnp.where(bad >= 0, bad, n + 1))
                new_bad = jnp.where(stopped, carry.bad, jnp.where(first <= n, first, -1))
                culprit = jnp.where(stopped | (first > n), carry.culprit, jnp.argmin(jnp.where(bad >= 0, bad, n + 1)))
                out = out._replace(bad=new_bad, culprit=culprit.astype(jnp.int64))
            return out, jax.vmap(flat.unpack)(zs)

        return advance

    def init(self, system, x0, settings) -> Carry:
        carry = super().init(system, x0, settings)
        culprit = jnp.argmax(system.status(x0) != 0) if getattr(system, "monitor_scale", None) else -1
        return carry._replace(culprit=jnp.where(carry.bad >= 0, culprit, -1).astype(jnp.int64))

    def stop_time(self, carry, settings, t0):
        return t0 + int(carry.bad) * settings.dt


class DiffraxSolver(Solver):
    """An adaptive diffrax solver with a PID step-size controller (see the module docstring).

    ``pcoeff``/``icoeff``: the PID controller's proportional and integral coefficients.
    0.3/0.3 (the values diffrax's documentation suggests for explicit solvers) instead of a
    plain integral controller (0/1): on the paper's run Tsit5 at rtol = atol = 1e-8 then
    rejects 39 steps instead of 2 368 for about the same number of accepted steps
    (41 265 against 39 416), and agrees with Dopri8 at 1e-10 to 1.7e-8 m.
    """

    adaptive = True
    method: ClassVar[str]
    pcoeff: ClassVar[float] = 0.3
    icoeff: ClassVar[float] = 0.3
    remedy = "loosen rtol/atol, raise max_steps"

    def _term(self, system, settings, flat):
        """The ODE term on the flat state and the PID step-size controller with the system's norm."""
        import diffrax

        term = diffrax.ODETerm(lambda t, z, a: flat.pack(system.vector_field(t, flat.unpack(z), a)))
        controller = diffrax.PIDController(
            rtol=settings.rtol,
            atol=settings.atol,
            pcoeff=self.pcoeff,
            icoeff=self.icoeff,
            norm=lambda e: system.error_norm(flat.unpack(e)),
        )
        return term, controller

    def make_advance(self, system, settings, t0, m):
        import diffrax

        if _discrete(system)[0] is not None:
            return self._make_sampled_advance(system, settings, t0, m)
        ts = jnp.asarray(settings.log_times(t0))
        padded = jnp.concatenate([ts, jnp.full((m,), ts[-1])])  # the last chunk may run short
        method = getattr(diffrax, self.method)()
        template = system

        def advance(carry, k0, args):
            system, args = bind(template, args)  # the system whose numbers are this call's arguments
            seg = jax.lax.dynamic_slice(padded, (k0,), (m + 1,))
            # diffrax integrates the state as one (entries, vehicles) array (see _FlatState):
            # far fewer kernels per step than a dict of small leaves.
            flat = _FlatState(carry.x)
            term, controller = self._term(system, settings, flat)

            def solve(c):
                sol = diffrax.diffeqsolve(
                    term,
                    method,
                    t0=seg[0],
                    t1=seg[-1],
                    dt0=c.dt,
                    y0=flat.pack(c.x),
                    args=args,
                    saveat=diffrax.SaveAt(ts=seg[1:]),
                    stepsize_controller=controller,
                    max_steps=settings.max_steps,
                    throw=False,
                )
                ys = jax.vmap(flat.unpack)(sol.ys)
                ok = jax.vmap(lambda x: _healthy(system, x))(ys)
                failed = sol.result != diffrax.RESULTS.successful
                first_bad = jnp.argmin(ok)  # the first unhealthy sample, if any
                bad = jnp.where(failed | ~jnp.all(ok), k0 + 1 + jnp.where(failed & jnp.all(ok), 0, first_bad), -1)
                accepted = sol.stats["num_accepted_steps"]
                steps = c.steps + accepted
                x_last = jax.tree_util.tree_map(lambda a: a[-1], ys)
                dt_next = jnp.where(accepted > 0, (seg[-1] - seg[0]) / jnp.maximum(accepted, 1), c.dt)
                new = Carry(
                    x=x_last,
                    bad=bad.astype(jnp.int64),
                    failed=failed | (steps > settings.max_steps),
                    steps=steps,
                    rejected=c.rejected + sol.stats["num_rejected_steps"],
                    dt=jnp.maximum(dt_next, 1e-12),
                )
                return new, ys

            def skip(c):
                return c, jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (m, *a.shape)), c.x)

            return jax.lax.cond(carry.bad < 0, solve, skip, carry)

        return advance

    def _make_sampled_advance(self, system, settings, t0, m):
        """``advance`` for a system with discrete events (:func:`_discrete`).

        The run is cut at every event step and every log step: sub-intervals of ``h = gcd(every,
        log_every)`` steps of ``dt``. Each is one adaptive solve (its first step the last one's
        average), then the events that fall at its end are applied, so a discontinuity of the
        held signals never lies inside a solve and the step-size control never has to find it.
        """
        import diffrax

        every, _ = _discrete(system)
        dt, n, k = settings.dt, settings.n_steps, settings.log_every
        h = math.gcd(every, k)
        q = k // h  # sub-intervals per log interval
        method = getattr(diffrax, self.method)()
        template = system

        def advance(carry, k0, args):
            system, args = bind(template, args)  # the system whose numbers are this call's arguments
            _, update = _discrete(system)
            flat = _FlatState(carry.x)
            term, controller = self._term(system, settings, flat)

            def sub(c, g):
                # sub-interval g: steps [g h, (g + 1) h], clipped to the run's n steps
                z, bad, failed, steps, rejected, dt_c = c
                i_a, i_b = jnp.minimum(g * h, n), jnp.minimum((g + 1) * h, n)
                live = (bad < 0) & ~failed & (i_b > i_a)

                def solve(z):
                    sol = diffrax.diffeqsolve(
                        term,
                        method,
                        t0=t0 + i_a * dt,
                        t1=t0 + i_b * dt,
                        dt0=jnp.minimum(dt_c, (i_b - i_a) * dt),
                        y0=z,
                        args=args,
                        saveat=diffrax.SaveAt(t1=True),
                        stepsize_controller=controller,
                        max_steps=settings.max_steps,
                        throw=False,
                    )
                    z1 = sol.ys[-1]
                    z1 = jax.lax.cond(
                        i_b % every == 0,
                        lambda zz: flat.pack(update(i_b, t0 + i_b * dt, flat.unpack(zz))),
                        lambda zz: zz,
                        z1,
                    )
                    acc = sol.stats["num_accepted_steps"]
                    return (
                        z1,
                        sol.result != diffrax.RESULTS.successful,
                        acc,
                        sol.stats["num_rejected_steps"],
                        jnp.where(acc > 0, (i_b - i_a) * dt / jnp.maximum(acc, 1), dt_c),
                    )

                def skip(z):
                    zero = jnp.asarray(0, dtype=steps.dtype)
                    return z, jnp.asarray(False), zero, zero, dt_c

                z1, fail, acc, rej, dt_next = jax.lax.cond(live, solve, skip, z)
                ok = _healthy(system, flat.unpack(z1))
                log_index = g // q + 1  # the log sample at the end of this sub-interval's log interval
                bad = jnp.where(live & (fail | ~ok), log_index, bad)
                steps = steps + acc
                failed = failed | (live & fail) | (steps > settings.max_steps)
                return (z1, bad, failed, steps, rejected + rej, jnp.maximum(dt_next, 1e-12)), z1

            def interval(c, j):
                c, _ = jax.lax.scan(sub, c, j * q + jnp.arange(q))
                return c, c[0]

            c0 = (flat.pack(carry.x), carry.bad, carry.failed, carry.steps, carry.rejected, carry.dt)
            (z, bad, failed, steps, rejected, dt_c), zs = jax.lax.scan(interval, c0, k0 + jnp.arange(m))
            new = Carry(flat.unpack(z), bad.astype(jnp.int64), failed, steps, rejected, dt_c)
            return new, jax.vmap(flat.unpack)(zs)

        return advance

    def stop_time(self, carry, settings, t0):
        return float(settings.log_times(t0)[min(int(carry.bad), settings.n_logs)])


class Tsit5(DiffraxSolver):
    """Tsitouras' 5(4) explicit Runge-Kutta pair (diffrax.Tsit5)."""

    name = "tsit5"
    method = "Tsit5"


class Dopri5(DiffraxSolver):
    """Dormand-Prince 5(4) explicit Runge-Kutta pair (diffrax.Dopri5)."""

    name = "dopri5"
    method = "Dopri5"


class Dopri8(DiffraxSolver):
    """Dormand-Prince 8(7) explicit Runge-Kutta pair (diffrax.Dopri8)."""

    name = "dopri8"
    method = "Dopri8"


class Kvaerno5(DiffraxSolver):
    """Kvaerno's L-stable implicit 5(4) ESDIRK method (diffrax.Kvaerno5), for stiff systems."""

    name = "kvaerno5"
    method = "Kvaerno5"


#: Solvers by scenario name (``[simulation] solver``); entry-point group ``shoal.solvers``.
SOLVERS = Registry("solver", "shoal.solvers", base=Solver)
for _cls in (RK4, Tsit5, Dopri5, Dopri8, Kvaerno5):
    SOLVERS.register(_cls)


def chunk_logs(settings, n_vehicles: int, solver: Solver) -> int:
    """Log intervals per chunk: about 2e5 vehicle-steps of work (a fraction of a second).

    A pure function of the settings and the fleet size, so a run's chunks (and with them an
    adaptive solver's restarts) are the same every time it runs.
    """
    steps_per_log = settings.log_every if not solver.adaptive else 4
    target = max(1, math.ceil(2e5 / (steps_per_log * max(n_vehicles, 3))))
    n_chunks = math.ceil(settings.n_logs / target)
    return math.ceil(settings.n_logs / n_chunks)  # chunks of equal length: the last is not padded much


__all__ = [
    "RK4",
    "SOLVERS",
    "SOLVER_FAILED",
    "Carry",
    "DiffraxSolver",
    "Dopri5",
    "Dopri8",
    "Kvaerno5",
    "Solver",
    "Tsit5",
    "chunk_logs",
]
