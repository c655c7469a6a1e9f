"""Exact time derivatives of pure functions of time, by nested forward-mode AD."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def time_jets(f, t):
    """``(f(t), f'(t), f''(t))`` of a pure JAX function of scalar time ``t`` (s).

    Exact to round-off (nested ``jax.jvp``), for any pytree output. Paths, formation
    strategies and references all take their velocities and accelerations from here.
    """
    t = jnp.asarray(t, dtype=jnp.float64)

    def first(tt):
        return jax.jvp(f, (tt,), (jnp.ones_like(tt),))

    (y, dy), (_, ddy) = jax.jvp(first, (t,), (jnp.ones_like(t),))
    return y, dy, ddy
