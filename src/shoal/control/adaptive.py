"""The paper's adaptive formation-tracking law (eq 9-11), vectorised over the fleet.

Frames (the paper mixes a body-frame velocity with an inertial position error; see
NOTES.md, "Gaps"). Shoal keeps every error where it is defined and maps between
frames with J(eta) of eq 5:

* position/attitude error, inertial {I}:   ``e_p = eta - eta_r``  (angles wrapped)
* reference velocity, body {B}:            ``nu_r = J(eta)^-1 (eta_r_dot - Lambda e_p)``
* sliding variable, body {B}:              ``s = nu - nu_r``
  (so ``J s = e_p_dot + Lambda e_p``: the paper's ``s = e_v + Lambda e_p`` of eq 10
  expressed in {I})
* control, body {B} (eq 9):                ``tau = Y(nu_r, nu_r_dot) alpha_hat - K_D s``
* adaptation (eq 11):                      ``alpha_hat_dot = -Gamma Y^T s``

With these choices, for a plant that matches the regressor's structure,
``M s_dot = Y alpha_tilde - K_D s - D_q(|nu| nu - |nu_r| nu_r)`` and the Lyapunov
function ``V = 1/2 s^T M s + 1/2 alpha_tilde^T Gamma^-1 alpha_tilde`` (eq 19; the second
term over the adapted entries, Gamma_j > 0) obeys ``V_dot <= -s^T K_D s`` (eq 32): the
quadratic mismatch is dissipative because x|x| is monotone.

Gamma is diagonal (the paper's is): a zero entry leaves that estimate at its initial
value for the whole run.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from shoal import kinematics
from shoal.errors import ParameterError

#: The paper's gains (section IV), ordered (x|u, y|v, z|w, psi|r) and alpha's order.
PAPER_K_D = (10.0, 20.0, 50.0, 10.0)
PAPER_LAMBDA = (50.0, 10.0, 20.0, 20.0)
PAPER_GAMMA = (200.0, 10.0, 20.0, 0.0, 0.0, 0.0, 10.0, 10.0)


def _vector(name, value, n, *, strictly_positive):
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise ParameterError(f"{name}: expected {n} values, got {arr.tolist() if arr.ndim <= 1 else arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}: values must be finite, got {arr.tolist()}")
    if strictly_positive and np.any(arr <= 0):
        raise ParameterError(f"{name}: every entry must be > 0 (positive definite), got {arr.tolist()}")
    if np.any(arr < 0):
        raise ParameterError(f"{name}: every entry must be >= 0, got {arr.tolist()}")
    return tuple(float(x) for x in arr)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class AdaptiveGains:
    """Gains of eq 9-11 (diagonals). Defaults: the paper's, section IV.

    Attributes:
        K_D: diag(K_D) over the model's active DOFs, N s/m (N m s/rad for yaw).
        Lambda: diag(Lambda) over the same DOFs' pose entries, 1/s.
        Gamma: diag(Gamma) over alpha (adaptation rates; 0 freezes an estimate).
    """

    K_D: tuple = PAPER_K_D
    Lambda: tuple = PAPER_LAMBDA
    Gamma: tuple = PAPER_GAMMA

    def checked(self, n_dofs: int, n_params: int) -> AdaptiveGains:
        """Return self after checking sizes and signs against a model."""
        return AdaptiveGains(
            K_D=_vector("K_D", self.K_D, n_dofs, strictly_positive=True),
            Lambda=_vector("Lambda", self.Lambda, n_dofs, strictly_positive=True),
            Gamma=_vector("Gamma", self.Gamma, n_params, strictly_positive=False),
        )


def _to_six(values, active_dofs):
    out = jnp.zeros(values.shape[:-1] + (6,), dtype=jnp.float64)
    return out.at[..., jnp.array(active_dofs)].set(values)


@dataclasses.dataclass(frozen=True)
class AdaptiveController:
    """The adaptive law of eq 9-11 for any model that provides ``regressor_entries`` (eq 16-18).

    Its state is ``alpha_hat`` (N, P), integrated alongside the plant.
    """

    model: object
    gains: AdaptiveGains

    name = "adaptive"

    def reference_velocity(self, eta, nu, ref, level=False):
        """``(e_p, nu_r, nu_r_dot)``, each ``(N, 6)``, from the pose and reference.

        ``ref = (eta_r, eta_r_dot, eta_r_ddot)`` in {I}. ``nu_r = J^-1 (eta_r_dot - Lambda e_p)``
        and ``nu_r_dot`` is its exact time derivative along the current motion
        (``eta_dot = J nu``), by forward-mode differentiation of
        :func:`kinematics.body_velocity` (``d/dt J^-1`` and ``w_dot`` together).
        ``level``: the fleet's roll and pitch are identically zero
        (:func:`kinematics.attitude_trig`); the same numbers, fewer operations.
        """
        eta_r, eta_r_dot, eta_r_ddot = ref
        lam = _to_six(jnp.asarray(self.gains.Lambda), self.model.active_dofs)
        e_p = kinematics.pose_error(eta, eta_r)
        etadot = kinematics.eta_dot(eta, nu, level)
        w = eta_r_dot - lam * e_p  # desired eta_dot, {I}
        w_dot = eta_r_ddot - lam * (etadot - eta_r_dot)
        # nu_r = J^-1(eta) w and its exact time derivative (product rule by forward-mode AD).
        nu_r, nu_r_dot = jax.jvp(lambda e, v: kinematics.body_velocity(e, v, level), (eta, w), (etadot, w_dot))
        return e_p, nu_r, nu_r_dot

    def __call__(self, eta, nu, alpha_hat, ref, level=False):
        """Control and adaptation (eq 9, 11).

        ``level``: as in :meth:`reference_velocity`.

        Returns a dict with ``tau`` (N, 6) in N / N m (body frame), ``alpha_hat_dot``
        (N, P), ``s`` (N, 6) body frame, ``e_p`` (N, 6) inertial.
        """
        e_p, nu_r, nu_r_dot = self.reference_velocity(eta, nu, ref, level)
        active = jnp.array([1.0 if i in self.model.active_dofs else 0.0 for i in range(6)])
        s = active * (nu - nu_r)
        y = self.model.regressor_entries(nu_r, nu_r_dot)  # Y of eq 18, structural zeros skipped
        k_d = _to_six(jnp.asarray(self.gains.K_D), self.model.active_dofs)
        tau = kinematics.apply(y, alpha_hat) - k_d * s
        gamma = jnp.asarray(self.gains.Gamma)
        alpha_hat_dot = -gamma * kinematics.apply(y, s, transpose=True)  # -Gamma Y^T s
        return {"tau": tau, "alpha_hat_dot": alpha_hat_dot, "s": s, "e_p": e_p}

    def lyapunov(self, s, alpha_hat, alpha_true, inertia_diag):
        """V of eq 19 per vehicle (J): ``1/2 s^T M s + 1/2 sum_{Gamma_j>0} alpha_tilde_j^2 / Gamma_j``."""
        gamma = jnp.asarray(self.gains.Gamma)
        adapted = gamma > 0
        inv_gamma = jnp.where(adapted, 1.0 / jnp.where(adapted, gamma, 1.0), 0.0)
        tilde = alpha_hat - alpha_true
        return 0.5 * jnp.sum(inertia_diag * s * s, axis=-1) + 0.5 * jnp.sum(inv_gamma * tilde * tilde, axis=-1)
