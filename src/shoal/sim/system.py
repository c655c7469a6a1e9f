"""The closed loop: plant + controller + formation strategy as one pure vector field.

The simulated state is one pytree, a dict of arrays with a leading vehicle axis:

* ``eta``       (N, 6): pose in {I} (m, rad)
* ``nu``        (N, 6): body velocity in {B} (m/s, rad/s)
* ``alpha_hat`` (N, P): the controller's parameter estimates (eq 11)
* ``effort``    (N,):   running control effort, the integral of ||tau||^2 dt (N^2 s)
* ``formation`` (N, k): the formation strategy's own state, where it has one
  (consensus: the reference positions r_i)

so the estimates, the strategy's state and the effort integral are integrated by the
same integrator as the plant (the effort then resolves the fast transient as
accurately as the state does).

A formation strategy provides ``plan(t)``, the time-only part of its references (the
path's and the offsets' jets), and ``references(t, x, accel, plan, eta_dot) ->
((eta_r, eta_r_dot, eta_r_ddot), formation_dot)``. ``eta_dot`` (given here, with this
loop's kinematics) is the fleet's ``J(eta) nu``; ``accel(ref)`` (given here) is the
fleet's ``eta_ddot`` under a candidate set of references, which leader-follower uses to
give followers their leader's actual acceleration.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from shoal import kinematics
from shoal.errors import ParameterError


@dataclasses.dataclass(frozen=True)
class Avoidance:
    """Smooth inter-vehicle repulsion (potential-field collision avoidance).

    For vehicles closer than ``safety_radius`` (m) a force pushes them apart along the
    line between them:

        f_ij = gain * (1 - d_ij^2 / r_s^2)^2 * (p_i - p_j) / d_ij,   d_ij < r_s

    zero beyond ``r_s`` with a zero derivative there (C1), bounded by ``gain`` (N) as
    d_ij -> 0. The sum over j is added to the commanded force in the body frame.
    """

    safety_radius: float = 2.0
    gain: float = 200.0

    def __post_init__(self):
        for key in ("safety_radius", "gain"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"avoidance.{key} must be > 0, got {v}")

    def force(self, p):
        """Repulsive force on each vehicle in {I}, ``(N, 3)`` N, from positions ``(N, 3)`` m.

        Coincident vehicles (closer than 1e-9 m) are pushed apart along north, the lower
        index towards -x, so the force stays finite, bounded and antisymmetric.
        """
        diff = p[:, None, :] - p[None, :, :]
        d2 = jnp.sum(diff * diff, axis=-1)
        n = p.shape[0]
        eye = jnp.eye(n, dtype=bool)
        apart = d2 > 1e-18
        d = jnp.sqrt(jnp.where(apart, d2, 1.0))
        index = jnp.arange(n)
        tie = jnp.where(index[:, None] > index[None, :], 1.0, -1.0)[..., None] * jnp.array([1.0, 0.0, 0.0])
        direction = jnp.where(apart[..., None], diff / d[..., None], tie)
        weight = jnp.where((d2 < self.safety_radius**2) & ~eye, (1.0 - d2 / self.safety_radius**2) ** 2, 0.0)
        return jnp.sum((self.gain * weight)[..., None] * direction, axis=1)


def stays_level(model, eta0, nu0) -> bool:
    """Whether roll and pitch stay exactly zero for the whole run.

    True when ``model`` moves neither roll nor pitch (3 and 4 are not in its
    ``active_dofs``, so p and q never change) and every vehicle starts with
    phi = theta = p = q = 0: then phi_dot = theta_dot = 0 exactly (eq 7 at zero attitude).
    """
    active = getattr(model, "active_dofs", range(6))  # a model that does not say moves all six
    if 3 in active or 4 in active:
        return False
    return bool(np.all(np.asarray(eta0)[:, 3:5] == 0) and np.all(np.asarray(nu0)[:, 3:5] == 0))


@dataclasses.dataclass(frozen=True)
class ClosedLoop:
    """Plant ``model`` with per-vehicle ``params``, driven by ``controller`` along ``formation``.

    ``level``: roll and pitch are identically zero over the run (see :func:`stays_level`;
    :func:`shoal.scenario.build` sets it). The kinematics then take cos = 1, sin = 0 for
    roll and pitch instead of computing them: the same numbers, with fewer operations
    in the compiled loop.
    """

    model: object
    params: object  # the model's Params with leaves of shape (N, ...)
    controller: object
    formation: object
    avoidance: Avoidance | None = None
    level: bool = False

    def _command(self, x, ref):
        out = self.controller(x["eta"], x["nu"], x["alpha_hat"], ref, level=self.level)
        if self.avoidance is not None:
            eta = x["eta"]
            f_inertial = self.avoidance.force(eta[:, :3])
            rot = kinematics.rotation_zyx(eta[:, 3], eta[:, 4], eta[:, 5])
            f_body = jnp.sum(rot * f_inertial[:, :, None], axis=1)  # R^T f
            out = dict(out, tau=out["tau"] + jnp.concatenate([f_body, jnp.zeros_like(f_body)], axis=-1))
        return out

    def plan(self, t):
        """The time-only part of the vector field at ``t`` (s): the formation's plan.

        :meth:`vector_field` computes it when not given; the RK4 engine evaluates it for
        the three stage times of a step at once and passes it in, which saves the compiled
        loop many small kernels (the result is the same).
        """
        return self.formation.plan(t)

    def _eta_dot(self, eta, nu):
        return kinematics.eta_dot(eta, nu, self.level)

    def _references(self, t, x, params, plan=None):
        eta_dot = self._eta_dot(x["eta"], x["nu"])

        def accel(ref):
            tau = self._command(x, ref)["tau"]
            nu_dot = self.model.nu_dot(x["eta"], x["nu"], tau, params)
            return jax.jvp(self._eta_dot, (x["eta"], x["nu"]), (eta_dot, nu_dot))[1]

        return self.formation.references(t, x, accel, plan, eta_dot)

    def vector_field(self, t, x, params=None, plan=None):
        """``dx/dt`` for the state pytree ``x`` at time ``t`` (s).

        ``params`` (the plant's parameter pytree, default ``self.params``) is an explicit
        argument so that a batch of plants is one ``jax.vmap``. ``plan``: :meth:`plan` at
        ``t`` if the caller has it (computed here otherwise).
        """
        params = self.params if params is None else params
        ref, formation_dot = self._references(t, x, params, plan)
        out = self._command(x, ref)
        dx = {
            "eta": self._eta_dot(x["eta"], x["nu"]),
            "nu": self.model.nu_dot(x["eta"], x["nu"], out["tau"], params),
            "alpha_hat": out["alpha_hat_dot"],
            "effort": jnp.sum(out["tau"] ** 2, axis=-1),
        }
        if formation_dot is not None:
            dx["formation"] = formation_dot
        return dx

    def initial_state(self, eta0, nu0, alpha_hat0):
        """The state pytree at t = 0 (numpy arrays)."""
        x = {"eta": eta0, "nu": nu0, "alpha_hat": alpha_hat0, "effort": jnp.zeros(eta0.shape[0])}
        extra = self.formation.init_state(eta0)
        if extra is not None:
            x["formation"] = extra
        return x

    def outputs(self, t, x, params=None):
        """Logged signals at one instant: references, tau, s, V (see :mod:`shoal.sim.result`)."""
        params = self.params if params is None else params
        ref, _ = self._references(t, x, params)
        eta_r, eta_r_dot, _ = ref
        out = self._command(x, ref)
        nu_ref = kinematics.body_velocity(eta_r, eta_r_dot)
        lyap = self.controller.lyapunov(
            out["s"], x["alpha_hat"], self.model.true_alpha(params), self.model.inertia_diag(params)
        )
        return {"eta_ref": eta_r, "nu_ref": nu_ref, "tau": out["tau"], "s": out["s"], "lyapunov": lyap}

    def outputs_over_time(self, ts, xs, params=None):
        """:meth:`outputs` mapped over a logged trajectory (leading time axis)."""
        return jax.vmap(lambda t, x: self.outputs(t, x, params))(ts, xs)
