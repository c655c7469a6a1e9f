"""The scenario template of `shoal new`: a valid run that documents every key."""

from __future__ import annotations

import dataclasses
import inspect
import re
import tomllib

import pydantic
import pytest
from pydantic_core import PydanticUndefined

from shoal.formation import STRATEGIES
from shoal.formation.geometry import GEOMETRIES
from shoal.paths import PATHS
from shoal.scenario import build, schema, validate
from shoal.scenario.template import _model_of, _toml, template_toml


@pytest.fixture(scope="module")
def text() -> str:
    return template_toml("my_survey")


@pytest.fixture(scope="module")
def scenario(text):
    return validate(tomllib.loads(text), "template.toml")


def _models() -> list[type]:
    """Every pydantic model defined in the schema module."""
    return [
        obj
        for obj in vars(schema).values()
        if isinstance(obj, type)
        and issubclass(obj, pydantic.BaseModel)
        and obj.__module__ == schema.__name__
        and not obj.__name__.startswith("_")
    ]


def _assigned(text: str, key: str) -> bool:
    """Whether ``key = ...`` appears on a line, active or commented out."""
    return re.search(rf"^(# )?{re.escape(key)} = ", text, flags=re.MULTILINE) is not None


def _prose(text: str) -> str:
    """The text with comment marks dropped and whitespace collapsed (wrapped comments joined)."""
    return " ".join(text.replace("#", " ").split())


def _sections(text: str) -> dict:
    """Active table name -> its lines (the active document's tables only)."""
    out, current = {"": []}, ""
    for line in text.splitlines():
        m = re.match(r"^\[\[?([\w.]+)\]\]?\s*(#.*)?$", line)
        if m:
            current = m.group(1)
            out.setdefault(current, [])
        else:
            out[current].append(line)
    return out


def test_header_says_what_the_file_is_and_how_to_use_it(text):
    head = "\n".join(text.splitlines()[:8])
    assert "Shoal scenario" in head
    assert "shoal validate FILE" in head
    assert "shoal run FILE --out DIR" in head


def test_the_active_document_parses_validates_and_builds(text, scenario):
    doc = tomllib.loads(text)
    assert "fleet" in doc and "vehicles" not in doc
    built = build(scenario)
    assert built.names == ("AUV1", "AUV2", "AUV3")
    assert scenario.n_vehicles == 3
    assert scenario.path.type == "line"
    assert scenario.formation.strategy == "virtual_structure"
    assert scenario.formation.geometry == "line_abreast"
    assert scenario.simulation.solver == "rk4"
    assert scenario.simulation.dt == 0.02 and scenario.simulation.duration == 60.0
    assert scenario.fleet.initial == "on_reference"
    assert scenario.controller.K_D == [200.0, 200.0, 200.0, 50.0]
    assert scenario.controller.Lambda == [0.5, 0.5, 0.5, 1.0]


@pytest.mark.parametrize("name", ["my_survey", "run 2", 'quote " and \\ backslash', "ünïcode"])
def test_name_is_the_scenario_name(name):
    text = template_toml(name)
    assert tomllib.loads(text)["name"] == name
    assert validate(tomllib.loads(text), "t.toml").name == name


def test_an_empty_name_is_refused():
    from shoal.errors import ScenarioError

    with pytest.raises(ScenarioError, match="name"):
        template_toml("")


def test_every_field_of_every_schema_model_is_documented(text):
    models = _models()
    assert {m.__name__ for m in models} >= {"Simulation", "Controller", "Formation", "Fleet", "Vehicle", "Scenario"}
    prose = _prose(text)
    for model in models:
        for key, field in model.model_fields.items():
            sub = _model_of(field.annotation)
            if sub is not None:
                # A table: its header is written (active or commented out), e.g. [fleet], [vehicles.params].
                header = rf"^(# )?\[\[?([\w.]+\.)?{key}\]\]?(\s|$)"
                assert re.search(header, text, flags=re.MULTILINE), (model.__name__, key)
            else:
                assert _assigned(text, key), f"{model.__name__}.{key} is not in the template"
            if field.description:
                assert " ".join(field.description.split()) in prose, f"{model.__name__}.{key}: description missing"


def test_defaults_are_written_next_to_each_key_of_the_plain_sections(text):
    sections = _sections(text)
    for key in ("simulation", "model", "controller", "avoidance", "outputs", "fleet"):
        model = _model_of(schema.Scenario.model_fields[key].annotation)
        body = "\n".join(sections[key])
        for name, field in model.model_fields.items():
            default = field.get_default(call_default_factory=True)
            if default is None:
                continue
            want = "required" if default is PydanticUndefined else f"default {_toml(default)}"
            # The note is on the key's line or, for a long line, on the comment just above it.
            lines = body.splitlines()
            idx = next(i for i, line in enumerate(lines) if re.match(rf"^(# )?{name} = ", line))
            window = " ".join(lines[max(0, idx - 2) : idx + 1])
            assert want in _prose(window), (key, name, want)


def _blocks(lines: list[str], key: str) -> dict:
    """Split a section's lines at each ``key = "value"`` line (active or commented): value -> block."""
    out, current = {}, None
    for line in lines:
        m = re.match(rf'^(# )?{key} = "(\w+)"', line)
        if m:
            current = m.group(2)
            out.setdefault(current, [])
        if current is not None:
            out[current].append(line)
    return {k: "\n".join(v) for k, v in out.items()}


def test_every_path_type_and_parameter_is_documented(text):
    blocks = _blocks(_sections(text)["path"], "type")
    assert set(blocks) == set(PATHS)
    for name, cls in PATHS.items():
        for f in dataclasses.fields(cls):
            if not f.init:
                continue
            assert _assigned(blocks[name], f.name), f"path {name}: parameter {f.name} missing"
            assert f"default {_toml(f.default)}" in _prose(blocks[name]), f"path {name}: default of {f.name}"


def test_every_geometry_and_parameter_is_documented(text):
    blocks = _blocks(_sections(text)["formation"], "geometry")
    assert set(blocks) == set(GEOMETRIES)
    for name, func in GEOMETRIES.items():
        for p in inspect.signature(func).parameters.values():
            if p.name == "n":
                continue
            assert _assigned(blocks[name], p.name), f"geometry {name}: parameter {p.name} missing"
            if p.default is inspect.Parameter.empty:
                assert "required" in blocks[name], (name, p.name)
            elif p.default is not None:
                assert f"default {_toml(p.default)}" in _prose(blocks[name]), (name, p.name)


def test_every_strategy_and_its_keys_are_documented(text):
    body = "\n".join(_sections(text)["formation"])
    for name in STRATEGIES:
        assert f'strategy = "{name}"' in body, name
    for keys in schema._STRATEGY_KEYS.values():
        for key in keys:
            assert re.search(rf"^# {key} = ", body, flags=re.MULTILINE), key  # commented: not this run's strategy


def test_vehicles_and_vehicle_params_are_shown_commented(text):
    assert re.search(r"^# \[\[vehicles\]\]$", text, flags=re.MULTILINE)
    assert re.search(r"^# \[vehicles\.params\]", text, flags=re.MULTILINE)
    assert "[[vehicles]]" not in [line.strip() for line in text.splitlines()]


def test_every_line_is_a_comment_a_table_or_an_assignment(text):
    for line in text.splitlines():
        assert line == "" or line.startswith("#") or re.match(r"^(\[\[?[\w.]+\]\]?\s*(#.*)?|\w+ = .+)$", line), line


def _swap_fleet_for_vehicles(text: str) -> str:
    """Comment out the active [fleet] table and uncomment the [[vehicles]] examples."""
    out, in_fleet, in_vehicles = [], False, False
    for line in text.splitlines():
        if re.match(r"^\[fleet\]", line):
            in_fleet = True
        elif in_fleet and line == "":
            in_fleet = False
        if line.startswith("# [[vehicles]]"):
            in_vehicles = True
        if in_fleet:
            line = "# " + line
        elif in_vehicles and re.match(r"^# (\[\[?vehicles(\.params)?\]\]?(\s|$)|\w+ = )", line):
            line = line[2:]
        out.append(line)
    return "\n".join(out) + "\n"


def test_the_vehicles_example_replaces_the_fleet_with_the_same_start(text, scenario):
    import numpy as np

    swapped = validate(tomllib.loads(_swap_fleet_for_vehicles(text)), "swapped.toml")
    assert swapped.fleet is None and [v.name for v in swapped.vehicles] == ["AUV1", "AUV2", "AUV3"]
    assert swapped.vehicles[0].params.mass is not None
    np.testing.assert_allclose(build(swapped).x0["eta"], build(scenario).x0["eta"], atol=1e-9)


def test_shoal_new_writes_the_template(tmp_path):
    from typer.testing import CliRunner

    from shoal.cli import app
    from shoal.scenario import load

    out = tmp_path / "survey.toml"
    res = CliRunner().invoke(app, ["new", "survey", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert out.read_text(encoding="utf-8") == template_toml("survey")
    assert load(out).name == "survey"
