"""report.html of `shoal sweep`: each metric against each swept key (a box per value for a grid or a Monte
Carlo, a scatter for sampled values) and each metric's distribution, their data equal to results.parquet;
`shoal report DIR` recognises a sweep folder; `shoal sweep` writes the page."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest
from test_report import invoke, payload_of
from test_report_compare import figures
from test_sweep import write_spec

from shoal.report import REPORT_FILE
from shoal.report.sweep import BOX_VALUES, read_sweep, swept_keys
from shoal.sweep.store import to_table

GAINS = [[10.0, 20.0, 50.0, 10.0], [20.0, 40.0, 100.0, 20.0], [40.0, 80.0, 200.0, 40.0]]


def synthetic_table(n_replicates: int = 4):
    """A grid of 3 gains x a sampled scale, each with `n_replicates` Monte Carlo draws; one run diverged."""
    rng = np.random.default_rng(1)
    rows = []
    for d, gain in enumerate(GAINS):
        for r in range(n_replicates):
            run = len(rows)
            rows.append({
                "run_id": run, "design": d, "replicate": r, "seed": r, "status": "diverged" if run == 5 else "ok",
                "error": "diverged" if run == 5 else None, "scenario_sha": "x",
                "values": {"controller.K_D": gain, "controller.scale": float(rng.uniform(0.2, 0.8)),
                           "fleet.count": 3},
                "metric.settling_time_s": float(100.0 / gain[0] + rng.normal()),
                "metric.tracking_error.rms_m": float(rng.lognormal()),
                "metric.vehicles_count": 3,  # constant: nothing to draw
                "metric.vehicles.AUV1.final_position_error_m": float(rng.normal()),  # per vehicle: not drawn
            })
    return to_table(rows, ["controller.K_D", "controller.scale", "fleet.count"])


@pytest.fixture
def sweep_folder(tmp_path):
    folder = tmp_path / "sweep"
    folder.mkdir()
    pq.write_table(synthetic_table(), folder / "results.parquet")
    (folder / "sweep.toml").write_text('name = "gains"\nscenario = "paper"\n')
    return folder


def test_the_page_draws_results_parquet(sweep_folder):
    res = invoke("report", sweep_folder)
    assert res.exit_code == 0, res.output
    page = (sweep_folder / REPORT_FILE).read_text(encoding="utf-8")
    table = pq.read_table(sweep_folder / "results.parquet")
    assert swept_keys(table) == ["controller.K_D", "controller.scale", "fleet.count"]
    ok = np.array([s == "ok" for s in table.column("status").to_pylist()])
    assert ok.sum() == 11
    figs = figures(page)
    payload = payload_of(page)
    axes = {f["id"]: f for f in payload["figures"]}
    # K_D varies in entries 0-3 (each a key of its own); the scale is sampled; fleet.count is constant
    assert list(figs) == [f"fig-vs-{k}" for k in range(5)] + ["fig-distributions"]
    metrics = ["settling_time_s", "tracking_error.rms_m"]
    for k in range(4):
        assert axes[f"fig-vs-{k}"]["layout"]["xaxis"]["title"]["text"] == f"controller.K_D[{k}]"
        for trace, m in zip(figs[f"fig-vs-{k}"]["data"], metrics, strict=True):
            assert trace["type"] == "box" and trace["name"] == m  # 3 values, each run 4 times: a box each
            x = np.array([g[k] for g in table.column("controller.K_D").to_pylist()])[ok]
            np.testing.assert_array_equal(trace["x"], x)
            np.testing.assert_array_equal(trace["y"], np.array(table.column(f"metric.{m}").to_pylist())[ok])
    scale = figs["fig-vs-4"]["data"]
    assert [t["type"] for t in scale] == ["scatter", "scatter"]  # sampled: every value once
    np.testing.assert_array_equal(scale[0]["x"], np.array(table.column("controller.scale").to_pylist())[ok])
    dist = figs["fig-distributions"]["data"]
    assert [t["type"] for t in dist] == ["histogram"] * 2 and [t["name"] for t in dist] == metrics
    np.testing.assert_array_equal(dist[1]["x"], np.array(table.column("metric.tracking_error.rms_m").to_pylist())[ok])
    assert "12 runs: 1 diverged, 11 ok." in page and "11 of the 12 runs finished" in page
    assert "Shoal report: sweep gains" in page
    v = np.array(table.column("metric.settling_time_s").to_pylist())[ok]
    assert f"<tr><th>settling_time_s</th><td>11</td><td>{v.mean():.6g}</td><td>{v.min():.6g}</td>" in page


def test_many_values_are_a_scatter_and_text_values_categories(tmp_path):
    rows = [{"run_id": i, "status": "ok", "values": {"a": float(i % (BOX_VALUES + 1)), "b": ["x", "y"][i % 2]},
             "metric.m": float(i)} for i in range(2 * (BOX_VALUES + 1))]
    folder = tmp_path / "s"
    folder.mkdir()
    pq.write_table(to_table(rows, ["a", "b"]), folder / "results.parquet")
    assert invoke("report", folder).exit_code == 0
    figs = figures((folder / REPORT_FILE).read_text(encoding="utf-8"))
    assert figs["fig-vs-0"]["data"][0]["type"] == "scatter"  # 13 values: too many boxes
    b = figs["fig-vs-1"]["data"][0]
    assert b["type"] == "box" and b["x"] == ['"x"', '"y"'] * (BOX_VALUES + 1)
    assert figs["fig-vs-1"]["layout"]["xaxis"]["type"] == "category"


def test_a_damaged_table_is_one_line(tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "results.parquet").write_bytes(b"PAR1 not really")
    res = invoke("report", folder)
    assert res.exit_code == 1
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot read") and "results.parquet" in lines[0]
    with pytest.raises(Exception, match="no column run_id, status"):
        pq.write_table(to_table([{"metric.m": 1.0}], []).drop(["run_id", "status"]), folder / "results.parquet")
        read_sweep(folder)


def test_shoal_sweep_writes_the_page_and_no_report_removes_it(tmp_path):
    spec = write_spec(tmp_path, '[grid]\n"controller.K_D" = [[200.0, 200.0, 200.0, 50.0], [100.0, 100.0, 100.0, 25.0]]\n'
                      "[monte_carlo]\nruns = 2\nfleet.offset = { spread = 1.0 }\n", duration=1.0)
    out = tmp_path / "out"
    res = invoke("sweep", spec, "--out", out, "--workers", 0, "--no-progress")
    assert res.exit_code == 0, res.output
    page = (out / REPORT_FILE).read_text(encoding="utf-8")
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 4 and "4 runs: 4 ok." in page
    figs = figures(page)
    first = figs["fig-vs-0"]["data"]
    assert first and all(t["type"] == "box" for t in first)  # 2 gains, each run twice
    np.testing.assert_array_equal(
        first[0]["y"], np.array(table.column("metric." + first[0]["name"]).to_pylist(), dtype=float)
    )
    res = invoke("sweep", spec, "--out", out, "--workers", 0, "--no-progress", "--no-report")
    assert res.exit_code == 0, res.output
    assert not (out / REPORT_FILE).exists() and "removed" in res.output
