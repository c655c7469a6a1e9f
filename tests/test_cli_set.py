"""`--set KEY=VALUE` on `shoal run` and `shoal compare`: a sweep's key path, a TOML value, one-line errors."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from shoal.cli import EXIT_ERROR, app, default_out, parse_set, parse_value
from shoal.errors import ScenarioError
from shoal.scenario import load
from shoal.sim import result as result_mod

runner = CliRunner()
GAINS = [20.0, 20.0, 50.0, 10.0]  # the paper's K_D is [10, 20, 50, 10]


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def _one_line_error(res, *needles):
    assert res.exit_code == EXIT_ERROR, res.output
    text = res.output.strip()
    assert "Traceback" not in text
    assert text.startswith("error:") and len(text.splitlines()) == 1, text
    for needle in needles:
        assert needle in text, (needle, text)


# -- the value and the option ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("[20,20,50,10]", [20, 20, 50, 10]),
        ("[1.5, 2]", [1.5, 2]),
        ("1e-3", 1e-3),
        ("50", 50),
        ('"tsit5"', "tsit5"),
        ("tsit5", "tsit5"),  # a bare word that is not TOML: a string
        ("true", True),
        ("my run", "my run"),
        ("a=b", "a=b"),
        (" rk4 ", "rk4"),
        ("{ a = 1 }", {"a": 1}),
    ],
)
def test_a_value_is_toml_or_a_bare_word(text, value):
    assert parse_value(text) == value


@pytest.mark.parametrize("text", ["[1,2", '"unclosed', "{ a = }"])
def test_a_malformed_toml_value_is_refused(text):
    with pytest.raises(ScenarioError, match="not a TOML value"):
        parse_value(text)


def test_an_option_is_split_at_the_first_equals_sign():
    assert parse_set("controller.K_D=[20,20,50,10]") == ("controller.K_D", [20, 20, 50, 10])
    assert parse_set(" name = a=b") == ("name", "a=b")
    with pytest.raises(ScenarioError, match=r"--set controller\.K_D: give KEY=VALUE"):
        parse_set("controller.K_D")
    with pytest.raises(ScenarioError, match="give the key path before '='"):
        parse_set("=5")


def test_the_default_folder_names_the_changes():
    assert default_out("paper", sets=["simulation.solver=dopri5"]) == Path("runs/paper-simulation.solver_dopri5")
    assert default_out("paper", duration=10.0, sets=["controller.K_D=[20,20,50,10]"]) == Path(
        "runs/paper-duration10-controller.K_D_20_20_50_10_"
    )
    assert default_out("paper", sets=[]) == Path("runs/paper")


# -- errors: one line, exit code 1, nothing written -------------------------------------------------

BAD_SETS = {
    "unknown key": (["controler.K_D=[1,2,3,4]"], ["--set controler.K_D", "'controler' is not in the scenario",
                                                  "did you mean 'controller'"]),
    "unknown leaf": (["controller.KD=[1,2,3,4]"], ["controller.KD", "unknown key", "did you mean 'K_D'"]),
    "no equals sign": (["controller.K_D"], ["--set controller.K_D: give KEY=VALUE"]),
    "empty key": (["=5"], ["--set =5", "key path"]),
    "wrong type": (["controller.K_D=abc"], ["with --set", "controller.K_D", "Input should be a valid list",
                                            "'abc'"]),
    "wrong length": (["controller.K_D=[1,2]"], ["controller.K_D", "has 2 entries"]),
    "out of range": (["simulation.duration=-5"], ["simulation.duration", "greater than 0"]),
    "unknown solver": (["simulation.solver=tsit6"], ["simulation.solver", "did you mean 'tsit5'"]),
    "index out of range": (["vehicles.7.eta0=[0,0,0,0,0,0]"], ["--set vehicles.7.eta0", "index 7 is out of range"]),
    "into a value": (["controller.K_D.x=1"], ["'controller.K_D' is a list"]),
    "bad TOML": (["controller.K_D=[1,2"], ["--set controller.K_D", "not a TOML value"]),
    "a later one": (["simulation.duration=1", "controller.K_D=abc"], ["controller.K_D", "valid list"]),
}


@pytest.mark.parametrize("case", list(BAD_SETS))
def test_a_bad_set_is_one_line(case, tmp_path):
    sets, needles = BAD_SETS[case]
    out = tmp_path / "out"
    args = [a for s in sets for a in ("--set", s)]
    _one_line_error(invoke("run", "paper", *args, "--out", out, "--no-progress"), *needles)
    assert not out.exists()


def test_compare_refuses_a_bad_set(tmp_path):
    out = tmp_path / "cmp"
    res = invoke("compare", "paper", "-c", "pd", "-c", "adaptive", "--set", "simulaton.duration=1", "--out", out)
    _one_line_error(res, "--set simulaton.duration", "did you mean 'simulation'")
    assert not out.exists()


def test_validate_is_unchanged():
    assert "--set" not in invoke("validate", "--help").output
    for command in ("run", "compare"):
        assert "--set" in invoke(command, "--help").output


# -- the changed values reach the run ---------------------------------------------------------------


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base, changed = tmp_path_factory.mktemp("base"), tmp_path_factory.mktemp("set")
    res = invoke("run", "paper", "--out", base, "--duration", 2, "--no-progress", "--no-figures")
    assert res.exit_code == 0, res.output
    res = invoke(
        "run", "paper", "--out", changed, "--no-progress", "--no-figures",
        "--set", "controller.K_D=[20,20,50,10]", "--set", "simulation.duration=2",
        "--set", "vehicles.0.eta0.2=0.5",
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    return base, changed


def test_the_written_scenario_holds_the_changes(runs):
    base, changed = runs
    written = tomllib.loads((changed / "scenario.toml").read_text())
    assert written["controller"]["K_D"] == GAINS
    assert written["simulation"]["duration"] == 2.0
    assert written["vehicles"][0]["eta0"][2] == 0.5
    assert tomllib.loads((base / "scenario.toml").read_text())["controller"]["K_D"] == [10.0, 20.0, 50.0, 10.0]
    sc = load(changed / "scenario.toml")  # it reproduces the run: every other key as the built-in has it
    assert list(sc.controller.K_D) == GAINS
    paper = load("paper").model_dump()
    assert sc.model_dump()["path"] == paper["path"] and sc.model_dump()["model"] == paper["model"]


def test_the_result_carries_the_gain(runs):
    base, changed = runs
    ds = result_mod.load(changed / "result.nc")
    assert tomllib.loads(ds.attrs["scenario_toml"])["controller"]["K_D"] == GAINS
    assert ds["eta"].values[0, 0, 2] == 0.5  # the initial depth of AUV1
    assert ds["time"].values[-1] == pytest.approx(2.0)


def test_the_metrics_differ(runs):
    base, changed = runs
    a = json.loads((base / "metrics.json").read_text())
    b = json.loads((changed / "metrics.json").read_text())
    assert a["control_effort_total_N2s"] != b["control_effort_total_N2s"]
    assert a["vehicles"]["AUV1"]["final_position_error_m"] != b["vehicles"]["AUV1"]["final_position_error_m"]


def test_duration_is_applied_after_set(tmp_path):
    res = invoke("run", "paper", "--out", tmp_path, "--no-progress", "--no-figures",
                 "--set", "simulation.duration=50", "--duration", "1", "--set", "simulation.solver=dopri5")  # fmt: skip
    assert res.exit_code == 0, res.output
    written = tomllib.loads((tmp_path / "scenario.toml").read_text())
    assert written["simulation"]["duration"] == 1.0 and written["simulation"]["solver"] == "dopri5"
    assert json.loads((tmp_path / "metrics.json").read_text())["solver"] == "dopri5"


def test_compare_applies_the_sets_to_every_run(tmp_path):
    out = tmp_path / "cmp"
    res = invoke("compare", "paper", "-c", "pd", "-c", "adaptive", "--out", out,
                 "--set", "simulation.duration=1", "--set", "vehicles.1.eta0.2=0.25")  # fmt: skip
    assert res.exit_code == 0, res.output
    for label in ("paper-pd", "paper-adaptive"):
        written = tomllib.loads((out / label / "scenario.toml").read_text())
        assert written["simulation"]["duration"] == 1.0, label
        assert written["vehicles"][1]["eta0"][2] == 0.25, label
        assert written["controller"]["name"] == label.split("-")[1]
