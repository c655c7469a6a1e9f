"""Reference paths for a formation's centre, with exact velocity and acceleration.

A path is a frozen dataclass with a class attribute ``name`` (its name in scenario
files) and ``position(t) -> (3,)``: (x, y, z) in m in the earth-fixed
north-east-down frame (z positive down) at time ``t`` in s, a pure JAX function of
``t`` (jit-, vmap- and jvp-able). :func:`derivatives` differentiates it exactly by
nested forward-mode AD and :func:`tangent_heading` gives the heading of its
horizontal velocity with two derivatives. All parameters are SI.

``circle`` -- :class:`Circle` (radius R = 20 m, omega = 0.01 rad/s, centre
(c_x, c_y) = (0, 0) m, depth = 10 m, phase = 0 rad); the paper's eq 33-34:
    x = c_x + R sin(omega t + phase), y = c_y + R cos(omega t + phase), z = depth.

``helix`` -- :class:`Helix` (radius 20 m, omega 0.01 rad/s, centre (0, 0) m,
depth 10 m at t = 0, descent_rate 0.05 m/s positive deeper, phase 0 rad): the
circle in (x, y) with z = depth + descent_rate t.

``line`` -- :class:`StraightLine` (start (x_0, y_0, z_0) = (0, 0, 10) m, heading
0 rad from north towards east, horizontal speed 1 m/s, descent_rate 0 m/s):
    (x, y, z) = start + (speed cos heading, speed sin heading, descent_rate) t.

``lawnmower`` -- :class:`Lawnmower` (origin corner (0, 0) m, length 100 m along
the legs in direction heading = 0 rad, width 40 m across, spacing 10 m between
legs, speed 1 m/s, depth 10 m): floor(width / spacing) + 1 straight legs joined by
semicircular turns of radius spacing / 2, flown at constant speed (arc length
s = speed t); |a| = 0 on legs and speed^2 / (spacing / 2) in turns; straight on
along the last leg after ``duration``.

``waypoints`` -- :class:`Waypoints` (points: at least 2 (x, y, z) in m, speed
1 m/s): knot times t_i = cumulative chord length / speed and, per coordinate, the
clamped (zero end velocity) C2 cubic spline through (t_i, P_i); holds the first
point before t = 0 and the last after ``duration``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from shoal.differentiation import time_jets
from shoal.errors import ScenarioError, did_you_mean
from shoal.paths._common import as_time
from shoal.paths.circular import Circle, Helix
from shoal.paths.lawnmower import Lawnmower
from shoal.paths.line import StraightLine
from shoal.paths.waypoints import Waypoints

PATHS = {cls.name: cls for cls in (Circle, Helix, StraightLine, Lawnmower, Waypoints)}


def derivatives(path, t):
    """``(p, v, a)`` of ``path`` at time ``t`` (s): position (m), velocity (m/s) and
    acceleration (m/s^2), each ``(3,)``, exact (nested forward-mode AD of ``position``)."""
    return time_jets(path.position, as_time(t))


def tangent_heading(path, t, eps=1e-6):
    """``(psi, psi_dot, psi_ddot)``: heading of the horizontal velocity at ``t`` (s).

    psi = atan2(v_y, v_x) in rad (from north towards east, in (-pi, pi]), and its
    exact rate (rad/s) and acceleration (rad/s^2): psi_dot = (v_x a_y - v_y a_x) /
    |v_h|^2, differentiated once more by jvp. The heading is undefined where the
    horizontal speed |v_h| is zero (a path at rest, a vertical motion); a pure
    function cannot remember the last direction, so the denominator is clipped to
    ``eps^2`` (``eps`` in m/s): below ``eps`` the values stay finite (psi_dot =
    (v_x a_y - v_y a_x) / eps^2 tends to 0 with the speed; at exact rest psi =
    atan2(0, 0) = 0) but do not describe a direction of motion.
    """

    def velocity_acceleration(tt):
        _, v, a = derivatives(path, tt)
        return v, a

    def rate(tt):
        v, a = velocity_acceleration(tt)
        return (v[0] * a[1] - v[1] * a[0]) / jnp.maximum(v[0] ** 2 + v[1] ** 2, eps**2)

    t = as_time(t)
    v, _ = velocity_acceleration(t)
    psi_dot, psi_ddot = jax.jvp(rate, (t,), (jnp.ones_like(t),))
    return jnp.arctan2(v[1], v[0]), psi_dot, psi_ddot


def make_path(name, /, **kwargs):
    """The path registered as ``name`` built from ``kwargs``; :class:`ScenarioError`
    for an unknown name or parameter (bad values raise ``ParameterError``)."""
    if name not in PATHS:
        raise ScenarioError(f"unknown path {name!r}{did_you_mean(name, PATHS)}; choose one of {', '.join(PATHS)}")
    cls = PATHS[name]
    allowed = [f.name for f in dataclasses.fields(cls) if f.init]
    for key in kwargs:
        if key not in allowed:
            raise ScenarioError(
                f"path '{name}' has no parameter '{key}'{did_you_mean(key, allowed)}; its parameters: {', '.join(allowed)}"
            )
    return cls(**kwargs)


__all__ = [
    "PATHS",
    "Circle",
    "Helix",
    "Lawnmower",
    "StraightLine",
    "Waypoints",
    "derivatives",
    "make_path",
    "tangent_heading",
]
