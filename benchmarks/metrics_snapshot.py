"""Snapshot of every built-in scenario's metrics, for a regression test (a tool, not a benchmark).

For each built-in scenario (``shoal.scenario.builtin_names()``, what ``shoal scenarios``
lists) it loads the scenario, shortens ``simulation.duration`` to ``min(duration,
DURATION_S)`` (everything else as the file has it), runs it with :func:`shoal.run`, and
computes :func:`shoal.metrics.compute`. It writes one JSON object::

    {scenario: {"solver": "rk4", "adaptive": false, "rtol": 1e-8, "atol": 1e-8,
                "duration": 30.0,
                "metrics": {"tracking_error.rms_m": 0.12, ...},
                "null_metrics": ["settling_time_s", ...]}}

``metrics`` holds every finite number of the metrics (nested keys joined by '.'), except
the timings (``wall_time_s``, ``compile_time_s``) and, for an adaptive solver, ``steps``
(its accepted-step count can move by one when the last bit of a state moves a step-size
decision; a fixed-step run's count is ``ceil(duration / dt)`` and is kept). ``null_metrics``
names the numeric entries that were null (or NaN) in that run, so a test can tell a value
that disappeared from one that was never there.

``tests/test_metrics_unchanged.py`` compares the current code against
``tests/data/metrics_before_pytrees.json``, written with the code before components became
pytrees (commit d8ea216) by::

    git worktree add /tmp/base d8ea216
    PYTHONPATH=/tmp/base/src python benchmarks/metrics_snapshot.py -o tests/data/metrics_before_pytrees.json

It uses only names that code has as well (``shoal.scenario.builtin_names``,
``shoal.scenario.with_overrides``, ``shoal.load_scenario``, ``shoal.run``,
``shoal.metrics.compute``, ``SolverSettings.method``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

#: The longest simulated span of a snapshot run, s (the test uses the same value, read from the JSON).
DURATION_S = 30.0

#: Entries of metrics.compute that measure the machine, not the run.
TIMING_KEYS = frozenset({"wall_time_s", "compile_time_s"})


def flatten(metrics: dict, prefix: str = "") -> tuple[dict[str, float], list[str]]:
    """``({dotted key: number}, [dotted keys that are null or NaN])`` of a metrics dict.

    Strings (names, definitions, notes) and booleans are not metrics and are left out; a
    number's nested keys are joined by '.'. A null entry is listed in the second item (it
    is not known, from a null alone, whether it would have been a number).
    """
    values: dict[str, float] = {}
    nulls: list[str] = []
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            sub_values, sub_nulls = flatten(value, f"{name}.")
            values.update(sub_values)
            nulls.extend(sub_nulls)
        elif isinstance(value, bool) or isinstance(value, str):
            continue
        elif value is None:
            nulls.append(name)
        elif isinstance(value, (int, float)):
            if math.isfinite(value):
                values[name] = value
            else:
                nulls.append(name)
    return values, nulls


def shortened(name: str, duration_s: float = DURATION_S):
    """The built-in scenario ``name`` with its duration cut to ``min(duration, duration_s)``."""
    import shoal

    sc = shoal.load_scenario(name)
    duration = min(float(sc.simulation.duration), float(duration_s))
    return shoal.scenario.with_overrides(sc, duration=duration)


def snapshot(name: str, duration_s: float = DURATION_S) -> dict:
    """One scenario's entry of the snapshot (see the module docstring)."""
    import shoal

    sc = shortened(name, duration_s)
    settings = sc.simulation
    adaptive = bool(settings.method.adaptive)
    ds = shoal.run(sc)
    values, nulls = flatten(shoal.metrics.compute(ds))
    excluded = set(TIMING_KEYS) | ({"steps"} if adaptive else set())
    return {
        "solver": settings.solver,
        "adaptive": adaptive,
        "rtol": float(settings.rtol),
        "atol": float(settings.atol),
        "duration": float(settings.duration),
        "metrics": {k: v for k, v in values.items() if k not in excluded},
        "null_metrics": sorted(k for k in nulls if k not in excluded),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", type=Path, required=True, help="JSON file to write")
    parser.add_argument("--duration", type=float, default=DURATION_S, help="longest simulated span, s")
    parser.add_argument("scenarios", nargs="*", help="built-in scenarios (default: all)")
    args = parser.parse_args(argv)

    import shoal
    import shoal.sim.engine  # noqa: F401  (float64, as the runs of the CLI and the tests)

    names = args.scenarios or shoal.scenario.builtin_names()
    out = {}
    for name in names:
        t0 = time.perf_counter()
        out[name] = snapshot(name, args.duration)
        print(
            f"{name}: {out[name]['solver']}, {out[name]['duration']:g} s, {len(out[name]['metrics'])} metrics, "
            f"{time.perf_counter() - t0:.1f} s",
            file=sys.stderr,
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # repr of a float round-trips, so the JSON keeps every bit of every value.
    args.out.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
