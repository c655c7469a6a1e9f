"""Formations: per-vehicle reference trajectories.

A formation is any object with ``n_vehicles``, ``pose(t) -> (N, 6)`` (the reference
pose eta_r in {I}, a pure JAX function of time) and ``neighbour_pairs()``.
:func:`reference` turns it into the (pose, velocity, acceleration) triple a
controller consumes, differentiating ``pose`` exactly by forward-mode AD.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from shoal.formation.concentric import ConcentricCircles

FORMATIONS = {ConcentricCircles.name: ConcentricCircles}


def reference(formation, t):
    """``(eta_r, eta_r_dot, eta_r_ddot)`` at time ``t`` (s), each ``(N, 6)`` in {I}.

    The derivatives are exact (nested forward-mode differentiation of ``pose``).
    """
    t = jnp.asarray(t, dtype=jnp.float64)

    def first(tt):
        return jax.jvp(formation.pose, (tt,), (jnp.ones_like(tt),))

    (eta_r, eta_r_dot), (_, eta_r_ddot) = jax.jvp(first, (t,), (jnp.ones_like(t),))
    return eta_r, eta_r_dot, eta_r_ddot


def desired_distances(formation, t=0.0):
    """Desired distance (m) of each neighbour pair, from the reference at time ``t``."""
    eta_r = formation.pose(jnp.asarray(t, dtype=jnp.float64))
    return tuple(float(jnp.linalg.norm(eta_r[i, :3] - eta_r[j, :3])) for i, j in formation.neighbour_pairs())


__all__ = ["FORMATIONS", "ConcentricCircles", "desired_distances", "reference"]
