"""A smooth path through waypoints: a clamped cubic spline in time."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
from scipy.interpolate import CubicSpline

from shoal.errors import ParameterError
from shoal.paths._common import as_time, validate


@dataclasses.dataclass(frozen=True)
class Waypoints:
    """C2 cubic spline through waypoints, at rest at both ends.

    Knot times t_0 = 0, t_i = t_{i-1} + |P_i - P_{i-1}| / speed (cumulative chord
    length over speed). Each coordinate is the clamped cubic spline through
    (t_i, P_i) (zero velocity at t_0 and t_last): on [t_i, t_{i+1}]

        p(t) = c3_i (t - t_i)^3 + c2_i (t - t_i)^2 + c1_i (t - t_i) + c0_i,

    continuous with its first two derivatives at the knots. Before t = 0 it holds the
    first point, after :attr:`duration` = t_last the last. The mean speed over the
    path is ``speed``; the instantaneous speed varies (it is 0 at the ends).

    Attributes:
        points: waypoints (x, y, z) in m, at least 2, no two consecutive equal.
        speed: nominal speed in m/s (> 0), sets the knot times.
    """

    points: tuple = ((0.0, 0.0, 10.0), (50.0, 0.0, 10.0), (50.0, 50.0, 15.0), (0.0, 50.0, 10.0))
    speed: float = 1.0
    _knots: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)
    _coeffs: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)

    name = "waypoints"

    def __post_init__(self):
        validate(self, speed=("m/s", "positive"))
        try:
            pts = np.asarray(self.points, dtype=float)
        except (TypeError, ValueError):
            pts = np.full(0, np.nan)
        if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ParameterError(f"path.points: expected at least 2 finite points (x, y, z) in m, got {self.points!r}")
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(chords <= 1e-9):
            i = int(np.argmax(chords <= 1e-9))
            raise ParameterError(f"path.points: points {i} and {i + 1} coincide at {pts[i].tolist()} m; remove one")
        knots = np.concatenate([[0.0], np.cumsum(chords)]) / self.speed
        object.__setattr__(self, "points", tuple(tuple(float(x) for x in p) for p in pts))
        object.__setattr__(self, "_knots", knots)
        object.__setattr__(self, "_coeffs", CubicSpline(knots, pts, axis=0, bc_type="clamped").c)

    @property
    def knot_times(self) -> tuple:
        """Time in s at which the path passes each point."""
        return tuple(float(t) for t in self._knots)

    @property
    def duration(self) -> float:
        """Time in s from the first point to the last."""
        return float(self._knots[-1])

    def position(self, t):
        """(x, y, z) in m at time ``t`` (s)."""
        t = as_time(t)
        knots = jnp.asarray(self._knots)
        tc = jnp.where(t < 0, 0.0, jnp.where(t > knots[-1], knots[-1], t))
        i = jnp.clip(jnp.searchsorted(knots, tc, side="right") - 1, 0, len(self._knots) - 2)
        c = jnp.asarray(self._coeffs)[:, i]
        dt = tc - knots[i]
        return ((c[0] * dt + c[1]) * dt + c[2]) * dt + c[3]
