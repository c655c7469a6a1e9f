"""Turn a validated Scenario into the objects the engine runs, through the registries."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from shoal.errors import ParameterError
from shoal.forces.base import FORCES
from shoal.formation.base import STRATEGIES
from shoal.formation.strategies import PathFrame, VirtualStructure
from shoal.kinematics import Kinematics
from shoal.scenario.preflight import preflight, take_assembled
from shoal.scenario.schema import plant_and_controller
from shoal.sim.engine import SolverSettings
from shoal.sim.system import ClosedLoop, stays_level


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


#: Largest half-width of a uniform draw NumPy can take (``high - low`` must stay finite).
MAX_SPREAD = 8e307


def _spread(key: str, value: float, unit: str) -> float:
    """A draw's half-width as NumPy takes it: -0.0 made 0.0, one beyond :data:`MAX_SPREAD` refused."""
    value = float(value) + 0.0  # -0.0 + 0.0 is 0.0: NumPy refuses uniform(0.0, -0.0)
    if value > MAX_SPREAD:
        raise ParameterError(f"{key} = {value:g} {unit} is too large to draw from; give a spread below {MAX_SPREAD:g} {unit}")
    return value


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
        spread = _spread("fleet.position_spread", fleet.position_spread, "m")
        eta0[:, :3] += np.asarray(fleet.offset) + rng.uniform(-spread, spread, size=(fleet.count, 3))
    else:
        with np.errstate(over="ignore"):
            sides = np.subtract(fleet.high, fleet.low)
        if not np.all(np.isfinite(sides)):
            raise ParameterError(
                f"fleet.low = {list(fleet.low)} and fleet.high = {list(fleet.high)} m are too far apart to draw from; "
                "give a box whose sides are finite numbers of metres"
            )
        eta0[:, :3] = rng.uniform(fleet.low, fleet.high, size=(fleet.count, 3))
    spread = _spread("fleet.heading_spread", fleet.heading_spread, "rad")
    eta0[:, 5] += rng.uniform(-spread, spread, size=fleet.count)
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


@dataclasses.dataclass(frozen=True)
class Assembled:
    """A scenario's closed loop and what its initial state is made of, before that state is made.

    :func:`shoal.scenario.preflight.preflight` sizes the log on it (shapes only, nothing
    allocated: a sampled link's buffers may be the largest part of one state) and :func:`build`
    then makes the state from it, so one ``shoal run`` assembles its loop once.
    """

    system: ClosedLoop
    eta0: np.ndarray  # (N, 6) pose at t = 0 in {I} (m, rad)
    nu0: np.ndarray  # (N, 6) body velocity at t = 0 (m/s, rad/s)
    controller_state: object  # the controller's state at t = 0 (the adaptive law's alpha_hat), or None
    seeds: dict  # {"sensing": int, "links": int}
    formation: object  # the bound formation strategy (its pairs for the metrics)

    def initial_state(self) -> dict:
        """The state pytree at t = 0 (:meth:`ClosedLoop.initial_state`), made anew (traceable by
        :func:`jax.eval_shape` where every component's ``init_state`` is)."""
        return self.system.initial_state(self.eta0, self.nu0, self.controller_state, self.seeds)

    @functools.cached_property
    def x0(self) -> dict:
        """The state pytree at t = 0, made once (the one :func:`build` returns)."""
        return self.initial_state()


def assemble(scenario) -> Assembled:
    """The closed loop of ``scenario`` with its initial state's parts, unchecked: :func:`build`
    runs :func:`shoal.scenario.preflight.preflight` first, which calls this."""
    model, params, controller, controller_state = plant_and_controller(scenario)  # built once, validation's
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
    return Assembled(system, eta0, nu0, controller_state, seeds, formation)


def build(scenario) -> Built:
    """Build the closed loop, the initial state and the solver settings of ``scenario``.

    :func:`shoal.scenario.preflight.preflight` first refuses, with the numbers and the key to
    change, a run the engine cannot hold (too many steps, a log beyond the memory); the loop it
    assembled to size the log is the one built here (:func:`shoal.scenario.preflight.take_assembled`).
    """
    preflight(scenario)
    a = take_assembled(scenario)
    return Built(
        system=a.system,
        x0=a.x0,
        settings=scenario.simulation,
        names=tuple(scenario.vehicle_names),
        pairs=metric_pairs(scenario, a.formation),
    )


__all__ = ["Assembled", "Built", "assemble", "bind_environment", "build", "build_formation", "metric_pairs"]
