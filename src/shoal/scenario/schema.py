"""The scenario schema: a whole run described in one validated, frozen document.

The schema is generated from the component registries (:mod:`shoal.registry`): ``[model]``,
``[controller]``, ``[path]``, ``[environment]`` and ``[formation]`` are discriminated unions of
the registered components' configs (chosen by ``name``, ``type``, or ``strategy`` and
``geometry``), every registered external force has a table of its own (``[avoidance]``), and
``[simulation]`` is :class:`shoal.sim.engine.SolverSettings`. Registering a component
rebuilds the schema, so a new model, controller, strategy, geometry or path is accepted
everywhere with no edit here. Pydantic's error locations name the bad key; unknown keys are
errors. Checks that need several tables at once (one formation slot per vehicle, a gain
vector as long as the model's DOFs, leader indices) run after the tables validate.

:func:`scenario_model` returns the current ``Scenario`` class; ``shoal.scenario.Scenario``
is the same class.
"""

from __future__ import annotations

import collections
import math
import typing
from typing import Annotated, Any, Literal, Union

import numpy as np
import pydantic
from pydantic import AfterValidator, BaseModel, ConfigDict, Discriminator, Field, Tag, field_validator, model_validator

# Importing the packages registers the built-in components.
import shoal.actuators
import shoal.communication
import shoal.control
import shoal.environment
import shoal.forces
import shoal.formation.geometry
import shoal.formation.strategies
import shoal.paths
import shoal.sensing
from shoal import registry
from shoal.actuators.base import ACTUATORS
from shoal.communication.base import LINKS
from shoal.config import Finite, NonNegative, first_error
from shoal.control.base import CONTROLLERS
from shoal.environment.base import ENVIRONMENTS
from shoal.forces.base import FORCES
from shoal.formation.base import GEOMETRIES, STRATEGIES, Strategy
from shoal.kinematics import PITCH_SINGULARITY_COS
from shoal.paths.base import PATHS
from shoal.sensing.base import SENSORS
from shoal.sim.engine import SolverSettings
from shoal.vehicles.base import MODELS

import shoal.vehicles  # noqa: F401  isort: skip

Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Vec6 = Annotated[list[Finite], Field(min_length=6, max_length=6)]


def _printable(name: str) -> str:
    """Names travel into file names, NetCDF and terminals: no control characters (NUL, newline, ...)."""
    for k, c in enumerate(name):
        if not c.isprintable():
            raise ValueError(
                f"contains the control character {c.encode('unicode_escape').decode('ascii')} at position {k}; "
                "use letters, digits, spaces and punctuation"
            )
    return name


Name = Annotated[str, Field(min_length=1, max_length=200), AfterValidator(_printable)]


class _Strict(BaseModel):
    # strict: "60" or true is not a number, "yes" is not a bool (ints are still floats).
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class Outputs(_Strict):
    """[outputs]: what `shoal run` writes besides result.nc, metrics.json and scenario.toml."""

    figures: bool = Field(True, description="draw Figs 5-13 of the paper into figures/")


class Fleet(_Strict):
    """[fleet]: a generated fleet, instead of listing [[vehicles]]."""

    count: int = Field(..., ge=1, le=100_000, description="number of vehicles (at most 100 000)")
    name_prefix: str = Field("AUV", min_length=1, description="names are prefix1, prefix2, ...")
    initial: Literal["on_reference", "uniform_box"] = Field(
        "on_reference", description="start on the formation's reference at t = 0 (+ offset), or uniform in a box"
    )
    offset: Vec3 = Field([0.0, 0.0, 0.0], description="on_reference: position offset from the reference, m")
    low: Vec3 | None = Field(None, description="uniform_box: lower corner, m")
    high: Vec3 | None = Field(None, description="uniform_box: upper corner, m")
    position_spread: NonNegative = Field(
        0.0, description="on_reference: each coordinate also uniform within +- this, per vehicle, m"
    )
    heading_spread: NonNegative = Field(0.0, description="initial heading uniform within +- this of the reference, rad")
    seed: int = Field(0, ge=0, le=2**63 - 1, description="random seed of the generator, 0 to 2^63 - 1")

    @model_validator(mode="after")
    def _box(self):
        if self.initial == "uniform_box":
            if self.low is None or self.high is None:
                raise ValueError("fleet.low and fleet.high are required by initial = 'uniform_box'")
            if any(lo > hi for lo, hi in zip(self.low, self.high, strict=True)):
                raise ValueError(f"fleet.low {self.low} must be <= fleet.high {self.high} in every coordinate")
        return self


def _pitch_ok(v):
    if abs(math.cos(v[4])) < PITCH_SINGULARITY_COS:
        raise ValueError(f"pitch theta = {v[4]} rad is at +-90 deg, where the kinematics are singular")
    return v


class VehicleBase(_Strict):
    """[[vehicles]]: one AUV and its initial state (controllers add their own keys, e.g. alpha_hat0)."""

    name: Name = Field(..., description="unique name (printable, at most 200 characters)")
    eta0: Vec6 = Field(..., description="initial pose x, y, z (m), phi, theta, psi (rad)")
    nu0: Vec6 = Field([0.0] * 6, description="initial body velocity u, v, w (m/s), p, q, r (rad/s)")
    params: dict[str, Any] | None = Field(None, description="overrides of [model]'s parameters for this vehicle")

    _pitch = field_validator("eta0")(classmethod(lambda cls, v: _pitch_ok(v)))


class ScenarioBase(_Strict):
    """A whole run. The top-level keys of a scenario file (the fields come from the registries)."""

    @property
    def n_vehicles(self) -> int:
        return self.fleet.count if self.fleet is not None else len(self.vehicles)

    @property
    def vehicle_names(self) -> list[str]:
        if self.fleet is not None:
            return [f"{self.fleet.name_prefix}{i + 1}" for i in range(self.fleet.count)]
        return [v.name for v in self.vehicles]

    def vehicle_model_configs(self) -> list:
        """One validated model config per vehicle: ``[model]`` with the vehicle's overrides."""
        base = self.model.model_dump()
        out = []
        for i, v in enumerate(self.vehicles or [None] * self.n_vehicles):
            if v is None or not v.params:
                out.append(self.model)
                continue
            unknown = [k for k in v.params if k not in base or k == "name"]
            if unknown:
                allowed = [k for k in base if k != "name"]
                raise ValueError(
                    f"vehicles[{i}].params.{unknown[0]}: unknown key{registry.did_you_mean(unknown[0], allowed)}; "
                    f"allowed keys here: {', '.join(allowed)}"
                )
            try:
                out.append(type(self.model).model_validate({**base, **v.params}))
            except pydantic.ValidationError as exc:
                raise ValueError(first_error(exc, f"vehicles[{i}].params").split(" (got {")[0]) from None
        return out

    def vehicle_initial(self) -> list[dict]:
        """Per vehicle, the controller's initial-state keys it gives (``alpha_hat0``)."""
        keys = CONTROLLERS[self.controller.name].vehicle_keys
        if self.vehicles is None:
            return [{}] * self.n_vehicles
        return [{k: getattr(v, k) for k in keys if getattr(v, k, None) is not None} for v in self.vehicles]

    @model_validator(mode="before")
    @classmethod
    def _default_actuators(cls, data):
        """No ``[actuators]`` table: the vehicle model's own set (ideal for the paper's model)."""
        if isinstance(data, dict) and "actuators" not in data:
            model = data.get("model", {})
            name = model.get("name", MODELS.default) if isinstance(model, dict) else getattr(model, "name", None)
            if isinstance(name, str) and name in MODELS.names():
                data = {**data, "actuators": {"type": MODELS[name].default_actuator}}
        return data

    @model_validator(mode="after")
    def _consistent(self):
        if self.fleet is not None and self.vehicles is not None:
            raise ValueError(
                "give either [[vehicles]] (one table per vehicle) or [fleet] (a generated fleet), not both"
            )
        if self.fleet is None and self.vehicles is None:
            raise ValueError(
                "no vehicles: give either [[vehicles]] (one table per vehicle) or [fleet] (a generated fleet)"
            )
        names = self.vehicle_names
        dup = sorted(n for n, k in collections.Counter(names).items() if k > 1)
        if dup:
            raise ValueError(f"vehicles: duplicate names {', '.join(dup)}")
        n = self.n_vehicles
        accepted = set(CONTROLLERS[self.controller.name].vehicle_keys)
        for i, v in enumerate(self.vehicles or []):
            for key in type(v).model_fields:
                if key not in VehicleBase.model_fields and getattr(v, key) is not None and key not in accepted:
                    raise ValueError(f"vehicles[{i}].{key}: not used by controller '{self.controller.name}'; remove it")
        # Formation: one slot per vehicle, then the strategy's own checks (leaders, graph).
        geometry = self.formation.geometry_config()
        slots = geometry.slots()
        if slots is not None and slots != n:
            raise ValueError(
                f"formation: geometry '{geometry.name}' has {slots} slots for {n} vehicles; give one slot per vehicle"
            )
        try:
            geometry.layout(n)
        except ValueError as exc:
            raise ValueError(str(exc).replace(f"{geometry.name}.", "formation.", 1)) from None
        self.formation.check(n)
        _check_path_frame(self)
        if isinstance(self.formation.pairs, list):
            seen = {}
            for k, (i, j) in enumerate(self.formation.pairs):
                if not (0 <= i < n and 0 <= j < n) or i == j:
                    raise ValueError(
                        f"formation.pairs[{k}]: expected two different vehicles in 0..{n - 1}, got [{i}, {j}]"
                    )
                key = (min(i, j), max(i, j))
                if key in seen:
                    raise ValueError(
                        f"formation.pairs[{k}]: [{i}, {j}] is the pair of formation.pairs[{seen[key]}] again; "
                        "give each pair once"
                    )
                seen[key] = k
        # The plant and the controller must fit together. What the controller outputs is checked
        # first, from its class (or its config's ``output``), so that a controller that cannot
        # drive these actuators at all is named as such, before its gains are sized to the model.
        demand = ACTUATORS[self.actuators.type].demand
        declared = getattr(self.controller, "output", None) or getattr(CONTROLLERS[self.controller.name], "output", None)
        if isinstance(declared, str) and declared != demand:
            _refuse_controller_for(self, declared, demand)
        controller = plant_and_controller(self)[2]
        if controller.output != demand:
            _refuse_controller_for(self, controller.output, demand)
        _check_sampling_of(self)
        if demand != "force":
            on = [name for name in FORCES.names() if getattr(self, name).enabled]
            if on:
                raise ValueError(
                    f"{on[0]}: an external force needs actuators that take a force, and set "
                    f"'{self.actuators.type}' takes {_demand_words(demand)}; set {on[0]}.enabled = false"
                )
        return self


#: The plants and controllers built lately, by what they are built from (:func:`plant_and_controller`).
_PARTS: collections.OrderedDict = collections.OrderedDict()
_PARTS_KEPT = 8


def plant_and_controller(scenario):
    """``(model, params, controller, controller_state)`` of ``scenario``, built once.

    Validation checks that the model and the controller fit together (a gain vector's length, an
    initial estimate's) by building them; the builder needs the same objects. They are kept by a
    fingerprint of what they are built from (``[model]``, the vehicles' overrides, ``[controller]``
    and the vehicles' initial-state keys), so that a scenario validated again with another
    ``[simulation]`` (``--duration``), and the build that follows, reuse them: each is built once
    per distinct table. They are immutable, so sharing them is safe.
    """
    from shoal.pytree import fingerprint

    n = scenario.n_vehicles
    configs, initial = scenario.vehicle_model_configs(), scenario.vehicle_initial()
    key = fingerprint((scenario.model, configs, scenario.controller, initial, n))
    if key in _PARTS:
        _PARTS.move_to_end(key)
        return _PARTS[key]
    model = MODELS[scenario.model.name].from_config(scenario.model)
    params = model.stack_params(configs)
    controller = CONTROLLERS[scenario.controller.name].from_config(scenario.controller, model)
    state = controller.init_state(params, n, initial)
    _PARTS[key] = (model, params, controller, state)
    while len(_PARTS) > _PARTS_KEPT:
        _PARTS.popitem(last=False)
    return _PARTS[key]


def _check_sampling_of(scenario) -> None:
    """Sampled sensors and links fit the run: periods in whole steps, a strategy that listens."""
    from shoal.sim.system import whole_steps

    dt = scenario.simulation.dt
    if scenario.sensing.period is not None:
        whole_steps("sensing.sample_period", scenario.sensing.period, dt)
    link = scenario.communication
    if link.message_period is not None:
        whole_steps("communication.period", link.message_period, dt)
        if getattr(link, "delay", 0) > 0:
            whole_steps("communication.delay", link.delay, dt)
        strategy = STRATEGIES[scenario.formation.strategy]
        if strategy.message_senders is Strategy.message_senders:
            raise ValueError(
                f"communication: strategy '{strategy.name}' exchanges no messages (its references need no other "
                f"vehicle's state), so link '{link.type}' would change nothing; use leader_follower or consensus, "
                "or remove [communication]"
            )


#: Slowest horizontal speed, as a fraction of ``path.speed``, at which a path may be followed
#: with ``formation.heading = "tangent"``: slower, its course swings round too fast to follow.
MIN_TANGENT_SPEED_FRACTION = 0.05


def _check_path_frame(scenario) -> None:
    """Refuse a path the formation's frame cannot turn with, saying where.

    The slots' offsets turn with the path's course (:class:`shoal.formation.strategies.PathFrame`),
    and so does a ``"tangent"`` heading. Two paths break that: a waypoint path that turns back on
    itself (its course swings by 180 deg at once, and the slots swap sides), and, under the
    virtual structure, a turn tighter than a slot's offset to its inside (that slot's reference
    stops and runs backwards: its speed is V (1 - y / R)).
    """
    path = scenario.path
    rigid = STRATEGIES[scenario.formation.strategy].rigid_slots
    offsets = np.asarray(scenario.formation.geometry_config().layout(scenario.n_vehicles), dtype=float)
    turning_slots = rigid and bool(np.any(np.abs(offsets[:, :2]) > 0.0))
    if (scenario.formation.heading == "tangent" or turning_slots) and hasattr(path, "slowest_horizontal"):
        points = [p[:2] for p in getattr(path, "points", ())]
        if any(math.dist(points[0], q) > 1e-9 for q in points):  # not a path that only moves vertically
            t, v = path.slowest_horizontal()
            if v < MIN_TANGENT_SPEED_FRACTION * path.speed:
                raise ValueError(
                    f"path: its horizontal speed falls to {v:.3g} m/s at t = {t:.3g} s (it turns back on itself near "
                    "a waypoint), where the formation's frame and a tangent heading would turn by up to 180 deg at "
                    "once; add waypoints that round the turn"
                )
    if not rigid:
        return
    # the tightest turn to each side: (radius m, how it is set) for port (cross < 0) and starboard (cross > 0)
    inside = path.tightest_turns()
    if not inside:
        return
    for k, cross in enumerate(offsets[:, 1]):
        side = "port" if cross < 0 else "starboard"
        if side in inside and abs(cross) >= inside[side][0]:
            radius, key = inside[side]
            raise ValueError(
                f"formation: vehicle {k}'s slot is {abs(cross):g} m to {side} of the path, at least the radius of the "
                f"path's turns to that side ({key} = {radius:g} m): on them its reference would stop and run "
                "backwards; widen the turns or narrow the formation"
            )


def _demand_words(demand: str) -> str:
    return "a generalised force" if demand == "force" else f"commands '{demand}'"


def _outputs_of(name: str) -> set | None:
    """What controller ``name`` can output: its config's ``output`` choices (None: any demand its
    validator accepts, as for ``open_loop``), else its class's ``output``."""
    cls = CONTROLLERS[name]
    field = cls.Config.model_fields.get("output")
    if field is not None:
        return set(typing.get_args(field.annotation)) or None
    return {getattr(cls, "output", "force")}


def _refuse_controller_for(scenario, output: str, demand: str) -> None:
    """One line: the controller outputs ``output`` but the actuators take ``demand``; names what fits."""
    fits = [name for name in CONTROLLERS.names() if (_outputs_of(name) or {demand}) >= {demand}]
    them = "one" if demand == "force" else "them"
    others = f"a controller that outputs {them} ({', '.join(repr(f) for f in fits)})" if fits else "another controller"
    raise ValueError(
        f"actuators: set '{scenario.actuators.type}' takes {_demand_words(demand)} but controller "
        f"'{scenario.controller.name}' outputs {_demand_words(output)}; choose {others}, or an actuator set "
        f"that takes {_demand_words(output)}"
    )


# -- generation from the registries ----------------------------------------------------------


def _union(role: str, key: str, configs: dict, default: str):
    """A discriminated union over ``configs`` ``{name: model}``, chosen by the table's ``key``."""

    def tag(value):
        if isinstance(value, dict):
            return f"{role}={value.get(key, default)}"
        return f"{role}={getattr(value, key, default)}"

    members = [Annotated[cfg, Tag(f"{role}={name}")] for name, cfg in configs.items()]
    return Annotated[Union[tuple(members)], Discriminator(tag)]  # noqa: UP007 (a runtime-built union)


def _formation_models() -> dict:
    """One model per (strategy, geometry): the strategy's config plus the geometry's fields."""
    out = {}
    for s_name, strategy in STRATEGIES.items():
        for g_name, geometry in GEOMETRIES.items():
            clash = set(geometry.model_fields) & (set(strategy.Config.model_fields) | {"geometry"})
            if clash:  # both share one [formation] table: a key may mean one thing only
                raise TypeError(
                    f"geometry '{g_name}' and strategy '{s_name}' both define {', '.join(sorted(clash))}; rename one"
                )
            fields = {
                "geometry": (Literal[g_name], Field(g_name, description="formation geometry")),
                **{k: (f.annotation, f) for k, f in geometry.model_fields.items()},
            }
            model = pydantic.create_model(
                f"Formation_{s_name}_{g_name}", __base__=strategy.Config, __module__=__name__, **fields
            )
            out[f"{s_name}/{g_name}"] = model
    return out


#: Where each discriminated table keeps its tag keys, and the registries they name.
TAG_KEYS = {
    "model": (("name", MODELS),),
    "controller": (("name", CONTROLLERS),),
    "path": (("type", PATHS),),
    "environment": (("type", ENVIRONMENTS),),
    "actuators": (("type", ACTUATORS),),
    "sensing": (("type", SENSORS),),
    "communication": (("type", LINKS),),
    "formation": (("strategy", STRATEGIES), ("geometry", GEOMETRIES)),
}

_CACHE: dict = {}


def scenario_model() -> type[ScenarioBase]:
    """The ``Scenario`` class for the components registered now (rebuilt after a registration)."""
    gen = registry.generation()
    if _CACHE.get("generation") == gen:
        return _CACHE["model"]
    tagged: dict[str, type] = {}

    def union(role, key, configs, default):
        tagged.update({f"{role}={k}": v for k, v in configs.items()})
        return _union(role, key, configs, default)

    formation = _formation_models()

    def formation_tag(value):
        get = value.get if isinstance(value, dict) else (lambda k, d: getattr(value, k, d))
        return f"formation={get('strategy', STRATEGIES.default)}/{get('geometry', GEOMETRIES.default)}"

    tagged.update({f"formation={k}": v for k, v in formation.items()})
    formation_union = Annotated[
        Union[tuple(Annotated[m, Tag(f"formation={k}")] for k, m in formation.items())],  # noqa: UP007
        Discriminator(formation_tag),
    ]
    users: dict[str, list[str]] = {}  # per-vehicle key -> the controllers that take it
    described: dict[str, str] = {}
    for ctrl in CONTROLLERS.values():
        for key, description in ctrl.vehicle_keys.items():
            users.setdefault(key, []).append(ctrl.name)
            described.setdefault(key, description)
    vehicle_fields = {}
    for key, names in users.items():
        who = f"{names[0]} controller" if len(names) == 1 else f"{', '.join(names)} controllers"
        vehicle_fields[key] = (list[Finite] | None, Field(None, description=f"{who}: {described[key]}"))
    vehicle = pydantic.create_model("Vehicle", __base__=VehicleBase, __module__=__name__, **vehicle_fields)
    fields = {
        "name": (
            Name,
            Field(
                "scenario",
                description="short name (printable, at most 200 characters); the default output folder's name",
            ),
        ),
        "description": (str, Field("", description="one line on what the run shows")),
        "simulation": (SolverSettings, Field(default_factory=SolverSettings)),
        "model": (
            union("model", "name", {k: c.Config for k, c in MODELS.items()}, MODELS.default),
            Field(default_factory=lambda: MODELS[MODELS.default].Config()),
        ),
        "controller": (
            union("controller", "name", {k: c.Config for k, c in CONTROLLERS.items()}, CONTROLLERS.default),
            Field(default_factory=lambda: CONTROLLERS[CONTROLLERS.default].Config()),
        ),
        "path": (
            union("path", "type", dict(PATHS.items()), PATHS.default),
            Field(default_factory=lambda: PATHS[PATHS.default]()),
        ),
        "formation": (formation_union, Field(default_factory=lambda: formation[f"{STRATEGIES.default}/{GEOMETRIES.default}"]())),
        **{
            name: (cls, Field(default_factory=cls, description=(cls.__doc__ or "").strip().splitlines()[0]))
            for name, cls in FORCES.items()
        },
        "environment": (
            union("environment", "type", dict(ENVIRONMENTS.items()), ENVIRONMENTS.default),
            Field(default_factory=lambda: ENVIRONMENTS[ENVIRONMENTS.default]()),
        ),
        "actuators": (
            union("actuators", "type", dict(ACTUATORS.items()), ACTUATORS.default),
            Field(
                default_factory=lambda: ACTUATORS[ACTUATORS.default](),
                description="what turns the controller's demand into force (default: the vehicle model's own set)",
            ),
        ),
        "sensing": (
            union("sensing", "type", dict(SENSORS.items()), SENSORS.default),
            Field(
                default_factory=lambda: SENSORS[SENSORS.default](),
                description="what the controller knows of its own vehicle (default: the true state)",
            ),
        ),
        "communication": (
            union("communication", "type", dict(LINKS.items()), SENSORS.default),
            Field(
                default_factory=lambda: LINKS[LINKS.default](),
                description="what vehicles know of each other (default: the true states, instantly)",
            ),
        ),
        "outputs": (Outputs, Field(default_factory=Outputs)),
        "fleet": (Fleet | None, Field(None, description="a generated fleet (instead of [[vehicles]])")),
        "vehicles": (
            Annotated[list[vehicle], Field(min_length=1)] | None,
            Field(None, description="the vehicles, one table each"),
        ),
    }
    model = pydantic.create_model("Scenario", __base__=ScenarioBase, __module__=__name__, **fields)
    _CACHE.update(generation=gen, model=model, tagged=tagged, vehicle=vehicle)
    return model


def tagged_models() -> dict:
    """``{tag: config model}`` of the discriminated tables, as tags appear in error locations."""
    scenario_model()
    return _CACHE["tagged"]


def __getattr__(name):
    if name == "Scenario":
        return scenario_model()
    if name == "Vehicle":
        scenario_model()
        return _CACHE["vehicle"]
    raise AttributeError(name)


__all__ = ["TAG_KEYS", "Fleet", "Outputs", "ScenarioBase", "VehicleBase", "scenario_model", "tagged_models"]
