"""Controllers: one file per law. ``adaptive`` is the paper's (eq 9-11)."""

from shoal.control.adaptive import PAPER_GAMMA, PAPER_K_D, PAPER_LAMBDA, AdaptiveController, AdaptiveGains

CONTROLLERS = {AdaptiveController.name: AdaptiveController}

__all__ = ["CONTROLLERS", "PAPER_GAMMA", "PAPER_K_D", "PAPER_LAMBDA", "AdaptiveController", "AdaptiveGains"]
