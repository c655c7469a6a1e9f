"""Fixed-step integrators over a state pytree. Integration lives only in ``shoal.sim``."""

from __future__ import annotations

import jax


def _axpy(a, dx, x):
    return jax.tree_util.tree_map(lambda xi, di: xi + a * di, x, dx)


def rk4_step(f, t, x, dt):
    """One classical 4th-order Runge-Kutta step of ``x_dot = f(t, x)`` (global error O(dt^4))."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * dt, _axpy(0.5 * dt, k1, x))
    k3 = f(t + 0.5 * dt, _axpy(0.5 * dt, k2, x))
    k4 = f(t + dt, _axpy(dt, k3, x))
    return jax.tree_util.tree_map(
        lambda xi, a, b, c, d: xi + (dt / 6.0) * (a + 2.0 * b + 2.0 * c + d), x, k1, k2, k3, k4
    )
