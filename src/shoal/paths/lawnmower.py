"""A lawnmower (boustrophedon) survey of a rectangle."""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp

from shoal.errors import ParameterError
from shoal.paths._common import as_time, validate


@dataclasses.dataclass(frozen=True)
class Lawnmower:
    """Lawnmower survey: parallel legs joined by semicircular turns, at constant speed.

    In the survey frame (``a`` along the legs, unit vector u = (cos heading,
    sin heading); ``c`` across them, n = (-sin heading, cos heading), i.e. 90 deg to
    starboard of the first leg) leg k = 0 .. n_legs - 1 lies at c = k spacing and
    runs from a = 0 to a = length for even k, back for odd k. Legs are joined by
    semicircles of radius r = spacing / 2 bulging past the ends, so with arc length
    s = speed t, period P = length + pi r, leg k = floor(s / P), sigma = s - k P:

        on a leg  (sigma <= length):  a = a_k + d_k sigma,  c = k spacing
        in a turn (phi = (sigma - length) / r in [0, pi]):
                  a = a_k' + d_k r sin(phi),  c = k spacing + r (1 - cos phi)

    with d_k = +1 / -1 and (a_k, a_k') = (0, length) / (length, 0) for even / odd k;
    (x, y) = origin + a u + c n, z = depth. Position and velocity are continuous, the
    speed is ``speed`` everywhere and |acceleration| is 0 on legs and speed^2 / r in
    turns. Before t = 0 and after :attr:`duration` the path runs straight along the
    first / last leg's line. n_legs = floor(width / spacing) + 1.

    Attributes:
        origin: (x_0, y_0) in m, the corner where the first leg starts.
        length: leg length in m (> 0).
        width: extent across the legs in m (> 0, >= spacing).
        spacing: distance between neighbouring legs in m (> 0, <= width).
        speed: speed along the path in m/s (> 0).
        depth: z in m (NED, positive down).
        heading: direction of the first leg in rad, from north (x) towards east (y).
    """

    origin: tuple = (0.0, 0.0)
    length: float = 100.0
    width: float = 40.0
    spacing: float = 10.0
    speed: float = 1.0
    depth: float = 10.0
    heading: float = 0.0

    name = "lawnmower"

    def __post_init__(self):
        validate(
            self,
            origin=("m", 2),
            length=("m", "positive"),
            width=("m", "positive"),
            spacing=("m", "positive"),
            speed=("m/s", "positive"),
            depth=("m", "finite"),
            heading=("rad", "finite"),
        )
        if self.spacing > self.width:
            raise ParameterError(f"path.spacing: must be <= width = {self.width} m, got {self.spacing}")

    @property
    def n_legs(self) -> int:
        """Number of legs, floor(width / spacing) + 1 (>= 2)."""
        return math.floor(self.width / self.spacing + 1e-9) + 1

    @property
    def turn_radius(self) -> float:
        """Radius of the turns in m, spacing / 2."""
        return self.spacing / 2

    @property
    def duration(self) -> float:
        """Time in s to fly every leg and turn."""
        n = self.n_legs
        return (n * self.length + (n - 1) * math.pi * self.turn_radius) / self.speed

    def position(self, t):
        """(x, y, z) in m at time ``t`` (s)."""
        t = as_time(t)
        r, length = self.turn_radius, self.length
        period = length + math.pi * r
        s = self.speed * t
        k = jnp.clip(jnp.floor(s / period), 0, self.n_legs - 1)
        sigma = s - k * period
        forward = k % 2 == 0
        d = jnp.where(forward, 1.0, -1.0)
        a_start = jnp.where(forward, 0.0, length)
        phi = (sigma - length) / r
        on_leg = (sigma <= length) | (k == self.n_legs - 1)
        a = jnp.where(on_leg, a_start + d * sigma, length - a_start + d * r * jnp.sin(phi))
        c = k * self.spacing + jnp.where(on_leg, 0.0, r * (1 - jnp.cos(phi)))
        cos_h, sin_h = math.cos(self.heading), math.sin(self.heading)
        x = self.origin[0] + a * cos_h - c * sin_h
        y = self.origin[1] + a * sin_h + c * cos_h
        return jnp.stack([x, y, self.depth + 0 * t])
