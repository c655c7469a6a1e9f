"""Turn a validated :class:`Scenario` into the objects the engine runs."""

from __future__ import annotations

import dataclasses

import numpy as np

from shoal.control import AdaptiveController, AdaptiveGains
from shoal.formation import ConcentricCircles
from shoal.scenario.schema import Scenario
from shoal.sim.engine import SolverSettings
from shoal.sim.system import ClosedLoop
from shoal.vehicles import get_model


@dataclasses.dataclass(frozen=True)
class Built:
    """Everything needed to simulate a scenario."""

    system: ClosedLoop
    x0: dict
    settings: SolverSettings
    names: tuple


def _stacked_params(model, scenario: Scenario):
    base = scenario.model.model_dump()
    per_vehicle = []
    for v in scenario.vehicles:
        over = {k: val for k, val in v.params.model_dump().items() if val is not None}
        fields = {k: base[k] for k in ("mass", "linear_damping", "quadratic_damping")} | over
        per_vehicle.append(model.Params(**fields))  # checks each vehicle's values
    params = model.Params.stack(per_vehicle)
    return params


def build(scenario: Scenario) -> Built:
    """Build the closed loop, the initial state and the solver settings of ``scenario``."""
    model = get_model(scenario.model.name, linear_damping_regressor=scenario.controller.linear_damping_regressor)
    params = _stacked_params(model, scenario)
    c = scenario.controller
    gains = AdaptiveGains(K_D=tuple(c.K_D), Lambda=tuple(c.Lambda), Gamma=tuple(c.Gamma)).checked(
        len(model.active_dofs), len(model.param_names)
    )
    controller = AdaptiveController(model, gains)
    f = scenario.formation
    formation = ConcentricCircles(
        radii=tuple(f.radii), omega=f.omega, depth=f.depth, heading=f.heading, centre=tuple(f.centre), phase=f.phase
    )
    true_alpha = np.asarray(model.true_alpha(params))
    alpha0 = np.array(
        [
            np.asarray(v.alpha_hat0, dtype=float)
            if v.alpha_hat0 is not None
            else c.initial_estimate_scale * true_alpha[i]
            for i, v in enumerate(scenario.vehicles)
        ]
    )
    system = ClosedLoop(model=model, params=params, controller=controller, formation=formation)
    x0 = system.initial_state(
        np.array([v.eta0 for v in scenario.vehicles], dtype=float),
        np.array([v.nu0 for v in scenario.vehicles], dtype=float),
        alpha0,
    )
    s = scenario.simulation
    settings = SolverSettings(
        duration=s.duration,
        dt=s.dt,
        log_every=s.log_every,
        solver=s.solver,
        rtol=s.rtol,
        atol=s.atol,
        max_steps=s.max_steps,
        divergence_bound=s.divergence_bound,
    )
    return Built(system=system, x0=x0, settings=settings, names=tuple(v.name for v in scenario.vehicles))
