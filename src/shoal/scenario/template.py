"""A commented scenario template that documents every key (``shoal new NAME``).

:func:`template_toml` writes a TOML scenario whose active (uncommented) lines are a
small valid run (3 AUVs line abreast on a straight line, virtual structure, RK4) and
whose comments document every key Shoal accepts, with its unit and default. The table
sections are generated from the pydantic models of :mod:`shoal.scenario.schema`
(``model_fields``: names, descriptions, defaults), the path parameters from the path
classes of :data:`shoal.paths.PATHS` (dataclass fields and the ``Attributes:`` of their
docstrings), the geometry parameters from :data:`shoal.formation.geometry.GEOMETRIES`
(``inspect.signature``) and the strategy keys from the schema, so the template cannot
drift from what the loader accepts.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
import textwrap
import typing

import pydantic
from pydantic_core import PydanticUndefined

from shoal.errors import ScenarioError
from shoal.formation import STRATEGIES
from shoal.formation.geometry import GEOMETRIES, make_offsets
from shoal.paths import PATHS
from shoal.scenario import schema

#: The small run the active lines describe (anything not listed takes its default).
_RUN = {
    "description": "3 AUVs line abreast on a straight line, virtual structure (template: edit me)",
    "simulation": {"duration": 60.0, "dt": 0.02, "solver": "rk4"},
    "controller": {"K_D": [200.0, 200.0, 200.0, 50.0], "Lambda": [0.5, 0.5, 0.5, 1.0]},
    "path": {"type": "line"},
    "formation": {"strategy": "virtual_structure", "geometry": "line_abreast", "heading": "tangent"},
    "fleet": {"count": 3, "initial": "on_reference", "offset": [-2.0, 1.5, 0.5]},
}

#: Example values of keys without a default (shown on commented lines).
_EXAMPLES = {
    ("Fleet", "low"): [-20.0, -20.0, 5.0],
    ("Fleet", "high"): [20.0, 20.0, 15.0],
    ("Formation", "leaders"): [-1, 0, 0],
    ("Formation", "graph"): "ring",
    ("Formation", "informed"): [0],
    ("Formation", "gain"): 0.2,
    ("Formation", "max_speed"): 1.0,
    ("radial", "radii"): [10.0, 20.0, 30.0],
    ("radial", "radius_centre"): 20.0,
    ("custom", "offsets"): [[0.0, -10.0, 0.0], [0.0, 0.0, 0.0], [0.0, 10.0, 0.0]],
}

#: What an absent (None) key means, where the schema leaves it to the builder.
_NONE_MEANS = {
    ("Formation", "leaders"): "required by leader_follower",
    ("Formation", "graph"): "required by consensus",
    ("Formation", "informed"): "default [0]",
    ("Formation", "gain"): "default 0.2",
    ("Formation", "max_speed"): "default 1.0",
    ("Fleet", "low"): "required by uniform_box",
    ("Fleet", "high"): "required by uniform_box",
    ("Vehicle", "alpha_hat0"): "default initial_estimate_scale * true alpha",
    ("radial", "radius_centre"): "default the mean of radii",
}

_NONE_MEANS.update({("VehicleParams", k): f"default [model].{k}" for k in schema.VehicleParams.model_fields})

#: Units and meaning of the geometry parameters (the geometry functions' docstrings say so in prose).
_GEOMETRY_PARAMS = {
    "spacing": "distance between neighbouring vehicles, m (> 0)",
    "angle": "half-angle of the V from the backward track axis, rad, in (0, pi)",
    "radius": "radius of the ring, m (> 0)",
    "radii": "one radius per vehicle (sets the vehicle count), m, each > 0 and distinct",
    "radius_centre": "radius of the centre path's circle, m (> 0)",
    "outward": "+1 or -1: the cross-track sign that points away from the circle's centre",
    "offsets": "one [along, cross, down] per vehicle (sets the vehicle count), m, path frame",
}

_COLUMN = 40  # where trailing comments start
_WIDTH = 110  # longest line before a comment moves above its key


# -- formatting -----------------------------------------------------------------------


def _toml(value) -> str:
    """``value`` as an inline TOML value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        import tomli_w

        return tomli_w.dumps({"k": value})[len("k = ") :].rstrip("\n")
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _plain(text: str) -> str:
    """A docstring fragment as one plain line (no reST roles or quotes, no line breaks)."""
    text = re.sub(r":\w+:`([^`]*)`", r"\1", text).replace("``", "").replace(" (module docstring)", "")
    return " ".join(text.split())


def _first_sentence(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    return _plain(doc.split("\n\n")[0])


def _key_line(key: str, value, comment: str, *, active: bool) -> list[str]:
    """``key = value  # comment``; commented out unless ``active``; long comments go above."""
    assign = ("" if active else "# ") + f"{key} = {_toml(value)}"
    line = f"{assign:<{_COLUMN}}# {comment}"
    if len(line) <= _WIDTH and len(assign) < _COLUMN - 1:
        return [line]
    return [f"# {w}" for w in textwrap.wrap(comment, _WIDTH - 2)] + [assign]


def _field_default(field):
    """A pydantic field's default (factories called); ``PydanticUndefined`` if required."""
    if field.default_factory is not None:
        return field.default_factory()
    return field.default


def _dump(value):
    return value.model_dump() if isinstance(value, pydantic.BaseModel) else value


def _choices(annotation) -> list[str]:
    """The allowed values of a ``Literal`` annotation (also inside unions)."""
    if typing.get_origin(annotation) is typing.Literal:
        return [str(a) for a in typing.get_args(annotation)]
    out = []
    for arg in typing.get_args(annotation):
        out += _choices(arg)
    return out


def _model_of(annotation):
    """The pydantic model inside ``annotation`` (``X``, ``X | None``, ``list[X] | None``), or None."""
    for cand in (annotation, *typing.get_args(annotation)):
        for inner in (cand, *typing.get_args(cand)):
            if isinstance(inner, type) and issubclass(inner, pydantic.BaseModel):
                return inner
    return None


def _describe(model, key: str, field) -> str:
    desc = field.description
    if desc is None and model is schema.VehicleParams and key in schema.ModelParams.model_fields:
        desc = f"override of [model].{key}: {schema.ModelParams.model_fields[key].description}"
    desc = desc or key
    missing = [c for c in _choices(field.annotation) if c not in desc]
    if missing:
        desc += f"; one of {', '.join(_choices(field.annotation))}"
    return desc


def _fields(model, values: dict, *, skip=(), comment_all=False) -> list[str]:
    """One line per field of ``model``: active with ``values[key]`` (or the default), or
    commented out (keys without a value, or everything when ``comment_all``)."""
    lines = []
    for key, field in model.model_fields.items():
        if key in skip:
            continue
        default = _field_default(field)
        desc = _describe(model, key, field)
        if default is PydanticUndefined:
            note = "required"
        elif default is None:
            note = _NONE_MEANS.get((model.__name__, key), "default: not set")
        else:
            note = f"default {_toml(_dump(default))}"
        if "default" in desc and default is None:
            note = ""
        value = values.get(key, default)
        value = _dump(value)
        active = not comment_all
        if value is None or value is PydanticUndefined:
            value = _EXAMPLES.get((model.__name__, key))
            active = False
            if value is None:
                lines.append(f"# {key} = ...{'':<{_COLUMN - len(key) - 8}}# {desc}" + (f" ({note})" if note else ""))
                continue
        lines += _key_line(key, value, f"{desc} ({note})" if note else desc, active=active)
    return lines


def _section_header(key: str, model, *, array=False, commented=False) -> list[str]:
    header = ("# " if commented else "") + (f"[[{key}]]" if array else f"[{key}]")
    desc = schema.Scenario.model_fields[key].description if key in schema.Scenario.model_fields else None
    if desc:
        header = f"{header:<{_COLUMN}}# {desc}"
    return ["", f"# {_first_sentence(model)}", header]


# -- paths, geometries, strategies -----------------------------------------------------------


def _attribute_docs(cls) -> dict:
    """``{name: text}`` from the ``Attributes:`` section of a class docstring."""
    doc = inspect.getdoc(cls) or ""
    if "Attributes:" not in doc:
        return {}
    out, key = {}, None
    for line in doc.split("Attributes:", 1)[1].splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        head, sep, rest = stripped.partition(":")
        if sep and head.isidentifier() and line.startswith("    ") and not line.startswith("     "):
            key = head
            out[key] = rest.strip()
        elif key is not None:
            out[key] += " " + stripped
    return {k: _plain(v).rstrip(".") for k, v in out.items()}


def _path_docs(cls) -> dict:
    """Attribute docs of a path class; a parameter it does not document (a helix's radius,
    say) takes the text of the first path class that does."""
    docs = {}
    for other in PATHS.values():
        for k, v in _attribute_docs(other).items():
            docs.setdefault(k, v)
    return {**docs, **_attribute_docs(cls)}


def _path_params(cls, values: dict, *, active: bool) -> list[str]:
    docs = _path_docs(cls)
    lines = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        default = f.default
        value = values.get(f.name, default)
        desc = docs.get(f.name, "see shoal.paths")
        lines += _key_line(f.name, value, f"{desc} (default {_toml(default)})", active=active)
    return lines


def _path_section(values: dict) -> list[str]:
    chosen = values["type"]
    lines = _section_header("path", schema.Path)
    lines.append("# The formation centre's path: `type` and that type's parameters (SI units; NED, z down).")
    lines += _fields(schema.Path, values)
    lines += _path_params(PATHS[chosen], values, active=True)
    lines.append("# Other path types (set `type` and use only that type's parameters):")
    for name, cls in PATHS.items():
        if name == chosen:
            continue
        lines += ["#", f"# --- type = {_toml(name)}: {_first_sentence(cls)}"]
        lines.append(f"# type = {_toml(name)}")
        lines += _path_params(cls, {}, active=False)
    return lines


def _geometry_params(name: str, values: dict, *, active: bool) -> list[str]:
    lines = []
    for p in inspect.signature(GEOMETRIES[name]).parameters.values():
        if p.name == "n":
            continue
        desc = _GEOMETRY_PARAMS.get(p.name, "see shoal.formation.geometry")
        if p.default is inspect.Parameter.empty:
            note, value = "required", _EXAMPLES.get((name, p.name))
        elif p.default is None:
            note, value = _NONE_MEANS.get((name, p.name), "default: not set"), _EXAMPLES.get((name, p.name))
        else:
            note, value = f"default {_toml(p.default)}", p.default
        value = values.get(p.name, value)
        if value is None:
            lines.append(f"# {p.name} = ...{'':<{_COLUMN - len(p.name) - 8}}# {desc} ({note})")
            continue
        comment = f"{desc} ({note}; pi/4 = 45 deg)" if p.name == "angle" else f"{desc} ({note})"
        lines += _key_line(p.name, value, comment, active=active)
    return lines


def _formation_section(values: dict) -> list[str]:
    strategy_keys = set().union(*schema._STRATEGY_KEYS.values())
    lines = _section_header("formation", schema.Formation)
    lines.append("# Offsets are in the path frame: along (forward), cross (to starboard), down; m.")
    lines += _fields(schema.Formation, values, skip=strategy_keys)
    lines.append("# Strategies and the keys each one uses (a key of another strategy is an error):")
    for name, cls in STRATEGIES.items():
        keys = [k for k in schema.Formation.model_fields if k in schema._STRATEGY_KEYS.get(name, ())]
        lines += ["#", f"# --- strategy = {_toml(name)}: {_first_sentence(cls)}"]
        if not keys:
            lines.append("#     (no keys of its own)")
        sub = {k: schema.Formation.model_fields[k] for k in keys}
        for key, field in sub.items():
            desc = field.description or key
            if "default" not in desc:
                desc += f" ({_NONE_MEANS.get(('Formation', key), 'default: not set')})"
            lines += _key_line(key, _EXAMPLES[("Formation", key)], desc, active=False)
    chosen = values["geometry"]
    lines += ["#", f"# Parameters of geometry {_toml(chosen)} (extra keys of [formation]):"]
    lines += _geometry_params(chosen, values, active=True)
    lines.append("# Other geometries (set `geometry` and use only that geometry's parameters):")
    for name in GEOMETRIES:
        if name == chosen:
            continue
        lines += ["#", f"# --- geometry = {_toml(name)}: {_first_sentence(GEOMETRIES[name])}"]
        lines.append(f"# geometry = {_toml(name)}")
        params = _geometry_params(name, {}, active=False)
        lines += params or ["#     (no parameters)"]
    return lines


# -- vehicles ----------------------------------------------------------------------------


def _reference_poses() -> list[list[float]]:
    """The active run's reference poses at t = 0 plus the fleet offset (for the [[vehicles]] example)."""
    path = PATHS[_RUN["path"]["type"]](**{k: v for k, v in _RUN["path"].items() if k != "type"})
    start, heading = path.position(0.0).tolist(), float(getattr(path, "heading", 0.0))
    offsets = make_offsets(_RUN["formation"]["geometry"], _RUN["fleet"]["count"])
    c, s = math.cos(heading), math.sin(heading)
    dx = _RUN["fleet"]["offset"]
    poses = []
    for along, cross, down in offsets.tolist():
        p = [
            start[0] + along * c - cross * s + dx[0],
            start[1] + along * s + cross * c + dx[1],
            start[2] + down + dx[2],
        ]
        poses.append([round(v, 6) + 0.0 for v in p] + [0.0, 0.0, heading])
    return poses


def _vehicles_section() -> list[str]:
    model = schema.ModelParams()
    scale = _field_default(schema.Controller.model_fields["initial_estimate_scale"])
    from shoal.vehicles import get_model

    m = get_model(model.name)
    true_alpha = m.true_alpha(m.Params(**model.model_dump(exclude={"name"})))
    alpha = [round(scale * float(a), 6) for a in true_alpha]
    lines = _section_header("vehicles", schema.Vehicle, array=True, commented=True)
    lines.append("# Instead of [fleet]: one [[vehicles]] table per vehicle (comment out [fleet] above).")
    lines.append(f"# alpha's order: {', '.join(m.param_names)}.")
    poses = _reference_poses()
    first = {"name": f"{_RUN['fleet'].get('name_prefix', 'AUV')}1", "eta0": poses[0], "alpha_hat0": alpha}
    lines += _fields(schema.Vehicle, first, skip=("params",), comment_all=True)
    params_doc = schema.Vehicle.model_fields["params"].description or _first_sentence(schema.VehicleParams)
    lines.append(f"# [vehicles.params]{'':<{_COLUMN - 19}}# {params_doc}, per vehicle (default: none)")
    lines += _fields(schema.VehicleParams, model.model_dump(), comment_all=True)
    for i, pose in enumerate(poses[1:], start=2):
        lines += ["#", "# [[vehicles]]"]
        lines += _key_line("name", f"AUV{i}", "unique name (required)", active=False)
        lines += _key_line("eta0", pose, "initial pose x, y, z (m), phi, theta, psi (rad) (required)", active=False)
    return lines


# -- the template ----------------------------------------------------------------------------


def template_toml(name: str) -> str:
    """A complete, commented scenario named ``name`` documenting every key, unit and default.

    The active lines are a valid scenario (``shoal validate`` accepts it and ``shoal run``
    simulates it); the commented lines show every other key and alternative.
    """
    if not isinstance(name, str) or not name.strip():
        raise ScenarioError(f"scenario name: expected a non-empty name, got {name!r}")
    top = {"name": name, **_RUN}
    lines = [
        f"# {name}: a Shoal scenario (formation of AUVs), written by `shoal new`.",
        "# Every key Shoal accepts is listed with its unit and default. The active lines are a small",
        "# valid run; commented lines (`# key = value`) show the defaults and the alternatives.",
        "# Check it:  shoal validate FILE",
        "# Run it:    shoal run FILE --out DIR",
        "# Units are SI (m, s, rad, kg, N); positions are NED: x north, y east, z down (depth).",
        "# Unknown keys are errors. Give either [fleet] or [[vehicles]], not both.",
        "",
    ]
    sections = {}
    for key, field in schema.Scenario.model_fields.items():
        model = _model_of(field.annotation)
        if model is None:
            lines += _fields(schema.Scenario, top, skip=[k for k in schema.Scenario.model_fields if k != key])
        else:
            sections[key] = model
    for key, model in sections.items():
        values = top.get(key, {})
        if key == "path":
            lines += _path_section(values)
        elif key == "formation":
            lines += _formation_section(values)
        elif key == "vehicles":
            lines += _vehicles_section()
        else:
            if key == "fleet":
                lines += ["", "# ---- The vehicles: [fleet] (a generated fleet) or [[vehicles]] (below), not both."]
            lines += _section_header(key, model)
            body = _fields(model, values)
            lines += body or ["# (no keys yet)"]
    return "\n".join(lines) + "\n"


__all__ = ["template_toml"]
