"""Hardening: bad input, special files, output locations, publishing, interruption, large fleets.

Fast checks of each guarantee in the README's "What Shoal guarantees on bad input and
interruption"; the generated inputs and the real-process checks are in test_fuzz.py.
"""

from __future__ import annotations

import math
import os
import re
import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from measure import log_bytes_per_sample
from shoal import cli, metrics
from shoal.errors import MESSAGE_LIMIT, DivergenceError, ScenarioError, ShoalError, one_line, short_repr
from shoal.scenario import build, builtin_names, load, validate
from shoal.scenario.loader import MAX_SCENARIO_BYTES, parse_toml, read_source
from shoal.scenario.preflight import MAX_STEPS, estimate, preflight
from shoal.sim.result import make_dataset
from shoal.sim.system import plant_variables

runner = CliRunner()

TINY = """
name = "{name}"
[simulation]
duration = 1.0
dt = 0.01
log_every = 10
[path]
type = "line"
[fleet]
count = 3
"""


def tiny_doc(**simulation) -> dict:
    doc = parse_toml(TINY.format(name="tiny"), "test")
    doc["simulation"].update(simulation)
    return doc


@pytest.fixture(autouse=True)
def _fresh_interrupt_state():
    cli._Interrupt.seen, cli._Interrupt.reported, cli._Interrupt.deferred = False, False, 0
    yield
    cli._Interrupt.seen, cli._Interrupt.reported, cli._Interrupt.deferred = False, False, 0


def tree(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` with its bytes (None for folders)."""
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = None if p.is_dir() else p.read_bytes()
    return out


# -- messages ---------------------------------------------------------------------------------


def test_one_line_escapes_control_characters_and_bounds_the_length():
    assert one_line("a\nb\x00c\td\x1b[31m") == "a\\nb\\x00c\\td\\x1b[31m"
    assert one_line("plain [[vehicles]] é") == "plain [[vehicles]] é"
    long = "start " + "x" * 10_000 + " (and 2 more problems)"
    short = one_line(long)
    assert len(short) <= MESSAGE_LIMIT and "\n" not in short
    assert short.startswith("start ") and short.endswith("(and 2 more problems)")
    kept = short.split(" ... (")[0] + short.split(" characters left out) ... ")[1]
    assert int(short.split(" ... (")[1].split(" ")[0]) == len(long) - len(kept)
    assert short_repr("y" * 1000).endswith("(1002 characters)") and len(short_repr("y" * 1000)) < 220


def test_a_huge_wrong_value_is_not_echoed_whole(tmp_path):
    f = tmp_path / "huge.toml"
    f.write_text(TINY.format(name="h").replace("duration = 1.0", "duration = [" + "1, " * 100_000 + "1]"))
    with pytest.raises(ScenarioError) as info:
        load(f)
    msg = str(info.value)
    assert "simulation.duration" in msg and len(msg) <= MESSAGE_LIMIT and "characters left out" in msg


def test_bracketed_text_reaches_the_terminal(tmp_path):
    f = tmp_path / "none.toml"
    f.write_text('name = "x"\n')
    res = runner.invoke(cli.app, ["validate", str(f)])
    assert res.exit_code == 1
    assert "give either [[vehicles]] (one table per vehicle) or [fleet] (a generated fleet)" in res.output


# -- files --------------------------------------------------------------------------------------


def _in_thread(fn, timeout=10.0):
    box = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001
            box["error"] = exc

    th = threading.Thread(target=target, daemon=True)
    th.start()
    th.join(timeout)
    assert not th.is_alive(), "reading hung"
    return box


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_refused_without_hanging(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    box = _in_thread(lambda: read_source(fifo))
    assert isinstance(box.get("error"), ScenarioError)
    assert "not a regular file" in str(box["error"])


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero here")
def test_a_device_is_refused_without_reading_it():
    box = _in_thread(lambda: read_source("/dev/zero"))
    assert isinstance(box.get("error"), ScenarioError) and "not a regular file" in str(box["error"])


def test_a_file_over_the_size_limit_is_refused(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * MAX_SCENARIO_BYTES + "\n")
    with pytest.raises(ScenarioError, match=r"more than the 1024 KiB a scenario file may have"):
        read_source(big)
    ok = tmp_path / "ok.toml"
    ok.write_text("# " + "x" * (MAX_SCENARIO_BYTES - 10) + "\n")
    assert read_source(ok)[0].startswith("# x")


def test_a_byte_order_mark_is_accepted(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + TINY.format(name="bom").encode())
    assert load(f).name == "bom"
    assert parse_toml("\ufeffname = 'x'\n", "text") == {"name": "x"}


def test_a_folder_or_file_named_like_a_builtin_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").mkdir()
    assert load("paper").name == "paper"
    (tmp_path / "wedge_survey").write_text("not toml [")
    assert load("wedge_survey").name == "wedge_survey"
    with pytest.raises(ScenarioError, match="is a folder"):
        load("./paper")
    (tmp_path / "mine").write_text(TINY.format(name="mine"))  # a bare name that is no built-in: a file
    assert load("mine").name == "mine"


# -- schema bounds --------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [-1, -(2**63), 2**64])
def test_seeds_numpy_cannot_take_are_refused(seed):
    doc = tiny_doc()
    doc["fleet"]["seed"] = seed
    with pytest.raises(ScenarioError, match=r"fleet\.seed"):
        validate(doc)


def test_the_largest_seed_works():
    doc = tiny_doc()
    doc["fleet"]["seed"] = 2**63 - 1
    assert validate(doc).fleet.seed == 2**63 - 1


@pytest.mark.parametrize("bad", ["a\x00b", "a\nb", "\x1b[2J", "tab\there", "x" * 201])
def test_names_with_control_characters_are_refused(bad):
    doc = tiny_doc()
    doc["name"] = bad
    with pytest.raises(ScenarioError) as info:
        validate(doc)
    msg = str(info.value)
    assert msg.startswith("scenario: name:") and msg.isprintable()
    vdoc = {"name": "v", "vehicles": [{"name": bad, "eta0": [0.0] * 6}]}
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.name"):
        validate(vdoc)


def test_printable_names_of_any_script_are_kept():
    doc = tiny_doc()
    doc["name"] = "essai é/../[x] 漢字"
    assert validate(doc).name == "essai é/../[x] 漢字"


# -- pre-flight ---------------------------------------------------------------------------------


def _fake(n=3, **sim):
    defaults = {"duration": 10.0, "dt": 0.01, "log_every": 10, "solver": "rk4", "rtol": 1e-8, "atol": 1e-8}
    defaults |= {"max_steps": 2_000_000} | sim
    return SimpleNamespace(simulation=SimpleNamespace(**defaults), n_vehicles=n)


def _real(n=3, **simulation):
    """The TINY scenario with ``n`` vehicles: one that passes every check but the one tested
    (the log check sizes the built closed loop, which a stand-in like :func:`_fake` has not)."""
    doc = tiny_doc(**simulation)
    doc["fleet"]["count"] = n
    return validate(doc)


def test_preflight_accepts_every_builtin():
    for name in builtin_names():
        preflight(load(name))


@pytest.mark.parametrize("dt", [5e-324, 1e-310, 1e-200])
def test_preflight_refuses_a_step_count_that_overflows(dt):
    sc = validate(tiny_doc(dt=dt))
    with pytest.raises(ScenarioError, match=r"raise simulation\.dt or shorten simulation\.duration"):
        preflight(sc)


def test_preflight_refuses_too_many_steps_with_the_numbers():
    with pytest.raises(ScenarioError) as info:
        preflight(_fake(duration=1e8, dt=0.01))
    assert "1e+10 steps" in str(info.value) and f"{MAX_STEPS:.0e}" in str(info.value)
    preflight(_real(duration=1e6, dt=0.01), memory_budget=1 << 50)  # 1e8 steps: allowed


def test_preflight_refuses_a_log_beyond_the_memory_budget():
    sc = _real(n=1000, duration=1e5, dt=0.01, log_every=1)  # 1e7 samples x 1000 vehicles
    with pytest.raises(ScenarioError) as info:
        preflight(sc, memory_budget=8 << 30)
    msg = str(info.value)
    assert "simulation.log_every (now 1)" in msg and "duration (now 100000 s)" in msg and "8 GiB" in msg
    # The floats per vehicle and sample are those a real short run of the same fleet holds.
    sc3 = _real(n=3, duration=1.0, dt=0.01, log_every=10)
    floats = log_bytes_per_sample(sc3) / (sc3.n_vehicles * 8)
    assert estimate(sc)["floats"] == math.ceil(floats) and f"x 1000 vehicles x {math.ceil(floats)} floats" in msg
    bytes_needed = (1e7 + 2) * 1000 * math.ceil(floats) * 8
    preflight(sc, memory_budget=int(bytes_needed) + 1)
    with pytest.raises(ScenarioError, match="memory budget"):
        preflight(sc, memory_budget=int(bytes_needed) - 1)


@pytest.mark.parametrize("name", ["paper_realistic_links", "helix_ring", "bluerov2_helix"])
def test_the_log_estimate_is_what_a_run_holds(name):
    """Sensors, a filter, links, a consensus state, thrusters: each counted as a short run logs it."""
    from shoal.scenario import with_overrides

    sc = with_overrides(load(name), duration=1.0)
    est = estimate(sc)
    assert est["floats"] == math.ceil(log_bytes_per_sample(sc) / (sc.n_vehicles * 8))
    assert est["log_bytes"] == est["samples"] * sc.n_vehicles * est["floats"] * 8


def test_preflight_assembles_the_loop_once_for_its_build(monkeypatch):
    import importlib

    build_mod = importlib.import_module("shoal.scenario.build")  # the module (shoal.scenario.build is the function)
    calls = []
    assemble = build_mod.assemble
    monkeypatch.setattr(build_mod, "assemble", lambda sc: calls.append(sc) or assemble(sc))
    sc = _real()
    preflight(sc)  # as `shoal run` does, before the run builds
    b = build(sc)
    assert calls == [sc] and set(b.x0) >= {"eta", "nu", "effort"}
    build(sc)  # a second build of the same scenario assembles anew (the loop is handed over once)
    assert len(calls) == 2


@pytest.mark.parametrize("key", ["rtol", "atol"])
def test_preflight_refuses_tolerances_float64_cannot_deliver(key):
    with pytest.raises(ScenarioError, match=rf"simulation\.{key} = 1e-15 is below 1e-13"):
        preflight(_fake(solver="kvaerno5", **{key: 1e-15}))
    preflight(_real(solver="rk4", **{key: 1e-15}))  # rk4 has no tolerances
    preflight(_real(solver="kvaerno5", **{key: 1e-13}))


def test_preflight_bounds_the_adaptive_step_budget():
    with pytest.raises(ScenarioError, match=r"simulation\.max_steps"):
        preflight(_fake(solver="kvaerno5", max_steps=10**12))


def test_preflight_refuses_all_pairs_of_a_huge_fleet():
    sc = _fake(n=100_000)
    sc.formation = SimpleNamespace(pairs="all")
    with pytest.raises(ScenarioError, match=r'formation\.pairs = "all"'):
        preflight(sc)


def test_a_control_character_in_a_generated_name_is_refused_before_running():
    doc = tiny_doc()
    doc["fleet"]["name_prefix"] = "A\x00"
    with pytest.raises(ScenarioError, match="control character"):
        preflight(validate(doc))


# -- metrics on large fleets -------------------------------------------------------------------


def _fleet_ds(positions, offsets=None):
    """A Result of vehicles at ``positions`` (T, N, 3) with references on them."""
    n_t, n = positions.shape[:2]
    eta = np.zeros((n_t, n, 6))
    eta[..., :3] = positions
    z6 = np.zeros((n_t, n, 6))
    values = {"eta": eta, "nu": z6, "control_effort": np.zeros((n_t, n)), "eta_ref": eta.copy(), "nu_ref": z6, "tau": z6}
    names = [f"v{i}" for i in range(n)]
    ds = make_dataset(np.arange(n_t, dtype=float), values, plant_variables(), names=names, attrs={})
    if offsets is not None:
        from shoal.sim.result import add_formation

        add_formation(ds, [(i, i + 1) for i in range(n - 1)], offsets)
    return ds


def _brute_min(p):
    d = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)
    d[:, np.arange(p.shape[1]), np.arange(p.shape[1])] = np.inf
    return float(d.min())


def test_min_separation_chunked_and_kd_tree_agree_with_brute_force(monkeypatch):
    rng = np.random.default_rng(3)
    p = rng.uniform(-50, 50, size=(7, 60, 3))
    ds = _fleet_ds(p)
    expected = _brute_min(p)
    assert metrics.min_separation(ds) == pytest.approx(expected, rel=1e-12)
    monkeypatch.setattr(metrics, "ALL_PAIRS_BUDGET", 10)  # forces the k-d tree
    assert metrics.min_separation(ds) == pytest.approx(expected, rel=1e-12)
    assert metrics.min_separation(_fleet_ds(p[:, :1])) is None


def test_a_fleet_too_large_for_all_pairs_gets_null_with_a_reason():
    rng = np.random.default_rng(4)
    n = 12_000  # 7.2e7 pairs per sample: all pairs as tuples would take gigabytes
    p = np.zeros((2, n, 3))
    p[:, :, 0] = np.arange(n) * 5.0
    p[1] += rng.uniform(-0.1, 0.1, size=(n, 3))
    offsets = np.zeros((n, 3))
    offsets[:, 1] = np.arange(n) * 5.0
    m = metrics.compute(_fleet_ds(p, offsets))
    assert m["formation_error_all_pairs"] is None
    assert "not computed" in m["formation_error_all_pairs_note"]
    assert m["formation_error_edges"]["pairs"] == n - 1
    assert 4.6 < m["min_separation_m"] <= 5.0


def test_all_pairs_summary_matches_the_definition():
    rng = np.random.default_rng(5)
    p = rng.uniform(-20, 20, size=(5, 6, 3))
    offsets = rng.uniform(-5, 5, size=(6, 3))
    ds = _fleet_ds(p, offsets)
    summary = metrics.compute(ds)["formation_error_all_pairs"]
    rms, worst = metrics.formation_error(ds, metrics.all_pairs(ds))
    assert summary["pairs"] == 15
    assert summary["final_max_m"] == pytest.approx(worst[-1], rel=1e-12)
    assert summary["rms_over_run_m"] == pytest.approx(np.sqrt(np.mean(rms**2)), rel=1e-12)


# -- output locations ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "expected"),
    [("paper", "paper"), ("../../evil", "_.._evil"), ("/etc/passwd", "_etc_passwd"), ("..", "scenario"),
     (".hidden", "hidden"), ("a b\x00c", "a_b_c"), ("", "scenario"), ("x" * 300, "x" * cli.SLUG_LIMIT)],
)  # fmt: skip
def test_slug(name, expected):
    assert cli.slug(name) == expected


def test_default_out_names_the_overrides():
    assert cli.default_out("paper") == Path("runs/paper")
    assert cli.default_out("paper", duration=100.0) == Path("runs/paper-duration100")
    assert cli.default_out("paper", duration=100.0, dt=0.005) == Path("runs/paper-duration100-dt0.005")
    assert cli.default_out("../x", dt=1e-6) == Path("runs/_x-dt1e-06")


# -- publishing -----------------------------------------------------------------------------------


def _stage(out: Path, files: dict[str, str]) -> cli._Staging:
    stage = cli._Staging(out)
    staging = stage.open()
    for rel, text in files.items():
        (staging / rel).parent.mkdir(parents=True, exist_ok=True)
        (staging / rel).write_text(text)
    return stage


def _siblings(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith("."))


def test_publish_into_a_new_folder_is_one_rename(tmp_path):
    out = tmp_path / "a" / "b" / "out"
    stage = _stage(out, {"result.nc": "new", "figures/fig05_trajectories_3d.png": "f"})
    assert stage.publish(["result.nc", "figures/fig05_trajectories_3d.png"]) == ([], [])
    assert tree(out) == {"figures": None, "figures/fig05_trajectories_3d.png": b"f", "result.nc": b"new"}
    assert _siblings(out) == []


def test_publish_replaces_exactly_its_files_and_says_so(tmp_path):
    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    for rel, text in {"result.nc": "old", "notes.txt": "mine", "figures/mine.png": "mine",
                      "figures/fig05_trajectories_3d.png": "old", "figures/fig11_distance_12.png": "old"}.items():  # fmt: skip
        (out / rel).write_text(text)
    files = ["result.nc", "metrics.json", "figures/fig05_trajectories_3d.png"]
    stage = _stage(out, dict.fromkeys(files, "new"))
    stale = [f"figures/{n}" for n in cli.SHOAL_FIGURES]
    replaced, removed = stage.publish(files, stale=stale)
    assert replaced == ["result.nc", "figures/fig05_trajectories_3d.png"]
    assert removed == ["figures/fig11_distance_12.png"]
    assert tree(out) == {
        "figures": None, "figures/fig05_trajectories_3d.png": b"new", "figures/mine.png": b"mine",
        "metrics.json": b"new", "notes.txt": b"mine", "result.nc": b"new",
    }  # fmt: skip
    assert _siblings(out) == []


def test_a_failed_publish_leaves_the_folder_as_it_was(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.nc").write_text("old")
    (out / "figures").write_text("a file where the figures folder would go")
    before = tree(out)
    stage = _stage(out, {"result.nc": "new", "figures/fig05_trajectories_3d.png": "new"})
    with pytest.raises(ShoalError, match="left as they were"):
        stage.publish(["result.nc", "figures/fig05_trajectories_3d.png"])
    stage.discard()
    assert tree(out) == before and _siblings(out) == []


def test_a_folder_where_a_result_file_goes_is_never_moved(tmp_path):
    out = tmp_path / "out"
    (out / "result.nc").mkdir(parents=True)
    (out / "result.nc" / "yours.txt").write_text("mine")
    (out / "metrics.json").write_text("old")
    before = tree(out)
    stage = _stage(out, {"metrics.json": "new", "result.nc": "new"})
    with pytest.raises(ShoalError, match="result.nc is a folder"):
        stage.publish(["metrics.json", "result.nc"])
    stage.discard()
    assert tree(out) == before and _siblings(out) == []


def test_an_interrupt_during_publish_undoes_it(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.nc").write_text("old")
    before = tree(out)
    stage = _stage(out, {"result.nc": "new", "metrics.json": "new"})
    cli._Interrupt.seen = True  # as if SIGINT arrived while the files were being swapped
    with pytest.raises(KeyboardInterrupt):
        stage.publish(["result.nc", "metrics.json"])
    stage.discard()
    assert tree(out) == before and _siblings(out) == []


def test_an_interrupt_while_a_new_out_is_renamed_undoes_it(tmp_path):
    stage = _stage(tmp_path / "new" / "out", {"result.nc": "new"})
    cli._Interrupt.seen = True
    with pytest.raises(KeyboardInterrupt):
        stage.publish(["result.nc"])
    stage.discard()
    assert list(tmp_path.iterdir()) == []


def test_discard_removes_the_folders_it_created(tmp_path):
    out = tmp_path / "new" / "deeper" / "out"
    stage = _stage(out, {"result.nc": "x"})
    stage.discard()
    assert list(tmp_path.iterdir()) == []


# -- the command line, with the simulation replaced by a recorded one ---------------------------


@pytest.fixture(scope="module")
def tiny_result():
    from shoal.runner import run

    return run(validate(parse_toml(TINY.format(name="tiny"), "test")))


@pytest.fixture
def fake_runner(monkeypatch, tiny_result):
    """``shoal.runner.run`` returns the recorded tiny result for any scenario named 'tiny*'."""
    import shoal.runner

    calls = []

    def fake(sc, progress=None):
        calls.append(sc.name)
        ds = tiny_result.copy()
        ds.attrs["scenario_name"] = sc.name
        return ds

    monkeypatch.setattr(shoal.runner, "run", fake)
    return calls


def _tiny_file(tmp_path, name="tiny") -> Path:
    f = tmp_path / f"{cli.slug(name)}.toml"
    f.write_text(TINY.format(name=name.replace("\\", "\\\\").replace('"', '\\"')))
    return f


def _last_line(res) -> str:
    return res.output.strip().splitlines()[-1]


STAGES = {
    "loading": ("shoal.scenario.loader", "read_source"),
    "simulating": ("shoal.runner", "run"),
    "metrics": ("shoal.metrics", "compute"),
    "writing the result": ("shoal.sim.result", "save"),
    "drawing figures": ("shoal.plots.paper", "start_paper_figures"),
}


@pytest.mark.parametrize("stage", list(STAGES))
def test_ctrl_c_at_every_stage_leaves_out_as_it_was(stage, tmp_path, monkeypatch, fake_runner):
    import importlib

    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "mine.png").write_text("mine")
    (out / "scenario.toml").write_text('name = "tiny"\n')
    before = tree(out)
    module, attr = STAGES[stage]

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(importlib.import_module(module), attr, interrupt)
    res = runner.invoke(cli.app, ["run", str(_tiny_file(tmp_path)), "--out", str(out), "--no-progress"])
    assert res.exit_code == 130, res.output
    assert _last_line(res) == "interrupted" and "Traceback" not in res.output
    assert tree(out) == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_ctrl_c_leaves_no_out_it_created(tmp_path, monkeypatch, fake_runner):
    import shoal.sim.result

    monkeypatch.setattr(shoal.sim.result, "save", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    out = tmp_path / "new" / "out"
    res = runner.invoke(cli.app, ["run", str(_tiny_file(tmp_path)), "--out", str(out), "--no-progress"])
    assert res.exit_code == 130 and _last_line(res) == "interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.toml"]


def test_a_failed_run_leaves_no_out_it_created(tmp_path, monkeypatch, fake_runner):
    import shoal.runner

    def diverge(sc, progress=None):
        raise DivergenceError("rk4 diverged at t = 0.01 s, AUV1: ...; use a smaller dt")

    monkeypatch.setattr(shoal.runner, "run", diverge)
    res = runner.invoke(
        cli.app, ["run", str(_tiny_file(tmp_path)), "--out", str(tmp_path / "a" / "out"), "--no-progress"]
    )
    assert res.exit_code == 1 and res.output.startswith("error: rk4 diverged")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.toml"]


def test_a_scenario_name_cannot_write_outside_runs(tmp_path, monkeypatch, fake_runner):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for name in ("tiny../../escape", "/tmp/tiny_absolute", "..", "tiny\\b"):
        res = runner.invoke(cli.app, ["run", str(_tiny_file(work, name)), "--no-progress", "--no-figures"])
        assert res.exit_code == 0, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["work"]
    assert sorted(p.name for p in (work / "runs").iterdir()) == [
        "_tmp_tiny_absolute", "scenario", "tiny.._.._escape", "tiny_b"
    ]  # fmt: skip


def test_a_run_with_overrides_does_not_land_on_the_plain_runs_folder(tmp_path, monkeypatch, fake_runner):
    monkeypatch.chdir(tmp_path)
    f = _tiny_file(tmp_path)
    assert runner.invoke(cli.app, ["run", str(f), "--no-progress", "--no-figures"]).exit_code == 0
    before = tree(tmp_path / "runs" / "tiny")
    res = runner.invoke(cli.app, ["run", str(f), "--duration", "0.5", "--no-progress", "--no-figures"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["tiny", "tiny-duration0.5"]
    assert tree(tmp_path / "runs" / "tiny") == before


@pytest.mark.slow
def test_rerun_keeps_the_users_files_and_a_different_scenario_needs_force(tmp_path, fake_runner):
    out = tmp_path / "out"
    args = ["--out", str(out), "--no-progress"]
    res = runner.invoke(cli.app, ["run", str(_tiny_file(tmp_path)), *args])
    assert res.exit_code == 0, res.output
    (out / "figures" / "mine.txt").write_text("mine")
    res = runner.invoke(cli.app, ["run", str(_tiny_file(tmp_path)), *args])
    assert res.exit_code == 0 and "replaced in" in res.output and "result.nc" in res.output
    assert (out / "figures" / "mine.txt").read_text() == "mine"
    before = tree(out)
    other = _tiny_file(tmp_path, "tiny_other")
    res = runner.invoke(cli.app, ["run", str(other), *args])
    assert res.exit_code == 1 and "holds the result of scenario 'tiny', not 'tiny_other'" in res.output
    assert "--force" in res.output and tree(out) == before
    res = runner.invoke(cli.app, ["run", str(other), *args, "--force", "--no-figures"])
    assert res.exit_code == 0 and "removed from" in res.output
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["mine.txt"]
    assert load(out / "scenario.toml").name == "tiny_other"


@pytest.mark.slow
def test_one_vehicle_is_not_silent_about_figures(tmp_path, fake_runner):
    f = tmp_path / "one.toml"
    f.write_text(TINY.format(name="tiny1").replace("count = 3", "count = 1"))
    out = tmp_path / "out"
    res = runner.invoke(cli.app, ["run", str(f), "--out", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    drawn = (out / "figures").is_dir() and any((out / "figures").iterdir())
    assert drawn or "figures not drawn" in res.output


def test_compare_names_the_failing_run_and_writes_nothing(tmp_path, monkeypatch, fake_runner):
    import shoal.runner

    fake = shoal.runner.run

    def second_fails(sc, progress=None):
        if sc.name.endswith("consensus"):
            raise DivergenceError("rk4 diverged at t = 0.5 s, AUV2: ...")
        return fake(sc, progress)

    monkeypatch.setattr(shoal.runner, "run", second_fails)
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    f = _tiny_file(tmp_path)
    res = runner.invoke(cli.app, ["compare", str(f), "-s", "virtual_structure", "-s", "consensus", "--out", str(out)])
    assert res.exit_code == 1
    assert "run 'tiny-consensus' (2 of 2): rk4 diverged" in res.output and "nothing was written" in res.output
    assert tree(out) == {"keep.txt": b"mine"}


def test_compare_labels_are_safe_and_collisions_refused(tmp_path, fake_runner):
    out = tmp_path / "cmp"
    dotdot = _tiny_file(tmp_path, "..")
    res = runner.invoke(cli.app, ["compare", str(dotdot), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp", "scenario.toml"]
    assert (out / "scenario" / "result.nc").is_file()
    a, b = _tiny_file(tmp_path, "x/y"), tmp_path / "b.toml"
    b.write_text(TINY.format(name="x_y"))
    res = runner.invoke(cli.app, ["compare", str(a), str(b), "--out", str(tmp_path / "c2")])
    assert res.exit_code == 1 and "share the label x_y" in res.output
    assert not (tmp_path / "c2").exists()


def test_the_real_sigint_handler_records_swallowed_interrupts():
    # A KeyboardInterrupt swallowed in a callback is recorded by the unraisable hook, not printed.
    old = sys.unraisablehook
    try:
        cli.install_sigint_handler()
        hook = sys.unraisablehook
        hook(SimpleNamespace(exc_value=KeyboardInterrupt(), exc_type=KeyboardInterrupt))
        assert cli._Interrupt.seen
        with pytest.raises(KeyboardInterrupt):
            cli._checkpoint()
    finally:
        import signal

        signal.signal(signal.SIGINT, signal.default_int_handler)
        sys.unraisablehook = old


@pytest.mark.parametrize("show_progress", [False, True])
def test_an_interrupt_recorded_but_swallowed_stops_the_run_while_compiling(monkeypatch, show_progress):
    # A SIGINT whose KeyboardInterrupt was swallowed where it landed (C-extension code, a gc hook)
    # leaves only the record. The engine's callbacks raise it while compiling, before any chunk
    # is integrated, not at the end of the run (seen in CI: a 6000 s run went on to 100 %).
    import shoal.runner
    fractions = []
    real = shoal.runner.simulate

    def spy(*args, progress=None, **kwargs):
        return real(*args, progress=lambda f: (fractions.append(f), progress(f)), **kwargs)

    monkeypatch.setattr(shoal.runner, "simulate", spy)
    sc = validate(tiny_doc(duration=100.0))
    cli._Interrupt.seen = True
    with pytest.raises(KeyboardInterrupt):
        cli._simulate(sc, show_progress)
    assert fractions == [0.0]


FLEET_DOC = {"simulation": {"duration": 1.0, "dt": 0.01, "solver": "rk4", "log_every": 10}, "path": {"type": "line"}}


def test_a_negative_zero_spread_draws_as_zero():
    """-0.0 passes the spread's bound (it equals 0), and NumPy refuses uniform(0.0, -0.0): it is drawn as 0."""
    starts = [
        np.asarray(build(validate({**FLEET_DOC, "fleet": {"count": 3, "position_spread": s, "heading_spread": s}}, "t")).x0["eta"])
        for s in (-0.0, 0.0)
    ]
    np.testing.assert_array_equal(starts[0], starts[1])


@pytest.mark.parametrize(
    "fleet, message",
    [
        ({"count": 3, "position_spread": 1.7e308}, "fleet.position_spread = 1.7e+308 m is too large to draw from"),
        ({"count": 3, "heading_spread": 1.7e308}, "fleet.heading_spread = 1.7e+308 rad is too large to draw from"),
        (
            {"count": 3, "initial": "uniform_box", "low": [-1.7e308, 0, 0], "high": [1.7e308, 1, 1]},
            "m are too far apart to draw from",
        ),
    ],
)
def test_a_spread_numpy_cannot_draw_is_one_line(fleet, message):
    with pytest.raises(ShoalError, match=re.escape(message)) as info:
        preflight(validate({**FLEET_DOC, "fleet": fleet}, "t"))
    assert "\n" not in str(info.value)
