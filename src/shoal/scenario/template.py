"""The scenario template of ``shoal new NAME`` and the README's key reference, from one walk.

:func:`schema_tables` walks the scenario schema (:func:`shoal.scenario.schema.scenario_model`)
and the component registries and returns every table of a scenario file with every key it
takes: its meaning and unit (the field's ``description``), its default (the field's default
or default factory), and, for a key without a default, an example value. A discriminated
table (``[model]``, ``[controller]``, ``[path]``, ``[environment]``, ``[formation]``; see
:data:`shoal.scenario.schema.TAG_KEYS`) lists one alternative per registered component, so a
component registered later (a plugin's path, say) appears with no edit here.

Two renderers read that walk:

* :func:`template_toml`: a TOML scenario whose active (uncommented) lines are a small valid
  run (3 AUVs line abreast on a straight line, virtual structure, RK4) and whose comments
  document every other key and alternative. Each alternative of a discriminated table is one
  block that starts with a ``# --- KEY = "NAME": summary`` line; uncommenting a block's
  ``# key = value`` lines in place of the active block of the same table gives a valid table.
* :func:`key_reference_markdown`: the same keys as Markdown tables, for the README.

Units and defaults are never written here: they come from the configs. The only hand-kept
data are the small run (:data:`_RUN`) and example values of keys that have no default
(a field's own ``examples``, else :data:`_EXAMPLES`).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
import textwrap
import types
import typing
from typing import Any

import pydantic
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from shoal.errors import ScenarioError
from shoal.registry import Registry
from shoal.scenario import schema
from shoal.scenario.build import build
from shoal.scenario.loader import validate
from shoal.sim.solvers import SOLVERS

#: The small run the active lines describe (every key not listed takes its default).
_RUN = {
    "description": "3 AUVs line abreast on a straight line, virtual structure (template: edit me)",
    "simulation": {"duration": 60.0, "dt": 0.02, "solver": "rk4"},
    # Gamma: five times the paper's adaptation gains (the default), so that the adaptation takes
    # out the tracking error the half-size initial estimates leave and the formation settles
    # (every error within 0.05 m) at about 12 s of the 60 s run; under the paper's gains the
    # error decays at about 0.025 /s and is still 0.09 m at 60 s.
    "controller": {
        "K_D": [200.0, 200.0, 200.0, 50.0],
        "Lambda": [0.5, 0.5, 0.5, 1.0],
        "Gamma": [1000.0, 50.0, 100.0, 0.0, 0.0, 0.0, 50.0, 50.0],
    },
    "path": {"type": "line"},
    "formation": {"strategy": "virtual_structure", "geometry": "line_abreast"},
    "fleet": {"count": 3, "initial": "on_reference", "offset": [-2.0, 1.5, 0.5]},
}

#: Example values of keys without a default, by (table, alternative or None, key). Each fits
#: the run above (three vehicles), so an uncommented block validates. A key missing here gets
#: a placeholder of its type (:func:`_placeholder`).
_EXAMPLES = {
    ("formation", "leader_follower", "leaders"): [-1, 0, 0],
    ("formation", "consensus", "graph"): "ring",
    ("formation", "radial", "radii"): [10.0, 20.0, 30.0],
    ("formation", "radial", "radius_centre"): 20.0,
    ("formation", "custom", "offsets"): [[0.0, -10.0, 0.0], [0.0, 0.0, 0.0], [0.0, 10.0, 0.0]],
    ("fleet", None, "count"): 3,
    ("fleet", None, "low"): [-20.0, -20.0, 5.0],
    ("fleet", None, "high"): [20.0, 20.0, 15.0],
    ("vehicles", None, "name"): "AUV1",
    ("vehicles", None, "eta0"): [0.0, 0.0, 10.0, 0.0, 0.0, 0.0],
}

#: Keys whose value names a registered component but whose type is a plain ``str``.
_NAMED = {("simulation", "solver"): SOLVERS}

_COLUMN = 40  # where trailing comments start
_WIDTH = 120  # longest line before a key's comment moves above it


# -- the walk ----------------------------------------------------------------------------------


class _Marker:
    """A default that is no value: :data:`REQUIRED` or :data:`UNSET`."""

    def __init__(self, label: str):
        self.label = label

    def __repr__(self) -> str:
        return self.label.upper().replace(" ", "_")


#: The default of a key that must be given.
REQUIRED = _Marker("required")
#: The default of an optional key that is absent unless given (``None`` in the schema).
UNSET = _Marker("not set")


@dataclasses.dataclass(frozen=True)
class KeyDoc:
    """One key of a table.

    Attributes:
        key: the key as written in a scenario file.
        meaning: what it is, with its unit (the field's description) and, where the
            description does not say, the values it allows.
        default: its default as a TOML-ready value (lists, not tuples), or
            :data:`REQUIRED` / :data:`UNSET`.
        example: a value to show where there is no default (``None`` where there is one).
        controllers: for a ``[[vehicles]]`` key a controller adds, the controllers that take it.
    """

    key: str
    meaning: str
    default: Any
    example: Any = None
    controllers: tuple[str, ...] = ()

    @property
    def shown(self):
        """The value to write for this key when nothing else is given: the default or the example."""
        return self.example if isinstance(self.default, _Marker) else self.default


@dataclasses.dataclass(frozen=True)
class Alternative:
    """One registered component of a discriminated table (``[path] type = "circle"``)."""

    name: str
    summary: str
    keys: tuple[KeyDoc, ...]


@dataclasses.dataclass(frozen=True)
class Choice:
    """A tag key of a discriminated table (``type``), its registry and its alternatives."""

    tag: KeyDoc
    registry: Registry
    alternatives: tuple[Alternative, ...]


@dataclasses.dataclass(frozen=True)
class TableDoc:
    """A table of a scenario file: ``name`` is ``""`` for the top-level keys.

    ``keys`` are taken whatever the alternative; each of ``choices`` picks one alternative
    whose keys join them (``[formation]`` has two: ``strategy`` and ``geometry``).
    """

    name: str
    summary: str
    keys: tuple[KeyDoc, ...]
    choices: tuple[Choice, ...] = ()
    array: bool = False


def _plain(text: str) -> str:
    """A docstring fragment as one plain line (no reST markup, no cross-reference asides)."""
    text = re.sub(r"\s*\(:\w+:`[^`]*`\)|\s*\(module docstring\)", "", text)
    text = re.sub(r":\w+:`~?([^`]*)`", r"\1", text).replace("``", "")
    return " ".join(text.split())


def _summary(obj) -> str:
    """The first paragraph of ``obj``'s docstring, as one plain line."""
    return _plain((inspect.getdoc(obj) or "").split("\n\n")[0])


def _plain_value(value):
    """A default as TOML-ready data: tuples become lists, models become tables."""
    if isinstance(value, pydantic.BaseModel):
        value = value.model_dump()
    if isinstance(value, (list, tuple)):
        return [_plain_value(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain_value(v) for k, v in value.items()}
    return value


def _literals(annotation) -> list:
    """The values of the ``Literal`` types inside ``annotation`` (unions and ``Annotated`` included)."""
    if typing.get_origin(annotation) is typing.Literal:
        return list(typing.get_args(annotation))
    return [v for arg in typing.get_args(annotation) for v in _literals(arg)]


def _min_length(metadata) -> int:
    """The ``min_length`` constraint among ``Annotated`` metadata (FieldInfo or annotated-types), or 0."""
    for item in metadata:
        if isinstance(item, FieldInfo):
            found = _min_length(item.metadata)
            if found:
                return found
        elif getattr(item, "min_length", None):
            return int(item.min_length)
    return 0


def _placeholder(annotation, min_length: int = 0):
    """A value of type ``annotation``, for a key that has neither a default nor an example.

    Best effort: it has the right type and, for a list, its minimum length.
    """
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return _placeholder(args[0], _min_length(annotation.__metadata__))
    if origin is typing.Literal:
        return args[0]
    if origin in (typing.Union, types.UnionType):
        return _placeholder(next(a for a in args if a is not type(None)))
    if origin in (list, tuple):
        if origin is tuple and args and args[-1] is not Ellipsis:
            return [_placeholder(a) for a in args]
        return [_placeholder(args[0]) if args else 0.0] * max(1, min_length)
    if origin is dict or annotation is dict:
        return {}
    if annotation is bool:
        return False
    if annotation is int:
        return 1
    if annotation is str:
        return "..."
    return 1.0


def _meaning(field, names: list | None = None) -> str:
    """The field's description, plus the allowed values where it does not name them all."""
    desc = " ".join((field.description or "").split())
    choices = [str(v) for v in (names if names is not None else _literals(field.annotation))]
    if choices and not all(c in desc for c in choices):
        desc = f"{desc}; one of {', '.join(choices)}" if desc else f"one of {', '.join(choices)}"
    return desc or "(no description)"


def _key_doc(table: str, alternative: str | None, key: str, field, **extra) -> KeyDoc:
    """The :class:`KeyDoc` of pydantic field ``key`` of ``table`` (in ``alternative``)."""
    default = field.get_default(call_default_factory=True)
    if default is PydanticUndefined:
        default = REQUIRED
    elif default is None:
        default = UNSET
    else:
        default = _plain_value(default)
    example = None
    if isinstance(default, _Marker):
        example = field.examples[0] if field.examples else _EXAMPLES.get((table, alternative, key))
        if example is None:
            example = _placeholder(field.annotation, _min_length(field.metadata))
    names = _NAMED.get((table, key))
    return KeyDoc(key, _meaning(field, names.names() if names else None), default, example, **extra)


def _config_of(component) -> type[pydantic.BaseModel]:
    """A registered component's config: the class itself (paths, geometries) or its ``Config``."""
    if isinstance(component, type) and issubclass(component, pydantic.BaseModel):
        return component
    return component.Config


def _common_base(configs: list[type]) -> type[pydantic.BaseModel] | None:
    """The nearest pydantic base class of all ``configs`` that is not one of them."""
    for base in configs[0].__mro__:
        if base in configs or not (isinstance(base, type) and issubclass(base, pydantic.BaseModel)):
            continue
        if all(issubclass(c, base) for c in configs):
            return base
    return None


def _same_field(a, b) -> bool:
    """Whether two pydantic fields declare the same key (a subclass did not redefine it)."""
    return all(getattr(a, n) == getattr(b, n) for n in ("annotation", "default", "default_factory", "description"))


def _discriminated(table: str, field) -> TableDoc:
    """A table of :data:`~shoal.scenario.schema.TAG_KEYS`: its common keys, then one choice per tag key."""
    default = field.get_default(call_default_factory=True)  # the table a scenario without it gets
    common: dict = {}
    choices = []
    for tag_key, reg in schema.TAG_KEYS[table]:
        configs = {name: _config_of(c) for name, c in reg.items()}
        base = _common_base(list(configs.values()))
        shared = {k: f for k, f in (base.model_fields.items() if base else ()) if k != tag_key}
        for key, f in shared.items():
            common.setdefault(key, _key_doc(table, None, key, f))
        alternatives = []
        for name, config in configs.items():
            keys = tuple(
                _key_doc(table, name, key, f)
                for key, f in config.model_fields.items()
                if key != tag_key and not (key in shared and _same_field(f, shared[key]))
            )
            alternatives.append(Alternative(name, _summary(reg.get(name)), keys))
        names = reg.names()
        tag = KeyDoc(tag_key, f"{reg.role}: one of {', '.join(names)}", getattr(default, tag_key))
        choices.append(Choice(tag, reg, tuple(alternatives)))
    roles = " and the ".join(c.registry.role for c in choices)
    tags = " and ".join(f"`{c.tag.key}`" for c in choices)
    return TableDoc(table, f"The {roles}, chosen by {tags}.", tuple(common.values()), tuple(choices))


def _model_of(annotation) -> type[pydantic.BaseModel] | None:
    """The pydantic model inside ``annotation`` (``X``, ``X | None``, ``list[X] | None``), or None."""
    if isinstance(annotation, type) and issubclass(annotation, pydantic.BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_of(arg)
        if found is not None:
            return found
    return None


def _is_array(annotation) -> bool:
    """Whether ``annotation`` holds a list of tables (``[[vehicles]]``)."""
    if typing.get_origin(annotation) is list:
        return _model_of(annotation) is not None
    return any(_is_array(a) for a in typing.get_args(annotation))


def _vehicle_controllers() -> dict:
    """``{key: (controller, ...)}`` of the per-vehicle keys the controllers add."""
    out: dict = {}
    for name, ctrl in schema.CONTROLLERS.items():
        for key in ctrl.vehicle_keys:
            out[key] = (*out.get(key, ()), name)
    return out


def schema_tables() -> list[TableDoc]:
    """Every table of a scenario file (top-level keys first), with every key, from the schema."""
    scenario = schema.scenario_model()
    top, tables = [], []
    per_controller = _vehicle_controllers()
    for name, field in scenario.model_fields.items():
        model = _model_of(field.annotation)
        if name in schema.TAG_KEYS:
            tables.append(_discriminated(name, field))
        elif model is None:
            top.append(_key_doc("", None, name, field))
        else:
            keys = tuple(
                _key_doc(name, None, k, f, controllers=per_controller.get(k, ())) for k, f in model.model_fields.items()
            )
            # "[simulation]: how long ..." -> "How long ..." (the table's name is in its heading).
            summary = re.sub(r"^\[+[\w.]+\]+:\s*", "", field.description or _summary(model))
            summary = summary[:1].upper() + summary[1:]
            tables.append(TableDoc(name, summary, keys, array=_is_array(field.annotation)))
    return [TableDoc("", "Keys outside any table, at the top of the file.", tuple(top)), *tables]


# -- the TOML template -------------------------------------------------------------------------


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
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }" if value else "{}"
    raise TypeError(f"cannot write {value!r} as TOML")


def _note(doc: KeyDoc) -> str:
    """``(default X)``, ``(required)`` or ``(optional, not set by default)``, after the meaning."""
    if doc.default is REQUIRED:
        return f"{doc.meaning} (required)"
    if doc.default is UNSET:  # the description may say what its absence means
        return f"{doc.meaning} (optional{'' if 'default' in doc.meaning else ', not set by default'})"
    return f"{doc.meaning} (default {_toml(doc.default)})"


def _line(key: str, value, comment: str, *, active: bool) -> list[str]:
    """``key = value  # comment``, commented out unless ``active``; a long comment goes above."""
    assign = ("" if active else "# ") + f"{key} = {_toml(value)}"
    line = f"{assign:<{_COLUMN}}# {comment}"
    if len(line) <= _WIDTH and len(assign) < _COLUMN - 1:
        return [line]
    return [f"# {w}" for w in textwrap.wrap(comment, _WIDTH - 2)] + [assign]


def _key_lines(doc: KeyDoc, values: dict, *, active: bool) -> list[str]:
    """The line of one key: the run's value, else its default, else its example (commented)."""
    if doc.key in values:
        return _line(doc.key, values[doc.key], _note(doc), active=active)
    return _line(doc.key, doc.shown, _note(doc), active=active and not isinstance(doc.default, _Marker))


def _header(table: TableDoc, *, commented: bool = False) -> list[str]:
    """A blank line, the table's summary and its header line (commented out if ``commented``)."""
    name = f"[[{table.name}]]" if table.array else f"[{table.name}]"
    return ["", f"# {name}: {table.summary}", ("# " if commented else "") + name]


def _choice_lines(choice: Choice, values: dict) -> list[str]:
    """One block per alternative: this run's active, the others commented out."""
    tag = choice.tag.key
    active_name = values.get(tag, choice.tag.default)
    intro = (
        f"`{tag}` picks the {choice.tag.meaning} (default {_toml(choice.tag.default)}). One block below per "
        f"{choice.registry.role}; to change it, comment out the active block and uncomment another (only the "
        "chosen block's keys are allowed)."
    )
    lines = ["#", *(f"# {w}" for w in textwrap.wrap(intro, _WIDTH - 2))]
    for alt in choice.alternatives:
        active = alt.name == active_name
        lines += ["#", f"# --- {tag} = {_toml(alt.name)}{' (this run)' if active else ''}: {alt.summary}"]
        lines.append(("" if active else "# ") + f"{tag} = {_toml(alt.name)}")
        for doc in alt.keys:
            lines += _key_lines(doc, values if active else {}, active=active)
        if not alt.keys:
            lines.append(f"#     ({tag} {alt.name} has no keys of its own)")
    return lines


def _initial_value(x0: dict, key: str):
    """Vehicle 0's entry of the controller's state at t = 0 that per-vehicle ``key`` sets, or None.

    By the controllers' convention a key ``alpha_hat0`` sets the state entry ``alpha_hat``.
    """
    state = x0.get("controller")
    entry = state.get(key.removesuffix("0")) if isinstance(state, dict) else None
    return None if entry is None else [round(float(v), 9) for v in entry[0].tolist()]


def _vehicle_lines(table: TableDoc, run_doc: dict, model_keys: dict) -> list[str]:
    """``[[vehicles]]`` examples, commented out, that start where the run's ``[fleet]`` does."""
    scenario = validate(run_doc, "template")
    x0 = build(scenario).x0
    poses = [[round(float(v), 9) + 0.0 for v in row] for row in x0["eta"].tolist()]
    controller = scenario.controller.name
    model_values = scenario.model.model_dump()
    lines = _header(table, commented=True)[:-1]
    lines.append("# Instead of [fleet]: one [[vehicles]] table per vehicle. Comment out [fleet] and uncomment these")
    lines.append("# (they start where the [fleet] above starts).")
    for i, (name, pose) in enumerate(zip(scenario.vehicle_names, poses, strict=True)):
        lines += ["#"] * bool(i) + [f"# [[{table.name}]]"]
        values = {"name": name, "eta0": pose}
        for doc in table.keys:
            if doc.key == "params":
                continue  # a sub-table, below
            if doc.controllers:  # a controller's per-vehicle key: shown on the first vehicle
                if i:
                    continue
                if controller not in doc.controllers:
                    lines.append(f"#   with controller {', '.join(doc.controllers)} only: {doc.key}: {doc.meaning}")
                    continue
                initial = _initial_value(x0, doc.key)
                if initial is not None:
                    values[doc.key] = initial
            lines += _key_lines(doc, values, active=False)
        if i == 0:
            params = next(d for d in table.keys if d.key == "params")
            lines += [f"# {w}" for w in textwrap.wrap(_note(params), _WIDTH - 2)] + [f"# [{table.name}.params]"]
            for key, doc in model_keys.items():
                comment = f"override of [model].{key}: {doc.meaning} (default [model]'s)"
                lines += _line(key, model_values[key], comment, active=False)
    return lines


def _active_keys(table: TableDoc, values: dict) -> dict:
    """``{key: KeyDoc}`` of ``table`` with the alternatives ``values`` picks (their tag keys excluded)."""
    keys = {d.key: d for d in table.keys}
    for choice in table.choices:
        active = values.get(choice.tag.key, choice.tag.default)
        keys.update({d.key: d for alt in choice.alternatives if alt.name == active for d in alt.keys})
    return keys


def template_toml(name: str) -> str:
    """A complete, commented scenario named ``name`` documenting every key, unit and default.

    The active lines are a valid scenario (``shoal validate`` accepts it and ``shoal run``
    simulates it); the commented lines show every other key and every registered alternative.
    """
    if not isinstance(name, str) or not name.strip():
        raise ScenarioError(f"scenario name: expected a non-empty name, got {name!r}")
    run = {"name": name, **_RUN}
    lines = [
        f"# {name}: a Shoal scenario (formation of AUVs), written by `shoal new`.",
        "# Every key Shoal accepts is listed with its unit and default. The active lines are a small",
        "# valid run; commented lines (`# key = value`) show the other keys and the alternatives.",
        "# Check it:  shoal validate FILE",
        "# Run it:    shoal run FILE --out DIR",
        "# Units are SI (m, s, rad, kg, N); positions are NED: x north, y east, z down (depth).",
        "# Unknown keys are errors. Give either [fleet] or [[vehicles]], not both.",
        "",
    ]
    tables = schema_tables()
    for table in tables:
        values = run if table.name == "" else run.get(table.name, {})
        if table.array:
            model = next(t for t in tables if t.name == "model")
            lines += _vehicle_lines(table, run, _active_keys(model, run.get("model", {})))
            continue
        if table.name:
            lines += _header(table)
        for doc in table.keys:
            lines += _key_lines(doc, values, active=True)
        for choice in table.choices:
            lines += _choice_lines(choice, values)
        if not table.keys and not table.choices:
            lines.append(f"#     ([{table.name}] has no keys yet)")
    return "\n".join(lines) + "\n"


# -- the Markdown reference --------------------------------------------------------------------


def _cell(text: str) -> str:
    """``text`` for a Markdown table cell (a ``|`` would end the cell)."""
    return text.replace("|", "\\|")


def _md_default(doc: KeyDoc) -> str:
    """The default column: the value, "required" with an example, or "not set"."""
    if doc.default is REQUIRED:
        return f"required (e.g. `{_cell(_toml(doc.example))}`)"
    if doc.default is UNSET:
        return "not set"
    return f"`{_cell(_toml(doc.default))}`"


def _md_table(keys) -> list[str]:
    """A Markdown table of ``keys`` (:class:`KeyDoc`): key, unit / meaning, default."""
    rows = ["| key | unit / meaning | default |", "| --- | --- | --- |"]
    rows += [f"| `{d.key}` | {_cell(d.meaning)} | {_md_default(d)} |" for d in keys]
    return rows


def key_reference_markdown(heading_level: int = 3) -> str:
    """A Markdown reference of every table and key of a scenario file (key, unit / meaning, default).

    Generated from :func:`schema_tables`, like the template; ``heading_level`` is the level of
    each table's heading (``###``), its alternatives' headings one below.
    """
    h = "#" * heading_level
    out = []
    for table in schema_tables():
        title = "Top-level keys" if not table.name else f"`[[{table.name}]]`" if table.array else f"`[{table.name}]`"
        out += [f"{h} {title}", "", _cell(table.summary), ""]
        keys = [*table.keys, *(choice.tag for choice in table.choices)]
        if keys:
            out += [*_md_table(keys), ""]
        for choice in table.choices:
            for alt in choice.alternatives:
                out += [f"{h}# `{choice.tag.key} = {_toml(alt.name)}`", "", _cell(alt.summary), ""]
                out += [*_md_table(alt.keys), ""] if alt.keys else ["No keys of its own.", ""]
        if not table.keys and not table.choices:
            out += ["No keys yet.", ""]
    return "\n".join(out).rstrip("\n") + "\n"


__all__ = [
    "REQUIRED",
    "UNSET",
    "Alternative",
    "Choice",
    "KeyDoc",
    "TableDoc",
    "key_reference_markdown",
    "schema_tables",
    "template_toml",
]
