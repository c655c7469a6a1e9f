"""Fixed-step integrators over a state pytree. Integration lives only in ``shoal.sim``."""

from __future__ import annotations

import jax


def _axpy(a, dx, x):
    return jax.tree_util.tree_map(lambda xi, di: xi + a * di, x, dx)


def rk4_step(f, t, x, dt, stage_args=None):
    """One classical 4th-order Runge-Kutta step of ``x_dot = f(t, x)`` (global error O(dt^4)).

    ``stage_args``: optional ``(a_0, a_half, a_1)``, passed as ``f``'s third argument at
    the stage times ``t``, ``t + dt/2`` (stages 2 and 3) and ``t + dt``: quantities that
    depend on time only, evaluated by the caller for all stage times at once.
    """
    if stage_args is None:

        def g(tt, xx, _):
            return f(tt, xx)

        stage_args = (None, None, None)
    else:
        g = f
    a0, a_half, a1 = stage_args
    k1 = g(t, x, a0)
    k2 = g(t + 0.5 * dt, _axpy(0.5 * dt, k1, x), a_half)
    k3 = g(t + 0.5 * dt, _axpy(0.5 * dt, k2, x), a_half)
    k4 = g(t + dt, _axpy(dt, k3, x), a1)
    return jax.tree_util.tree_map(
        lambda xi, a, b, c, d: xi + (dt / 6.0) * (a + 2.0 * b + 2.0 * c + d), x, k1, k2, k3, k4
    )
