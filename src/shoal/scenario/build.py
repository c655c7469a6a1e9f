"""Turn a validated Scenario into the objects the engine runs, through the registries."""

from __future__ import annotations

import dataclasses

import numpy as np

from shoal.control.base import CONTROLLERS
from shoal.forces.base import FORCES
from shoal.formation.base import STRATEGIES
from shoal.formation.strategies import PathFrame, VirtualStructure
from shoal.kinematics import Kinematics
from shoal.scenario.preflight import preflight
from shoal.sim.engine import SolverSettings
from shoal.sim.system import ClosedLoop, stays_level
from shoal.vehicles.base import MODELS


@dataclasses.dataclass(frozen=True)
class Built:
    """Everything a run needs: the closed loop, its initial state, the solver settings."""

    system: ClosedLoop
    x0: dict
    settings: SolverSettings
    names: tuple
    pairs: tuple  # the (i, j) pairs the metrics report


def build_formation(scenario):
    """The formation strategy of ``scenario`` (its geometry's slots on its path)."""
    f = scenario.formation
    offsets = f.geometry_config().layout(scenario.n_vehicles)
    frame = PathFrame(path=scenario.path, heading=f.heading, heading_value=f.heading_value)
    return STRATEGIES[f.strategy].from_config(f, frame, offsets)


def metric_pairs(scenario, formation) -> tuple:
    """The (i, j) pairs the metrics report: formation.pairs resolved against the strategy."""
    n = scenario.n_vehicles
    spec = scenario.formation.pairs
    if spec == "all":
        return tuple((i, j) for i in range(n) for j in range(i + 1, n))
    if spec == "edges":
        return tuple(formation.neighbour_pairs())
    return tuple(tuple(int(v) for v in p) for p in spec)


def _initial_poses(scenario, formation) -> tuple[np.ndarray, np.ndarray]:
    """(eta0, nu0), each (N, 6), from [[vehicles]] or the [fleet] generator."""
    if scenario.vehicles is not None:
        eta0 = np.array([v.eta0 for v in scenario.vehicles], dtype=float)
        nu0 = np.array([v.nu0 for v in scenario.vehicles], dtype=float)
        return eta0, nu0
    fleet = scenario.fleet
    rng = np.random.default_rng(fleet.seed)
    plan = VirtualStructure(frame=formation.frame, offsets=formation.offsets)
    eta0 = np.array(plan.pose(0.0), dtype=float)
    if fleet.initial == "on_reference":
        spread = fleet.position_spread
        eta0[:, :3] += np.asarray(fleet.offset) + rng.uniform(-spread, spread, size=(fleet.count, 3))
    else:
        eta0[:, :3] = rng.uniform(fleet.low, fleet.high, size=(fleet.count, 3))
    eta0[:, 5] += rng.uniform(-fleet.heading_spread, fleet.heading_spread, size=fleet.count)
    return eta0, np.zeros_like(eta0)


def bind_environment(scenario):
    """The scenario's environment bound to its run (:meth:`shoal.environment.base.Environment.bind`).

    The duration given covers the last RK4 step, which may end past ``simulation.duration``.
    """
    settings = scenario.simulation
    return scenario.environment.bind(scenario.n_vehicles, max(settings.duration, settings.n_steps * settings.dt))


def _bind_links(scenario, formation, n):
    """The scenario's sampled link bound to who listens to whom, or ``None`` (perfect links)."""
    link = scenario.communication
    if link.message_period is None:
        return None
    return link.bind(formation.message_senders(), n)


def build(scenario) -> Built:
    """Build the closed loop, the initial state and the solver settings of ``scenario``.

    :func:`shoal.scenario.preflight.preflight` first refuses, with the numbers and the key to
    change, a run the engine cannot hold (too many steps, a log beyond the memory).
    """
    preflight(scenario)
    model = MODELS[scenario.model.name].from_config(scenario.model)
    params = model.stack_params(scenario.vehicle_model_configs())
    controller = CONTROLLERS[scenario.controller.name].from_config(scenario.controller, model)
    formation = build_formation(scenario)
    forces = tuple(getattr(scenario, name) for name in FORCES.names() if getattr(scenario, name).enabled)
    eta0, nu0 = _initial_poses(scenario, formation)
    n = scenario.n_vehicles
    system = ClosedLoop(
        model=model,
        params=params,
        controller=controller,
        formation=formation,
        forces=forces,
        environment=bind_environment(scenario),
        actuators=scenario.actuators.bind(model, params, n),
        kin=Kinematics(level=stays_level(model, eta0, nu0)),
        divergence_bound=scenario.simulation.divergence_bound,
        sensing=scenario.sensing.bind(model, n) if scenario.sensing.period is not None else None,
        links=_bind_links(scenario, formation, n),
        dt=scenario.simulation.dt,
    )
    seeds = {"sensing": getattr(scenario.sensing, "seed", 0), "links": getattr(scenario.communication, "seed", 0)}
    x0 = system.initial_state(eta0, nu0, controller.init_state(params, n, scenario.vehicle_initial()), seeds)
    return Built(
        system=system,
        x0=x0,
        settings=scenario.simulation,
        names=tuple(scenario.vehicle_names),
        pairs=metric_pairs(scenario, formation),
    )


__all__ = ["Built", "bind_environment", "build", "build_formation", "metric_pairs"]
