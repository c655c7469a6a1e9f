"""The closed loop's health: what the engine watches for divergence and step-size control (a mixin
of :class:`~shoal.sim.system.ClosedLoop`).

The engine names no AUV quantity; it asks the loop through :meth:`Health.monitor` (scaled
magnitudes that must stay at most 1), :meth:`Health.status` and :meth:`Health.failure_message`
(which vehicle failed and how) and :meth:`Health.error_norm` (the adaptive solvers' error norm).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from shoal.kinematics import PITCH_SINGULARITY_COS
from shoal.sim.loop_events import DISCRETE

#: Per-vehicle status codes of :meth:`ClosedLoop.status`.
OK, NONFINITE, OUT_OF_BOUND, PITCH_SINGULAR = 0, 1, 2, 3


class Health:
    """Divergence checks of a closed loop with fields ``divergence_bound`` and ``kin``."""

    def monitor_scale(self, x):
        """Per-entry weights of the state's magnitudes in :meth:`monitor` (same pytree as ``x``).

        ``1 / divergence_bound`` on positions and velocities, 0 elsewhere: every other entry
        then enters as ``0 * entry``, so a NaN or inf anywhere still shows.
        """
        inv = 1.0 / self.divergence_bound
        scale = jax.tree_util.tree_map(jnp.zeros_like, x)
        scale["eta"] = jnp.zeros_like(x["eta"]).at[:, :3].set(inv)
        scale["nu"] = jnp.full_like(x["nu"], inv)
        return scale

    def monitor_extra(self, x):
        """The nonlinear part of :meth:`monitor`: ``PITCH_SINGULARITY_COS / |cos theta|`` per vehicle
        (above 1 at the Euler-angle singularity of eq 7), or ``None`` when the loop is level."""
        if self.kin.level:
            return None
        return PITCH_SINGULARITY_COS / jnp.maximum(jnp.abs(jnp.cos(x["eta"][:, 4])), 1e-300)

    def monitor(self, x):
        """Scaled magnitudes whose largest must stay <= 1 (and finite) for the run to go on:
        ``|x| * monitor_scale`` and :meth:`monitor_extra`, flattened."""
        scaled = jax.tree_util.tree_map(lambda v, w: jnp.ravel(jnp.abs(v) * w), x, self.monitor_scale(x))
        extra = self.monitor_extra(x)
        return jnp.concatenate(jax.tree_util.tree_leaves(scaled) + ([] if extra is None else [extra]))

    def status(self, x):
        """Per-vehicle status ``(N,)``: OK, NONFINITE, OUT_OF_BOUND or PITCH_SINGULAR."""
        n = x["eta"].shape[0]
        finite = jnp.ones(n, dtype=bool)
        for leaf in jax.tree_util.tree_leaves(x):
            finite &= jnp.all(jnp.isfinite(jnp.reshape(leaf, (n, -1))), -1)
        b = self.divergence_bound
        big = (jnp.max(jnp.abs(x["eta"][:, :3]), -1) > b) | (jnp.max(jnp.abs(x["nu"]), -1) > b)
        pitch = jnp.abs(jnp.cos(x["eta"][:, 4])) < PITCH_SINGULARITY_COS
        code = jnp.where(~finite, NONFINITE, jnp.where(big, OUT_OF_BOUND, jnp.where(pitch, PITCH_SINGULAR, OK)))
        return code.astype(jnp.int32)

    def failure_message(self, code: int) -> str:
        """What a status code means, in words."""
        return {
            NONFINITE: "the state became NaN/inf",
            OUT_OF_BOUND: f"a position or velocity exceeded divergence_bound = {self.divergence_bound:g}",
            PITCH_SINGULAR: "pitch reached +-90 deg, where the Euler-angle kinematics (eq 7) are singular",
        }.get(int(code), "the state left its valid range")

    #: Remedies the engine appends to a divergence message.
    remedy = "gentler gains, or actuator limits ([actuators])"

    @staticmethod
    def error_norm(scaled_error) -> jax.Array:
        """RMS of a scaled error over the dynamic state (step-size control).

        The running ``effort`` integral is a pure quadrature (nothing depends on it): it is
        integrated at the steps the dynamics need, at the same order, and left out of
        step-size control, so it does not force smaller steps on the fast transient. The
        discrete entries (``sensing``, ``links``) do not change within a step and are left
        out too (their zero errors would only dilute the mean).
        """
        skip = ("effort", *DISCRETE)
        leaves = jax.tree_util.tree_leaves({k: v for k, v in scaled_error.items() if k not in skip})
        flat = jnp.concatenate([jnp.ravel(leaf) for leaf in leaves])
        return jnp.sqrt(jnp.mean(flat * flat))


__all__ = ["NONFINITE", "OK", "OUT_OF_BOUND", "PITCH_SINGULAR", "Health"]
