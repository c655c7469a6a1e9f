"""Computed torque (feedback linearisation) in the adaptive law's error coordinates.

With the model's inverse dynamics (:func:`shoal.control.tracking.inverse_dynamics`, eq 13
solved for tau for the paper's model)::

    tau = ID_hat(eta, nu; accel = nu_r_dot - K_s s),      s = nu - nu_r,
    nu_r = J^-1 (eta_r_dot - Lambda e_p)

``ID_hat`` uses the simulated plant's own parameters times ``parameter_scale``: 1 is the
exact model, the ideal that adaptation is judged against; another value is a uniformly wrong
model, the one the adaptive law must beat (0.5 is the estimate the adaptive law starts from,
``initial_estimate_scale``). With the exact model in still water the loop is linear:
``s_dot = -K_s s`` and ``e_p_dot = -Lambda e_p + J s``, so each DOF's error obeys
``(d/dt + K_s)(d/dt + Lambda) e = 0``. ``K_s`` (1/s) defaults to ``Lambda``, the paper's
(section IV): a double pole at ``-Lambda``, as fast as the adaptive law's sliding surface.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar, Literal

from pydantic import Field

from shoal.config import Positive, vector
from shoal.control.adaptive import PAPER_LAMBDA
from shoal.control.base import CONTROLLERS, Controller, ControllerConfig, ControlOutput
from shoal.control.tracking import active_mask, check_gain, inverse_dynamics, scale_params, sliding_reference, to_six
from shoal.variables import Variable


class ComputedTorqueConfig(ControllerConfig):
    """[controller] of ``computed_torque``: inverse dynamics of the (exact or scaled) plant model."""

    name: Literal["computed_torque"] = Field("computed_torque", description="controller")
    Lambda: vector(Positive, min_length=1) = Field(
        list(PAPER_LAMBDA), description="diag Lambda over the model's active DOFs' pose entries, 1/s; the paper's"
    )
    K_s: vector(Positive, min_length=1) | None = Field(
        None,
        description="diag K_s, the decay rate of s over the same DOFs, 1/s; default Lambda",
        examples=[[5.0, 5.0, 5.0, 5.0]],
    )
    parameter_scale: Positive = Field(
        1.0, description="the controller's model = the plant's parameters times this (1 = exact; a ratio)"
    )


@CONTROLLERS.register
@dataclasses.dataclass(frozen=True)
class ComputedTorque(Controller):
    """Computed torque with the plant's model (module docstring)."""

    model: object
    Lambda: tuple
    K_s: tuple
    parameter_scale: float = 1.0

    name: ClassVar[str] = "computed_torque"
    Config: ClassVar[type] = ComputedTorqueConfig
    uses_plant_params: ClassVar[bool] = True

    @classmethod
    def from_config(cls, config: ComputedTorqueConfig, model) -> ComputedTorque:
        lam = check_gain("Lambda", config.Lambda, model, config=config)
        k_s = lam if config.K_s is None else check_gain("K_s", config.K_s, model, config=config)
        return cls(model, lam, k_s, config.parameter_scale)

    def model_force(self, eta, nu, ref, kin, params):
        """``(s, ID_hat(eta, nu; nu_r_dot - K_s s))``: the sliding variable and the model's force."""
        active = self.model.active_dofs
        _, nu_r, nu_r_dot = sliding_reference(eta, nu, ref, to_six(self.Lambda, active), kin)
        s = active_mask(active) * (nu - nu_r)
        # always scaled (x * 1.0 is x exactly), so that parameter_scale is a number of the run's data
        model_params = scale_params(params, self.parameter_scale)
        accel = nu_r_dot - to_six(self.K_s, active) * s
        return s, inverse_dynamics(self.model, eta, nu, accel, model_params, active)

    def control(self, eta, nu, state, ref, kin, params=None):
        s, tau = self.model_force(eta, nu, ref, kin, params)
        return ControlOutput(tau, None, {"s": s})

    def variables(self):
        return {"s": Variable("m/s (u, v, w); rad/s (p, q, r)", "sliding variable nu - nu_r, {B}", ("nu_dof",))}
