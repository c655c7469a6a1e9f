"""The path interface. One file per path; each registers in :data:`PATHS`.

A path is a frozen :class:`~shoal.config.Config` (its fields are its parameters, with units
and bounds) with ``type`` (its name in scenario files) and ``position(t) -> (3,)``: (x, y, z)
in m in the earth-fixed north-east-down frame (z positive down) at time ``t`` in s, a pure
JAX function of ``t`` (jit-, vmap- and jvp-able). Velocities and accelerations are exact
derivatives of ``position`` by forward-mode AD (:func:`shoal.differentiation.time_jets`).
A path may give its course (direction of horizontal motion, rad) in closed form as
``course(t)``; otherwise :func:`course` takes it from the velocity.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

import jax
import jax.numpy as jnp

from shoal.config import Config
from shoal.registry import Registry

#: Horizontal speed (m/s) below which a path is treated as at rest: its course is then 0
#: (a pure function cannot remember the last direction of motion).
REST_SPEED = 1e-9


def as_time(t):
    """``t`` (s) as a JAX float array (float64 when x64 is enabled)."""
    return jnp.asarray(t, dtype=jnp.result_type(float))


class Path(Config):
    """Base of every path: a config whose fields are the path's parameters."""

    name: ClassVar[str]

    @abstractmethod
    def position(self, t):
        """(x, y, z) in m at time ``t`` (s)."""

    def tightest_turns(self) -> dict:
        """``{side: (radius m, the key that sets it)}`` of the path's tightest horizontal turn to
        each side it turns to (``"port"``, ``"starboard"``), for the check that a rigid formation's
        slots stay outside them; ``{}`` for a path that does not say (none is checked)."""
        return {}

    def course(self, t):
        """Direction of horizontal motion at ``t`` (rad, from north towards east).

        atan2 of the horizontal velocity; where the path is at rest (horizontal speed
        below :data:`REST_SPEED`), 0 with zero derivatives instead of NaN. Paths with a
        closed form override this.
        """
        t = as_time(t)
        v = jax.jvp(self.position, (t,), (jnp.ones_like(t),))[1]
        moving = v[0] ** 2 + v[1] ** 2 > REST_SPEED**2
        return jnp.arctan2(jnp.where(moving, v[1], 0.0), jnp.where(moving, v[0], 1.0))


#: Paths by scenario name (``[path] type``); entry-point group ``shoal.paths``.
PATHS = Registry("path", "shoal.paths", base=Path, default="circle")

__all__ = ["PATHS", "REST_SPEED", "Path", "as_time"]
