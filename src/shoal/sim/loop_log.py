"""What a closed loop's Result logs: its outputs, variables and constants (a mixin of
:class:`~shoal.sim.system.ClosedLoop`).

Every Result logs the plant's variables (:func:`plant_variables`); the current where the
environment has one, the demand where the controller demands a force, and whatever the
actuators, sensors, links and the controller declare.
"""

from __future__ import annotations

import jax

from shoal import kinematics
from shoal.variables import Variable

ETA_UNITS = "m (x, y, z); rad (phi, theta, psi)"
NU_UNITS = "m/s (u, v, w); rad/s (p, q, r)"
TAU_UNITS = "N (X, Y, Z); N m (K, M, N)"


def plant_variables() -> dict:
    """What every Result logs, whatever the controller: pose, velocity, force, references, effort."""
    return {
        "eta": Variable(ETA_UNITS, "pose in {I}", ("eta_dof",)),
        "nu": Variable(NU_UNITS, "body velocity", ("nu_dof",)),
        "tau": Variable(TAU_UNITS, "body forces and moments delivered by the actuators", ("nu_dof",)),
        "eta_ref": Variable(ETA_UNITS, "reference pose", ("eta_dof",)),
        "nu_ref": Variable(NU_UNITS, "reference body velocity", ("nu_dof",)),
        "control_effort": Variable("N^2 s", "running integral of ||tau||^2 dt"),
    }


#: The water velocity each vehicle saw, logged when the environment has a current.
CURRENT_VARIABLE = Variable(
    "m/s", "water velocity at the vehicle, {I} (NED)", ("ned",), {"ned": (("north", "east", "down"), None)}
)


def demand_variables() -> dict:
    """What a Result logs when the controller demands a generalised force (``tau_cmd``)."""
    return {"tau_cmd": Variable(TAU_UNITS, "body forces and moments the controller demands", ("nu_dof",))}


class Logging:
    """The logged signals of a closed loop (its ``controller``, ``sensing``, ``links`` and actuators)."""

    def outputs(self, t, x, params=None):
        """Logged signals at one instant: references, tau and the controller's signals."""
        if params is not None:
            return self.bind(params).outputs(t, x)
        params = self.params
        (ref, _), _, nu_current = self._references(t, x, params)
        eta_r, eta_r_dot, _ = ref
        out = self._command(t, self.seen(x), ref, params)
        tau, _, actuator_signals = self._deliver(t, x, out.tau, nu_current)
        state = x.get("controller")
        diag = self.controller.diagnostics(x["eta"], x["nu"], state, ref, self.kin, params, out.signals)
        nu_ref = kinematics.body_velocity(eta_r, eta_r_dot)
        demand = {"tau_cmd": out.tau} if self._actuators.demand == "force" else {}
        logged = {"eta_ref": eta_r, "nu_ref": nu_ref, "tau": tau, **demand, **actuator_signals, **out.signals, **diag}
        current = self._current(t, x["eta"])
        if current is not None:
            logged["current"] = current
        if self._sensing_sampled:
            logged.update(self.sensing.logged(x["sensing"]))
        if self._links_sampled:
            logged.update(self.links.logged(t, x["links"]))
        return logged

    def outputs_over_time(self, ts, xs, params=None):
        """:meth:`outputs` mapped over a logged trajectory (leading time axis)."""
        return jax.vmap(lambda t, x: self.outputs(t, x, params))(ts, xs)

    def constants(self) -> dict:
        """``{name: Constant}`` the Result records: the controller's, then the actuators'."""
        out = {**self.controller.constants(self.params), **self._actuators.constants()}
        for part in (self.sensing, self.links):
            # a bound sensor or link is its model's own run-time object, with no common base to
            # declare these on: the one probe of what it records
            if part is not None and hasattr(part, "constants"):
                out.update(part.constants())
        return out

    def variables(self) -> dict:
        """Declarations of every logged variable: the plant's, the current (with one), the actuators',
        the controller's."""
        demand = demand_variables() if self._actuators.demand == "force" else {}
        current = {"current": CURRENT_VARIABLE} if self.has_current else {}
        discrete = {}
        for part in (self.sensing, self.links):
            if part is not None and hasattr(part, "variables"):
                discrete.update(part.variables())
        return {
            **plant_variables(),
            **current,
            **demand,
            **self._actuators.variables(),
            **discrete,
            **self.controller.variables(),
        }

    def logged(self, xs, outputs) -> dict:
        """``{name: array}`` of every declared variable from logged states and outputs."""
        values = {"eta": xs["eta"], "nu": xs["nu"], "control_effort": xs["effort"], **outputs}
        state = xs.get("controller")
        if isinstance(state, dict):
            values.update(state)
        elif state is not None:
            values[self.controller.name] = state
        return {k: values[k] for k in self.variables() if k in values}


__all__ = ["CURRENT_VARIABLE", "ETA_UNITS", "NU_UNITS", "TAU_UNITS", "Logging", "demand_variables", "plant_variables"]
