"""Circular paths: the paper's circle (eq 33-34) and a helix."""

from __future__ import annotations

from typing import ClassVar, Literal

import jax.numpy as jnp
from pydantic import Field

from shoal.config import Finite, Positive, fixed
from shoal.paths.base import PATHS, Path, as_time


@PATHS.register
class Circle(Path):
    """Horizontal circle at constant depth (eq 33-34 of Subudhi & Sahu, ACODS-2012).

        x = c_x + R sin(omega t + phase),  y = c_y + R cos(omega t + phase),  z = depth

    Speed R |omega|, acceleration R omega^2 towards the centre. For omega > 0 the course
    psi = -(omega t + phase) decreases: the path turns to port, counter-clockwise seen from
    above in NED (x north, y east, z down). Drawn with x to the right and y up (the view
    from below), it looks clockwise.
    """

    name: ClassVar[str] = "circle"
    type: Literal["circle"] = Field("circle", description="path type")
    radius: Positive = Field(20.0, description="R, m; eq 33-34")
    omega: Finite = Field(0.01, description="angular rate, rad/s; eq 33-34")
    centre: fixed(Finite, 2) = Field((0.0, 0.0), description="(c_x, c_y), m")
    depth: Finite = Field(10.0, description="z, m (NED, positive down)")
    phase: Finite = Field(0.0, description="angle offset, rad")

    def _z(self, t):
        return self.depth + 0 * t

    def course(self, t):
        """Direction of horizontal motion (rad): ``-(omega t + phase)``, plus pi for omega < 0.

        Closed form of atan2(v_y, v_x); formations turn their offsets with it.
        """
        t = as_time(t)
        omega = jnp.asarray(self.omega, dtype=t.dtype)  # a number of the run's data: no Python branch on it
        turning = -(omega * t + self.phase) + jnp.where(omega < 0, jnp.pi, 0.0)
        return jnp.where(omega == 0, 0 * t, turning)

    def tightest_turns(self) -> dict:
        """Its one turn, of ``radius`` (m): to port for omega > 0, to starboard for omega < 0."""
        if self.omega == 0.0:
            return {}
        return {("port" if self.omega > 0 else "starboard"): (self.radius, "path.radius")}

    def position(self, t):
        """(x, y, z) in m at time ``t`` (s)."""
        t = as_time(t)
        angle = self.omega * t + self.phase
        x = self.centre[0] + self.radius * jnp.sin(angle)
        y = self.centre[1] + self.radius * jnp.cos(angle)
        return jnp.stack([x, y, self._z(t)])


@PATHS.register
class Helix(Circle):
    """The circle of :class:`Circle` with a constant vertical rate.

    x = c_x + R sin(omega t + phase),  y = c_y + R cos(omega t + phase),
    z = depth + descent_rate t
    """

    name: ClassVar[str] = "helix"
    type: Literal["helix"] = Field("helix", description="path type")
    depth: Finite = Field(10.0, description="z at t = 0, m (NED, positive down)")
    descent_rate: Finite = Field(0.05, description="dz/dt, m/s (positive = going deeper)")

    def _z(self, t):
        return self.depth + self.descent_rate * t
