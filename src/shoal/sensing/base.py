"""What the controller knows of its own vehicle: the sensing role. One file per sensor model.

A sensor model is a config (the ``[sensing]`` table, chosen by ``type``). The closed loop asks
it, at run time, for what the controller and the formation see instead of the true state::

    eta_seen, nu_seen = sensor.seen(state, eta, nu, kin)

A sampled sensor (:attr:`Sensor.period` not ``None``) keeps its own *discrete* state (the last
measurement, a navigation filter's estimate), updated only at its sample instants
``t_k = k * period``::

    state = sensor.sample(k, t_k, state, eta, nu, kin)

and held constant in between (a zero-order hold). The engine calls it through the closed
loop's discrete update (:meth:`shoal.sim.system.ClosedLoop.update`), at step boundaries, so
the state is a piecewise-constant part of the simulated state, integrated by no solver, and
the same for RK4 and the adaptive solvers. Its randomness comes from the sensor's own
``seed`` and the sample index alone (``jax.random.fold_in(key(seed), k)``): the same scenario
gives the same measurements at any ``dt`` and with any solver. The seed is part of the initial
state, not of the compiled program, so runs that differ only in their seeds batch under
``jax.vmap``.

The vehicle model and the actuators always see the true state; only the controller's
feedback and the formation's references (and the messages a vehicle sends) go through the
sensor.
"""

from __future__ import annotations

from typing import ClassVar

from shoal.config import Config
from shoal.registry import Registry


class Sensor(Config):
    """Base of a sensor model's ``[sensing]`` table.

    Class attribute ``name``: its name in scenario files (``[sensing] type``).
    """

    name: ClassVar[str]

    @property
    def period(self) -> float | None:
        """Sample period (s), or ``None`` for a sensor that sees the true state continuously."""
        return None

    def bind(self, model, n: int):
        """The object the closed loop runs (``self`` by default); ``model``: the vehicle model,
        ``n``: the fleet size."""
        del model, n
        return self

    def init_state(self, eta0, nu0, seed: int = 0):
        """The sensor's discrete state before its first sample (a pytree of ``(N, ...)`` arrays),
        or ``None`` for a sensor without one. ``seed``: the scenario's ``sensing.seed``, which a
        random sensor keeps in its state (not in its compiled program)."""
        del eta0, nu0, seed

    def sample(self, k, t, state, eta, nu, kin):
        """The state after the ``k``-th sample at ``t`` (s) of the true ``eta``, ``nu`` (each (N, 6));
        ``kin``: the loop's :class:`~shoal.kinematics.Kinematics`."""
        del k, t, eta, nu, kin
        return state

    def seen(self, state, eta, nu, kin):
        """``(eta, nu)`` as the controller sees them (each (N, 6)); the true state by default."""
        del state, kin
        return eta, nu

    def variables(self) -> dict:
        """``{name: Variable}`` of the state entries the Result logs (see :meth:`logged`)."""
        return {}

    def logged(self, state) -> dict:
        """``{name: array}`` of the declared variables from the (logged) state."""
        del state
        return {}

    def constants(self) -> dict:
        """``{name: Constant}``: fixed quantities the Result records (noise levels)."""
        return {}


#: Sensor models by scenario name (``[sensing] type``); entry-point group ``shoal.sensors``.
SENSORS = Registry("sensor model", "shoal.sensors", base=Sensor, default="perfect")

__all__ = ["SENSORS", "Sensor"]
