"""`shoal compare`: one scenario under several strategies, side by side."""

from __future__ import annotations

import csv
import json

import pytest
from typer.testing import CliRunner

from shoal import compare
from shoal.cli import app
from shoal.errors import ScenarioError
from shoal.scenario import load

runner = CliRunner()


def test_with_strategy_sets_the_strategy_and_its_defaults():
    sc = load("transect_line")
    lf = compare.with_strategy(sc, "leader_follower")
    assert lf.formation.strategy == "leader_follower"
    assert lf.formation.leaders == [-1] + [0] * 19
    cons = compare.with_strategy(sc, "consensus")
    assert (cons.formation.graph, cons.formation.informed, cons.formation.gain) == ("ring", [0], 0.2)
    assert cons.formation.geometry == sc.formation.geometry and cons.path == sc.path
    back = compare.with_strategy(cons, "virtual_structure")
    assert not hasattr(back.formation, "graph") and back.formation.strategy == "virtual_structure"
    with pytest.raises(ScenarioError, match="did you mean 'consensus'"):
        compare.with_strategy(sc, "consensos")


def test_markdown_and_csv_tables_agree():
    metrics = [
        {"vehicles_count": 3, "settling_time_s": 1.5, "min_separation_m": 2.0},
        {"vehicles_count": 3, "settling_time_s": None, "min_separation_m": 3.25},
    ]
    rows = compare.table_rows(["a", "b"], metrics)
    assert rows[0] == ["metric", "a", "b"]
    by_label = {r[0]: r[1:] for r in rows[1:]}
    assert by_label["settling time (s)"] == ["1.5", "-"]
    assert by_label["minimum separation (m)"] == ["2", "3.25"]
    assert list(csv.reader(compare.to_csv(rows).splitlines())) == rows
    md = compare.to_markdown(rows).splitlines()
    assert md[0] == "| metric | a | b |" and len(md) == len(rows) + 1


@pytest.mark.slow
def test_compare_command_end_to_end(tmp_path):
    doc = load("transect_line").model_dump(exclude_none=True)
    doc["fleet"]["count"] = 3
    doc["simulation"].update(duration=20.0, log_every=50)
    import tomli_w

    path = tmp_path / "small.toml"
    path.write_text(tomli_w.dumps(doc))
    out = tmp_path / "cmp"
    res = runner.invoke(app, ["compare", str(path), "-s", "virtual_structure", "-s", "consensus", "--out", str(out)])
    assert res.exit_code == 0, res.output
    labels = ["transect_line-virtual_structure", "transect_line-consensus"]
    rows = list(csv.reader((out / "compare.csv").read_text().splitlines()))
    assert rows[0] == ["metric", *labels]
    assert (out / "compare.md").read_text().startswith("| metric |")
    assert (out / "compare.png").read_bytes()[:4] == b"\x89PNG"
    for label in labels:
        m = json.loads((out / label / "metrics.json").read_text())
        assert m["vehicles_count"] == 3
        row = {r[0]: r for r in rows}["minimum separation (m)"]
        assert float(row[1 + labels.index(label)]) == pytest.approx(m["min_separation_m"], rel=1e-3)
        assert (out / label / "result.nc").exists() and (out / label / "scenario.toml").exists()


def test_compare_rejects_bad_input(tmp_path):
    res = runner.invoke(app, ["compare", "transect_line", "-s", "consensos", "--out", str(tmp_path / "o")])
    assert res.exit_code != 0 and "did you mean 'consensus'" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["compare", "paper", "paper", "--out", str(tmp_path / "o")])
    assert res.exit_code != 0 and "share the label" in res.output
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_compare_writes_the_traces_and_the_estimates_only_when_a_run_has_them(tmp_path):
    """A controller with estimates gives compare_estimates.png; comparing controllers without estimates
    into the same folder writes none and removes the older one (it would describe other runs)."""
    out = tmp_path / "cmp"
    args = ["compare", "paper", "--duration", "2", "--out", str(out)]
    res = runner.invoke(app, [*args, "-c", "adaptive_projection", "-c", "pd"])
    assert res.exit_code == 0, res.output
    for name in ("compare.png", "compare_traces.png", "compare_estimates.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    rows = {r[0]: r[1:] for r in csv.reader((out / "compare.csv").read_text().splitlines())}
    m = json.loads((out / "paper-adaptive_projection" / "metrics.json").read_text())
    assert rows["parameter-estimate error, final, mean over vehicles (1)"] == [
        f"{m['parameter_error']['final_mean']:.3g}", "-"
    ]
    # the paper's start: alpha_hat(0) = alpha / 2, so the error starts at 1/2 and the adaptation moves it
    assert 0.0 < m["parameter_error"]["final_mean"] < 1.0
    res = runner.invoke(app, [*args, "-c", "pd", "-c", "computed_torque"])
    assert res.exit_code == 0, res.output
    assert (out / "compare_traces.png").exists() and not (out / "compare_estimates.png").exists()
    assert "compare_estimates.png" in res.output  # said so
