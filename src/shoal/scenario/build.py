"""Turn a validated :class:`Scenario` into the objects the engine runs."""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import re

import numpy as np

from shoal.control import AdaptiveController, AdaptiveGains
from shoal.errors import ParameterError, ScenarioError, did_you_mean
from shoal.formation import Consensus, LeaderFollower, PathFrame, VirtualStructure, graphs
from shoal.formation.geometry import GEOMETRIES, make_offsets
from shoal.paths import PATHS, make_path
from shoal.scenario.schema import _as_python
from shoal.sim.engine import SolverSettings
from shoal.sim.system import Avoidance, ClosedLoop, stays_level
from shoal.vehicles import get_model


@dataclasses.dataclass(frozen=True)
class Built:
    """Everything needed to simulate a scenario."""

    system: ClosedLoop
    x0: dict
    settings: SolverSettings
    names: tuple
    pairs: tuple  # the (i, j) pairs the metrics report


def _stacked_params(model, scenario):
    base = scenario.model.model_dump()
    fields = ("mass", "linear_damping", "quadratic_damping")
    overrides = [v.params.model_dump() for v in scenario.vehicles] if scenario.vehicles else [{}] * scenario.n_vehicles
    per_vehicle = [
        model.Params(**{k: (o.get(k) if o.get(k) is not None else base[k]) for k in fields}) for o in overrides
    ]
    return model.Params.stack(per_vehicle)


@contextlib.contextmanager
def _keyed(prefix: str, strip: str = ""):
    """Re-raise a component's error with the scenario key path ``prefix`` in front.

    ``strip`` is the component's own prefix (``line_abreast`` in ``line_abreast.spacing: ...``),
    replaced by ``prefix`` (``formation.spacing: ...``).
    """
    try:
        yield
    except (ParameterError, ScenarioError) as exc:
        msg = str(exc)
        if strip and msg.startswith((strip + ".", strip + "[")):
            msg = msg[len(strip) :]
        if msg.startswith((".", "[")):
            keyed = prefix + msg
        elif msg.startswith((prefix + " ", prefix + ":")):
            keyed = msg
        elif re.match(r"[A-Za-z_]\w*[.\[:]", msg):
            keyed = f"{prefix}.{msg}"
        else:
            keyed = f"{prefix}: {msg}"
        raise type(exc)(keyed) from None


def build_path(table):
    """The path of a [path] table; errors name ``path.<key>``."""
    if table.type not in PATHS:
        raise ScenarioError(
            f"path.type: {table.type!r} is unknown{did_you_mean(table.type, PATHS)}; known paths: {', '.join(PATHS)}"
        )
    params = _as_python(table.model_extra or {})
    allowed = [f.name for f in dataclasses.fields(PATHS[table.type]) if f.init]
    for key in params:
        if key not in allowed:
            raise ScenarioError(
                f"path.{key}: unknown key for path '{table.type}'{did_you_mean(key, allowed)}; "
                f"its parameters: {', '.join(allowed)}"
            )
    with _keyed("path", strip="path"):
        return make_path(table.type, **params)


def build_formation(scenario):
    """The formation strategy of ``scenario`` (checks geometry, slots, leaders and graph).

    Errors name the scenario key (``formation.spacing``, ``formation.graph`` ...).
    """
    f = scenario.formation
    n = scenario.n_vehicles
    path = build_path(scenario.path)
    if f.geometry not in GEOMETRIES:
        raise ScenarioError(
            f"formation.geometry: {f.geometry!r} is unknown{did_you_mean(f.geometry, GEOMETRIES)}; "
            f"known geometries: {', '.join(GEOMETRIES)}"
        )
    allowed = [p for p in inspect.signature(GEOMETRIES[f.geometry]).parameters if p != "n"]
    for key in f.geometry_params():
        if key not in allowed:
            raise ScenarioError(
                f"formation.{key}: unknown key for geometry '{f.geometry}'{did_you_mean(key, allowed)}; "
                f"its parameters: {', '.join(allowed) or 'none'}"
            )
    with _keyed("formation", strip=f"{f.geometry}"):
        offsets = make_offsets(f.geometry, None if f.geometry in ("radial", "custom") else n, **f.geometry_params())
    if len(offsets) != n:
        raise ParameterError(
            f"formation: geometry '{f.geometry}' has {len(offsets)} slots for {n} vehicles; give one slot per vehicle"
        )
    frame = PathFrame(path=path, heading=f.heading, heading_value=f.heading_value)
    if f.strategy == "virtual_structure":
        return VirtualStructure(frame=frame, offsets=offsets)
    if f.strategy == "leader_follower":
        leaders = tuple(None if (lead is None or lead < 0) else int(lead) for lead in f.leaders)
        with _keyed("formation"):
            return LeaderFollower(frame=frame, offsets=offsets, leaders=leaders)
    with _keyed("formation.graph", strip="graph.edges"):
        edges = graphs.edges_from(f.graph if isinstance(f.graph, str) else [list(e) for e in f.graph], n)
        graphs.require_connected(edges, n)
    informed = tuple(f.informed) if f.informed is not None else (0,)
    with _keyed("formation"):
        return Consensus(
            frame=frame,
            offsets=offsets,
            edges=tuple(map(tuple, edges)),
            informed=informed,
            gain=f.gain if f.gain is not None else 0.2,
            max_speed=f.max_speed if f.max_speed is not None else 1.0,
        )


def metric_pairs(scenario, formation) -> tuple:
    """The (i, j) pairs the metrics report: formation.pairs resolved against the strategy."""
    n = scenario.n_vehicles
    spec = scenario.formation.pairs
    if spec == "all":
        return tuple((i, j) for i in range(n) for j in range(i + 1, n))
    if spec == "edges":
        return tuple(formation.neighbour_pairs())
    pairs = tuple(tuple(int(v) for v in p) for p in spec)
    for k, (i, j) in enumerate(pairs):
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise ParameterError(f"formation.pairs[{k}]: expected two different vehicles in 0..{n - 1}, got [{i}, {j}]")
    return pairs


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


def build(scenario) -> Built:
    """Build the closed loop, the initial state and the solver settings of ``scenario``."""
    model = get_model(scenario.model.name, linear_damping_regressor=scenario.controller.linear_damping_regressor)
    params = _stacked_params(model, scenario)
    c = scenario.controller
    gains = AdaptiveGains(K_D=tuple(c.K_D), Lambda=tuple(c.Lambda), Gamma=tuple(c.Gamma)).checked(
        len(model.active_dofs), len(model.param_names)
    )
    formation = build_formation(scenario)
    a = scenario.avoidance
    avoidance = Avoidance(safety_radius=a.safety_radius, gain=a.gain) if a.enabled else None
    eta0, nu0 = _initial_poses(scenario, formation)
    system = ClosedLoop(
        model=model,
        params=params,
        controller=AdaptiveController(model, gains),
        formation=formation,
        avoidance=avoidance,
        level=stays_level(model, eta0, nu0),
    )
    true_alpha = np.asarray(model.true_alpha(params))
    vehicles = scenario.vehicles or [None] * scenario.n_vehicles
    alpha0 = np.array(
        [
            np.asarray(v.alpha_hat0, dtype=float)
            if v is not None and v.alpha_hat0 is not None
            else c.initial_estimate_scale * true_alpha[i]
            for i, v in enumerate(vehicles)
        ]
    )
    x0 = system.initial_state(eta0, nu0, alpha0)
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
    return Built(
        system=system,
        x0=x0,
        settings=settings,
        names=tuple(scenario.vehicle_names),
        pairs=metric_pairs(scenario, formation),
    )


__all__ = ["Built", "build", "build_formation"]
