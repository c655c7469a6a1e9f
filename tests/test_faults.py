"""Fault suite, round two: every stop signal, a full or failing disk, the environment, odd output paths.

What the README's "What Shoal guarantees on bad input and interruption" promises for SIGTERM and
SIGHUP (as for Ctrl-C), for an output that cannot be written, for ``JAX_PLATFORMS`` naming a missing
backend, a path too long, a closed stdout, ``--out ''``, ``shoal new NAME.toml`` and a damaged sweep
part. Each case asserts the exit code, the one line on stderr and what is left on disk. The checks
of the real process (signals, the environment, the pipe, a real full tmpfs) are marked ``slow``. No
assertion depends on the machine's speed: a signal is sent when the process has reached a state it
can be seen in (its staging folder, a sweep's first part), and the timeouts only stop a hang.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from shoal import cli
from shoal.cli import interrupts
from shoal.errors import EnvironmentProblem
from shoal.scenario import validate
from shoal.scenario.loader import parse_toml

runner = CliRunner()
HANG = 600  # seconds: only so that a hung process fails the test instead of the suite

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


@pytest.fixture(autouse=True)
def _fresh_interrupt_state():
    def reset():
        cli._Interrupt.seen, cli._Interrupt.reported, cli._Interrupt.deferred = False, False, 0
        cli._Interrupt.signum = signal.SIGINT

    reset()
    yield
    reset()


def tree(root: Path) -> dict:
    return {str(p.relative_to(root)): None if p.is_dir() else p.read_bytes() for p in sorted(root.rglob("*"))}


def shoal_cmd(*args) -> list[str]:
    return [sys.executable, "-c", "import sys; from shoal.cli import main; sys.argv[0] = 'shoal'; main()", *args]


def _one_error_line(text: str) -> str:
    """The one ``error:`` line, the last one printed (a progress bar may come before it)."""
    lines = [line for line in text.strip().splitlines() if line]
    errors = [line for line in lines if line.startswith("error: ")]
    assert len(errors) == 1 and lines[-1] == errors[0], text[-3000:]
    assert "Traceback" not in text and "internal error" not in text, text[-3000:]
    return errors[0]


@pytest.fixture(scope="module")
def tiny_result():
    from shoal.runner import run

    return run(validate(parse_toml(TINY.format(name="tiny"), "test")))


@pytest.fixture
def fake_runner(monkeypatch, tiny_result):
    """``shoal.runner.run`` returns the recorded tiny result (the simulation is not what is tested)."""
    import shoal.runner

    def fake(sc, progress=None):
        ds = tiny_result.copy()
        ds.attrs["scenario_name"] = sc.name
        return ds

    monkeypatch.setattr(shoal.runner, "run", fake)


def _tiny_file(folder: Path) -> Path:
    f = folder / "tiny.toml"
    f.write_text(TINY.format(name="tiny"))
    return f


# -- the signal policy ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("signum", "code", "line"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated (SIGTERM)"),
     (signal.SIGHUP, 129, "hung up (SIGHUP)")],
)  # fmt: skip
def test_each_stop_signal_has_its_line_and_128_plus_its_number(signum, code, line):
    cli._Interrupt.seen, cli._Interrupt.signum = True, signum
    assert (cli._Interrupt.code(), cli._Interrupt.line()) == (code, line)
    assert code in interrupts.STOP_CODES


def test_a_bare_keyboard_interrupt_is_ctrl_c():
    cli._Interrupt.signum = signal.SIGTERM  # left over, but no signal was seen: a KeyboardInterrupt as such
    assert (cli._Interrupt.code(), cli._Interrupt.line()) == (130, "interrupted")


def test_the_handler_takes_every_stop_signal_but_leaves_nohups_choice():
    saved = {s: signal.getsignal(s) for s in interrupts.STOP_SIGNALS}
    try:
        signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as `nohup shoal ...` starts it
        cli.install_sigint_handler()
        assert signal.getsignal(signal.SIGINT) is interrupts._on_signal
        assert signal.getsignal(signal.SIGTERM) is interrupts._on_signal
        assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
        with pytest.raises(KeyboardInterrupt):
            interrupts._on_signal(signal.SIGTERM, None)
        assert cli._Interrupt.seen and cli._Interrupt.code() == 143
        with cli._deferred():  # recorded, not raised, while outputs are swapped in; the first one counts
            interrupts._on_signal(signal.SIGINT, None)
        assert cli._Interrupt.code() == 143
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
        sys.unraisablehook = sys.__unraisablehook__


def test_a_terminated_run_leaves_out_as_it_was(tmp_path, monkeypatch, fake_runner):
    """SIGTERM while writing (recorded by the handler, raised where the run can clean up)."""
    import shoal.sim.result

    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")

    def terminated(*args, **kwargs):
        interrupts._on_signal(signal.SIGTERM, None)

    monkeypatch.setattr(shoal.sim.result, "save", terminated)
    res = runner.invoke(cli.app, ["run", str(_tiny_file(tmp_path)), "--out", str(out), "--no-progress"])
    assert res.exit_code == 143 and res.output.strip().splitlines()[-1] == "terminated (SIGTERM)", res.output
    assert tree(out) == {"keep.txt": b"mine"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "tiny.toml"]


# -- output paths -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args",
    [["run", "paper", "--out", ""], ["run", "paper", "-o", ""], ["run", "paper", "--out="],
     ["compare", "paper", "--out", ""], ["sweep", "s.toml", "--out", ""], ["new", "x", "--out", ""]],
)  # fmt: skip
def test_an_empty_out_is_refused_before_anything_runs(args, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(cli.app, args)
    assert res.exit_code == 1
    flag = "-o" if "-o" in args else "--out"  # named as typed
    assert _one_error_line(res.output) == (
        f"error: {flag} '': an empty path is not a folder; give a folder name (--out . for the current folder)"
    )
    assert list(tmp_path.iterdir()) == []


def test_an_out_named_dot_is_still_the_current_folder(tmp_path, monkeypatch, fake_runner):
    monkeypatch.chdir(tmp_path)
    _tiny_file(tmp_path)
    res = runner.invoke(cli.app, ["run", "tiny.toml", "--out", ".", "--no-progress", "--no-figures"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "result.nc").is_file()


@pytest.mark.parametrize("shape", ["a name over 255 bytes", "a path over PATH_MAX"])
@pytest.mark.parametrize("command", ["run", "compare", "sweep"])
def test_an_out_too_long_for_the_file_system_is_named_as_such(shape, command, tmp_path, fake_runner):
    out = tmp_path / ("n" * 300) if shape.startswith("a name") else tmp_path.joinpath(*["d" * 200] * 25)
    target = _sweep_spec(tmp_path) if command == "sweep" else _tiny_file(tmp_path)
    before = tree(tmp_path)
    res = runner.invoke(cli.app, [command, str(target), "--out", str(out)])
    assert res.exit_code == 1
    line = _one_error_line(res.output)
    assert "path too long for the file system (ENAMETOOLONG)" in line and "choose a shorter --out" in line, line
    assert tree(tmp_path) == before


# -- outputs that cannot be written -----------------------------------------------------------------

CAUSES = {"ENOSPC": "no space left on the device (ENOSPC)", "EIO": "input/output error"}


def _failing(code: int):
    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    return fail


@pytest.mark.parametrize("cause", list(CAUSES))
@pytest.mark.parametrize("output", ["result.nc", "metrics.json", "scenario.toml", "figures"])
def test_an_output_that_cannot_be_written_fails_the_run_and_leaves_out(output, cause, tmp_path, monkeypatch,
                                                                        fake_runner):
    import pathlib

    import shoal.plots.paper
    import shoal.sim.result

    code = getattr(errno, cause)
    monkeypatch.setenv("SHOAL_FIGURE_WORKER", "0")  # every figure drawn (and written) in this process
    if output == "result.nc":
        monkeypatch.setattr(shoal.sim.result, "write_atomic", _failing(code))
    elif output == "figures":
        monkeypatch.setattr(shoal.plots.paper, "_write_png", _failing(code))
    else:
        real = pathlib.Path.write_text

        def write_text(self, *args, **kwargs):
            if self.name == output:
                raise OSError(code, os.strerror(code))
            return real(self, *args, **kwargs)

        monkeypatch.setattr(pathlib.Path, "write_text", write_text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    before = tree(out)
    res = runner.invoke(cli.app, ["run", str(_tiny_file(tmp_path)), "--out", str(out), "--no-progress"])
    assert res.exit_code == 1, res.output
    line = _one_error_line(res.output)
    named = f"the figures into {out}/figures" if output == "figures" else f"{out}/{output}"
    assert line.startswith(f"error: cannot write {named}: {CAUSES[cause]}"), line
    assert line.endswith(f"--out {out} is left as it was"), line
    assert tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "tiny.toml"]  # no staging folder left


def test_a_compare_output_that_cannot_be_written_names_the_run_file(tmp_path, monkeypatch, fake_runner):
    import shoal.sim.result

    monkeypatch.setattr(shoal.sim.result, "write_atomic", _failing(errno.ENOSPC))
    out = tmp_path / "cmp"
    res = runner.invoke(cli.app, ["compare", str(_tiny_file(tmp_path)), "--out", str(out)])
    assert res.exit_code == 1
    line = _one_error_line(res.output)
    assert f"cannot write {out}/tiny/result.nc: no space left on the device (ENOSPC)" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.toml"]


def test_a_nearly_full_disk_writes_the_result_in_one_piece_or_refuses_it(tmp_path, monkeypatch, fake_runner,
                                                                         tiny_result):
    """Below the margin the file is built in memory: refused with both sizes when it does not fit,
    written whole (the same Result) when it does; HDF5 never meets a full disk half way through."""
    from shoal.cli import output
    from shoal.sim.result import load

    real = shutil.disk_usage
    free = {"bytes": 1000}
    monkeypatch.setattr(
        output.shutil, "disk_usage", lambda p: real(p)._replace(free=free["bytes"])
    )
    out = tmp_path / "out"
    args = ["run", str(_tiny_file(tmp_path)), "--out", str(out), "--no-progress", "--no-figures"]
    res = runner.invoke(cli.app, args)
    assert res.exit_code == 1
    line = _one_error_line(res.output)
    assert f"cannot write {out}/result.nc: no space left on the device (ENOSPC: result.nc needs " in line, line
    assert "MiB, 0.000954 MiB are free)" in line and not out.exists()
    free["bytes"] = 50 * 2**20  # tight (under 4x the arrays + 64 MiB) but enough
    res = runner.invoke(cli.app, args)
    assert res.exit_code == 0, res.output
    assert load(out / "result.nc").equals(tiny_result)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("unshare") is None or os.geteuid() != 0, reason="needs root and unshare for a tmpfs")
def test_a_real_full_tmpfs_fails_the_run_in_one_line(tmp_path):
    """A 200 kB tmpfs (a private mount, gone with the process): the paper's run does not fit."""
    (tmp_path / "disk").mkdir()
    script = (f"mount -t tmpfs -o size=200k tmpfs {tmp_path / 'disk'} || exit 77; "
              f"{' '.join(map(repr, shoal_cmd('run', 'paper', '--duration', '20', '--no-progress', '--out')))} "
              f"{tmp_path / 'disk' / 'out'}; echo \"rc=$?\"; ls -A {tmp_path / 'disk'}")  # fmt: skip
    proc = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=HANG, check=False)
    if proc.returncode == 77:
        pytest.skip("no tmpfs can be mounted here")
    line = _one_error_line(proc.stderr)
    assert "no space left on the device (ENOSPC" in line and "is left as it was" in line, line
    assert proc.stdout.strip().splitlines()[-1] == "rc=1", proc.stdout  # and `ls -A` listed nothing


# -- shoal new --------------------------------------------------------------------------------------


def test_new_with_a_toml_name_writes_that_file_and_refuses_an_existing_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "exist.toml").write_text("mine\n")
    res = runner.invoke(cli.app, ["new", "exist.toml"])
    assert res.exit_code == 1
    assert _one_error_line(res.output) == "error: exist.toml already exists; choose another name or pass --force"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exist.toml"]
    assert (tmp_path / "exist.toml").read_text() == "mine\n"
    res = runner.invoke(cli.app, ["new", "fresh.toml"])
    assert res.exit_code == 0 and res.output.startswith("wrote fresh.toml:"), res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exist.toml", "fresh.toml"]
    assert validate(parse_toml((tmp_path / "fresh.toml").read_text(), "fresh.toml")).name == "fresh"
    res = runner.invoke(cli.app, ["new", "exist.toml", "--force"])
    assert res.exit_code == 0
    assert (tmp_path / "exist.toml").read_text().startswith("# exist: a Shoal scenario")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exist.toml", "fresh.toml"]


# -- a damaged sweep part ---------------------------------------------------------------------------

SWEEP_SCENARIO = """\
name = "tiny"
[simulation]
duration = 0.5
dt = 0.02
solver = "rk4"
log_every = 5
[path]
type = "line"
[fleet]
count = 2
[outputs]
figures = false
"""


def _sweep_spec(folder: Path, runs: int = 2) -> Path:
    (folder / "tiny.toml").write_text(SWEEP_SCENARIO)
    spec = folder / "s.toml"
    spec.write_text(textwrap.dedent(f"""\
        scenario = "tiny.toml"
        seed = 1
        [monte_carlo]
        runs = {runs}
        "model.mass" = {{ relative = 0.1 }}
        """))
    return spec


def test_a_truncated_sweep_part_is_reported_moved_aside_and_its_runs_run_again(tmp_path):
    import pyarrow.parquet as pq

    spec, out = _sweep_spec(tmp_path), tmp_path / "out"
    args = ["sweep", str(spec), "--out", str(out), "--workers", "0", "--batch-size", "1", "--no-report",
            "--no-progress"]  # fmt: skip
    first = runner.invoke(cli.app, args)
    assert first.exit_code == 0, first.output
    parts = sorted((out / "parts").glob("part-*.parquet"))
    assert len(parts) == 2
    damaged = parts[0]
    data = damaged.read_bytes()
    damaged.write_bytes(data[: len(data) // 2])  # cut short after it was written
    again = runner.invoke(cli.app, args)
    assert again.exit_code == 0, again.output
    notes = [line for line in again.output.splitlines() if line.startswith("note: ")]
    assert len(notes) == 1, again.output
    moved = out / "parts-damaged" / damaged.name
    assert notes[0].startswith(f"note: {damaged} could not be read (") and notes[0].endswith(
        f"moved to {moved}, its runs run again"
    ), notes[0]
    assert moved.read_bytes() == data[: len(data) // 2]  # kept as it was, out of parts/
    assert "2 runs: 2 ok (1 already recorded, skipped)" in again.output
    now = sorted((out / "parts").glob("part-*.parquet"))
    assert damaged not in now and len(now) == 2 and all(pq.read_table(p).num_rows == 1 for p in now)
    third = runner.invoke(cli.app, args)  # nothing damaged any more: no note, nothing to run
    assert third.exit_code == 0 and "note:" not in third.output and "2 already recorded" in third.output


# -- the environment (real processes) ---------------------------------------------------------------


def test_a_backend_jax_cannot_start_is_the_environments_problem(monkeypatch):
    class Jax:
        @staticmethod
        def devices():
            raise AssertionError  # what jax 0.10 raises for JAX_PLATFORMS=cuda without CUDA

    monkeypatch.setenv("JAX_PLATFORMS", "cuda")
    with pytest.raises(EnvironmentProblem) as info:
        interrupts._check_backend(Jax)
    text = str(info.value)
    assert text.startswith("JAX_PLATFORMS=cuda: JAX cannot start that backend on this machine (AssertionError)")
    assert "unset JAX_PLATFORMS (or set it to cpu)" in text and "pip install 'shoal[gpu]'" in text


@pytest.mark.slow
@pytest.mark.parametrize(("platform", "command"), [("cuda", "validate"), ("gpu", "run"), ("nosuch", "sweep")])
def test_jax_platforms_naming_a_missing_backend_is_one_line(platform, command, tmp_path):
    spec = _sweep_spec(tmp_path)
    target = {"validate": "paper", "run": "paper", "sweep": str(spec)}[command]
    before = tree(tmp_path)
    env = {**os.environ, "JAX_PLATFORMS": platform}
    proc = subprocess.run(shoal_cmd(command, target, "--out", "out")[: None if command != "validate" else -2],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=HANG, check=False)  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    line = _one_error_line(proc.stderr)
    assert line.startswith(f"error: JAX_PLATFORMS={platform}: JAX cannot start that backend on this machine ("), line
    assert tree(tmp_path) == before


@pytest.mark.slow
def test_a_closed_stdout_ends_quietly_with_141(tmp_path):
    """`shoal scenarios | head -2`: the reader is gone before the first line (the pipe's read end is
    closed before the process starts), so every write meets EPIPE, whatever the timing."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = subprocess.run(shoal_cmd("scenarios"), stdout=write_end, stderr=subprocess.PIPE, text=True,
                              timeout=HANG, cwd=tmp_path, check=False)  # fmt: skip
    finally:
        os.close(write_end)
    assert proc.returncode == 141 and proc.stderr == "", proc.stderr


@pytest.mark.slow
def test_head_of_the_scenario_list_is_quiet(tmp_path):
    proc = subprocess.run(" ".join(map(repr, shoal_cmd("scenarios"))) + " | head -2; echo \"rc=${PIPESTATUS[0]}\"",
                          shell=True, executable="/bin/bash", capture_output=True, text=True, timeout=HANG,
                          cwd=tmp_path, check=False)  # fmt: skip
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 3 and lines[-1] in ("rc=0", "rc=141"), proc.stdout  # 0: it had finished writing
    assert proc.stderr == "", proc.stderr


# -- signals sent to real processes -----------------------------------------------------------------

LONG_RUN = """name = "long"
[simulation]
duration = 20000.0
dt = 0.01
log_every = 100
[path]
type = "line"
[fleet]
count = 20
"""

SIGNALS = {"SIGTERM": (signal.SIGTERM, 143, "terminated (SIGTERM)"), "SIGHUP": (signal.SIGHUP, 129, "hung up (SIGHUP)")}


def _wait_for(condition, proc, what: str) -> None:
    deadline = time.monotonic() + HANG
    while not condition():
        if proc.poll() is not None:
            raise AssertionError(f"the process ended ({proc.returncode}) before {what}: {proc.stderr.read()[-2000:]}")
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"no {what} within {HANG} s")
        time.sleep(0.02)


def _staging(work: Path) -> list[Path]:
    return [p for p in work.iterdir() if p.name.startswith(".out.shoal-")]


@pytest.mark.slow
@pytest.mark.parametrize("moment", ["simulating", "later"])
@pytest.mark.parametrize("name", list(SIGNALS))
def test_a_signal_stops_a_real_run_with_one_line_and_out_as_it_was(name, moment, tmp_path):
    """The signal is sent once the run has opened its staging folder beside --out (it has loaded the
    scenario and is compiling or simulating), and, for "later", two seconds after that (well into
    compiling or integrating, whichever this machine has reached: both must hold)."""
    signum, code, line = SIGNALS[name]
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("earlier work")
    (tmp_path / "long.toml").write_text(LONG_RUN)
    before = tree(tmp_path)
    proc = subprocess.Popen(shoal_cmd("run", "long.toml", "--out", "out"), cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    _wait_for(lambda: _staging(tmp_path), proc, "staging folder")
    if moment == "later":
        time.sleep(2.0)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=HANG)
    assert proc.returncode == code, (proc.returncode, err[-2000:])
    assert err.strip().splitlines()[-1] == line, err[-2000:]
    assert "Traceback" not in err and "Exception ignored" not in err, err[-2000:]
    assert tree(tmp_path) == before  # --out as it was, nothing beside it


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SIGNALS))
def test_a_signal_stops_a_real_compare(name, tmp_path):
    signum, code, line = SIGNALS[name]
    (tmp_path / "long.toml").write_text(LONG_RUN)
    before = tree(tmp_path)
    proc = subprocess.Popen(shoal_cmd("compare", "long.toml", "--out", "cmp"),
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    _wait_for(lambda: [p for p in tmp_path.iterdir() if p.name.startswith(".cmp.shoal-")], proc, "staging folder")
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=HANG)
    assert proc.returncode == code and err.strip().splitlines()[-1] == line, (proc.returncode, err[-2000:])
    assert tree(tmp_path) == before


def _sweep_env(tmp_path: Path) -> dict:
    import shoal

    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(shoal.__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    env["SHOAL_JAX_CACHE_DIR"] = str(tmp_path / "jax-cache")
    return env


@pytest.mark.slow
@pytest.mark.parametrize("moment", ["before the first batch", "after the first batch"])
def test_sigterm_to_a_dask_sweeps_process_group(moment, tmp_path):
    """A job scheduler's stop (SIGTERM to the whole group, the embedded cluster's workers too): one
    line, 143, the workers gone; before any batch, --out is removed as it was never there; after
    one, the finished parts are kept, complete, and a rerun skips them."""
    import psutil
    import pyarrow.parquet as pq

    spec = _sweep_spec(tmp_path, runs=40)
    (tmp_path / "tiny.toml").write_text(SWEEP_SCENARIO.replace("duration = 0.5", "duration = 5.0"))
    out = tmp_path / "out"
    proc = subprocess.Popen(
        shoal_cmd("sweep", str(spec), "--out", str(out), "--workers", "2", "--batch-size", "1", "--no-progress",
                  "--no-report"),
        cwd=tmp_path, env=_sweep_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    if moment == "before the first batch":
        _wait_for(lambda: (out / "sweep.toml").exists(), proc, "sweep.toml")
    else:
        _wait_for(lambda: list((out / "parts").glob("part-*.parquet")), proc, "a finished part")
    children = psutil.Process(proc.pid).children(recursive=True)
    os.killpg(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=HANG)
    assert proc.returncode == 143 and err.strip().splitlines() == ["terminated (SIGTERM)"], (proc.returncode, err)
    _, alive = psutil.wait_procs(children, timeout=HANG)
    assert not alive
    if moment == "before the first batch":
        parts = list((out / "parts").glob("part-*.parquet")) if out.exists() else []
        if not parts:  # (a batch that finished between the check and the signal is kept, rightly)
            assert not out.exists(), sorted(p.name for p in out.rglob("*"))
            return
    parts = sorted((out / "parts").glob("part-*.parquet"))
    assert parts and all(pq.read_table(p).num_rows == 1 for p in parts)
    assert not (out / "results.parquet").exists() and not list(out.rglob("*.part"))
    rerun = subprocess.run(shoal_cmd("sweep", str(spec), "--out", str(out), "--workers", "0", "--no-progress",
                                     "--no-report"),
                           cwd=tmp_path, env=_sweep_env(tmp_path), capture_output=True, text=True, timeout=HANG, check=False)  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr
    assert f"({len(parts)} already recorded, skipped)" in rerun.stdout and "40 runs: 40 ok" in rerun.stdout


# -- extreme but valid starts -----------------------------------------------------------------------

FAR_START = "vehicles.0.eta0=[999000.0, 11.5, 9.0, 0.0, 0.0, 1.2]"  # 1e6 m off, inside divergence_bound
NOISY = 'sensing={type="noisy", position_std=1e6}'


@pytest.mark.parametrize(
    ("setting", "cause", "remedy"),
    [
        (FAR_START, "AUV1: it starts 9.99e+05 m from its reference", "start AUV1 nearer its reference (vehicles.0"),
        (NOISY, "AUV1: its measured position is", "lower sensing.position_std"),
    ],
)
def test_a_start_the_adaptive_solver_cannot_follow_is_refused_before_any_step(
    setting, cause, remedy, tmp_path, monkeypatch
):
    """Tsit5 spent its 2e6 max_steps before t = 0.1 s on these (25-55 s) and blamed rtol/atol: now
    the pre-flight check refuses them, naming the vehicle and the quantity, and nothing integrates."""
    import shoal.runner

    steps = []
    monkeypatch.setattr(shoal.runner, "simulate", lambda *a, **k: steps.append(1))
    out = tmp_path / "out"
    res = runner.invoke(cli.app, ["run", "paper", "--out", str(out), "--no-progress", "--no-figures", "--set", setting])
    assert res.exit_code == 1
    line = _one_error_line(res.output)
    assert line.startswith(f"error: {cause}"), line
    assert "the closed loop changes its velocity at" in line and "simulation.divergence_bound = 1e+06 m/s" in line
    assert remedy in line and "rtol" not in line, line
    assert steps == [] and not out.exists()


def test_the_start_check_passes_a_far_start_the_solver_follows():
    """100 m off, AUV1 reaches the bound at its initial rate in 0.025 s (above MIN_TIME_TO_BOUND), and
    tsit5 runs it (13 002 steps over 5 s); 1000 m off, in 2.5e-4 s, and it does not: the line is between."""
    from shoal.cli.overrides import with_sets
    from shoal.errors import ScenarioError
    from shoal.scenario import load
    from shoal.scenario.preflight import MIN_TIME_TO_BOUND, preflight

    paper = load("paper")
    preflight(with_sets(paper, ["vehicles.0.eta0=[100.0, 11.5, 9.0, 0.0, 0.0, 1.2]"]))
    with pytest.raises(ScenarioError, match=r"reaches simulation.divergence_bound = 1e\+06 m/s in 0.000247 s"):
        preflight(with_sets(paper, ["vehicles.0.eta0=[1000.0, 11.5, 9.0, 0.0, 0.0, 1.2]"]))
    assert MIN_TIME_TO_BOUND == 1e-3
    # rk4 has no step-size control to collapse: its own stability check and divergence test apply
    preflight(with_sets(paper, [FAR_START, "simulation.solver=rk4", "simulation.dt=0.001"]))
