"""A straight line at constant velocity."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from shoal.paths._common import as_time, validate


@dataclasses.dataclass(frozen=True)
class StraightLine:
    """Straight line at constant velocity.

        x = x_0 + speed cos(heading) t,  y = y_0 + speed sin(heading) t,
        z = z_0 + descent_rate t

    Attributes:
        start: (x_0, y_0, z_0) in m, the position at t = 0.
        heading: direction in rad, from north (x) towards east (y).
        speed: horizontal speed in m/s (> 0).
        descent_rate: dz/dt in m/s (positive = going deeper).
    """

    start: tuple = (0.0, 0.0, 10.0)
    heading: float = 0.0
    speed: float = 1.0
    descent_rate: float = 0.0

    name = "line"

    def __post_init__(self):
        validate(
            self, start=("m", 3), heading=("rad", "finite"), speed=("m/s", "positive"), descent_rate=("m/s", "finite")
        )

    def position(self, t):
        """(x, y, z) in m at time ``t`` (s)."""
        t = as_time(t)
        velocity = jnp.array(
            [self.speed * jnp.cos(self.heading), self.speed * jnp.sin(self.heading), self.descent_rate]
        )
        return jnp.asarray(self.start) + velocity * t

    def course(self, t):
        """Direction of horizontal motion (rad): the constant ``heading``."""
        return self.heading + 0 * as_time(t)
