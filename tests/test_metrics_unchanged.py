"""Every built-in scenario's metrics are what they were before components became pytrees.

``tests/data/metrics_before_pytrees.json`` was written by ``benchmarks/metrics_snapshot.py``
with the code of commit d8ea216 (before the closed loop and its components were pytrees
whose floats are leaves); see that script's docstring for the command. Each scenario runs
here the same way (the script's own functions: its duration cut to the snapshot's, at most
30 s, everything else as the file has it) and every metric of the snapshot is compared:

* fixed-step (rk4): relative 1e-12, with an absolute floor of 1e-12 for values near zero
  (``|new - old| <= max(1e-12 * |old|, 1e-12)``). The same steps of the same arithmetic give
  the same numbers up to the order in which XLA fuses and sums them, a few ulps that a
  30 s run does not grow past 1e-12.
* adaptive (tsit5, dopri5, dopri8, kvaerno5): within the scenario's own ``rtol`` relative,
  with an absolute floor of its ``atol`` (``|new - old| <= max(rtol * |old|, atol)``). The
  step-size controller decides each step from an error estimate; a last-bit difference in
  the state can accept or reject a step the other code did not, and from there the two runs
  take different steps, each accurate to the tolerance asked for, not equal to each other
  to the last bit. For the same reason an adaptive run's step count is not in the snapshot.

Every key of the snapshot must be a number now. The "honest metrics" change made a run
without a reference (open_loop) report null tracking, formation and settling entries; a
key that is null now for that reason is listed in :data:`NEWLY_NULL` with the reason, and
nothing is skipped silently. No built-in scenario is open loop, so the list is empty; an
entry that is not null now fails as stale. Entries null in the snapshot (``null_metrics``:
a run that never settles within 30 s, say) must still be null.

Found when this was written (at e0a2f03): the six rk4 scenarios and ``paper`` pass (rk4
worst relative difference 5.3e-13, helix_ring; transect_line and wedge_survey bit for bit;
paper 1.1e-10). ``paper_realistic`` and ``paper_realistic_links`` fail: at t = 0 the new code
differs from the old in the last bit only (nu_ref -0.2598076211353316 -> -0.25980762113533157,
an adaptive rate -47653.18063042172 -> -47653.18063042171, the same as in ``paper``), and their
saturated, noisy transient grows that to metres in 30 s. The old code does the same to
itself: one ulp more in AUV1's starting x moves paper_realistic's distance_difference.final_m
from -0.488 to 1.373 m, and 1e-15 m more in AUV2's moves paper_realistic_links' from 0.048 to
0.136 m. Their 30 s metrics are not a function of the model to any tolerance a solver gives.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SNAPSHOT = ROOT / "tests" / "data" / "metrics_before_pytrees.json"

#: Fixed-step runs: relative tolerance, and the absolute floor for values near zero.
FIXED_RTOL = 1e-12
FIXED_ATOL = 1e-12

#: (scenario, dotted key) -> why the key is null now though the snapshot has a number.
NEWLY_NULL: dict[tuple[str, str], str] = {}

#: Scenarios whose 30 s metrics a last-bit change of the start moves by metres (module docstring):
#: for them the refactor's difference is compared with the scenario's own sensitivity instead.
SENSITIVE = {
    "paper_realistic": "saturated, noisy transient with a Kalman filter: one ulp of a start moves metres",
    "paper_realistic_links": "the same, over lossy links: 1e-15 m of a start moves 0.09 m",
}
#: The refactor's typical (median over the metrics) relative change may be at most this many
#: times the typical change one ulp of AUV1's starting x makes in the code as it is now.
SENSITIVITY_FACTOR = 10.0


def _snapshot_tool():
    spec = importlib.util.spec_from_file_location("metrics_snapshot", ROOT / "benchmarks" / "metrics_snapshot.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _before() -> dict:
    return json.loads(SNAPSHOT.read_text())


BEFORE = _before()


def test_snapshot_scenarios_are_builtin():
    """Every scenario of the snapshot is still built in (when it was written, they were all of them;
    one added since has no "before" to compare with)."""
    import shoal

    assert set(BEFORE) <= set(shoal.scenario.builtin_names())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(set(BEFORE) - set(SENSITIVE)))
def test_metrics_unchanged(name):
    tool = _snapshot_tool()
    old = BEFORE[name]
    now = tool.snapshot(name, old["duration"])
    assert (now["solver"], now["adaptive"], now["duration"]) == (old["solver"], old["adaptive"], old["duration"])
    if old["adaptive"]:
        rtol, atol = old["rtol"], old["atol"]
    else:
        rtol, atol = FIXED_RTOL, FIXED_ATOL

    problems = []
    for key, before in old["metrics"].items():
        reason = NEWLY_NULL.get((name, key))
        if key not in now["metrics"]:
            if key in now["null_metrics"] and reason is not None:
                continue
            problems.append(f"{key}: {before!r} -> {'null' if key in now['null_metrics'] else 'missing'}")
            continue
        if reason is not None:
            problems.append(f"{key}: listed in NEWLY_NULL ({reason}) but is {now['metrics'][key]!r} now")
        after = now["metrics"][key]
        if abs(after - before) > max(rtol * abs(before), atol):
            rel = abs(after - before) / abs(before) if before else math.inf
            problems.append(f"{key}: {before!r} -> {after!r} (rel {rel:.3g})")
    for key in old["null_metrics"]:
        if key in now["metrics"]:
            problems.append(f"{key}: null -> {now['metrics'][key]!r}")
    assert not problems, f"{name} ({old['solver']}, tolerance rel {rtol:g}, abs {atol:g}):\n" + "\n".join(problems)


def _median_relative_change(a: dict, b: dict) -> float:
    keys = sorted(set(a) & set(b))
    changes = sorted(abs(b[k] - a[k]) / max(abs(a[k]), 1e-300) for k in keys if a[k] != 0)
    return changes[len(changes) // 2]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SENSITIVE))
def test_sensitive_scenarios_change_no_more_than_one_ulp_of_a_start_does(name):
    """For a scenario in :data:`SENSITIVE` the before-and-after difference is no larger than the
    scenario's own spread: one ulp more in AUV1's starting x, run with the code as it is now,
    moves the metrics by a typical (median) relative amount; the refactor's typical change must
    be within :data:`SENSITIVITY_FACTOR` of it. The same keys must be numbers, and the same ones null."""
    import numpy as np

    import shoal

    tool = _snapshot_tool()
    old = BEFORE[name]
    now = tool.snapshot(name, old["duration"])
    assert set(now["metrics"]) == set(old["metrics"]) and now["null_metrics"] == old["null_metrics"]
    doc = tool.shortened(name, old["duration"]).model_dump(mode="python", exclude_none=True)
    eta0 = doc["vehicles"][0]["eta0"]
    eta0[0] = float(np.nextafter(eta0[0], np.inf))
    ds = shoal.run(shoal.scenario.validate(doc, f"{name}, AUV1 one ulp east"))
    nudged, _ = tool.flatten(shoal.metrics.compute(ds))
    nudged = {k: v for k, v in nudged.items() if k in now["metrics"]}
    refactor = _median_relative_change(old["metrics"], now["metrics"])
    ulp = _median_relative_change(now["metrics"], nudged)
    assert ulp > 0, "one ulp of the start changed nothing: the scenario is not sensitive, compare it exactly"
    assert refactor <= SENSITIVITY_FACTOR * ulp, (refactor, ulp)
