"""Sweeps: the sweep file, sampling, vmapped batches against single runs, the store, Dask clusters."""

from __future__ import annotations

import io
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import shoal
from measure import log_bytes_per_sample
from shoal.cli import app
from shoal.errors import ScenarioError
from shoal.scenario import validate
from shoal.sweep import batch as batch_mod
from shoal.sweep.driver import items_of, run_sweep
from shoal.sweep.spec import expand, grid_points, latin_hypercube, load_spec, parse_spec, unit_points
from shoal.sweep.store import comparable

TINY = """\
name = "tiny"
[simulation]
duration = {duration}
dt = 0.02
solver = "rk4"
log_every = 5
[controller]
name = "adaptive"
K_D = [200.0, 200.0, 200.0, 50.0]
Lambda = [0.5, 0.5, 0.5, 1.0]
[path]
type = "line"
start = [0.0, 0.0, 10.0]
heading = 0.0
speed = 1.0
[formation]
strategy = "virtual_structure"
geometry = "line_abreast"
spacing = 5.0
heading = "tangent"
[fleet]
count = 3
offset = [-1.0, 0.5, 0.2]
position_spread = 0.5
seed = 3
[outputs]
figures = false
"""


def write_spec(folder: Path, body: str, duration: float = 2.0, name: str = "s.toml") -> Path:
    (folder / "tiny.toml").write_text(TINY.format(duration=duration))
    path = folder / name
    path.write_text('scenario = "tiny.toml"\n' + textwrap.dedent(body))
    return path


MC = """\
seed = 4
[monte_carlo]
runs = 3
"model.mass" = { relative = 0.2 }
fleet.offset = { spread = 1.0 }
"""


# -- batches against single runs ----------------------------------------------------------------


@pytest.mark.slow
def test_vmapped_batch_equals_the_runs_one_by_one(tmp_path):
    """Three runs with different masses and starts, in one vmapped batch padded to 4, against
    `shoal.run` on each: trajectories and metrics agree to round-off, and the runs differ."""
    spec = load_spec(write_spec(tmp_path, MC))
    runs = expand(spec)
    out = batch_mod.run_batch(items_of(runs), source=spec.source, pad_to=4, netcdf=True)
    rows = {r["run_id"]: r for r in out["rows"]}
    assert [rows[r.index]["status"] for r in runs] == ["ok"] * 3
    rms = []
    for r in runs:
        ds_single = shoal.run(validate(r.document))
        m = shoal.metrics.compute(ds_single)
        ds_batch = xr_open(out["netcdf"][r.index])
        eta_diff = np.max(np.abs(ds_batch["eta"].values - ds_single["eta"].values))
        tau_diff = np.max(np.abs(ds_batch["tau"].values - ds_single["tau"].values))
        tau_scale = np.max(np.abs(ds_single["tau"].values))
        assert eta_diff < 1e-10, eta_diff  # m, over positions of order 10 m
        assert tau_diff < 1e-10 * tau_scale, (tau_diff, tau_scale)
        row = rows[r.index]
        for key, value in batch_mod.flat_metrics(m).items():
            if isinstance(value, float):
                assert row[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
            else:
                assert row[key] == value, key
        rms.append(m["tracking_error"]["rms_m"])
    assert min(abs(a - b) for k, a in enumerate(rms) for b in rms[k + 1 :]) > 1e-3  # three different runs


def test_a_batch_split_over_the_cores_is_the_batch_on_one_core(tmp_path):
    """Shoal gives the process one CPU device per core (shoal/__init__.py); a batch split over
    them (three runs padded to 4) has the rows of the same batch on one device, to round-off."""
    import jax

    from shoal.sim.engine import batch_devices, batch_sharding

    if batch_devices() < 2:
        pytest.skip("one device: nothing to split over (a 1-core machine, or XLA_FLAGS set otherwise)")
    assert batch_sharding(batch_devices()) is not None and batch_sharding(batch_devices() + 1) is None
    assert {d.platform for d in jax.local_devices()} == {jax.default_backend()}
    spec = load_spec(write_spec(tmp_path, MC))
    items = items_of(expand(spec))
    spread = batch_mod.run_batch(items, source=spec.source, pad_to=4, spread=True)["rows"]
    alone = batch_mod.run_batch(items, source=spec.source, pad_to=4, spread=False)["rows"]
    assert [r["status"] for r in spread] == ["ok"] * 3
    metrics = [k for k in spread[0] if k.startswith(batch_mod.METRIC_PREFIX)]
    assert len(metrics) > 10
    for a, b in zip(spread, alone, strict=True):
        for k in metrics:  # XLA may sum the effort integrand's six terms in another order: round-off
            assert a[k] == (b[k] if not isinstance(b[k], float) else pytest.approx(b[k], rel=1e-13, abs=0)), k
    assert spread[0]["metric.tracking_error.rms_m"] != spread[1]["metric.tracking_error.rms_m"]


@pytest.mark.slow
def test_a_batch_taken_in_blocks_is_the_batch_at_once(tmp_path, monkeypatch):
    """A device integrates a large batch in blocks of runs (engine.BATCH_BLOCK_VEHICLES, for the
    cache): blocks of one run, and blocks of 4 runs that do not divide 6 (the last block short),
    give the rows of the whole batch at once, to round-off."""
    from shoal.sim import engine, fence

    spec = load_spec(write_spec(tmp_path, MC))
    items = items_of(expand(spec))
    rows = {}
    for vehicles_per_block, spread in ((10_000, False), (3, True), (12, False)):
        monkeypatch.setattr(engine, "BATCH_BLOCK_VEHICLES", vehicles_per_block)
        rows[vehicles_per_block] = batch_mod.run_batch(items, source=spec.source, pad_to=6, spread=spread)["rows"]
    # blocks of 2 runs on each of the devices with the compute-once fence open (6 vehicles >= 5)
    monkeypatch.setattr(engine, "BATCH_BLOCK_VEHICLES", 6)
    monkeypatch.setattr(fence, "FENCE_MIN_VEHICLES", 5)
    rows["fenced"] = batch_mod.run_batch(items, source=spec.source, pad_to=8, spread=True)["rows"][:3]
    monkeypatch.setattr(fence, "FENCE_MIN_VEHICLES", 16)
    monkeypatch.setattr(engine, "BATCH_BLOCK_VEHICLES", 12)
    assert engine._block_runs(6, 3) == 4  # 12 vehicles a block: 6 runs of 3 in blocks of 4 and 2
    monkeypatch.setattr(engine, "BATCH_BLOCK_VEHICLES", 3)
    assert engine._block_runs(3, 3) == 1
    monkeypatch.setattr(engine, "BATCH_BLOCK_VEHICLES", 10_000)
    assert engine._block_runs(6, 3) is None
    whole = rows[10_000]
    assert [r["status"] for r in whole] == ["ok"] * 3
    metrics = [k for k in whole[0] if k.startswith(batch_mod.METRIC_PREFIX)]
    for blocked in (rows[3], rows[12], rows["fenced"]):
        for a, b in zip(blocked, whole, strict=True):
            for k in metrics:
                assert a[k] == (b[k] if not isinstance(b[k], float) else pytest.approx(b[k], rel=1e-12, abs=0)), k


def xr_open(data: bytes):
    import xarray as xr

    return xr.open_dataset(io.BytesIO(data), engine="h5netcdf").load()


def _batches(tmp_path, body, size=8):
    spec = load_spec(write_spec(tmp_path, body))
    return batch_mod.plan_batches(items_of(expand(spec)), spec.source, size)


def test_runs_share_a_batch_only_when_what_was_built_is_equal(tmp_path):
    # Masses, fleet seeds and offsets enter only params and x0: one compiled program.
    same = _batches(tmp_path, '[grid]\n"fleet.seed" = [1, 2]\n"model.mass" = [[99.0, 108.5, 126.5, 29.1], [90.0, 100.0, 120.0, 25.0]]\n')
    assert len({b.group for b in same}) == 1 and sum(len(b.items) for b in same) == 4
    # A gain and a path's speed are data too: one program for all of them.
    gains = _batches(tmp_path, '[grid]\n"controller.K_D" = [[200.0, 200.0, 200.0, 50.0], [100.0, 100.0, 100.0, 50.0]]\n'
                     '"path.speed" = [0.5, 0.6]\n')
    assert len({b.group for b in gains}) == 1 and sum(len(b.items) for b in gains) == 4
    # The solver is structure: one group per solver.
    solvers = _batches(tmp_path, '[grid]\n"simulation.solver" = ["rk4", "tsit5"]\n')
    assert len({b.group for b in solvers}) == 2
    # Batches of a group are balanced and compiled for one size (7 runs, at most 3 a batch: 3 + 3 + 1 padded to 3).
    seeds = _batches(tmp_path, '[grid]\n"fleet.seed" = [1, 2, 3, 4, 5, 6, 7]\n', size=3)
    assert [len(b.items) for b in seeds] == [3, 3, 1] and {b.pad_to for b in seeds} == {3}


def test_a_batch_stays_within_memory(tmp_path, monkeypatch):
    from shoal.scenario import preflight

    # 2 s / 0.02 s / log_every 5 = 20 intervals: (20 + 2) samples of what a real run logs per sample
    # (its states, the outputs derived from them and the Result's time series, counted from the arrays)
    (tmp_path / "tiny.toml").write_text(TINY.format(duration=2.0))  # the scenario _batches sweeps over
    per_run = 22 * log_bytes_per_sample(shoal.load_scenario(str(tmp_path / "tiny.toml")))
    monkeypatch.setattr(preflight, "memory_budget_bytes", lambda: int(2 * 2.5 * per_run))  # room for 2.5 runs
    seeds = _batches(tmp_path, '[grid]\n"fleet.seed" = [1, 2, 3, 4, 5, 6, 7]\n', size=8)
    assert [len(b.items) for b in seeds] == [2, 2, 2, 1]


def test_a_start_that_changes_the_kinematics_is_not_batched_with_a_level_one():
    """Only x0 differs, but a rolled start makes the build choose the general kinematics (eq 5-7):
    the fingerprint sees it, so the two runs are not merged."""
    doc = shoal.load_scenario("paper").model_dump(mode="python", exclude_none=True)
    rolled = {**doc, "vehicles": [dict(v) for v in doc["vehicles"]]}
    rolled["vehicles"][0]["eta0"] = [2.0, 11.5, 9.0, 0.1, 0.0, 1.25]
    moved = {**doc, "vehicles": [dict(v) for v in doc["vehicles"]]}
    moved["vehicles"][0]["eta0"] = [3.0, 11.5, 9.0, 0.0, 0.0, 1.25]
    keys = [batch_mod.shape_key(shoal.build(validate(d))) for d in (doc, moved, rolled)]
    assert keys[0] == keys[1] and keys[0] != keys[2]
    assert batch_mod.shape_key(shoal.build(validate(doc))) == keys[0]  # a second build: equal


# -- sampling -----------------------------------------------------------------------------------------


def test_latin_hypercube_has_one_point_per_stratum_in_every_dimension():
    n, d = 25, 4
    u = latin_hypercube(n, d, np.random.default_rng(1))
    assert u.shape == (n, d) and np.all((u >= 0) & (u < 1))
    for j in range(d):
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))


def test_samples_are_reproducible_and_seeds_differ():
    a, b = unit_points("lhs", 10, 3, 7, 1), unit_points("lhs", 10, 3, 7, 1)
    assert np.array_equal(a, b)
    assert np.min(np.abs(unit_points("lhs", 10, 3, 8, 1) - a)) > 0  # another seed: every number differs
    assert not np.array_equal(unit_points("random", 10, 3, 7, 1), a)


def test_grid_is_the_cartesian_product():
    pts = grid_points({"a": [1, 2, 3], "b": ["x", "y"]})
    assert len(pts) == 6 and {(p["a"], p["b"]) for p in pts} == {(a, b) for a in (1, 2, 3) for b in "xy"}


def test_expansion_bounds_and_common_random_numbers(tmp_path):
    spec = load_spec(
        write_spec(
            tmp_path,
            """\
            seed = 2
            [grid]
            "model.mass" = [[99.0, 108.5, 126.5, 29.1], [50.0, 50.0, 50.0, 10.0]]
            [sample]
            count = 5
            "controller.initial_estimate_scale" = { uniform = [0.2, 0.8] }
            "fleet.seed" = { integers = [10, 12] }
            [monte_carlo]
            runs = 4
            "model.mass" = { relative = 0.1 }
            """,
        )
    )
    runs = expand(spec)
    assert len(runs) == 2 * 5 * 4 and len({r.sha for r in runs}) == len(runs)
    scale = sorted({r.values["controller.initial_estimate_scale"] for r in runs})
    assert len(scale) == 5 and 0.2 <= scale[0] and scale[-1] <= 0.8
    # LHS: the five scales fall in the five strata of [0.2, 0.8]
    assert sorted(np.floor((np.array(scale) - 0.2) / 0.6 * 5).astype(int)) == list(range(5))
    assert {r.values["fleet.seed"] for r in runs} <= {10, 11, 12}
    # replicate r perturbs every design point by the same factors (common random numbers)
    for rep in range(4):
        ratios = [np.array(r.values["model.mass"]) / np.array(r.document["model"]["mass"]) for r in runs]  # == 1
        assert np.allclose(ratios, 1.0)
        factors = {
            tuple(np.round(np.array(r.values["model.mass"]) / np.array(base), 12))
            for r in runs
            if r.replicate == rep
            for base in [[99.0, 108.5, 126.5, 29.1] if r.design < 5 else [50.0, 50.0, 50.0, 10.0]]
        }
        assert len(factors) == 1 and all(0.9 <= f <= 1.1 for f in next(iter(factors)))
    assert expand(load_spec(spec.source)) == runs  # the same file, the same runs


# -- strict validation -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ('[gird]\n"fleet.seed" = [1]\n', "gird: unknown key (did you mean 'grid'?)"),
        ('[grid]\n"controler.K_D" = [[1.0, 1.0, 1.0, 1.0]]\n', "'controler' is not a scenario key (did you mean 'controller'?)"),
        ('[grid]\n"fleet.sed" = [1]\n', None),  # a new key of an existing table: the loader names it (below)
        ('[grid]\n"fleet.seed" = 3\n', "[grid] 'fleet.seed': give a list of the values"),
        ('[sample]\ncount = 4\n"model.mass" = { unifrom = [1.0, 2.0] }\n', "unknown distribution 'unifrom' (did you mean 'uniform'?)"),
        ('[sample]\n"model.mass" = { relative = 0.1 }\n', "'count' is missing"),
        ('[sample]\ncount = 4\nmethod = "lsh"\n"model.mass" = { relative = 0.1 }\n', "unknown method 'lsh' (did you mean 'lhs'?)"),
        ('[monte_carlo]\nruns = 2\n"model.mass" = { relative = 1.5 }\n', "would change a sign"),
        ('[monte_carlo]\nruns = 2\n"model.mass" = { relative = [0.1, 0.1] }\n', "2 entries for a value of 4"),
        ('[monte_carlo]\nruns = 2\n"model.mass.7" = { spread = 1.0 }\n', "index 7 is out of range: 'model.mass' has 4 entries"),
        ('[set]\n"simulation.duration" = 1.0\n[grid]\n"simulation.duration" = [1.0, 2.0]\n', "in both [set] and [grid]"),
        ('[grid]\n"fleet" = [{ count = 2 }]\n"fleet.seed" = [1]\n', "[grid] 'fleet' holds [grid] 'fleet.seed'"),
        ('[grid]\n"fleet.offset.0" = [1.0]\n[sample]\ncount = 2\n"fleet.offset" = { spread = 1.0 }\n',
         "[sample] 'fleet.offset' holds [grid] 'fleet.offset.0' and would overwrite it"),
        ("seed = -1\n", "seed: give a whole number from 0 to 2^63 - 1"),
    ],
)
def test_bad_sweep_files_give_one_line_errors(tmp_path, body, expected):
    path = write_spec(tmp_path, body)
    if expected is None:
        spec = load_spec(path)
        with pytest.raises(ScenarioError) as exc:
            batch_mod.plan_batches(items_of(expand(spec)), spec.source, 4)
        message = str(exc.value)
        assert "run 0: fleet.sed: unknown key (did you mean 'seed'?)" in message
    else:
        with pytest.raises(ScenarioError) as exc:
            load_spec(path)
        message = str(exc.value)
        assert expected in message, message
    assert "\n" not in message and message.startswith(str(path))


def test_switching_a_component_drops_the_old_ones_keys_and_set_keys_can_be_refined(tmp_path):
    body = """\
    [set]
    "fleet.offset" = [0.0, 0.0, 0.0]
    [grid]
    "path.type" = ["line", "circle"]
    "fleet.offset.1" = [0.5, 1.0]
    """
    spec = load_spec(write_spec(tmp_path, body))
    runs = expand(spec)
    paths = [r.document["path"] for r in runs]
    assert paths[0]["type"] == "line" and paths[0]["speed"] == 1.0 and paths[0]["start"][:2] == [0.0, 0.0]
    assert paths[2] == {"type": "circle"}  # the line's keys dropped: the circle takes its defaults
    assert [r.document["fleet"]["offset"] for r in runs[:2]] == [[0.0, 0.5, 0.0], [0.0, 1.0, 0.0]]
    batches = batch_mod.plan_batches(items_of(runs), spec.source, 8)  # every run valid
    assert len({b.group for b in batches}) == 2  # two paths, two programs


def test_a_fixed_length_field_can_be_perturbed_and_a_key_a_run_lacks_is_one_line(tmp_path):
    spec = load_spec(write_spec(tmp_path, '[monte_carlo]\nruns = 3\n"path.start.2" = { spread = 0.5 }\n'))
    depths = [r.document["path"]["start"][2] for r in expand(spec)]
    assert len(set(depths)) == 3 and all(abs(z - 10.0) <= 0.5 for z in depths)
    body = '[grid]\n"path.type" = ["line", "circle"]\n[monte_carlo]\nruns = 1\n"path.start.2" = { spread = 0.5 }\n'
    with pytest.raises(ScenarioError) as exc:
        expand(load_spec(write_spec(tmp_path, body)))
    assert "run 1: 'path.start.2' does not lead into that run's scenario" in str(exc.value)
    assert "\n" not in str(exc.value)


def test_a_bad_value_names_the_run_and_the_key(tmp_path):
    spec = load_spec(write_spec(tmp_path, '[grid]\n"simulation.dt" = [0.02, -1.0]\n'))
    with pytest.raises(ScenarioError, match=r"run 1: simulation\.dt: Input should be greater than 0"):
        batch_mod.plan_batches(items_of(expand(spec)), spec.source, 4)


def test_the_command_prints_one_line_for_a_bad_sweep_file(tmp_path):
    path = write_spec(tmp_path, '[grid]\n"controler.K_D" = [[1.0, 1.0, 1.0, 1.0]]\n')
    res = CliRunner().invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "0"])
    assert res.exit_code == 1
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "did you mean 'controller'" in lines[0]


@pytest.mark.slow
def test_the_command_writes_the_table_and_refuses_another_sweeps_folder(tmp_path):
    import pyarrow.parquet as pq

    path = write_spec(tmp_path, MC, name="mc.toml")
    out = tmp_path / "o"
    args = ["sweep", str(path), "--out", str(out), "--workers", "0", "--no-report", "--no-progress"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert res.output.splitlines() == [f"3 runs: 3 ok; table {out / 'results.parquet'}"]
    assert pq.read_table(out / "results.parquet").num_rows == 3
    assert 'name = "mc"' in (out / "sweep.toml").read_text()  # the sweep's name travels with the folder
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0 and "(3 already recorded, skipped)" in res.output
    other = write_spec(tmp_path, MC, name="other.toml")
    res = CliRunner().invoke(app, ["sweep", str(other), "--out", str(out), "--workers", "0"])
    assert res.exit_code == 1 and res.output.strip() == (
        f"error: --out {out} holds sweep 'mc', not 'other'; give another --out or pass --force"
    )


def test_the_readme_example_is_the_example_file_and_batches_as_the_readme_says():
    root = Path(__file__).resolve().parent.parent
    example = (root / "examples" / "paper_monte_carlo.toml").read_text()
    readme = (root / "README.md").read_text()
    assert "```toml\n" + example + "```" in readme
    spec = load_spec(root / "examples" / "paper_monte_carlo.toml")
    batches = batch_mod.plan_batches(items_of(expand(spec)), spec.source, 32)
    assert [len(b.items) for b in batches] == [30, 30] and len({b.group for b in batches}) == 1


def test_parse_spec_needs_a_scenario():
    with pytest.raises(ScenarioError, match="scenario: required key is missing"):
        parse_spec({"grid": {}}, "x.toml")


# -- the store: divergence, resuming ------------------------------------------------------------------


@pytest.mark.slow
def test_a_64_run_grid_over_a_gain_and_a_current_compiles_one_program(tmp_path, monkeypatch):
    """8 values of controller.K_D x 8 of a constant current's speed: every number is data, so the
    64 runs are one group, one batch, one compiled solve (counted where the sweep compiles, and as
    XLA's own compile events: two, the vmapped solve and its outputs)."""
    import jax

    (tmp_path / "tiny.toml").write_text(
        TINY.format(duration=1.0) + '[environment]\ntype = "constant"\nspeed = 0.1\ndirection = 45.0\n'
    )

    def spec_of(n: int, name: str):
        gains = [[k, k, k, k / 4] for k in np.linspace(100.0, 300.0, n).tolist()]
        speeds = np.linspace(0.0, 0.35, n).tolist()
        path = tmp_path / name
        path.write_text(f'scenario = "tiny.toml"\n[grid]\n"controller.K_D" = {gains}\n"environment.speed" = {speeds}\n')
        return load_spec(path)

    # A 2 x 2 grid first, so that what compiles once per process (the build's small programs) has.
    run_sweep(spec_of(2, "warm.toml"), tmp_path / "warm", workers=0, batch_size=64)
    compiles = []
    original = batch_mod._programs
    monkeypatch.setattr(batch_mod, "_COMPILED", type(batch_mod._COMPILED)())  # the solve not compiled yet
    monkeypatch.setattr(batch_mod, "_programs", lambda *a, **k: compiles.append(a[1]) or original(*a, **k))
    events = []
    listener = lambda name, *_, **__: events.append(name) if name.endswith("backend_compile_duration") else None
    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        outcome = run_sweep(spec_of(8, "s.toml"), tmp_path / "out", workers=0, batch_size=64)
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)
    rows = outcome.table.to_pylist()
    assert outcome.counts == {"ok": 64} and len({r["batch"] for r in rows}) == 1
    assert len(compiles) == 1 and len(batch_mod._COMPILED) == 1  # one program for the 64 runs
    assert len(events) == 2, events  # XLA compiled twice: the vmapped solve and its logged outputs
    finals = {(tuple(r["controller.K_D"]), r["environment.speed"]): r["metric.tracking_error.rms_m"] for r in rows}
    assert len(set(finals.values())) == 64  # each run its own numbers


@pytest.mark.slow
def test_a_diverging_run_is_a_row_with_its_error(tmp_path):
    # The second start is beyond divergence_bound = 1e6 m: it stops at once; the first runs on.
    spec = load_spec(write_spec(tmp_path, '[grid]\n"fleet.offset" = [[-1.0, 0.5, 0.2], [2e6, 0.0, 0.0]]\n'))
    outcome = run_sweep(spec, tmp_path / "out", workers=0, netcdf=True)
    rows = outcome.table.to_pylist()
    assert sorted(p.name for p in (tmp_path / "out" / "runs").iterdir()) == ["000000"]  # the finished run's Result
    assert xr_open((tmp_path / "out" / "runs" / "000000" / "result.nc").read_bytes()).sizes["vehicle"] == 3
    assert [r["status"] for r in rows] == ["ok", "diverged"] and outcome.counts == {"diverged": 1, "ok": 1}
    assert rows[0]["error"] is None and rows[0]["metric.tracking_error.rms_m"] > 0
    # the start itself is out of range, so the error says so (no step size would help)
    assert rows[1]["error"].startswith("the initial state of AUV1 is out of range at t = 0 s"), rows[1]["error"]
    assert "divergence_bound" in rows[1]["error"] and rows[1]["metric.tracking_error.rms_m"] is None
    assert rows[1]["fleet.offset"] == [2e6, 0.0, 0.0]


@pytest.mark.slow
def test_a_rerun_skips_recorded_runs_and_completes_a_lost_batch(tmp_path):
    spec = load_spec(write_spec(tmp_path, MC))
    out = tmp_path / "out"
    first = run_sweep(spec, out, workers=0, batch_size=1)
    parts = sorted((out / "parts").iterdir())
    assert first.skipped == 0 and len(parts) == 3
    again = run_sweep(spec, out, workers=0, batch_size=1)
    assert again.skipped == 3 and sorted((out / "parts").iterdir()) == parts
    assert comparable(again.table) == comparable(first.table)
    # Another seed changes every run's document: nothing is skipped, and the table holds the new runs;
    # going back to the first seed finds the first runs again.
    reseeded = load_spec(write_spec(tmp_path, MC.replace("seed = 4", "seed = 5")))
    other = run_sweep(reseeded, out, workers=0, batch_size=1)
    assert other.skipped == 0 and other.table.column("scenario_sha").to_pylist() == [r.sha for r in expand(reseeded)]
    write_spec(tmp_path, MC)
    assert run_sweep(spec, out, workers=0, batch_size=1).skipped == 3
    parts[1].unlink()  # a batch that was in flight when the sweep was killed
    third = run_sweep(spec, out, workers=0, batch_size=1)
    assert third.skipped == 2 and third.table.num_rows == 3
    assert comparable(third.table) == comparable(first.table)


@pytest.mark.slow
def test_the_report_has_a_figure_per_varying_entry_and_the_tables_statistics(tmp_path):
    from shoal.sweep.report import write_report

    spec = load_spec(write_spec(tmp_path, MC))
    out = tmp_path / "out"
    table = run_sweep(spec, out, workers=0).table
    files = write_report(table, spec.swept_keys, spec.name, out / "report")
    # model.mass has 4 entries, fleet.offset 3, each varying: 7 figures against them
    assert files[0] == "distributions.png" and files[-1] == "summary.md" and len(files) == 2 + 4 + 3
    assert all((out / "report" / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for f in files[:-1])
    summary = (out / "report" / "summary.md").read_text()
    rms = np.array(table.column("metric.tracking_error.rms_m").to_pylist())
    stats = [rms.mean(), rms.std(ddof=1), rms.min(), *np.quantile(rms, [0.05, 0.5, 0.95]), rms.max()]
    assert f"| tracking_error.rms_m | 3 | {' | '.join(f'{v:.4g}' for v in stats)} |" in summary


# -- real Dask clusters ------------------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(tmp_path):
    env = dict(os.environ)
    src = str(Path(shoal.__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    env["SHOAL_JAX_CACHE_DIR"] = str(tmp_path / "jax-cache")
    return env


class Cluster:
    """A `dask scheduler` and `dask worker` processes on 127.0.0.1, started and stopped by the test."""

    def __init__(self, tmp_path, n_workers=2, allowed_failures=3):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.env = _env(tmp_path)
        dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
        scheduler_env = {**self.env, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": str(allowed_failures)}
        self.scheduler = subprocess.Popen(
            [*dask, "--host", "127.0.0.1", "--port", str(self.port), "--dashboard-address", ":0", "--no-show"],
            env=scheduler_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        self.workers = [
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", self.address, "--nthreads", "1", "--no-nanny",
                 "--host", "127.0.0.1", "--dashboard-address", ":0"],
                env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )
            for _ in range(n_workers)
        ]
        from distributed import Client

        with Client(self.address, timeout="30s") as client:
            client.wait_for_workers(n_workers, timeout=60)

    def close(self):
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(3)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.fixture
def cluster(tmp_path, request):
    # allowed_failures = 0 (the kill test): a batch whose worker dies is lost, not run again elsewhere
    c = Cluster(tmp_path, allowed_failures=getattr(request, "param", 3))
    try:
        yield c
    finally:
        c.close()


def _same_tables(a, b):
    ra, rb = comparable(a), comparable(b)
    assert len(ra) == len(rb)
    for x, y in zip(ra, rb, strict=True):
        assert x.keys() == y.keys()
        for k in x:
            if isinstance(x[k], float):
                assert x[k] == pytest.approx(y[k], rel=1e-12, abs=1e-15), k
            else:
                assert x[k] == y[k], k


@pytest.mark.slow
def test_a_cluster_gives_the_table_of_the_embedded_cluster(tmp_path, cluster, monkeypatch):
    spec = load_spec(write_spec(tmp_path, MC))
    for k, v in cluster.env.items():
        monkeypatch.setenv(k, v)  # the embedded cluster's workers: the same code and cache
    embedded = run_sweep(spec, tmp_path / "embedded", workers=2, batch_size=2)
    remote = run_sweep(spec, tmp_path / "remote", scheduler=cluster.address, batch_size=2)
    assert embedded.counts == {"ok": 3} and remote.counts == {"ok": 3}
    workers = set(remote.table.column("worker").to_pylist())
    assert len(workers) >= 1 and all(str(os.getpid()) not in w for w in workers)  # it ran on the cluster
    _same_tables(embedded.table, remote.table)


@pytest.mark.slow
@pytest.mark.parametrize("cluster", [0], indirect=True)
def test_killing_a_worker_loses_nothing_written_and_a_rerun_completes(tmp_path, cluster):
    spec_path = write_spec(tmp_path, MC.replace("runs = 3", "runs = 8"), duration=5.0)
    out = tmp_path / "out"
    sweep = subprocess.Popen(
        [sys.executable, "-m", "shoal.cli", "sweep", str(spec_path), "--out", str(out), "--scheduler",
         cluster.address, "--batch-size", "1", "--no-report", "--no-progress"],
        env=cluster.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    parts_dir = out / "parts"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(parts_dir.glob("part-*.parquet"))) < 2:
        time.sleep(0.05)
    written = {p: p.read_bytes() for p in parts_dir.glob("part-*.parquet")}
    assert len(written) >= 2
    cluster.workers[0].send_signal(signal.SIGKILL)
    _, err = sweep.communicate(timeout=180)
    # The killed worker's batch is lost (it was running one; in the rare case that it was between
    # batches, the other worker finishes the sweep): the sweep says so in one line, exit code 1.
    assert sweep.returncode in (0, 1), err
    if sweep.returncode == 1:
        assert err.count("\n") == 1 and "runs were not finished" in err and "rerun the same command" in err, err
    print(f"sweep exit code after the kill: {sweep.returncode}; {len(written)} parts written before it")
    for p, data in written.items():
        assert p.read_bytes() == data  # nothing already written was lost or changed
    rerun = run_sweep(load_spec(spec_path), out, workers=0, batch_size=4)
    assert rerun.skipped >= len(written) and rerun.counts == {"ok": 8}
    reference = run_sweep(load_spec(spec_path), tmp_path / "reference", workers=0, batch_size=8)
    _same_tables(reference.table, rerun.table)


@pytest.mark.slow
def test_ctrl_c_stops_a_sweep_with_one_line_and_keeps_finished_batches(tmp_path):
    """Ctrl-C in a terminal: SIGINT to the whole process group, the embedded cluster's workers too."""
    import psutil

    spec_path = write_spec(tmp_path, MC.replace("runs = 3", "runs = 40"), duration=5.0)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "shoal.cli", "sweep", str(spec_path), "--out", str(out), "--workers", "2",
         "--batch-size", "1", "--no-progress"],
        env=_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((out / "parts").glob("part-*.parquet")):
        time.sleep(0.05)
    children = psutil.Process(proc.pid).children(recursive=True)
    assert len(children) >= 2  # the cluster's worker processes
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)  # only so that a hang fails the test
    assert proc.returncode == 130 and err.strip().splitlines() == ["interrupted"], err
    _, alive = psutil.wait_procs(children, timeout=10)
    assert not alive
    assert not (out / "results.parquet").exists() and not list(out.rglob("*.part"))
    parts = list((out / "parts").glob("part-*.parquet"))
    assert 0 < len(parts) < 40  # stopped part-way: the 40 one-run batches did not all run
    import pyarrow.parquet as pq

    assert all(pq.read_table(p).num_rows == 1 for p in parts)  # every part complete


def test_the_controller_study_draws_the_same_realisations_under_every_controller():
    root = Path(__file__).resolve().parent.parent
    spec = load_spec(root / "examples" / "controllers_monte_carlo.toml")
    runs = expand(spec)
    assert len(runs) == 100
    by_controller: dict = {}
    for run in runs:
        by_controller.setdefault(run.document["controller"]["name"], []).append(run.document["environment"]["seed"])
    assert sorted(by_controller) == ["adaptive", "adaptive_projection", "computed_torque", "pd", "smc"]
    seeds = list(by_controller.values())
    assert all(s == seeds[0] for s in seeds) and len(set(seeds[0])) == 20
