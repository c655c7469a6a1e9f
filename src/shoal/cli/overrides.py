"""Loading a scenario with the command line's overrides: ``--duration``, ``--dt`` and ``--set KEY=VALUE``.

``--set`` takes a sweep's key path (table keys and list indices joined by dots: ``controller.K_D``,
``simulation.duration``, ``vehicles.0.eta0.2``) and a TOML value, and changes the scenario's
document (every default written out, as a sweep's base) before it is validated again, with the
sweep's own functions (:func:`shoal.sweep.spec.check_path`, :func:`shoal.sweep.spec.set_path`).
"""

from __future__ import annotations

import re
import tomllib

from shoal.errors import ScenarioError, one_line

#: How a ``--set`` value that is meant as a TOML array, table or string starts; one of these that is
#: not valid TOML is an error (a bare word that is not valid TOML is a string).
_TOML_STARTS = ("[", "{", '"', "'")
#: An example for the messages.
SET_EXAMPLE = "--set controller.K_D=[20,20,50,10]"
#: The help text of ``--set`` (``shoal run``, ``shoal compare``).
SET_HELP = (
    "Change one scenario key before validation (repeatable). KEY: a key path as in a sweep "
    "(controller.K_D, simulation.duration, vehicles.0.eta0.2); VALUE: TOML ([20,20,50,10], 1e-3, "
    '"tsit5", true; a bare word is a string), in the key\'s unit (SI: m, s, kg, N, rad; see '
    "`shoal new` or the README's key reference). E.g. --set simulation.duration=50."
)


def parse_value(text: str):
    """A ``--set`` value: TOML (``[1, 2]``, ``1e-3``, ``"tsit5"``, ``true``), or a bare word as a string.

    >>> parse_value("[20, 20, 50, 10]"), parse_value("1e-3"), parse_value("tsit5"), parse_value('"a b"')
    ([20, 20, 50, 10], 0.001, 'tsit5', 'a b')
    """
    text = text.strip()
    try:
        parsed = tomllib.loads(f"value = {text}\n")
    except tomllib.TOMLDecodeError as exc:
        if text.startswith(_TOML_STARTS):
            reason = re.sub(r"\s*\(at [^)]*\)$", "", str(exc))  # its line and column are of "value = ..."
            raise ScenarioError(
                one_line(
                    f'{text}: not a TOML value ({reason}); write a list as [1, 2], a string as "text" or as a bare word'
                )
            ) from None
        return text
    if set(parsed) != {"value"}:  # more than one value (a newline in it): the text as it is
        return text
    return parsed["value"]


def parse_set(option: str) -> tuple[str, object]:
    """``"controller.K_D=[20,20,50,10]"`` -> ``("controller.K_D", [20, 20, 50, 10])``."""
    key, sep, text = option.partition("=")
    if not sep:
        raise ScenarioError(
            one_line(
                f"--set {option}: give KEY=VALUE, a key path and its value, e.g. {SET_EXAMPLE} "
                "or --set simulation.duration=50"
            )
        )
    key = key.strip()
    if not key:
        raise ScenarioError(one_line(f"--set {option}: give the key path before '=', e.g. {SET_EXAMPLE}"))
    try:
        return key, parse_value(text)
    except ScenarioError as exc:
        raise ScenarioError(one_line(f"--set {key}: {exc}")) from None


def with_sets(scenario, options: list[str], source: str = "scenario"):
    """A copy of ``scenario`` with each ``--set KEY=VALUE`` of ``options`` applied, validated like the file.

    The keys are applied in order to the scenario's document, every default written out (as a
    sweep applies its ``[set]`` table); a key that does not lead into it is named, with the closest.
    ``source`` (the scenario's label) starts the messages.
    """
    from shoal.scenario import validate
    from shoal.sweep.spec import _lists, check_path, set_path

    doc = _lists(scenario.model_dump(mode="python", exclude_none=True))
    for option in options:
        key, value = parse_set(option)
        check_path(doc, key, f"{source}: --set {key}")
        set_path(doc, key, value)
    return validate(doc, f"{source} with --set")


def _load(scenario: str, duration: float | None, dt: float | None, sets: list[str] | None = None):
    from shoal.scenario import load, validate, with_overrides
    from shoal.scenario.loader import parse_toml, read_source
    from shoal.scenario.preflight import preflight

    if sets:
        text, source = read_source(scenario)  # load(), keeping the scenario's label for the messages
        sc = with_sets(validate(parse_toml(text, source), source), sets, source)
    else:
        sc = load(scenario)
    if duration is not None or dt is not None:
        sc = with_overrides(sc, duration=duration, dt=dt)
    preflight(sc)
    return sc
