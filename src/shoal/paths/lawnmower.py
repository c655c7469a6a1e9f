"""A lawnmower (boustrophedon) survey of a rectangle."""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import jax.numpy as jnp
from pydantic import Field, model_validator

from shoal.config import Finite, Positive, fixed
from shoal.paths.base import PATHS, Path, as_time


@PATHS.register
class Lawnmower(Path):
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
    """

    name: ClassVar[str] = "lawnmower"
    type: Literal["lawnmower"] = Field("lawnmower", description="path type")
    origin: fixed(Finite, 2) = Field((0.0, 0.0), description="(x_0, y_0), the corner where the first leg starts, m")
    #: The number of legs (floor(width / spacing) + 1) is the program's structure: width and spacing
    #: are kept static (shoal.pytree), so a sweep over them compiles once per value.
    __static_fields__: ClassVar[tuple] = ("width", "spacing")
    length: Positive = Field(100.0, description="leg length, m")
    width: Positive = Field(100.0, description="extent across the legs, m (>= spacing)")
    spacing: Positive = Field(
        25.0,
        description="distance between neighbouring legs, m (<= width); the turns' radius is spacing / 2, which a "
        "virtual structure's slots must stay inside of",
    )
    speed: Positive = Field(1.0, description="speed along the path, m/s")
    depth: Finite = Field(10.0, description="z, m (NED, positive down)")
    heading: Finite = Field(0.0, description="direction of the first leg, rad, from north (x) towards east (y)")

    @model_validator(mode="after")
    def _spacing_within_width(self):
        if self.spacing > self.width:
            raise ValueError(f"spacing = {self.spacing} m must be <= width = {self.width} m")
        return self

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

    def tightest_turns(self) -> dict:
        """Its half-circle turns between legs, of ``spacing / 2`` (m), to both sides in turn."""
        r = self.spacing / 2.0
        return {"port": (r, "path.spacing / 2"), "starboard": (r, "path.spacing / 2")}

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
        cos_h, sin_h = jnp.cos(self.heading), jnp.sin(self.heading)
        x = self.origin[0] + a * cos_h - c * sin_h
        y = self.origin[1] + a * sin_h + c * cos_h
        return jnp.stack([x, y, self.depth + 0 * t])
