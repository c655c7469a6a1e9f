"""Vehicle models: a frozen parameter set plus pure dynamics, one file per model.

The registry maps a model name (as written in a scenario file) to its class.
"""

from __future__ import annotations

from shoal.errors import ScenarioError, did_you_mean
from shoal.vehicles.subudhi_sahu import FourDOFParams, SubudhiSahu4DOF

MODELS = {SubudhiSahu4DOF.name: SubudhiSahu4DOF}


def get_model(name: str, **options):
    """Return the model registered as ``name``, built with ``options``."""
    try:
        cls = MODELS[name]
    except KeyError:
        raise ScenarioError(
            f"unknown vehicle model '{name}'{did_you_mean(name, MODELS)}; known models: {', '.join(MODELS)}"
        ) from None
    return cls(**options)


__all__ = ["MODELS", "FourDOFParams", "SubudhiSahu4DOF", "get_model"]
