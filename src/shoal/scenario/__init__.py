"""Scenarios: the schema, the loader and the built-in scenario files."""

from shoal.scenario.build import build
from shoal.scenario.loader import builtin_names, load, to_toml, validate, with_overrides
from shoal.scenario.schema import Scenario

__all__ = ["Scenario", "build", "builtin_names", "load", "to_toml", "validate", "with_overrides"]
