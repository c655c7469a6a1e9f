"""Per-DOF force and moment limits, rate limits and a first-order lag, for any plant driven by
a generalised force (the paper's 4-DOF model included).

The delivered force ``f`` (N, N m) follows the demand ``tau_d`` saturated at the limits
``L`` (per DOF):

* with ``time_constant = 0`` and no rate limit, ``f = sat_L(tau_d)`` at every instant (no state);
* otherwise ``f`` is a state, ``f_dot = clip((sat_L(tau_d) - f) / T, -R, R)``: a first-order
  lag of time constant ``T`` (s) whose rate is clipped at ``R`` (N/s, N m/s). It starts at
  ``f = 0`` (actuators at rest). A pure rate limiter (``T = 0`` with a finite ``R``) would
  switch its rate between +-R at every instant; give a small ``T`` instead.

``sat_L`` clips each DOF separately: a force saturated in one DOF does not keep its
direction. (Thruster allocations that keep the direction of the demanded force, where it
matters, belong to the thruster sets.) The Result logs the demand (``tau_cmd``), the
delivered force (``tau``) and which DOFs are saturated.
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, Literal

import jax.numpy as jnp
import numpy as np
from pydantic import AfterValidator, Field, PrivateAttr, model_validator

from shoal.actuators.base import ACTUATORS, Actuator
from shoal.config import NonNegative, fixed
from shoal.variables import Constant, Variable


def _not_nan(value: float) -> float:
    if math.isnan(value):
        raise ValueError("must be a number > 0, or inf for no limit")
    return value


#: A positive bound, ``inf`` (TOML ``inf``) for none.
Bound = Annotated[float, Field(gt=0, allow_inf_nan=True), AfterValidator(_not_nan)]

INF6 = (math.inf,) * 6


def saturate(tau, limits):
    """``sat_L(tau)``: each entry of ``tau`` (N, 6) clipped to ``[-L_k, L_k]`` (limits (6,))."""
    lim = jnp.asarray(limits)
    return jnp.clip(tau, -lim, lim)


def lag_rate(f, target, time_constant, rate_limits):
    """``clip((target - f) / T, -R, R)``: the rate of a rate-limited first-order lag (N/s)."""
    rate = jnp.asarray(rate_limits)
    return jnp.clip((target - f) / time_constant, -rate, rate)


@ACTUATORS.register
class Limited(Actuator):
    """Per-DOF force/moment limits, rate limits and a first-order lag (module docstring)."""

    name: ClassVar[str] = "limited"
    type: Literal["limited"] = Field("limited", description="actuator set")
    limits: fixed(Bound, 6) = Field(
        ...,
        description="largest |force| per DOF (X, Y, Z in N; K, M, N in N m); inf for no limit",
    )
    rate_limits: fixed(Bound, 6) = Field(
        INF6, description="largest rate of the delivered force per DOF (N/s; N m/s); inf for none"
    )
    time_constant: NonNegative = Field(
        0.0, description="first-order lag of the delivered force (s); 0 = instantaneous"
    )

    @model_validator(mode="after")
    def _rate_needs_lag(self):
        if self.time_constant == 0 and any(math.isfinite(r) for r in self.rate_limits):
            raise ValueError(
                "rate_limits need a time_constant > 0 (a pure rate limiter switches at every instant); "
                "give e.g. time_constant = 0.05"
            )
        return self

    _dynamic: bool = PrivateAttr(False)

    def model_post_init(self, context):
        # a lag or none is the program's structure (a state or none), decided where the number is concrete
        del context
        self._dynamic = bool(self.time_constant > 0)

    @property
    def dynamic(self) -> bool:
        return self._dynamic

    def init_state(self, n: int):
        return jnp.zeros((n, 6)) if self.dynamic else None

    def deliver(self, t, state, demand, eta, nu, nu_current):
        del t, eta, nu, nu_current
        target = saturate(demand, self.limits)
        saturated = (jnp.abs(demand) > jnp.asarray(self.limits)).astype(demand.dtype)
        if not self.dynamic:
            return target, None, {"saturated": saturated}
        return state, lag_rate(state, target, self.time_constant, self.rate_limits), {"saturated": saturated}

    def constants(self) -> dict:
        return {
            "tau_limits": Constant(
                np.asarray(self.limits, dtype=float), "N (X, Y, Z); N m (K, M, N)", "force limits per DOF", ("nu_dof",)
            ),
            "tau_rate_limits": Constant(
                np.asarray(self.rate_limits, dtype=float), "N/s; N m/s", "force rate limits per DOF", ("nu_dof",)
            ),
        }

    def variables(self) -> dict:
        return {
            "saturated": Variable(
                "1", "1 where the demand exceeds the DOF's limit, else 0", ("nu_dof",)
            ),
        }
