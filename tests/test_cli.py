"""The `shoal` command end to end, and its answers to bad input."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from shoal.cli import app
from shoal.scenario import load
from shoal.sim import result as result_mod

FIGURES = [
    "fig05_trajectories_3d.png",
    "fig06_position_heading.png",
    "fig07_velocities.png",
    "fig08_position_errors.png",
    "fig09_velocity_errors.png",
    "fig10_forces.png",
    "fig11_distance_12.png",
    "fig12_distance_23.png",
    "fig13_distance_error.png",
]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    res = invoke("run", "paper", "--out", out, "--duration", 3, "--no-progress")
    assert res.exit_code == 0, res.output
    return out, res


@pytest.mark.slow
def test_run_writes_every_output(paper_run):
    out, res = paper_run
    assert sorted(p.name for p in out.iterdir()) == ["figures", "metrics.json", "report.html", "result.nc", "scenario.toml"]
    assert sorted(p.name for p in (out / "figures").iterdir()) == FIGURES
    for name in FIGURES:
        data = (out / "figures" / name).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000, name
    assert "final position error" in res.output and "settling time" in res.output


@pytest.mark.slow
def test_result_has_the_schema(paper_run):
    out, _ = paper_run
    ds = result_mod.load(out / "result.nc")
    n_t = ds.sizes["time"]
    assert ds["time"].values[0] == 0.0 and ds["time"].values[-1] == pytest.approx(3.0)
    assert list(ds["vehicle_name"].values) == ["AUV1", "AUV2", "AUV3"]
    assert list(ds["eta_dof"].values) == ["x", "y", "z", "phi", "theta", "psi"]
    assert list(ds["nu_dof"].values) == ["u", "v", "w", "p", "q", "r"]
    assert list(ds["param"].values) == ["m11", "d11", "m22", "d22", "m33", "d33", "m44", "d44"]
    shapes = {
        "eta": ("time", "vehicle", "eta_dof"),
        "nu": ("time", "vehicle", "nu_dof"),
        "tau": ("time", "vehicle", "nu_dof"),
        "eta_ref": ("time", "vehicle", "eta_dof"),
        "nu_ref": ("time", "vehicle", "nu_dof"),
        "alpha_hat": ("time", "vehicle", "param"),
        "s": ("time", "vehicle", "nu_dof"),
        "lyapunov": ("time", "vehicle"),
    }
    for name, dims in shapes.items():
        assert ds[name].dims == dims, name
        assert ds[name].sizes["time"] == n_t
        assert ds[name].attrs.get("units"), name
        assert np.all(np.isfinite(ds[name].values)), name
    for name in ds.coords:
        assert "units" in ds[name].attrs, name
    assert "[simulation]" in ds.attrs["scenario_toml"]


@pytest.mark.slow
def test_metrics_json(paper_run):
    out, _ = paper_run
    m = json.loads((out / "metrics.json").read_text())
    assert set(m["vehicles"]) == {"AUV1", "AUV2", "AUV3"}
    assert set(m["neighbour_pairs"]) == {"AUV1-AUV2", "AUV2-AUV3"}
    for key in ("settling_time_s", "control_effort_total_N2s", "wall_time_s", "steps", "settling_criterion"):
        assert key in m
    ds = result_mod.load(out / "result.nc")
    err = np.linalg.norm(ds["eta"].values[-1, :, :3] - ds["eta_ref"].values[-1, :, :3], axis=-1)
    assert m["vehicles"]["AUV2"]["final_position_error_m"] == pytest.approx(err[1], rel=1e-12)
    assert m["steps"] > 100


@pytest.mark.slow
def test_resolved_scenario_reproduces_the_run(paper_run, tmp_path):
    out, _ = paper_run
    sc = load(out / "scenario.toml")
    assert sc.simulation.duration == 3.0
    assert sc.model_dump() == load("paper").model_copy(update={"simulation": sc.simulation}).model_dump()
    res = invoke("run", out / "scenario.toml", "--out", tmp_path, "--no-figures", "--no-progress")
    assert res.exit_code == 0, res.output
    a, b = result_mod.load(out / "result.nc"), result_mod.load(tmp_path / "result.nc")
    for name in ("eta", "nu", "tau", "alpha_hat", "lyapunov"):
        np.testing.assert_array_equal(a[name].values, b[name].values)


def test_help_explains_every_command():
    res = invoke("--help")
    assert res.exit_code == 0
    for command in ("run", "scenarios", "validate"):
        assert command in res.output
    res = invoke("run", "--help")
    for option in ("--out", "--duration", "--dt"):
        assert option in res.output


def _one_line_error(res, *needles):
    assert res.exit_code != 0
    text = res.output.strip()
    assert "Traceback" not in text
    assert text.startswith("error:"), text
    assert len(text.splitlines()) == 1 or text.count("error:") == 1, text
    for needle in needles:
        assert needle in text, (needle, text)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


BAD_INPUTS = {
    "unknown scenario": (["run", "papr"], ["unknown scenario 'papr'", "did you mean 'paper'"]),
    "missing file": (["run", "no/such/file.toml"], ["no such file"]),
    "dt <= 0": (["run", "paper", "--dt", "0"], ["simulation.dt", "greater than 0"]),
    "negative dt": (["run", "paper", "--dt", "-0.01"], ["simulation.dt"]),
    "duration <= 0": (["run", "paper", "--duration", "0"], ["simulation.duration", "greater than 0"]),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_is_one_line(case, tmp_path):
    args, needles = BAD_INPUTS[case]
    out = tmp_path / "out"
    res = invoke(*args, "--out", out)
    _one_line_error(res, *needles)
    assert not out.exists() or not any(out.iterdir())


def test_malformed_file(tmp_path):
    bad = _write(tmp_path / "bad.toml", "name = [\n")
    _one_line_error(invoke("run", bad, "--out", tmp_path / "o"), "bad.toml", "not valid TOML")
    assert not (tmp_path / "o").exists()


def test_misspelled_key(tmp_path):
    text = (Path(__file__).parent.parent / "src/shoal/scenario/builtin/paper.toml").read_text()
    bad = _write(tmp_path / "typo.toml", text.replace("[controller]", "[controler]"))
    _one_line_error(invoke("run", bad, "--out", tmp_path / "o"), "controler", "did you mean 'controller'")


def test_unwritable_out(tmp_path):
    blocker = _write(tmp_path / "a_file", "x")
    _one_line_error(invoke("run", "paper", "--out", blocker / "sub"), "--out", "cannot write")
    _one_line_error(invoke("run", "paper", "--out", blocker), "--out", "not a folder")
    assert blocker.read_text() == "x"


def test_divergence_leaves_nothing_written(tmp_path):
    """The paper's start on explicit RK4 at dt = 0.01 s diverges: a clear error, no files."""
    text = (Path(__file__).parent.parent / "src/shoal/scenario/builtin/paper.toml").read_text()
    rk4 = _write(tmp_path / "rk4.toml", text.replace('solver = "tsit5"', 'solver = "rk4"'))
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("earlier work")
    res = invoke("run", rk4, "--out", out, "--duration", 1, "--no-progress")
    _one_line_error(res, "diverged at t =", "AUV", "smaller dt", "tsit5")
    assert sorted(os.listdir(out)) == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "earlier work"


def test_validate_and_scenarios(tmp_path):
    res = invoke("validate", "paper")
    assert res.exit_code == 0 and "valid" in res.output
    res = invoke("scenarios")
    assert res.exit_code == 0 and "paper:" in res.output
    bad = _write(
        tmp_path / "m.toml",
        "[[vehicles]]\nname = 'a'\neta0 = [0, 0, 0, 0, 0, 0]\n[model]\nmass = [0, 1, 1, 1]\n",
    )
    _one_line_error(invoke("validate", bad), "model.mass[0]", "greater than 0")
