"""Perfect sensing: the controller sees the true state, continuously (the paper's assumption,
section III: the control law of eq 10 uses eta and nu themselves)."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from shoal.sensing.base import SENSORS, Sensor


@SENSORS.register
class Perfect(Sensor):
    """The true pose and velocity, at every instant, without noise."""

    name: ClassVar[str] = "perfect"
    type: Literal["perfect"] = Field("perfect", description="sensor model")
