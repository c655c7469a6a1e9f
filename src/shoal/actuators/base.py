"""The actuator interface: what turns a controller's demand into the force on the vehicle.

One file per actuator set; each registers in :data:`ACTUATORS` and is chosen by the
scenario's ``[actuators] type``. An actuator set is a config (its limits, time constants,
layout) with::

    tau, state_dot, signals = actuators.deliver(t, state, demand, eta, nu, nu_current)

* ``demand``: what the controller output (:attr:`shoal.control.base.ControlOutput.tau`):
  a generalised body force ``(N, 6)`` (N, N m) when :attr:`Actuator.demand` is ``"force"``,
  else the set's own command vector ``(N, k)`` (a torpedo AUV's rudder, stern plane and rpm);
* ``state``: the actuators' own state ``(N, k)`` (thrusts, fin angles), integrated with the
  plant, or ``None``;
* ``tau``: the generalised force ``(N, 6)`` the actuators put on the vehicle (what the
  vehicle model's ``nu_dot`` receives);
* ``signals``: named outputs the Result logs, declared in :meth:`Actuator.variables`.

``nu_current`` is the water's velocity in {B} ``(N, 6)`` or ``None``, for actuators whose
force depends on the flow (fins). A controller declares which demand it produces
(:attr:`shoal.control.base.Controller.output`); a scenario whose controller and actuators
do not fit is refused before anything runs.
"""

from __future__ import annotations

from typing import ClassVar

from shoal.config import Config
from shoal.registry import Registry


class Actuator(Config):
    """Base of an actuator set's ``[actuators]`` table.

    Class attributes a set defines:
        name: its name in scenario files (``[actuators] type``).
        demand: what it takes from the controller: ``"force"`` (a generalised force, N and
            N m) or the name of its command vector.
    """

    name: ClassVar[str]
    demand: ClassVar[str] = "force"

    def bind(self, model, params, n: int):
        """The object the closed loop runs (precomputed matrices, say); ``self`` by default.

        ``model``/``params``: the plant's model and parameter pytree; ``n``: fleet size.
        """
        del model, params, n
        return self

    def init_state(self, n: int):
        """The actuators' state at t = 0 ``(N, k)``, or ``None`` for a set without one."""
        del n

    def deliver(self, t, state, demand, eta, nu, nu_current):
        """``(tau (N, 6), state_dot, signals)``: see the module docstring."""
        raise NotImplementedError

    def variables(self) -> dict:
        """``{name: Variable}`` of the signals :meth:`deliver` returns (all are logged)."""
        return {}

    def constants(self) -> dict:
        """``{name: Constant}``: fixed quantities the Result records (limits, layouts)."""
        return {}


#: Actuator sets by scenario name (``[actuators] type``); entry-point group ``shoal.actuators``.
ACTUATORS = Registry("actuator set", "shoal.actuators", base=Actuator, default="ideal")

__all__ = ["ACTUATORS", "Actuator"]
