"""Plugins through real entry-point metadata, and :func:`shoal.check_component`.

A small plugin package is written into a temporary folder with its ``.dist-info`` (METADATA
and entry_points.txt), which :mod:`importlib.metadata` discovers once the folder is on
``sys.path``: a working path and environment, a path whose module fails to import, an
environment entry point that is not a class, and a broken controller in another group.
"""

from __future__ import annotations

import importlib
import sys
import textwrap

import jax
import numpy as np
import pytest

import shoal
from shoal import registry
from shoal.contract import ContractError, check_component
from shoal.control import CONTROLLERS
from shoal.environment import ENVIRONMENTS
from shoal.errors import ScenarioError
from shoal.paths import PATHS
from shoal.scenario import build, load, validate

jax.config.update("jax_enable_x64", True)

PACKAGE = "shoal-demo-plugin"

PLUGIN = '''
from typing import ClassVar, Literal

import jax.numpy as jnp
from pydantic import Field

from shoal.config import Finite, Positive, fixed
from shoal.environment import Environment
from shoal.paths import Path


class Spiral(Path):
    """An outward spiral at constant depth."""

    name: ClassVar[str] = "spiral"
    type: Literal["spiral"] = Field("spiral", description="path type")
    radius: Positive = Field(20.0, description="radius at t = 0, m")
    growth: Finite = Field(0.01, description="growth of the radius, m/s")
    omega: Positive = Field(0.01, description="angular rate, rad/s")
    depth: Finite = Field(10.0, description="z, m (NED, positive down)")

    def position(self, t):
        t = jnp.asarray(t, dtype=float)
        r = self.radius + self.growth * t
        return jnp.stack([r * jnp.sin(self.omega * t), r * jnp.cos(self.omega * t), self.depth + 0 * t])


class Drift(Environment):
    """A uniform drift."""

    name: ClassVar[str] = "demo_drift"
    type: Literal["demo_drift"] = Field("demo_drift", description="environment model")
    velocity: fixed(Finite, 3) = Field((0.1, 0.0, 0.0), description="water velocity (north, east, down), m/s")

    def current(self, t, eta):
        return jnp.broadcast_to(jnp.asarray(self.velocity), (eta.shape[0], 3))


NOT_A_CLASS = 42
'''

ENTRY_POINTS = """
[shoal.paths]
demo_spiral = shoal_demo_plugin:Spiral
broken_path = shoal_demo_broken:Thing

[shoal.environments]
demo_drift = shoal_demo_plugin:Drift
not_a_class = shoal_demo_plugin:NOT_A_CLASS

[shoal.controllers]
broken_controller = shoal_demo_broken:Law
"""


def _forget_plugin_modules():
    for name in [m for m in sys.modules if m.startswith("shoal_demo_")]:
        del sys.modules[name]


@pytest.fixture
def plugin(tmp_path):
    (tmp_path / "shoal_demo_plugin.py").write_text(textwrap.dedent(PLUGIN))
    (tmp_path / "shoal_demo_broken.py").write_text("import shoal_no_such_dependency_anywhere\n")
    info = tmp_path / "shoal_demo_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {PACKAGE}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    sys.path.insert(0, str(tmp_path))
    importlib.invalidate_caches()
    _forget_plugin_modules()
    registry.reset_entry_points()
    try:
        yield tmp_path
    finally:
        sys.path.remove(str(tmp_path))
        importlib.invalidate_caches()
        _forget_plugin_modules()
        registry.reset_entry_points()


def _doc(**tables) -> dict:
    doc = {"simulation": {"duration": 2.0, "dt": 0.01}, "fleet": {"count": 3}}
    doc.update(tables)
    return doc


def test_names_list_the_entry_points_without_importing_them(plugin):
    assert PATHS.names()[-2:] == ["demo_spiral", "broken_path"]
    assert "demo_drift" in ENVIRONMENTS.names() and "broken_controller" in CONTROLLERS.names()
    assert not [m for m in sys.modules if m.startswith("shoal_demo_")]  # nothing imported to list them
    # a built-in lookup never reads a plugin
    assert PATHS["circle"].name == "circle" and "circle" in PATHS
    assert not [m for m in sys.modules if m.startswith("shoal_demo_")]


def test_one_name_imports_one_plugin(plugin):
    assert PATHS.get("demo_spiral").__module__ == "shoal_demo_plugin"
    assert "shoal_demo_broken" not in sys.modules  # its sibling in the same group was not tried


def test_a_scenario_uses_the_plugins_by_their_entry_point_names(plugin):
    sc = validate(_doc(path={"type": "demo_spiral", "growth": 0.02}, environment={"type": "demo_drift"}), "plugin")
    assert type(sc.path).__name__ == "Spiral" and sc.path.type == "demo_spiral" and sc.path.growth == 0.02
    assert sc.environment.velocity == (0.1, 0.0, 0.0)
    b = build(sc)
    # the formation's reference follows the plugin's path: the spiral's centre at t = 0 is (0, 20, 10)
    eta_r = np.asarray(b.system.formation.plan(0.0)[0])
    np.testing.assert_allclose(eta_r[:, :3].mean(axis=0), [0.0, 20.0, 10.0], atol=1e-9)
    np.testing.assert_allclose(np.asarray(b.system.environment.current(0.0, b.x0["eta"])), [[0.1, 0.0, 0.0]] * 3)


def test_the_entry_point_name_is_the_only_name(plugin):
    """The class says ``name = "spiral"``; the entry point calls it ``demo_spiral``: that is its name."""
    cls = PATHS["demo_spiral"]
    assert cls.name == "demo_spiral" and cls().type == "demo_spiral"
    assert issubclass(cls, sys.modules["shoal_demo_plugin"].Spiral)
    with pytest.raises(ScenarioError, match=r"unknown path 'spiral' \(did you mean 'demo_spiral'\?\)"):
        PATHS.get("spiral")
    with pytest.raises(ScenarioError, match=r"path\.type: unknown path 'spiral'"):
        validate(_doc(path={"type": "spiral"}), "plugin")
    check_component(cls)  # the renamed class keeps the contract too


def test_broken_siblings_do_not_stop_the_paper_scenario(plugin):
    sc = load("paper")  # builds the schema: every plugin of every group is tried
    assert sc.path.type == "circle"
    build(sc)
    # the broken ones are left out, the working ones are in
    assert "broken_path" not in PATHS.names() and "demo_spiral" in PATHS.names()
    assert "not_a_class" not in ENVIRONMENTS.names() and "broken_controller" not in CONTROLLERS.names()
    assert "demo_spiral" in dict(PATHS.items()) and "broken_path" not in dict(PATHS.items())


def test_using_a_broken_plugin_is_one_line_naming_its_package(plugin):
    with pytest.raises(ScenarioError) as info:
        validate(_doc(path={"type": "broken_path"}), "plugin")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("path 'broken_path': the plugin entry point broken_path = shoal_demo_broken:Thing")
    assert f"package '{PACKAGE}' 1.0" in msg
    assert "ModuleNotFoundError: No module named 'shoal_no_such_dependency_anywhere'" in msg
    assert f"pip uninstall {PACKAGE}" in msg and "choose another path" in msg
    # asked directly, the same line (the first lookup and every later one)
    for _ in range(2):
        with pytest.raises(ScenarioError) as again:
            PATHS.get("broken_path")
        assert str(again.value) == msg


def test_an_entry_point_that_is_not_a_component_class(plugin):
    with pytest.raises(ScenarioError) as info:
        "not_a_class" in ENVIRONMENTS  # noqa: B015  (a scenario asking for the name)
    msg = str(info.value)
    assert "int 42 is not a subclass of shoal.environment.base.Environment" in msg
    assert f"package '{PACKAGE}'" in msg and "\n" not in msg
    with pytest.raises(ScenarioError, match=r"controller 'broken_controller': .*ModuleNotFoundError"):
        CONTROLLERS["broken_controller"]


def test_reset_forgets_an_uninstalled_plugin(plugin):
    PATHS.get("demo_spiral")
    sys.path.remove(str(plugin))
    try:
        registry.reset_entry_points()
        assert "demo_spiral" not in PATHS.names()
        with pytest.raises(ScenarioError, match="unknown path 'demo_spiral'"):
            PATHS.get("demo_spiral")
    finally:
        sys.path.insert(0, str(plugin))


# -- check_component ---------------------------------------------------------------------------

#: Configs for the built-in components whose configs have keys without a default.
CONFIGS = {
    ("shoal.actuators", "limited"): lambda c: c(limits=(100.0,) * 6),
    ("shoal.geometries", "radial"): lambda c: c(radii=[5.0, 10.0, 15.0]),
    ("shoal.geometries", "custom"): lambda c: c(offsets=[[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, -10.0, 0.0]]),
    ("shoal.strategies", "leader_follower"): lambda c: c.Config(leaders=[-1, 0, 0]),
    ("shoal.strategies", "consensus"): lambda c: c.Config(graph="line"),
}

BUILT_IN = [(group, name) for group, reg in registry.registries().items() for name in reg.names()]


def test_every_role_has_its_group():
    assert set(registry.registries()) == set(registry.GROUPS)
    assert {g for g, _ in BUILT_IN} == set(registry.GROUPS)


@pytest.mark.parametrize(("group", "name"), BUILT_IN, ids=[f"{g.removeprefix('shoal.')}-{n}" for g, n in BUILT_IN])
def test_every_built_in_component_keeps_its_contract(group, name):
    cls = registry.registries()[group][name]
    make = CONFIGS.get((group, name))
    if make is None:
        assert check_component(cls) is cls
    else:
        config = make(cls)
        assert check_component(cls, config=config) is cls
        if config is not cls and isinstance(config, cls):
            assert check_component(config) is cls  # an instance is checked with its own values


def _circle():
    return PATHS["circle"]


def test_a_path_of_the_wrong_shape_and_undescribed_fields():
    from typing import ClassVar, Literal

    import jax.numpy as jnp
    from pydantic import Field

    class Flat(_circle().__mro__[1]):  # shoal.paths.Path
        name: ClassVar[str] = "flat"
        type: Literal["other"] = Field("other", description="path type")
        speed: float = 1.0

        def position(self, t):
            return jnp.stack([self.speed * t, 0.0 * t])

    with pytest.raises(ContractError) as info:
        check_component(Flat)
    problems = info.value.problems
    assert "field `speed` has no description" in problems[0]
    assert "the config's `type` defaults to 'other', not to its name 'flat'" in problems[1]
    assert "position(0.0) returned shape (2,), expected (3,)" in problems[2]
    assert len(problems) == 3
    msg = str(info.value)
    assert msg.startswith("path 'flat' (") and "3 problems: (1) field `speed`" in msg and "\n" not in msg


def test_a_vehicle_model_missing_pieces():
    import jax.numpy as jnp

    from shoal.vehicles import VehicleModel

    class Half(VehicleModel):
        name = "half model"
        default_actuator = "no_such_set"

        def nu_dot(self, eta, nu, tau, params, nu_current=None):
            return jnp.zeros((eta.shape[0], 3))

    with pytest.raises(ContractError) as info:
        check_component(Half)
    p = info.value.problems
    assert any("`name` must be an identifier" in x for x in p)
    assert any("does not implement the abstract method stack_params" in x for x in p)
    assert any("`Config` must be a subclass of shoal.config.Config, got None" in x for x in p)

    class Wrong(VehicleModel):
        name = "wrong"
        Config = PATHS["line"].__mro__[1].__mro__[1]  # shoal.config.Config itself: not a ModelConfig

        def stack_params(self, configs):
            return {}

        def nu_dot(self, eta, nu, tau, params, nu_current=None):
            return jnp.zeros((eta.shape[0], 3))

    with pytest.raises(ContractError) as info:
        check_component(Wrong, role="models")
    p = info.value.problems
    assert any("`Config` must derive from shoal.vehicles.base.ModelConfig" in x for x in p)
    assert any("the config has no `name` field" in x for x in p)


def test_a_model_whose_acceleration_has_the_wrong_shape():
    import jax.numpy as jnp

    base = shoal.vehicles.MODELS["subudhi_sahu_4dof"]

    class Truncated(base):
        def nu_dot(self, eta, nu, tau, params, nu_current=None):
            return super().nu_dot(eta, nu, tau, params, nu_current)[:, :3]

    class Poisoned(base):
        def nu_dot(self, eta, nu, tau, params, nu_current=None):
            return jnp.full_like(nu, jnp.nan)

    with pytest.raises(ContractError, match=r"nu_dot\(eta, nu, tau, params\) returned shape \(3, 3\), expected \(3, 6\)"):
        check_component(Truncated)
    with pytest.raises(ContractError, match=r"nu_dot\(eta, nu, tau, params\) returned non-finite values"):
        check_component(Poisoned)


def test_a_controller_whose_state_rate_does_not_match_its_state():
    import jax.numpy as jnp

    from shoal.control import ControlOutput

    base = CONTROLLERS["pd"]

    class Leaky(base):
        def init_state(self, params, n, initial):
            return {"z": jnp.zeros((n, 2))}

        def control(self, eta, nu, state, ref, kin):
            out = super().control(eta, nu, None, ref, kin)
            return ControlOutput(out.tau, {"z": jnp.zeros((eta.shape[0], 5))}, {"undeclared": out.tau})

    with pytest.raises(ContractError) as info:
        check_component(Leaky)
    p = info.value.problems
    assert any("control(...).state_dot has a leaf of shape (3, 5) where its state has (3, 2)" in x for x in p)
    assert any("control(...).signals undeclared not declared in variables()" in x for x in p)


def test_an_environment_and_a_geometry_that_break_their_shapes():
    import jax.numpy as jnp

    class Everywhere(ENVIRONMENTS["constant"]):
        def current(self, t, eta):
            return jnp.zeros(3)

    with pytest.raises(ContractError, match=r"current\(0\.0, eta\) returned shape \(3,\), expected \(3, 3\)"):
        check_component(Everywhere)

    class Crowded(shoal.formation.GEOMETRIES["line_abreast"]):
        def layout(self, n):
            return np.zeros((n + 1, 3))

    with pytest.raises(ContractError, match=r"layout\(3\) returned shape \(4, 3\), expected \(3, 3\)"):
        check_component(Crowded)


def test_a_method_that_raises_is_named_with_its_error():
    class Failing(PATHS["line"]):
        def position(self, t):
            raise RuntimeError("not today")

    with pytest.raises(ContractError, match=r"position\(0\.0\) raised RuntimeError: not today"):
        check_component(Failing)


def test_a_class_of_no_role_and_an_unknown_role():
    with pytest.raises(ContractError, match=r"derives from no role's base; derive it from one of .*shoal\.paths\.base\.Path"):
        check_component(int)
    with pytest.raises(ContractError, match=r"unknown role 'pathz'; give one of models, controllers"):
        check_component(PATHS["circle"], role="pathz")
    assert check_component(PATHS["circle"], role="path") is PATHS["circle"]


def test_a_default_that_breaks_its_own_bound_is_named():
    from typing import ClassVar, Literal

    from pydantic import Field

    from shoal.config import Positive

    class Bad(PATHS["line"]):
        name: ClassVar[str] = "bad_line"
        type: Literal["bad_line"] = Field("bad_line", description="path type")
        speed: Positive = Field(-1.0, description="horizontal speed, m/s", validate_default=True)

    with pytest.raises(ContractError, match=r"its default config is invalid: speed: Input should be greater than 0"):
        check_component(Bad)


def test_check_component_is_public():
    assert shoal.check_component is check_component and "check_component" in shoal.__all__


# -- the README's sensor and link examples -----------------------------------------------------


@pytest.fixture
def readme_sensor_and_link():
    import re
    from pathlib import Path

    from shoal.communication.base import LINKS
    from shoal.sensing.base import SENSORS

    text = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    start = text.index("## Extending Shoal")
    section = text[start : text.find("\n## ", start + 1)]
    blocks = [b for b in re.findall(r"```py\n(.*?)```", section, flags=re.DOTALL) if ".register" in b]
    assert len(blocks) == 2
    namespace: dict = {"__name__": "readme_sensor_and_link"}
    try:
        for block in blocks:
            exec(compile(block, "README.md", "exec", dont_inherit=True), namespace)  # noqa: S102
        yield SENSORS["held"], LINKS["periodic"]
    finally:
        SENSORS.unregister("held")
        LINKS.unregister("periodic")


def test_the_readme_sensor_and_link_keep_their_contracts_and_run(readme_sensor_and_link):
    from shoal.runner import run

    held, periodic = readme_sensor_and_link
    assert check_component(held) is held and check_component(periodic) is periodic
    doc = {
        "simulation": {"duration": 1.0, "dt": 0.01, "log_every": 1},
        "formation": {"strategy": "leader_follower", "leaders": [-1, 0, 1], "geometry": "column"},
        "sensing": {"type": "held", "sample_period": 0.02},
        "controller": {"name": "pd"},
        "communication": {"type": "periodic", "period": 1.0},
        "fleet": {"count": 3},
    }
    with pytest.raises(ScenarioError, match=r"sensing\.sample_period"):
        validate({**doc, "sensing": {"type": "held", "sample_period": 0.075}}, "readme")
    ds = run(validate(doc, "readme"))
    perfect = run(validate({k: v for k, v in doc.items() if k != "sensing"}, "readme"))
    # the held sensor is in the loop: the run differs from perfect sensing, a little (2-step hold)
    gap = np.abs(ds["eta"].values - perfect["eta"].values).max()
    assert 1e-9 < gap < 0.1
    assert np.isfinite(ds["eta"].values).all() and ds["eta"].shape[0] == 101
