"""A constant, uniform current: the same water velocity everywhere, at all times.

Fossen's steady irrotational current (Fossen, *Handbook of Marine Craft Hydrodynamics and
Motion Control*, 2nd ed. 2021, section 10.3): horizontal speed V_c, flowing towards the
compass direction beta_c (clockwise from north), plus a vertical component w_c (NED, positive
down). See :mod:`shoal.environment.base` for the conventions and docs/currents.md.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import jax.numpy as jnp
from pydantic import Field, field_validator

from shoal.config import Finite, NonNegative
from shoal.environment.base import ENVIRONMENTS, Environment, check_speed, velocity_ned


@ENVIRONMENTS.register
class ConstantCurrent(Environment):
    """A uniform, steady current: speed and direction (flowing towards, clockwise from north), plus a vertical part."""

    name: ClassVar[str] = "constant"
    type: Literal["constant"] = Field("constant", description="environment model")
    speed: NonNegative = Field(0.2, description="horizontal current speed V_c, m/s")
    direction: Finite = Field(
        90.0,
        description="direction the water flows towards, deg clockwise from north (Fossen's beta_c; 90 = flowing east)",
    )
    vertical: Finite = Field(0.0, description="vertical current w_c, m/s, NED: positive flows down")

    @field_validator("speed", "vertical")
    @classmethod
    def _speed(cls, value, info):
        return check_speed(value, info.field_name)

    def velocity(self):
        """The current's velocity ``(3,)`` in {I} (m/s, NED)."""
        return velocity_ned(self.speed, jnp.deg2rad(self.direction), self.vertical)

    def current(self, t, eta):
        """The same velocity ``(N, 3)`` (m/s, {I}) at every vehicle, at any time ``t`` (s)."""
        del t
        return jnp.broadcast_to(self.velocity(), (eta.shape[0], 3))
