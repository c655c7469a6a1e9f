"""The closed loop: plant + controller + formation as one pure vector field.

The simulated state is one pytree, a dict of arrays with a leading vehicle axis:

* ``eta``       (N, 6): pose in {I} (m, rad)
* ``nu``        (N, 6): body velocity in {B} (m/s, rad/s)
* ``alpha_hat`` (N, P): the controller's parameter estimates (eq 11)
* ``effort``    (N,):   running control effort, the integral of ||tau||^2 dt (N^2 s)

so the estimates, and the effort integral, are integrated by the same integrator as the
plant (the effort then resolves the fast transient as accurately as the state does).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from shoal import kinematics
from shoal.formation import reference


@dataclasses.dataclass(frozen=True)
class ClosedLoop:
    """Plant ``model`` with per-vehicle ``params``, driven by ``controller`` along ``formation``."""

    model: object
    params: object  # the model's Params with leaves of shape (N, ...)
    controller: object
    formation: object

    def vector_field(self, t, x, params=None):
        """``dx/dt`` for the state pytree ``x`` at time ``t`` (s).

        ``params`` (the plant's parameter pytree, default ``self.params``) is an explicit
        argument so that a batch of plants is one ``jax.vmap``.
        """
        params = self.params if params is None else params
        ref = reference(self.formation, t)
        out = self.controller(x["eta"], x["nu"], x["alpha_hat"], ref)
        return {
            "eta": kinematics.eta_dot(x["eta"], x["nu"]),
            "nu": self.model.nu_dot(x["eta"], x["nu"], out["tau"], params),
            "alpha_hat": out["alpha_hat_dot"],
            "effort": jnp.sum(out["tau"] ** 2, axis=-1),
        }

    def outputs(self, t, x):
        """Logged signals at one instant: references, tau, s, V (see :mod:`shoal.sim.result`)."""
        ref = reference(self.formation, t)
        eta_r, eta_r_dot, _ = ref
        out = self.controller(x["eta"], x["nu"], x["alpha_hat"], ref)
        nu_ref = kinematics.matvec(kinematics.J_inv(eta_r), eta_r_dot)
        lyap = self.controller.lyapunov(
            out["s"], x["alpha_hat"], self.model.true_alpha(self.params), self.model.inertia_diag(self.params)
        )
        return {"eta_ref": eta_r, "nu_ref": nu_ref, "tau": out["tau"], "s": out["s"], "lyapunov": lyap}

    def outputs_over_time(self, ts, xs):
        """:meth:`outputs` mapped over a logged trajectory (leading time axis)."""
        return jax.vmap(self.outputs)(ts, xs)
