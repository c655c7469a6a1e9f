"""Link models (what vehicles know of each other), see :mod:`shoal.communication.base`."""

from shoal.communication.acoustic import Acoustic
from shoal.communication.base import LINKS, Link, Neighbours
from shoal.communication.perfect import PerfectLink

__all__ = ["LINKS", "Acoustic", "Link", "Neighbours", "PerfectLink"]
