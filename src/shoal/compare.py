"""Side-by-side comparison of runs: variants of a scenario, and a metrics table.

Pure functions; the ``shoal compare`` command (``shoal.cli``) does the I/O.
"""

from __future__ import annotations

import csv
import io
import re
import tomllib

from shoal.control.base import CONTROLLERS
from shoal.errors import ScenarioError, one_line, unknown_message
from shoal.formation.base import STRATEGIES, FormationConfig, Strategy
from shoal.scenario import validate

#: Keys a strategy needs that have no default, for a scenario switched to it (``None``: built
#: from the fleet size). Any other strategy takes its config's defaults.
STRATEGY_DEFAULTS = {
    "leader_follower": None,  # every vehicle follows vehicle 0
    "consensus": {"graph": "ring"},
}

#: (label, metrics path, format) rows of the comparison table.
ROWS = (
    ("vehicles", ("vehicles_count",), "{:d}"),
    ("settling time (s)", ("settling_time_s",), "{:.4g}"),
    ("tracking error, RMS (m)", ("tracking_error", "rms_m"), "{:.4g}"),
    ("tracking error, final max (m)", ("tracking_error", "final_max_m"), "{:.4g}"),
    ("formation error over edges, RMS over run (m)", ("formation_error_edges", "rms_over_run_m"), "{:.4g}"),
    ("formation error over edges, max after settling (m)", ("formation_error_edges", "max_after_settling_m"), "{:.4g}"),
    ("formation error over edges, final max (m)", ("formation_error_edges", "final_max_m"), "{:.4g}"),
    ("formation error over all pairs, final max (m)", ("formation_error_all_pairs", "final_max_m"), "{:.4g}"),
    ("minimum separation (m)", ("min_separation_m",), "{:.4g}"),
    ("control effort (N^2 s)", ("control_effort_total_N2s",), "{:.4g}"),
    ("time with an actuator saturated (%)", ("actuator_saturation_percent",), "{:.3g}"),
    ("parameter-estimate error, final, mean over vehicles (1)", ("parameter_error", "final_mean"), "{:.3g}"),
    ("parameter-estimate error, adapted parameters, final, mean over vehicles (1)",
     ("parameter_error_adapted", "final_mean"), "{:.3g}"),
    ("parameter-estimate error, adapted parameters, RMS over run, mean over vehicles (1)",
     ("parameter_error_adapted", "rms_over_run_mean"), "{:.3g}"),
    ("solver steps", ("steps",), "{:d}"),
    ("wall time, run (s)", ("wall_time_s",), "{:.3g}"),
)


def with_strategy(scenario, strategy: str):
    """``scenario`` with its formation strategy replaced (defaults for the new strategy's keys).

    Leader-follower gets every vehicle following vehicle 0; consensus a ring graph with
    vehicle 0 informed and gain 0.2 1/s. A strategy that exchanges no messages (the virtual
    structure) drops the scenario's ``[communication]``; the others keep it.
    """
    if strategy not in STRATEGIES:
        raise ScenarioError(f"--strategy: {unknown_message('formation strategy', strategy, STRATEGIES)}")
    doc = scenario.model_dump(mode="python", exclude_none=True)
    formation = doc["formation"]
    if strategy != scenario.formation.strategy:
        # Drop the old strategy's own keys; keep the common ones and the geometry's.
        own = set(STRATEGIES[scenario.formation.strategy].Config.model_fields) - set(FormationConfig.model_fields)
        formation = {k: v for k, v in formation.items() if k not in own}
        formation["strategy"] = strategy
        if strategy == "leader_follower":
            formation["leaders"] = [-1] + [0] * (scenario.n_vehicles - 1)
        else:
            formation.update(STRATEGY_DEFAULTS.get(strategy) or {})
    doc["formation"] = formation
    if STRATEGIES[strategy].message_senders is Strategy.message_senders:
        # a strategy whose references need no other vehicle's state exchanges no messages: the
        # scenario's links (if any) have nothing to carry, and perfect links are its only meaning
        doc.pop("communication", None)
    doc["name"] = f"{scenario.name}-{strategy}"
    return validate(doc, f"{scenario.name} with strategy '{strategy}'")


def parse_controller(spec: str) -> tuple[str, dict]:
    """``"NAME"`` or ``"NAME:key=value,key=value"`` (values in TOML: ``0.5``, ``[1, 2]``, ``true``)
    as ``(name, {key: value})``; a one-line :class:`ScenarioError` for a malformed spec."""
    name, _, rest = spec.partition(":")
    name = name.strip()
    if name not in CONTROLLERS:
        raise ScenarioError(f"--controller: {unknown_message('controller', name, CONTROLLERS)}")
    keys: dict = {}
    # split at commas outside brackets, so a list value keeps its commas
    for item in (p for p in re.split(r",(?![^\[]*\])", rest) if p.strip()) if rest else ():
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ScenarioError(
                one_line(f"--controller {spec}: expected NAME:key=value,key=value, got '{item}'; e.g. pd:Kd=[1,2,3,4]")
            )
        try:
            keys[key] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            raise ScenarioError(
                one_line(f"--controller {spec}: the value of {key} is not a TOML value: {value.strip()!r}")
            ) from None
    return name, keys


def with_controller(scenario, spec: str):
    """``scenario`` under the controller ``spec`` (:func:`parse_controller`), with that controller's
    defaults for every key not given. Per-vehicle keys of the old controller (``alpha_hat0``) are
    dropped when the new one does not take them."""
    name, keys = parse_controller(spec)
    doc = scenario.model_dump(mode="python", exclude_none=True)
    doc["controller"] = {"name": name, **keys}
    accepted = set(CONTROLLERS[name].vehicle_keys)
    old = set(CONTROLLERS[scenario.controller.name].vehicle_keys) - accepted
    for vehicle in doc.get("vehicles") or []:
        for key in old:
            vehicle.pop(key, None)
    label = name + "".join(f"-{k}{_compact(v)}" for k, v in keys.items())
    doc["name"] = f"{scenario.name}-{label}"
    return validate(doc, f"{scenario.name} with controller '{spec}'")


def _compact(value) -> str:
    text = str(value)
    return re.sub(r"[^0-9A-Za-z.+-]+", "_", text).strip("_")


def _lookup(metrics: dict, path: tuple):
    value = metrics
    for key in path:
        value = value.get(key) if isinstance(value, dict) else None
    return value


def table_rows(labels: list[str], metrics: list[dict]) -> list[list[str]]:
    """Header plus one row per metric, one column per run (strings)."""
    rows = [["metric", *labels]]
    for label, path, fmt in ROWS:
        cells = []
        for m in metrics:
            v = _lookup(m, path)
            cells.append("-" if v is None else fmt.format(v))
        rows.append([label, *cells])
    return rows


def to_csv(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def to_markdown(rows: list[list[str]]) -> str:
    head, *body = rows
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines) + "\n"
