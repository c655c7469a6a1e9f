"""Load, validate, override and write scenarios. Every failure is one :class:`ScenarioError` line."""

from __future__ import annotations

import tomllib
import typing
from importlib import resources
from pathlib import Path

import pydantic

from shoal.errors import ScenarioError, did_you_mean
from shoal.scenario.schema import Scenario

BUILTIN_PACKAGE = "shoal.scenario.builtin"


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with Shoal."""
    files = resources.files(BUILTIN_PACKAGE).iterdir()
    return sorted(p.name[: -len(".toml")] for p in files if p.name.endswith(".toml"))


_UNION_TAGS = {"str", "int", "float", "bool", "list", "dict", "none"}


def _is_union_tag(part) -> bool:
    """pydantic's names for the branches of a union (``literal['a','b']``, ``str``): not keys."""
    return isinstance(part, str) and ("[" in part or part in _UNION_TAGS or part.startswith("function-"))


def _loc_str(loc) -> str:
    out = ""
    for part in loc:
        if _is_union_tag(part):
            continue
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _model_at(loc):
    """The pydantic model class that holds the key at ``loc`` (for 'did you mean')."""
    model = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        ann = field.annotation
        for cand in (ann, *typing.get_args(ann)):
            for inner in (cand, *typing.get_args(cand)):
                if isinstance(inner, type) and issubclass(inner, pydantic.BaseModel):
                    model = inner
                    break
            else:
                continue
            break
        else:
            return None
    return model


def _format_error(err: dict) -> str:
    loc = tuple(err.get("loc", ()))
    where = _loc_str(loc)
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        model = _model_at(loc)
        allowed = list(model.model_fields) if model else []
        if not allowed:
            return f"{where}: unknown key; [{'.'.join(str(p) for p in loc[:-1])}] takes no keys yet"
        hint = did_you_mean(loc[-1], allowed) if loc else ""
        return f"{where}: unknown key{hint}; allowed keys here: {', '.join(allowed)}"
    if kind == "missing":
        return f"{where}: required key is missing"
    msg = err.get("msg", "invalid value")
    msg = msg.removeprefix("Value error, ")
    got = err.get("input")
    if kind.startswith("literal_error") and loc:
        expected = err.get("ctx", {}).get("expected", "")
        choices = [c.strip().strip("'") for c in expected.replace(" or ", ",").split(",") if c.strip()]
        return f"{where}: {got!r} is not allowed{did_you_mean(got, choices)}; expected {expected}"
    if kind == "value_error" and (where == "(top level)" or msg.startswith((where + ".", where + ":"))):
        return msg
    if isinstance(got, dict) or where == "(top level)" or kind == "value_error":
        return f"{where}: {msg}"
    return f"{where}: {msg} (got {got!r})"


def validate(document: dict, source: str = "scenario") -> Scenario:
    """Validate a parsed document; raise :class:`ScenarioError` naming ``source`` and the key path."""
    if not isinstance(document, dict):
        raise ScenarioError(f"{source}: a scenario must be a table of keys, got {type(document).__name__}")
    try:
        return Scenario.model_validate(document)
    except pydantic.ValidationError as exc:
        # Unknown (often misspelled) keys explain the other errors, so they come first.
        errors = sorted(exc.errors(), key=lambda e: e.get("type") != "extra_forbidden")
        more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        message = f"{source}: {_format_error(errors[0])}{more}"
        # One line, whatever the document holds (a key or value with a newline in it).
        raise ScenarioError(message.replace("\r", "\\r").replace("\n", "\\n")) from None


def parse_toml(text: str, source: str) -> dict:
    """Parse TOML text; a syntax error becomes a one-line :class:`ScenarioError`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None


def load(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path."""
    text, source = read_source(name_or_path)
    return validate(parse_toml(text, source), source)


def read_source(name_or_path: str | Path) -> tuple[str, str]:
    """Return ``(toml_text, source_label)`` for a built-in name or a file path."""
    s = str(name_or_path)
    path = Path(s)
    looks_like_file = s.endswith(".toml") or "/" in s or path.exists()
    if not looks_like_file:
        names = builtin_names()
        if s not in names:
            raise ScenarioError(
                f"unknown scenario '{s}'{did_you_mean(s, names)}; built-in scenarios: {', '.join(names)} "
                "(or give the path of a .toml file)"
            )
        return resources.files(BUILTIN_PACKAGE).joinpath(f"{s}.toml").read_text(encoding="utf-8"), f"built-in '{s}'"
    if not path.exists():
        raise ScenarioError(f"{s}: no such file")
    if path.is_dir():
        raise ScenarioError(f"{s}: is a folder, not a scenario file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{s}: cannot be read ({exc.__class__.__name__}: {exc})") from None
    return text, s


def with_overrides(scenario: Scenario, *, duration: float | None = None, dt: float | None = None) -> Scenario:
    """A copy of ``scenario`` with simulation overrides, validated like the file itself."""
    doc = scenario.model_dump(mode="python")
    if duration is not None:
        doc["simulation"]["duration"] = duration
    if dt is not None:
        doc["simulation"]["dt"] = dt
    return validate(doc, "command-line overrides")


def to_toml(scenario: Scenario) -> str:
    """The fully resolved scenario (every default written out) as TOML text."""
    import tomli_w

    doc = scenario.model_dump(mode="python", exclude_none=True)
    header = (
        "# Resolved Shoal scenario: every key, defaults included. `shoal run` on this file\n"
        "# reproduces the run that wrote it.\n"
    )
    return header + tomli_w.dumps(doc)
