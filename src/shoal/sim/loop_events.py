"""The closed loop's discrete events: sampled sensors and links (a mixin of :class:`~shoal.sim.system.ClosedLoop`).

The ``sensing`` and ``links`` entries of the state are *discrete*: their derivative is zero, and
:meth:`DiscreteEvents.update` changes them at their sample instants, which the engine calls at
step boundaries (every :attr:`DiscreteEvents.update_every` steps of ``dt``). The controller and the
formation see the sensors' state (:meth:`DiscreteEvents.seen`), the plant and the actuators the
true one; the formation hears the links' messages (:meth:`DiscreteEvents.neighbours`).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from shoal.errors import ParameterError

#: State entries changed only by :meth:`DiscreteEvents.update` (zero derivative, no error control).
DISCRETE = ("sensing", "links")

#: Longest sample period, message period or delay, in steps of dt (a step index is an int64 in
#: the compiled loop; preflight's MAX_STEPS bounds the run itself).
MAX_EVENT_STEPS = 10**9


def whole_steps(key: str, value: float, dt: float) -> int:
    """``value / dt`` as a whole number of steps, or a one-line ParameterError naming ``key``."""
    if value / dt > MAX_EVENT_STEPS:
        raise ParameterError(
            f"{key} = {value:g} s is more than {MAX_EVENT_STEPS:.0e} steps of simulation.dt = {dt:g} s; "
            "give at most the run's duration"
        )
    steps = round(value / dt)
    if steps < 1 or abs(steps * dt - value) > 1e-9 * max(value, dt):
        raise ParameterError(
            f"{key} = {value:g} s is not a whole number of simulation.dt = {dt:g} s steps; "
            f"make it a multiple of dt (e.g. {max(1, steps) * dt:g} s)"
        )
    return steps


class DiscreteEvents:
    """Sampling and messaging of a closed loop with fields ``sensing``, ``links``, ``kin`` and ``dt``."""

    DISCRETE = DISCRETE

    def _event_steps(self) -> dict:
        """``{key: steps of dt}`` of every sampled sensor's and link's period and delay (checked whole)."""
        periods = {}
        if self._sensing_sampled:
            periods["sensing.sample_period"] = self.sensing.period
        if self._links_sampled:
            periods["communication.period"] = self.links.message_period
            if self.links.delay > 0:
                periods["communication.delay"] = self.links.delay
        if periods and self.dt is None:
            raise ParameterError("a sampled sensor or link needs the step dt of the run (ClosedLoop(dt=...))")
        return {key: whole_steps(key, value, self.dt) for key, value in periods.items()}

    @property
    def _sensing_sampled(self) -> bool:
        return self.sensing is not None and self.sensing.period is not None

    @property
    def _links_sampled(self) -> bool:
        return self.links is not None and self.links.message_period is not None

    @property
    def update_every(self) -> int | None:
        """Steps of ``dt`` between the instants at which :meth:`update` may change the state (the
        greatest common divisor of the sensors' and links' periods and delay), or ``None`` when
        nothing is sampled."""
        if not self._steps:
            return None
        return math.gcd(*self._steps.values())

    def seen(self, x):
        """``x`` as the controller and the formation see it: pose and velocity from the sensors."""
        if not self._sensing_sampled:
            return x
        eta, nu = self.sensing.seen(x.get("sensing"), x["eta"], x["nu"], self.kin)
        return {**x, "eta": eta, "nu": nu}

    def neighbours(self, t, x):
        """What each vehicle knows of those it listens to
        (:class:`~shoal.communication.base.Neighbours`), or ``None`` with perfect links."""
        if not self._links_sampled:
            return None
        return self.links.neighbours(t, x["links"])

    def update(self, i, t, x):
        """The state after the discrete events at step ``i`` (time ``t``, s): a sensor sample,
        a broadcast, an arrival, whichever fall on this step (integer step arithmetic, so they
        land on the same steps whatever the solver). The engine calls it at t = 0 and after
        every ``update_every`` steps."""
        x = dict(x)
        i = jnp.asarray(i)
        if self._sensing_sampled:
            every = self._steps["sensing.sample_period"]
            x["sensing"] = jax.lax.cond(
                i % every == 0,
                lambda s: self.sensing.sample(i // every, t, s, x["eta"], x["nu"], self.kin),
                lambda s: s,
                x["sensing"],
            )
        if self._links_sampled:
            period = self._steps["communication.period"]
            delay = self._steps.get("communication.delay", 0)
            seen = self.seen(x)
            eta_dot = self.kin.eta_dot(seen["eta"], seen["nu"])
            p_true = x["eta"][:, :3]
            links = jax.lax.cond(
                i % period == 0,
                lambda s: self.links.send(i // period, t, s, seen["eta"], eta_dot, p_true),
                lambda s: s,
                x["links"],
            )
            x["links"] = jax.lax.cond(
                (i >= delay) & ((i - delay) % period == 0),
                lambda s: self.links.deliver(jnp.maximum(i - delay, 0) // period, s, p_true),
                lambda s: s,
                links,
            )
        return x


__all__ = ["DISCRETE", "MAX_EVENT_STEPS", "DiscreteEvents", "whole_steps"]
