"""Planning a sweep: bounded before anything is expanded, and interruptible while it validates."""

from __future__ import annotations

import textwrap

import pytest

from shoal.errors import ScenarioError
from shoal.sweep import driver
from shoal.sweep import spec as spec_mod
from shoal.sweep.spec import load_spec

HUGE = """\
scenario = "paper"
[set]
"simulation.duration" = 2.0
[grid]
"controller.initial_estimate_scale" = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
[monte_carlo]
runs = 100000
"model.mass" = { relative = 0.1 }
"""


def _spec(tmp_path, body: str):
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(body))
    return load_spec(path)


def test_a_million_run_sweep_is_refused_before_it_is_expanded(tmp_path, monkeypatch):
    """10 x 100 000 runs: refused with the count, what planning would take and the remedy, after
    expanding one run (the first, to measure), never the million; nothing is written."""
    expanded = []
    original = spec_mod.expand
    monkeypatch.setattr(driver, "expand", lambda s: expanded.append(original(s)) or expanded[-1])
    with pytest.raises(ScenarioError) as info:
        driver.plan_sweep(_spec(tmp_path, HUGE), tmp_path / "out")
    text = str(info.value)
    assert "\n" not in text
    assert "the sweep has 1,000,000 runs, more than the 100,000 Shoal plans at once" in text
    assert "ms each here) would take about" in text and "more with --netcdf" in text
    assert "split it into sweeps of at most 100,000 runs" in text and "SHOAL_MAX_SWEEP_RUNS" in text
    assert [len(runs) for runs in expanded] == [1]
    assert not (tmp_path / "out").exists()


def test_the_limit_is_the_environments_where_it_says(tmp_path, monkeypatch):
    small = HUGE.replace("runs = 100000", "runs = 2")  # 20 runs
    monkeypatch.setenv("SHOAL_MAX_SWEEP_RUNS", "10")
    with pytest.raises(ScenarioError, match=r"the sweep has 20 runs, more than the 10 Shoal plans at once"):
        driver.plan_sweep(_spec(tmp_path, small), tmp_path / "out")
    monkeypatch.setenv("SHOAL_MAX_SWEEP_RUNS", "not a number")  # ignored: the default holds
    assert driver.max_planned_runs() == driver.MAX_PLANNED_RUNS


def test_planning_polls_before_every_run_so_ctrl_c_is_heard(tmp_path):
    """poll() runs before each run is validated and built; what it raises stops the planning."""
    calls = []

    def poll():
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt

    spec = _spec(tmp_path, HUGE.replace("runs = 100000", "runs = 1"))  # 10 runs
    with pytest.raises(KeyboardInterrupt):
        driver.plan_sweep(spec, tmp_path / "out", poll=poll)
    assert len(calls) == 3  # stopped at the third run, not after the tenth
    plan = driver.plan_sweep(spec, tmp_path / "out", poll=lambda: calls.append(1))
    assert len(calls) == 3 + 10 and len(plan.runs) == 10


def test_a_report_drawn_from_the_same_table_is_kept(tmp_path, monkeypatch):
    """A resumed sweep with nothing to run keeps its report (drawing it was most of the resume's
    time); a missing figure or another table draws it again."""
    from shoal.sweep import report

    spec = _spec(tmp_path, HUGE.replace("runs = 100000", "runs = 1").replace(
        '[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]', "[0.4, 0.6]"))  # 2 runs of 2 s
    table = driver.run_sweep(spec, tmp_path / "out", workers=0).table
    drawn = []
    original = report.draw
    monkeypatch.setattr(report, "draw", lambda *a, **k: drawn.append(1) or original(*a, **k))
    folder = tmp_path / "report"
    folder.mkdir()
    keys = spec.swept_keys
    first = report.write_report(table, keys, "s", folder)
    assert report.write_report(table, keys, "s", folder) == first and len(drawn) == 1
    figure = next(f for f in first if f.endswith(".png"))
    (folder / figure).unlink()
    report.write_report(table, keys, "s", folder)
    assert len(drawn) == 2 and (folder / figure).is_file()
    report.write_report(table.slice(0, 1), keys, "s", folder)  # another table: one run fewer
    assert len(drawn) == 3
