"""Sensor models (what the controller knows of its own vehicle), see :mod:`shoal.sensing.base`."""

from shoal.sensing.base import SENSORS, Sensor
from shoal.sensing.noisy import Noisy
from shoal.sensing.perfect import Perfect

__all__ = ["SENSORS", "Noisy", "Perfect", "Sensor"]
