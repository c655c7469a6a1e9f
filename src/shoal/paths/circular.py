"""Circular paths: the paper's circle (eq 33-34) and a helix."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from shoal.paths._common import as_time, validate


def _circle_xy(radius, omega, centre, phase, t):
    angle = omega * t + phase
    return centre[0] + radius * jnp.sin(angle), centre[1] + radius * jnp.cos(angle)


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

    def position(self, t):
        """(x, y, z) in m at time ``t`` (s)."""
        t = as_time(t)
        x, y = _circle_xy(self.radius, self.omega, self.centre, self.phase, t)
        return jnp.stack([x, y, self.depth + 0 * t])


@dataclasses.dataclass(frozen=True)
class Helix:
    """The circle of :class:`Circle` with a constant vertical rate.

        x = c_x + R sin(omega t + phase),  y = c_y + R cos(omega t + phase),
        z = depth + descent_rate t

    Attributes:
        radius: R in m (> 0).
        omega: angular rate in rad/s.
        centre: (c_x, c_y) in m.
        depth: z at t = 0 in m (NED, positive down).
        descent_rate: dz/dt in m/s (positive = going deeper).
        phase: angle offset in rad.
    """

    radius: float = 20.0
    omega: float = 0.01
    centre: tuple = (0.0, 0.0)
    depth: float = 10.0
    descent_rate: float = 0.05
    phase: float = 0.0

    name = "helix"

    def __post_init__(self):
        validate(
            self,
            radius=("m", "positive"),
            omega=("rad/s", "finite"),
            centre=("m", 2),
            depth=("m", "finite"),
            descent_rate=("m/s", "finite"),
            phase=("rad", "finite"),
        )

    def position(self, t):
        """(x, y, z) in m at time ``t`` (s)."""
        t = as_time(t)
        x, y = _circle_xy(self.radius, self.omega, self.centre, self.phase, t)
        return jnp.stack([x, y, self.depth + self.descent_rate * t])
