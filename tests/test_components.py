"""Contracts every registered component must meet (as Gymnasium's env checker does for environments).

For every vehicle model, controller, formation strategy, geometry, path, external force,
environment and solver in the registries: it builds from its default config, its config
round-trips through a scenario's TOML, every field is documented (numeric fields with their
units), and a small fleet of it runs 10 s (the runs are in the slow tier). The registries
themselves: one "did you mean" message, no silent replacement, entry points.
"""

from __future__ import annotations

import re
import tomllib
from importlib import metadata

import jax
import numpy as np
import pytest

from shoal.actuators import ACTUATORS
from shoal.communication import LINKS
from shoal.control import CONTROLLERS
from shoal.environment import ENVIRONMENTS
from shoal.errors import ScenarioError
from shoal.forces import FORCES
from shoal.formation import GEOMETRIES, STRATEGIES, VirtualStructure
from shoal.paths import PATHS
from shoal.registry import Registry
from shoal.runner import run
from shoal.scenario import build, load, schema, to_toml, validate
from shoal.sensing import SENSORS
from shoal.sim.engine import SolverSettings
from shoal.sim.solvers import SOLVERS
from shoal.vehicles import MODELS

#: A unit (SI, with products, powers and quotients) or an explicit "no unit" word.
UNIT = re.compile(
    r"((?<![\w'])(m|s|rad|kg|N|J|deg)(?![\w'])|1/s|m/s|rad/s|kg m\^2|N s/m|\bdimensionless\b|\bcount\b|\bnumber of\b|\bindex|\bindic|"
    r"\bsign\b|\bseed\b|\bratio\b|\brelative\b|\bsteps\b|\bper unit\b)"
)

#: Values for required keys (a component whose config has a required field says how to fill it).
REQUIRED = {
    ("geometry", "radial", "radii"): [10.0, 20.0, 30.0],
    ("geometry", "custom", "offsets"): [[0.0, -10.0, 0.0], [0.0, 0.0, 0.0], [0.0, 10.0, 0.0]],
    ("strategy", "leader_follower", "leaders"): [-1, 0, 1],
    ("strategy", "consensus", "graph"): "line",
    ("actuator", "limited", "limits"): [1e4, 1e4, 1e4, 1e3, 1e3, 1e3],
}
#: Models whose DOFs, parameters or speed do not fit the paper's 4-DOF gains and the default path: the
#: built-in scenario whose [controller], [actuators] and [path] their contract runs use (a BlueROV2
#: tops out near 0.7 m/s, slower than the default line's 1 m/s plus its start offset).
MODEL_SCENARIO = {"bluerov2_heavy": "bluerov2_helix"}


def _configs():
    """(role, name, config class) of every registered component."""
    out = [("model", n, c.Config) for n, c in MODELS.items()]
    out += [("controller", n, c.Config) for n, c in CONTROLLERS.items()]
    out += [("strategy", n, c.Config) for n, c in STRATEGIES.items()]
    out += [("geometry", n, c) for n, c in GEOMETRIES.items()]
    out += [("path", n, c) for n, c in PATHS.items()]
    out += [("force", n, c) for n, c in FORCES.items()]
    out += [("environment", n, c) for n, c in ENVIRONMENTS.items()]
    out += [("actuator", n, c) for n, c in ACTUATORS.items()]
    out += [("sensing", n, c) for n, c in SENSORS.items()]
    out += [("link", n, c) for n, c in LINKS.items()]
    return out


CONFIGS = _configs()
IDS = [f"{role}-{name}" for role, name, _ in CONFIGS]
#: The tables that are not components, documented the same way.
TABLES = [
    ("table", "simulation", SolverSettings),
    ("table", "fleet", schema.Fleet),
    ("table", "outputs", schema.Outputs),
    ("table", "vehicles", schema.Vehicle),
]


def _is_numeric(annotation) -> bool:
    text = str(annotation)
    return ("float" in text or "int" in text) and "Literal" not in text


@pytest.mark.parametrize(("role", "name", "config"), CONFIGS + TABLES, ids=IDS + [f"table-{t[1]}" for t in TABLES])
def test_every_field_is_documented_and_numbers_carry_units(role, name, config):
    for key, field in config.model_fields.items():
        assert field.description, f"{role} {name}: field {key} has no description"
        if _is_numeric(field.annotation) and key not in ("name", "type"):
            assert UNIT.search(field.description), f"{role} {name}: {key} ({field.description!r}) states no unit"


def _scenario_doc(role, name, duration=10.0):
    """A small valid scenario with component ``name`` in ``role`` and defaults elsewhere."""
    doc = {
        "name": f"contract-{role}-{name}",
        "simulation": {"duration": duration, "dt": 0.02, "solver": "rk4", "log_every": 25},
        "controller": {"K_D": [200.0, 200.0, 200.0, 50.0], "Lambda": [0.5, 0.5, 0.5, 1.0]},
        "path": {"type": "line"},
        "formation": {"strategy": "virtual_structure", "geometry": "line_abreast", "heading": "tangent"},
        "fleet": {"count": 3, "initial": "on_reference", "offset": [-1.0, 0.5, 0.2]},
    }
    required = {k: v for (r, n, k), v in REQUIRED.items() if r == role and n == name}
    if role == "model":
        doc["model"] = {"name": name}
        if name in MODEL_SCENARIO:
            own = load(MODEL_SCENARIO[name])
            doc["controller"] = own.controller.model_dump(mode="python")
            doc["actuators"] = own.actuators.model_dump(mode="python")
            doc["path"] = own.path.model_dump(mode="python")
        else:
            partner = _controller_for(ACTUATORS[MODELS[name].default_actuator].demand)
            if partner is not None:
                doc["controller"] = {"name": partner}
    elif role == "controller" and name != "adaptive":
        fields = CONTROLLERS[name].Config.model_fields
        gentle = {k: v for k, v in doc["controller"].items() if k in fields}  # the adaptive law's gentler gains
        doc["controller"] = {"name": name, **gentle}
        partner = _model_for(getattr(CONTROLLERS[name], "output", "force"))
        if partner is not None:
            doc["model"] = {"name": partner}
    elif role == "strategy":
        doc["formation"].update(strategy=name, **required)
    elif role == "geometry":
        doc["formation"].update(geometry=name, **required)
    elif role == "path":
        doc["path"] = {"type": name}
    elif role == "force":
        doc[name] = {"enabled": True}
    elif role == "environment":
        doc["environment"] = {"type": name}
    elif role == "solver":
        doc["simulation"]["solver"] = name
    elif role == "sensing":
        doc["sensing"] = {"type": name}
    elif role == "link":  # links carry what a strategy's vehicles tell each other: a leader's pose
        doc["formation"].update(strategy="leader_follower", leaders=[-1, 0, 1])
        doc["communication"] = {"type": name}
    elif role == "actuator":
        owner = next((m for m in sorted(MODELS.names()) if MODELS[m].default_actuator == name), None)
        if owner is not None:  # a vehicle's own set (thrusters, fins) runs on that vehicle
            return _scenario_doc("model", owner, duration)
        doc["actuators"] = {"type": name, **required}
    return doc


def _controller_for(demand: str):
    """A controller that outputs ``demand`` (None for a force: the default adaptive law fits)."""
    if demand == "force":
        return None
    return next(n for n in sorted(CONTROLLERS.names()) if getattr(CONTROLLERS[n], "output", "force") == demand)


def _model_for(output: str):
    """A model whose own actuators take ``output`` (None for a force: the default model fits)."""
    if output == "force":
        return None
    return next(n for n in sorted(MODELS.names()) if ACTUATORS[MODELS[n].default_actuator].demand == output)


@pytest.mark.parametrize(("role", "name", "config"), CONFIGS, ids=IDS)
def test_every_component_validates_from_its_defaults_and_round_trips_through_toml(role, name, config):
    sc = validate(_scenario_doc(role, name), "contract")
    again = validate(tomllib.loads(to_toml(sc)), "round trip")
    assert again == sc
    assert again.model_dump() == sc.model_dump()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("role", "name"), [(r, n) for r, n, _ in CONFIGS] + [("solver", s) for s in SOLVERS.names() if s != "kvaerno5"]
)
def test_a_fleet_of_every_component_runs_ten_seconds(role, name):
    sc = validate(_scenario_doc(role, name), "contract")
    # a vehicle driven by commands (a torpedo AUV's fins and propeller) starts at rest and needs
    # time to get up to speed: it gets 30 s instead of 10
    duration = 10.0 if ACTUATORS[sc.actuators.type].demand == "force" else 30.0
    if duration != 10.0:
        sc = validate(_scenario_doc(role, name, duration=duration), "contract")
    ds = run(sc)
    assert float(ds["time"][-1]) == pytest.approx(duration)
    for var in ("eta", "nu", "tau"):
        assert np.all(np.isfinite(ds[var].values)), var
    # every run starts off its slots in the formation (the fleet's offset) and, on average over the
    # fleet, closes in on them (followers of a chain and uninformed consensus vehicles lag)
    f = build(sc).system.formation
    slots = jax.vmap(VirtualStructure(frame=f.frame, offsets=f.offsets).pose)(ds["time"].values)
    err = np.linalg.norm(ds["eta"].values[..., :3] - np.asarray(slots)[..., :3], axis=-1)
    if getattr(CONTROLLERS[sc.controller.name], "tracks_reference", True):  # not open-loop commands
        assert np.mean(err[-1]) < 0.9 * np.mean(err[0])
    for key in ("alpha_hat", "s", "lyapunov") if sc.controller.name == "adaptive" else ():
        assert ds[key].dims[:2] == ("time", "vehicle") and np.all(np.isfinite(ds[key].values)), key


def test_solver_settings_are_one_config_with_every_solver_registered():
    assert {"rk4", "tsit5", "dopri5", "dopri8", "kvaerno5"} <= set(SOLVERS.names())
    for name in SOLVERS.names():
        assert SolverSettings(solver=name).method.name == name


# -- the registries ------------------------------------------------------------------------------


def test_one_message_for_unknown_names_with_did_you_mean():
    for reg, wrong in ((MODELS, "subudhi_sahu_4do"), (PATHS, "circel"), (STRATEGIES, "consensu"), (SOLVERS, "tsit")):
        with pytest.raises(ScenarioError) as info:
            reg.get(wrong)
        msg = str(info.value)
        assert msg.startswith(f"unknown {reg.role} '{wrong}' (did you mean '")
        assert "; known: " in msg and "\n" not in msg


def test_a_taken_name_cannot_be_replaced_silently():
    class Impostor(PATHS.get("circle")):
        pass

    with pytest.raises(ValueError, match="already registered"):
        PATHS.register(Impostor, name="circle")
    with pytest.raises(TypeError, match="does not derive"):
        PATHS.register(int, name="not_a_path")


def test_entry_points_register_third_party_components(monkeypatch):
    """A package that declares ``[project.entry-points."<group>"]`` is found by its name, lazily."""
    group = "shoal.test_plugins"
    circle = PATHS.get("circle")
    same = metadata.EntryPoint(name="circle", value=f"{circle.__module__}:{circle.__qualname__}", group=group)
    ep = metadata.EntryPoint(name="plugin_circle", value=f"{circle.__module__}:{circle.__qualname__}", group=group)
    broken = metadata.EntryPoint(name="broken", value="no_such_module_anywhere:Thing", group=group)
    monkeypatch.setattr(metadata, "entry_points", lambda group=None, **kw: [same, ep, broken] if group == "shoal.test_plugins" else [])
    reg = Registry("path", group, base=PATHS.base)
    assert reg.names() == ["circle", "plugin_circle", "broken"]  # listed, none imported
    assert reg._items == {}
    assert reg.get("circle") is circle  # the class's own name: the class itself
    renamed = reg.get("plugin_circle")  # another name: the class under that name
    assert renamed is not circle and issubclass(renamed, circle)
    assert renamed.name == "plugin_circle" and renamed().type == "plugin_circle" and renamed().radius == circle().radius
    with pytest.raises(ScenarioError, match=r"^path 'broken': the plugin entry point broken = no_such_module_anywhere:Thing "
                       r"\(group shoal.test_plugins, an unknown package\) cannot be used: importing it raised "
                       r"ModuleNotFoundError"):
        reg.get("broken")
    assert reg.names() == ["circle", "plugin_circle"]  # known broken: no longer offered
    assert [n for n, _ in reg.items()] == ["circle", "plugin_circle"]
    # a built-in name is never looked up among the entry points (a plugin cannot replace it)
    monkeypatch.setattr(metadata, "entry_points", lambda group=None, **kw: [ep] if group == PATHS.group else [])
    PATHS.reset_entry_points()
    try:
        assert PATHS.get("circle") is circle and "plugin_circle" in PATHS.names()
    finally:
        monkeypatch.undo()
        PATHS.reset_entry_points()
    assert "plugin_circle" not in PATHS.names()


def test_the_schema_is_rebuilt_when_a_component_registers():
    before = schema.scenario_model()
    circle = PATHS.get("circle")

    class Wide(circle):
        """A circle of another name (for the test)."""

        name = "wide_circle_for_test"
        type: str = "wide_circle_for_test"

    try:
        PATHS.register(Wide)
        after = schema.scenario_model()
        assert after is not before
        sc = validate({**_scenario_doc("path", "circle"), "path": {"type": "wide_circle_for_test", "radius": 50.0}})
        assert type(sc.path) is Wide and sc.path.radius == 50.0
    finally:
        PATHS.unregister("wide_circle_for_test")
    with pytest.raises(ScenarioError, match="unknown path 'wide_circle_for_test'"):
        validate({**_scenario_doc("path", "circle"), "path": {"type": "wide_circle_for_test"}})
