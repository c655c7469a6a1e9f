"""Circular paths: the paper's circle (eq 33-34) and a helix."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from shoal.paths._common import as_time, validate


@dataclasses.dataclass(frozen=True)
class Circle:
    """Horizontal circle at constant depth (eq 33-34 of Subudhi & Sahu, ACODS-2012).

        x = c_x + R sin(omega t + phase),  y = c_y + R cos(omega t + phase),  z = depth

    Speed R |omega|, acceleration R omega^2 towards the centre; for omega > 0 the
    circle is run clockwise seen from above (north towards east) and the tangent
    heading is psi = -(omega t + phase).

    Attributes:
        radius: R in m (> 0).
        omega: angular rate in rad/s.
        centre: (c_x, c_y) in m.
        depth: z in m (NED, positive down).
        phase: angle offset in rad.
    """

    radius: float = 20.0
    omega: float = 0.01
    centre: tuple = (0.0, 0.0)
    depth: float = 10.0
    phase: float = 0.0

    name = "circle"

    def __post_init__(self):
        validate(
            self,
            radius=("m", "positive"),
            omega=("rad/s", "finite"),
            centre=("m", 2),
            depth=("m", "finite"),
            phase=("rad", "finite"),
        )

    def _z(self, t):
        return self.depth + 0 * t

    def course(self, t):
        """Direction of horizontal motion (rad): ``-(omega t + phase)``, plus pi for omega < 0.

        Closed form of atan2(v_y, v_x); formations turn their offsets with it.
        """
        t = as_time(t)
        if self.omega == 0:
            return 0 * t
        return -(self.omega * t + self.phase) + (jnp.pi if self.omega < 0 else 0.0)

    def position(self, t):
        """(x, y, z) in m at time ``t`` (s)."""
        t = as_time(t)
        angle = self.omega * t + self.phase
        x = self.centre[0] + self.radius * jnp.sin(angle)
        y = self.centre[1] + self.radius * jnp.cos(angle)
        return jnp.stack([x, y, self._z(t)])


@dataclasses.dataclass(frozen=True)
class Helix(Circle):
    """The circle of :class:`Circle` with a constant vertical rate.

        x = c_x + R sin(omega t + phase),  y = c_y + R cos(omega t + phase),
        z = depth + descent_rate t

    Attributes: those of :class:`Circle` (``depth`` is z at t = 0), and
        descent_rate: dz/dt in m/s (positive = going deeper).
    """

    descent_rate: float = 0.05

    name = "helix"

    def __post_init__(self):
        super().__post_init__()
        validate(self, descent_rate=("m/s", "finite"))

    def _z(self, t):
        return self.depth + self.descent_rate * t
