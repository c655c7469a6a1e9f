"""The environment the fleet moves in, evaluated per vehicle. One file per model.

An environment is a config (the ``[environment]`` table, chosen by ``type``) with
``current(t, eta) -> (N, 3)``: the water's velocity in {I} (m/s, NED) at every vehicle's
position, or ``None`` for still water. The closed loop turns it into the body frame and
the vehicle model applies its hydrodynamic forces to the velocity relative to the water
(:meth:`shoal.vehicles.base.VehicleModel.nu_dot`), so adding a current model is one file
here and touches no engine or closed-loop code.

Conventions shared by the built-in current models (``constant``, ``depth_profile``,
``gauss_markov``, ``scheduled``; derivations in ``docs/currents.md``):

* ``speed`` (m/s, >= 0) is the current's horizontal speed and ``direction`` (deg) the compass
  direction the water flows **towards**, clockwise from north (0 = flowing north, 90 = flowing
  east): Fossen's current angle beta_c (Fossen, *Handbook of Marine Craft Hydrodynamics and
  Motion Control*, 2nd ed. 2021, section 10.3; MSS). ``vertical`` (m/s) is the down (NED z)
  component, positive when the water sinks. The velocity in {I} is
  ``[speed cos(beta_c), speed sin(beta_c), vertical]`` (:func:`velocity_ned`).
* A current that needs the run's length or the fleet's size (a pre-sampled random process)
  gets them from :meth:`Environment.bind`, which the scenario builder calls once.
"""

from __future__ import annotations

import math
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from shoal.columns import stack_columns
from shoal.config import Config
from shoal.registry import Registry

#: Fastest water speed (m/s) a current model accepts, horizontal or vertical. The strongest tidal
#: currents known, in Saltstraumen (Norway), reach about 20 knots (10 m/s); the Gulf Stream's core
#: flows at about 2.5 m/s. A larger value is taken for a mistake in units or magnitude: refused at
#: its key, where it would otherwise make the run diverge with advice about the step size.
MAX_CURRENT_SPEED = 20.0


def check_speed(value: float, what: str = "speed") -> float:
    """``value`` (m/s) if ``|value| <= MAX_CURRENT_SPEED``, else a ``ValueError`` that says why."""
    if abs(value) > MAX_CURRENT_SPEED:
        raise ValueError(
            f"{what} {value:g} m/s is faster than any ocean current (at most {MAX_CURRENT_SPEED:g} m/s here; the "
            "fastest tidal currents reach about 10 m/s); check the value and its units"
        )
    return value


class Environment(Config):
    """Base of an environment model."""

    name: ClassVar[str]

    def current(self, t, eta):
        """Water velocity ``(N, 3)`` in {I} (m/s) at each vehicle's pose ``eta`` (N, 6), or ``None``."""
        del t, eta

    @property
    def has_current(self) -> bool:
        """Whether this environment moves the water (it defines :meth:`current`); the Result then
        logs the current each vehicle saw."""
        return type(self).current is not Environment.current

    def bind(self, n_vehicles: int, duration: float) -> Environment:
        """The environment ready for a run of ``n_vehicles`` over ``[0, duration]`` s.

        Called once by :func:`shoal.scenario.build.build` before the closed loop is made. The
        default returns ``self``; a model that pre-computes something that depends on the run
        (the Gauss-Markov current's seeded samples on a time grid that covers the run, one
        sequence per vehicle or one for the fleet) returns an object with the same
        ``current(t, eta)`` and ``has_current``. Its randomness comes from the model's own keys
        (``[environment] seed``), so the same scenario gives the same current.
        """
        del n_vehicles, duration
        return self


def velocity_ned(speed, direction_rad, vertical):
    """The current's velocity in {I} (m/s, NED), shape ``(..., 3)``.

    ``speed`` (m/s): horizontal speed V_c; ``direction_rad``: the direction it flows towards,
    clockwise from north (Fossen's beta_c, rad); ``vertical`` (m/s): down component w_c.
    ``v_c = [V_c cos beta_c, V_c sin beta_c, w_c]`` (Fossen 2021, section 10.3, with the
    vertical angle alpha_c = 0 and the vertical velocity given directly; see docs/currents.md).
    """
    speed, direction_rad, vertical = jnp.broadcast_arrays(
        jnp.asarray(speed, dtype=float), jnp.asarray(direction_rad, dtype=float), jnp.asarray(vertical, dtype=float)
    )
    return stack_columns([speed * jnp.cos(direction_rad), speed * jnp.sin(direction_rad), vertical])


def unwrap_degrees(directions) -> np.ndarray:
    """Directions (deg) made continuous row to row: each step taken the short way round, in [-180, 180).

    Interpolating the result linearly turns the current through the smaller angle between two
    rows (350 deg to 10 deg passes through 0, not 180).
    """
    d = np.asarray(directions, dtype=float)
    steps = (np.diff(d) + 180.0) % 360.0 - 180.0
    return np.concatenate([d[:1], d[0] + np.cumsum(steps)])


def check_table(rows, *, first: str, first_unit: str, increasing_what: str) -> list[list[float]]:
    """Validate a current table: rows ``(first, speed, direction[, vertical])``.

    At least one row, every row 3 or 4 finite numbers and all rows the same length, speed >= 0,
    and the first column strictly increasing. Raises ``ValueError`` (pydantic prefixes the key)
    saying which row is wrong and how to fix it.
    """
    if len(rows) < 1:
        raise ValueError(f"give at least one row [{first} ({first_unit}), speed (m/s), direction (deg)]")
    width = len(rows[0])
    for k, row in enumerate(rows):
        if len(row) not in (3, 4):
            raise ValueError(
                f"row {k} has {len(row)} values; each row is [{first} ({first_unit}), speed (m/s), "
                "direction (deg)] or [..., vertical (m/s)]"
            )
        if len(row) != width:
            raise ValueError(f"row {k} has {len(row)} values and row 0 has {width}; give every row the same columns")
        if not all(math.isfinite(v) for v in row):
            raise ValueError(f"row {k} = {list(row)}: every value must be finite")
        if row[1] < 0:
            raise ValueError(
                f"row {k}: speed {row[1]} m/s is negative; give speed >= 0 and turn the direction by 180 deg"
            )
        check_speed(row[1], f"row {k}: speed")
        if len(row) == 4:
            check_speed(row[3], f"row {k}: vertical speed")
        if k and row[0] <= rows[k - 1][0]:
            raise ValueError(
                f"row {k} ({first} {row[0]} {first_unit}) does not come after row {k - 1} ({first} "
                f"{rows[k - 1][0]} {first_unit}); sort the rows by {increasing_what}, each {first} once"
            )
    return rows


def table_columns(rows):
    """``(first, speed, direction_unwrapped_rad, vertical)`` float64 arrays of a checked table."""
    if any(isinstance(v, jax.core.Tracer) for row in rows for v in row):  # a table of the run's data
        a = jnp.stack([jnp.stack([jnp.asarray(v, dtype=float) for v in row]) for row in rows])
        d = a[:, 2]
        steps = (jnp.diff(d) + 180.0) % 360.0 - 180.0  # unwrap_degrees, traced
        unwrapped = jnp.concatenate([d[:1], d[0] + jnp.cumsum(steps)])
        vertical = a[:, 3] if a.shape[1] == 4 else jnp.zeros(a.shape[0])
        return a[:, 0], a[:, 1], jnp.deg2rad(unwrapped), vertical
    a = np.asarray(rows, dtype=float)
    vertical = a[:, 3] if a.shape[1] == 4 else np.zeros(a.shape[0])
    return a[:, 0], a[:, 1], np.radians(unwrap_degrees(a[:, 2])), vertical


#: Environment models by scenario name (``[environment] type``); group ``shoal.environments``.
ENVIRONMENTS = Registry("environment", "shoal.environments", base=Environment, default="still_water")

__all__ = ["ENVIRONMENTS", "Environment", "check_table", "table_columns", "unwrap_degrees", "velocity_ned"]
