"""A smooth path through waypoints: a natural cubic spline in time, never at rest."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
from scipy.interpolate import CubicSpline

from shoal.errors import ParameterError
from shoal.paths._common import as_time, validate


@dataclasses.dataclass(frozen=True)
class Waypoints:
    """C2 cubic spline through waypoints, moving through both ends.

    Knot times t_0 = 0, t_i = t_{i-1} + |P_i - P_{i-1}| / speed (cumulative chord
    length over speed). Each coordinate is the natural cubic spline through
    (t_i, P_i) (zero acceleration at t_0 and t_last): on [t_i, t_{i+1}]

        p(t) = c3_i (t - t_i)^3 + c2_i (t - t_i)^2 + c1_i (t - t_i) + c0_i,

    continuous with its first two derivatives at the knots. Before t = 0 and after
    :attr:`duration` = t_last it continues in a straight line at its end velocity, which
    keeps it C2 there too (the natural end condition). The path is never at rest, so a
    formation turning with its tangent always has a direction. The mean speed between
    the first and last point is close to ``speed``; the instantaneous speed varies.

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
        object.__setattr__(self, "_coeffs", CubicSpline(knots, pts, axis=0, bc_type="natural").c)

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
        tc = jnp.clip(t, 0.0, knots[-1])
        i = jnp.clip(jnp.searchsorted(knots, tc, side="right") - 1, 0, len(self._knots) - 2)
        c = jnp.asarray(self._coeffs)[:, i]
        dt = tc - knots[i]
        p = ((c[0] * dt + c[1]) * dt + c[2]) * dt + c[3]
        v = (3.0 * c[0] * dt + 2.0 * c[1]) * dt + c[2]
        # Outside [0, duration]: straight on at the end velocity (t - tc is 0 inside).
        return p + v * (t - tc)
