"""Noisy, sampled sensors: Gaussian noise on pose and velocity, a zero-order hold, an optional
Kalman filter (:mod:`shoal.sensing.kalman`).

Every ``sample_period`` seconds each vehicle measures its pose and body velocity:

    eta_m = eta + n_eta,   n_eta ~ N(0, diag(s_pos^2, s_pos^2, s_depth^2, s_att^2, s_att^2, s_head^2))
    nu_m  = nu  + n_nu,    n_nu  ~ N(0, diag(s_vel^2 (x3), s_rate^2 (x3)))

(the position sensors of an AUV, e.g. USBL or LBL fixes, a pressure sensor for depth, an AHRS
for attitude, a DVL and gyros for the velocities; the standard deviations are the scenario's
keys, in their units). Between samples the measurement is held (zero-order hold): the
controller runs continuously on the last measurement, the way a controller running faster
than its sensors does. With ``filter = "kalman"`` the controller sees a constant-velocity
Kalman filter's estimate instead (:mod:`shoal.sensing.kalman`), also held between samples.

A coordinate the vehicle model does not move (roll and pitch of the paper's 4-DOF model)
stays exactly zero and is measured without noise, so such a fleet stays level.

The noise of sample ``k`` comes from ``jax.random.fold_in(jax.random.key(seed), k)``: the same
``seed`` gives the same noise sequence whatever ``dt``, solver or chunking, two seeds give
independent ones. The defaults are illustrative magnitudes of small-AUV navigation sensors
(sub-metre acoustic fixes, centimetre depth, about a degree of heading); set them from your own
sensors' data sheets.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar, Literal

import jax
import jax.numpy as jnp
import numpy as np
from pydantic import Field

from shoal.columns import stack_columns
from shoal.config import NonNegative, Positive
from shoal.sensing import kalman
from shoal.sensing.base import SENSORS, Sensor
from shoal.variables import Constant, Variable

FILTERS = ("none", "kalman")


@SENSORS.register
class Noisy(Sensor):
    """Seeded Gaussian noise on pose and velocity, sampled and held; optionally Kalman-filtered."""

    name: ClassVar[str] = "noisy"
    type: Literal["noisy"] = Field("noisy", description="sensor model")
    sample_period: Positive = Field(
        0.1, description="time between measurements, s (a whole number of simulation.dt steps)"
    )
    position_std: NonNegative = Field(0.5, description="noise on the horizontal position x, y (std), m")
    depth_std: NonNegative = Field(0.05, description="noise on the depth z (std), m")
    attitude_std: NonNegative = Field(0.005, description="noise on roll and pitch (std), rad")
    heading_std: NonNegative = Field(0.02, description="noise on the heading psi (std), rad")
    velocity_std: NonNegative = Field(0.02, description="noise on the body velocities u, v, w (std), m/s")
    angular_rate_std: NonNegative = Field(0.002, description="noise on the body rates p, q, r (std), rad/s")
    filter: Literal["none", "kalman"] = Field(
        "none", description='"none" (the controller sees the held measurement) or "kalman" (a navigation filter)'
    )
    process_noise: Positive = Field(
        0.05,
        description="the Kalman filter's white acceleration noise q (its density is q^2), m s^-3/2 (rad s^-3/2 "
        "for the angles)",
    )
    seed: int = Field(0, ge=0, le=2**32 - 1, description="random seed of the noise, 0 to 2^32 - 1")

    @property
    def period(self) -> float:
        return self.sample_period

    def eta_std(self):
        """``(6,)`` standard deviations of the pose noise (m, m, m, rad, rad, rad)."""
        s = self
        values = [s.position_std, s.position_std, s.depth_std, s.attitude_std, s.attitude_std, s.heading_std]
        return jnp.stack([jnp.asarray(v, dtype=float) for v in values])

    def nu_std(self):
        """``(6,)`` standard deviations of the velocity noise (m/s x3, rad/s x3)."""
        return jnp.stack([jnp.asarray(v, dtype=float) for v in [self.velocity_std] * 3 + [self.angular_rate_std] * 3])

    def bind(self, model, n):
        """The run's sensor. The seed is not part of it: it enters the run through the initial
        state (:meth:`_BoundNoisy.init_state`), so runs that differ only in their seeds share one
        compiled program and a sweep over seeds runs as one vmapped batch."""
        active = model.active_dofs
        mask = np.array([1.0 if i in active else 0.0 for i in range(6)])
        return _BoundNoisy(self.model_copy(update={"seed": 0}), mask)


@dataclasses.dataclass(frozen=True)
class _BoundNoisy:
    """:class:`Noisy` for one run: the noise levels with the model's fixed coordinates masked out."""

    config: Noisy
    mask: np.ndarray  # (6,) 1 on the coordinates the model moves

    @property
    def period(self) -> float:
        return self.config.sample_period

    @property
    def kalman(self) -> bool:
        return self.config.filter == "kalman"

    def _std(self):
        return self.config.eta_std() * self.mask, self.config.nu_std() * self.mask

    def init_state(self, eta0, nu0, seed: int = 0):
        """The state before the first sample; ``seed`` (the scenario's ``sensing.seed``) is carried
        in it, one copy per vehicle, as a float (exact for seeds below 2^53)."""
        eta0, nu0 = jnp.asarray(eta0), jnp.asarray(nu0)
        state = {"eta_meas": eta0, "nu_meas": nu0, "seed": jnp.full((eta0.shape[0], 1), float(seed))}
        if self.kalman:
            n = eta0.shape[0]
            state["eta_est"] = eta0
            state["eta_dot_est"] = jnp.zeros_like(eta0)
            state["covariance"] = jnp.zeros((n, 6, 3))
        return state

    def sample(self, k, t, state, eta, nu, kin):
        """Measure (eq in the module docstring); with the filter, predict and correct."""
        del t
        s_eta, s_nu = self._std()
        seed = state["seed"][0, 0].astype(jnp.uint32)
        key = jax.random.fold_in(jax.random.key(seed), k)
        noise = jax.random.normal(key, (eta.shape[0], 12), dtype=jnp.float64)
        eta_m = eta + noise[:, :6] * s_eta
        nu_m = nu + noise[:, 6:] * s_nu
        new = {"eta_meas": eta_m, "nu_meas": nu_m, "seed": state["seed"]}
        if self.kalman:
            rate_m = kin.eta_dot(eta_m, nu_m)
            z = stack_columns([eta_m, rate_m])  # (N, 6, 2)
            r2 = jnp.broadcast_to(stack_columns([jnp.asarray(s_eta) ** 2, jnp.asarray(s_nu) ** 2]), z.shape)
            x = stack_columns([state["eta_est"], state["eta_dot_est"]])
            q = kalman.process_covariance(self.config.process_noise * self.mask, self.period)
            x_pred, p_pred = kalman.predict(x, state["covariance"], q, self.period)
            x_new, p_new = kalman.update(x_pred, p_pred, z, r2)
            # The first sample starts the filter at the measurement with the measurement's variance.
            first = k == 0
            p_first = stack_columns([r2[..., 0], jnp.zeros_like(r2[..., 0]), r2[..., 1]])
            x_new = jnp.where(first, z, x_new)
            p_new = jnp.where(first, p_first, p_new)
            # A coordinate the model does not move is known exactly: keep it at the truth.
            fixed = self.mask == 0
            new["eta_est"] = jnp.where(fixed, eta, x_new[..., 0])
            new["eta_dot_est"] = jnp.where(fixed, 0.0, x_new[..., 1])
            new["covariance"] = jnp.where(fixed[:, None], 0.0, p_new)
        return new

    def seen(self, state, eta, nu, kin):
        del eta, nu
        if self.kalman:
            eta_hat = state["eta_est"]
            return eta_hat, kin.body_velocity(eta_hat, state["eta_dot_est"])
        return state["eta_meas"], state["nu_meas"]

    def variables(self) -> dict:
        out = {
            "eta_meas": Variable("m (x, y, z); rad (phi, theta, psi)", "last pose measurement (held)", ("eta_dof",)),
            "nu_meas": Variable("m/s (u, v, w); rad/s (p, q, r)", "last body-velocity measurement (held)", ("nu_dof",)),
        }
        if self.kalman:
            out["eta_est"] = Variable(
                "m (x, y, z); rad (phi, theta, psi)", "navigation filter's pose estimate (held)", ("eta_dof",)
            )
            out["eta_dot_est"] = Variable(
                "m/s (x, y, z); rad/s (phi, theta, psi)", "navigation filter's pose-rate estimate (held)", ("eta_dof",)
            )
        return out

    def logged(self, state) -> dict:
        return {k: state[k] for k in self.variables()}

    def constants(self) -> dict:
        s_eta, s_nu = self._std()
        return {
            "sensing_eta_std": Constant(s_eta, "m (x, y, z); rad (phi, theta, psi)", "pose noise std", ("eta_dof",)),
            "sensing_nu_std": Constant(s_nu, "m/s (u, v, w); rad/s (p, q, r)", "velocity noise std", ("nu_dof",)),
            "sensing_period": Constant(np.asarray(self.period), "s", "sensor sample period", ()),
        }


__all__ = ["FILTERS", "Noisy"]
