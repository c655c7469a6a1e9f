"""Fuzz and fault suite: generated scenario documents, files and command lines, and real interrupts.

Every generated input must either work or end in a :class:`ShoalError` whose message is one
printable line; the real ``shoal`` process must answer with exit code 0 or 1 (130 when
interrupted), one ``error:`` line and no traceback, and must change nothing outside ``--out``.
The process and simulation checks are marked ``slow``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from shoal.errors import MESSAGE_LIMIT, ShoalError
from shoal.scenario import to_toml, validate
from shoal.scenario.loader import load, parse_toml
from shoal.scenario.preflight import preflight

FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FEW = settings(max_examples=6, deadline=None, suppress_health_check=list(HealthCheck))

BASE = {
    "name": "fuzz",
    "simulation": {"duration": 1.0, "dt": 0.01, "solver": "rk4", "log_every": 10},
    "path": {"type": "line"},
    "fleet": {"count": 3},
}
VEHICLES = [{"name": "a", "eta0": [0.0] * 6}, {"name": "b", "eta0": [0.0, 5.0, 0.0, 0.0, 0.0, 0.0]}]

NASTY_FLOATS = [0.0, -0.0, 5e-324, 1e-310, 1e-300, 1e-15, 1e-13, 1e-9, 1e300, 1.7976931348623157e308, -1.0]
NASTY_INTS = [0, 1, -1, 2, 2**31, 2**63 - 1, -(2**63), 2**64, 10**9, 100_001]
NASTY_STRINGS = ["../x", "/abs/path", "..", ".", "", "a\x00b", "\n", "\x1b[31m", "[[vehicles]]", "[fleet]",
                 "rk4", "kvaerno5", "line", "circle", "helix", "edges", "all", "ring", "complete", "é漢"]  # fmt: skip
KEYS = [
    "name", "description", "unknown_key",
    "simulation.duration", "simulation.dt", "simulation.log_every", "simulation.solver", "simulation.rtol",
    "simulation.atol", "simulation.max_steps", "simulation.divergence_bound", "simulation.unknown",
    "fleet.count", "fleet.seed", "fleet.name_prefix", "fleet.position_spread", "fleet.initial", "fleet.offset",
    "fleet.heading_spread", "formation.strategy", "formation.geometry", "formation.pairs", "formation.spacing",
    "formation.leaders", "formation.graph", "formation.heading", "path.type", "path.speed", "path.heading",
    "avoidance.enabled", "avoidance.safety_radius", "controller.K_D", "model.mass", "outputs.figures",
]  # fmt: skip

scalars = st.one_of(
    st.floats(0.001, 10.0),  # plausible values, so that many documents pass and are run further
    st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
    st.sampled_from(NASTY_FLOATS),
    st.integers(min_value=-(2**65), max_value=2**65),
    st.sampled_from(NASTY_INTS),
    st.integers(min_value=0, max_value=6),
    st.text(max_size=12),
    st.sampled_from(NASTY_STRINGS),
    st.booleans(),
)
values = st.one_of(
    scalars,
    st.lists(st.one_of(st.floats(-50, 50), st.integers(-2, 6)), max_size=7),
    st.lists(st.lists(st.integers(-1, 5), min_size=2, max_size=2), max_size=4),
    st.dictionaries(st.sampled_from(["a", "type", "name"]), scalars, max_size=2),
)

plausible = st.one_of(
    st.floats(0.01, 5.0),
    st.integers(1, 5),
    st.booleans(),
    st.sampled_from(["line", "circle", "helix", "rk4", "edges", "all", "ring", "virtual_structure", "consensus",
                     "leader_follower", "tangent", "fixed", "on_reference", "wedge", "column"]),
    st.lists(st.floats(0.5, 50.0), min_size=3, max_size=4),
)  # fmt: skip


def _set(doc: dict, key: str, value) -> None:
    *parents, last = key.split(".")
    for p in parents:
        if not isinstance(doc.get(p), dict):
            doc[p] = {}
        doc = doc[p]
    doc[last] = value


@st.composite
def documents(draw):
    """A scenario document: the base (a fleet or listed vehicles) with up to five keys set to anything."""
    import copy

    doc = copy.deepcopy(BASE)
    if draw(st.booleans()):
        del doc["fleet"]
        doc["vehicles"] = copy.deepcopy(VEHICLES)
    gentle = draw(st.booleans())  # half the documents get only plausible values, so more of them pass
    for key in draw(st.lists(st.sampled_from(KEYS), max_size=4)):
        value = draw(plausible if gentle else values)
        if key == "fleet.count" and isinstance(value, int) and 50 < value <= 100_000:
            value = 50  # large fleets are checked by the pre-flight tests; here they would only be slow
        _set(doc, key, value)
    return doc


def assert_one_line(exc: BaseException) -> None:
    assert isinstance(exc, ShoalError), f"{type(exc).__name__}: {exc}"
    msg = str(exc)
    assert msg and msg.isprintable() and len(msg) <= MESSAGE_LIMIT, repr(msg)


@FUZZ
@given(documents())
def test_generated_documents_load_or_fail_in_one_line(doc):
    try:
        sc = validate(doc, "fuzz.toml")
        preflight(sc)
    except Exception as exc:  # noqa: BLE001 - anything but a one-line ShoalError fails the test
        assert_one_line(exc)
        event("refused")
        return
    event("accepted")
    # A scenario that passes is written out and read back to the same scenario.
    again = validate(parse_toml(to_toml(sc), "resolved"), "resolved")
    assert again.model_dump() == sc.model_dump()


@FUZZ
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200).map(lambda b: b.decode("latin-1"))))
def test_generated_text_parses_or_fails_in_one_line(text):
    try:
        parse_toml(text, "fuzz.toml")
    except Exception as exc:  # noqa: BLE001
        assert_one_line(exc)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=300), st.sampled_from(["a.toml", "no_extension", "dir/x.toml"]))
def test_generated_files_load_or_fail_in_one_line(tmp_path, data, name):
    path = tmp_path / name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(b"\xef\xbb\xbf" + data if data[:1] == b"\x00" else data)
    try:
        load(path)
    except Exception as exc:  # noqa: BLE001
        assert_one_line(exc)


# -- short runs of generated scenarios --------------------------------------------------------------


@st.composite
def small_scenarios(draw):
    """Valid-looking small scenarios with generated strategies, paths, pairs and steps."""
    n = draw(st.integers(1, 4))
    strategy = draw(st.sampled_from(["virtual_structure", "leader_follower", "consensus"]))
    formation = {"strategy": strategy, "pairs": draw(st.sampled_from(["edges", "all", []]))}
    if strategy == "leader_follower":
        formation["leaders"] = draw(st.sampled_from([[-1] * n, [-1] + [0] * (n - 1)]))
    if strategy == "consensus":
        formation["graph"] = draw(st.sampled_from(["line", "ring", "complete"]))
    return {
        "name": draw(st.sampled_from(["run", "../run", "[x]"])),
        "simulation": {
            "duration": draw(st.floats(0.05, 1.0)),
            "dt": draw(st.sampled_from([0.005, 0.01, 0.02, 0.05])),
            "log_every": draw(st.integers(1, 20)),
        },
        "path": {"type": draw(st.sampled_from(["line", "circle", "helix"]))},
        "formation": formation,
        "fleet": {"count": n, "position_spread": draw(st.sampled_from([0.0, 1.0])), "seed": draw(st.integers(0, 9))},
    }


@pytest.mark.slow
@FEW
@given(small_scenarios())
def test_generated_short_runs_succeed_or_fail_in_one_line(doc):
    import numpy as np

    from shoal import metrics
    from shoal.runner import run

    try:
        sc = validate(doc, "fuzz.toml")
        preflight(sc)
        ds = run(sc)
        m = metrics.compute(ds)
    except Exception as exc:  # noqa: BLE001
        assert_one_line(exc)
        return
    assert np.all(np.isfinite(ds["eta"].values)) and m["vehicles_count"] == sc.n_vehicles


# -- the real process ---------------------------------------------------------------------------------


def shoal_cmd(*args) -> list[str]:
    return [sys.executable, "-c", "import sys; from shoal.cli import main; sys.argv[0] = 'shoal'; main()", *args]


def snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(root.rglob("*"))}


@pytest.fixture
def sandbox(tmp_path):
    """A working directory ``work`` beside a sentinel file: nothing outside ``work`` may change."""
    work = tmp_path / "work"
    work.mkdir()
    (tmp_path / "sentinel.txt").write_text("outside")
    return work


def _check_answer(proc, *, allowed=(0, 1)):
    err = proc.stderr
    assert proc.returncode in allowed, (proc.returncode, err[-2000:])
    assert "Traceback" not in err and "Exception ignored" not in err, err[-2000:]
    if proc.returncode == 1:
        lines = [line for line in err.splitlines() if line.startswith("error:")]
        assert len(lines) == 1 and err.strip().endswith(lines[0]), err[-2000:]


HOSTILE = {
    "subnormal dt": 'name = "s"\n[simulation]\ndt = 5e-324\nduration = 1.0\n[fleet]\ncount = 2\n',
    "negative seed": 'name = "s"\n[fleet]\ncount = 2\nseed = -1\n',
    "terabyte log": 'name = "s"\n[simulation]\nduration = 1e6\ndt = 0.001\nlog_every = 1\n[fleet]\ncount = 1000\n',
    "tight tolerance": 'name = "s"\n[simulation]\nsolver = "kvaerno5"\nrtol = 1e-16\n[fleet]\ncount = 2\n',
    "NUL in name": 'name = "a\\u0000b"\n[fleet]\ncount = 2\n',
    "brackets": 'name = "s"\n',
    "BOM": '\ufeffname = "s"\n[simulation]\nduration = 1.0\n[fleet]\ncount = 2\n',
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(HOSTILE))
def test_validate_process_on_hostile_files(case, sandbox):
    (sandbox / "s.toml").write_text(HOSTILE[case], encoding="utf-8")
    before = snapshot(sandbox.parent)
    proc = subprocess.run(
        shoal_cmd("validate", "s.toml"), cwd=sandbox, check=False, capture_output=True, text=True, timeout=120
    )
    _check_answer(proc)
    assert proc.returncode == (0 if case == "BOM" else 1)
    if case == "brackets":
        assert "[[vehicles]]" in proc.stderr and "[fleet]" in proc.stderr
    assert snapshot(sandbox.parent) == before


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_validate_process_on_a_fifo_and_a_device(sandbox):
    os.mkfifo(sandbox / "pipe.toml")
    for target in ("pipe.toml", "/dev/zero"):
        proc = subprocess.run(
            shoal_cmd("validate", target), cwd=sandbox, check=False, capture_output=True, text=True, timeout=60
        )
        _check_answer(proc)
        assert proc.returncode == 1 and "not a regular file" in proc.stderr


@pytest.mark.slow
@settings(max_examples=5, deadline=None, suppress_health_check=list(HealthCheck))
@given(documents())
def test_run_process_on_generated_documents_changes_nothing_outside_out(tmp_path_factory, doc):
    import tomli_w

    root = tmp_path_factory.mktemp("proc")
    work = root / "work"
    work.mkdir()
    (root / "sentinel.txt").write_text("outside")
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return  # not writable as TOML (a None or a non-string key): covered by the document fuzz
    (work / "s.toml").write_text(text, encoding="utf-8")
    before = snapshot(root)
    cmd = shoal_cmd("run", "s.toml", "--out", "out", "--no-progress", "--no-figures", "--duration", "0.2")
    proc = subprocess.run(cmd, cwd=work, check=False, capture_output=True, text=True, timeout=300)
    _check_answer(proc)
    after = snapshot(root)
    changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
    changed.discard("work")  # the working directory's own time stamp: it gained "out"
    assert all(k == "work/out" or k.startswith("work/out/") for k in changed), changed
    if proc.returncode == 1:
        assert not (work / "out").exists()


@pytest.mark.slow
def test_a_name_with_dot_dots_writes_under_runs(sandbox):
    (sandbox / "s.toml").write_text(
        'name = "../../escape"\n[simulation]\nduration = 0.5\n[path]\ntype = "line"\n[fleet]\ncount = 2\n'
    )
    before = snapshot(sandbox.parent)
    proc = subprocess.run(
        shoal_cmd("run", "s.toml", "--no-progress", "--no-figures"), cwd=sandbox, check=False, capture_output=True,
        text=True, timeout=300,
    )  # fmt: skip
    _check_answer(proc, allowed=(0,))
    changed = {k for k, v in snapshot(sandbox.parent).items() if before.get(k) != v} - {"work"}
    assert changed and all(k.startswith("work/runs") for k in changed), changed
    assert (sandbox / "runs" / "_.._escape" / "result.nc").is_file()


# -- interrupting a real run ---------------------------------------------------------------------------

LONG_RUN = """name = "long"
[simulation]
duration = {duration}
dt = 0.01
log_every = 100
[path]
type = "line"
[fleet]
count = 20
"""


def _import_seconds() -> float:
    started = time.perf_counter()
    code = "import shoal.cli, shoal.runner, shoal.metrics, h5netcdf"  # what a run imports before it loads
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
    return time.perf_counter() - started


def _package_imports_jax_eagerly() -> bool:
    code = "import sys, shoal.cli; print('jax' in sys.modules)"
    return (
        subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True).stdout.strip()
        == "True"
    )


def _interrupt(work: Path, delay: float, duration: float, timeout: float = 240.0):
    out = work / "out"
    out.mkdir(exist_ok=True)
    (out / "keep.txt").write_text("earlier work")
    (work / "long.toml").write_text(LONG_RUN.format(duration=duration))
    before = snapshot(work)
    proc = subprocess.Popen(
        shoal_cmd("run", "long.toml", "--out", "out"), cwd=work, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=timeout)  # only so that a hang fails the test
    assert proc.returncode == 130, (delay, proc.returncode, err[-2000:])
    assert err.strip().splitlines()[-1] == "interrupted", err[-2000:]
    assert "Traceback" not in err and "Exception ignored" not in err, err[-2000:]
    assert snapshot(work) == before, "--out or the working directory changed"


@pytest.mark.slow
@pytest.mark.parametrize("moment", ["loading", "compiling", "integrating"])
def test_sigint_on_a_real_run(moment, tmp_path):
    """Exit code 130, one 'interrupted' line, --out as it was, at several moments of a run.

    The moments are timed from the measured import time: just after the imports (loading and
    building), a second later (compiling), and well into a run that integrates for many seconds.
    A run that did not notice the interrupt would finish its 20000 s and write --out (exit 0);
    how soon it stops is the machine's speed, measured in benchmarks/bench_interrupt.py.
    """
    start = _import_seconds()
    delay = {"loading": start + 0.3, "compiling": start + 1.5, "integrating": start + 8.0}[moment]
    _interrupt(tmp_path, delay, duration=20000.0)  # about 20 s of integration, on both cores


@pytest.mark.slow
def test_sigint_during_start_up(tmp_path):
    if _package_imports_jax_eagerly():
        pytest.skip("importing shoal.cli imports jax before main() can hold SIGINT (src/shoal/__init__.py)")
    for delay in (0.4, 0.8, 1.5):
        _interrupt(tmp_path, delay, duration=1.0, timeout=60.0)


@pytest.mark.slow
def test_a_malformed_command_line_is_one_line(sandbox):
    for args, needle in (
        (("run", "paper", "--duration", "abc"), "error: Invalid value for '--duration'"),
        (("run",), "error: Missing argument 'scenario'"),
        (("frobnicate",), "error: No such command 'frobnicate'"),
    ):
        proc = subprocess.run(shoal_cmd(*args), cwd=sandbox, check=False, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.startswith(needle) and len(proc.stderr.splitlines()) == 1, proc.stderr
        assert "--help" in proc.stderr
