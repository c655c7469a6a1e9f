"""report.html: its data equal the run's, large runs decimated as the page says, the commands' files and errors."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from shoal.cli import app
from shoal.metrics import distances
from shoal.report import REPORT_FILE, render_run, write_report
from shoal.report import data as report_data
from shoal.report.page import metric_rows
from shoal.sim import result as result_mod

runner = CliRunner()
DTYPES = {"f4": "<f4", "f8": "<f8", "u2": "<u2", "u4": "<u4"}


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def payload_of(page: str) -> dict:
    """The page's data block, with its arrays decoded."""
    block = re.search(r'<script type="application/json" id="shoal-data">(.*?)</script>', page, re.S).group(1)
    payload = json.loads(block)
    payload["arrays"] = {
        k: np.frombuffer(base64.b64decode(v["b64"]), dtype=DTYPES[v["dtype"]]) for k, v in payload["arrays"].items()
    }
    return payload


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    res = invoke("run", "paper", "--out", out, "--duration", 20, "--no-progress", "--no-figures")
    assert res.exit_code == 0, res.output
    return out


def synthetic(n_vehicles: int, n_t: int, seed: int = 0) -> xr.Dataset:
    """A Result-shaped Dataset (no simulation): random walks, a chain of edges, 10 m apart."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 100.0, n_t)
    walk = np.cumsum(rng.normal(size=(n_t, n_vehicles, 6)), axis=0) * 0.01
    eta = walk.copy()
    eta[..., 1] += 10.0 * np.arange(n_vehicles)
    eta_ref = eta + 0.1 * rng.normal(size=eta.shape)
    dims = ("time", "vehicle", "eta_dof")
    ds = xr.Dataset(
        {
            "eta": (dims, eta),
            "eta_ref": (dims, eta_ref),
            "nu": (("time", "vehicle", "nu_dof"), rng.normal(size=eta.shape)),
            "nu_ref": (("time", "vehicle", "nu_dof"), rng.normal(size=eta.shape)),
            "tau": (("time", "vehicle", "nu_dof"), 1e3 * rng.normal(size=eta.shape)),
        },
        coords={
            "time": t,
            "vehicle": np.arange(n_vehicles),
            "vehicle_name": ("vehicle", [f"V{i}" for i in range(n_vehicles)]),
            "pair_i": ("pair", np.arange(n_vehicles - 1)),
            "pair_j": ("pair", np.arange(1, n_vehicles)),
        },
        attrs={"scenario_name": "synthetic"},
    )
    return ds


def test_page_is_self_contained_and_carries_the_run(paper_run):
    page = (paper_run / REPORT_FILE).read_text(encoding="utf-8")
    # nothing fetched: no element that loads a file or a host
    assert re.findall(r"<(?:script|link|img|iframe|source)\b[^>]*\b(?:src|href)\s*=", page, re.I) == []
    assert "plotly.js v" in page  # inlined, not linked
    scenario = (paper_run / "scenario.toml").read_text(encoding="utf-8")
    assert f'<pre id="scenario">{scenario.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace(chr(34), "&quot;").replace(chr(39), "&#x27;")}</pre>' in page
    import shoal

    assert f"Shoal {shoal.__version__}" in page
    metrics = json.loads((paper_run / "metrics.json").read_text())
    assert f"<tr><th>tracking_error / rms_m</th><td>{metrics['tracking_error']['rms_m']:.6g}</td></tr>" in page
    # a 20 s paper run is small: nothing decimated, and the page says so
    assert "None: every vehicle and every logged sample is drawn." in page


def test_data_equal_the_result(paper_run):
    ds = result_mod.load(paper_run / "result.nc")
    p = payload_of((paper_run / REPORT_FILE).read_text(encoding="utf-8"))
    a = p["arrays"]
    np.testing.assert_array_equal(a[p["time"]], ds["time"].values)
    v = p["view"]
    assert v["vehicles"] == ["AUV1", "AUV2", "AUV3"] and v["frames"] == ds.sizes["time"] == 201
    state = a[v["state"]].reshape(v["frames"], 3, 12)
    np.testing.assert_allclose(state[..., :6], ds["eta"].values, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(state[..., 6:], ds["nu"].values, rtol=1e-6, atol=1e-6)
    actual, desired = distances(ds)
    assert v["edges"] == [[0, 1], [1, 2]] and v["edge_names"] == ["AUV1-AUV2", "AUV2-AUV3"]
    edge_error = a[v["edge_error"]].reshape(v["frames"], 2)
    np.testing.assert_allclose(edge_error, actual - desired, atol=1e-5)
    assert v["error_scale"] == pytest.approx(np.max(np.abs(actual - desired)))
    assert v["dofs"] == [0, 1, 2, 5]  # the paper's 4-DOF model

    figures = {f["id"]: f for f in p["figures"]}
    assert list(figures) == ["fig-pose", "fig-pose-errors", "fig-velocities", "fig-velocity-errors", "fig-forces",
                             "fig-distances"]
    psi = figures["fig-pose"]["rows"][3]
    assert psi["ylabel"] == "psi (deg)"
    auv2 = [c for c in psi["curves"] if c["vehicle"] == "AUV2"]
    assert [c["kind"] for c in auv2] == ["reference", "actual"] and "x" not in auv2[1]
    np.testing.assert_allclose(a[auv2[1]["y"]], np.degrees(ds["eta"].values[:, 1, 5]), rtol=1e-6)
    err = figures["fig-pose-errors"]["rows"][3]["curves"][0]
    expected = np.degrees((ds["eta"].values[:, 0, 5] - ds["eta_ref"].values[:, 0, 5] + np.pi) % (2 * np.pi) - np.pi)
    np.testing.assert_allclose(a[err["y"]], expected, rtol=1e-5, atol=1e-5)
    fx = figures["fig-forces"]["rows"][0]["curves"][0]
    np.testing.assert_allclose(a[fx["y"]], ds["tau"].values[:, 0, 0], rtol=1e-6)
    rows = figures["fig-distances"]["rows"]
    assert [r["ylabel"] for r in rows] == ["d(AUV1-AUV2) (m)", "d(AUV2-AUV3) (m)",
                                           "d(AUV1-AUV2) - d(AUV2-AUV3) (m)", "max |d - d*| (m)"]
    np.testing.assert_allclose(a[rows[2]["curves"][0]["y"]], actual[:, 0] - actual[:, 1], atol=1e-5)
    np.testing.assert_allclose(a[rows[3]["curves"][0]["y"]], np.max(np.abs(actual - desired), axis=1), atol=1e-5)


def test_large_run_is_decimated_as_the_page_says():
    ds = synthetic(130, 20001)
    page = render_run(ds, {"scenario": "synthetic"}, 'name = "synthetic"\n')
    p = payload_of(page)
    a = p["arrays"]
    v = p["view"]
    assert v["frames"] == 248  # one in 81 of 20001 samples, and the last
    times = a[v["frame_time"]]
    np.testing.assert_allclose(times, np.r_[ds["time"].values[::81], 100.0])
    assert len(v["vehicles"]) == report_data.MAX_VIEW_VEHICLES and v["vehicles"][0] == "V0" and v["vehicles"][-1] == "V129"
    # only edges between drawn vehicles, with their error at the frame times
    drawn = [int(n[1:]) for n in v["vehicles"]]
    assert all(drawn[j] - drawn[i] == 1 for i, j in v["edges"])
    figure_vehicles = {c["vehicle"] for f in p["figures"][:5] for r in f["rows"] for c in r["curves"]}
    assert figure_vehicles == {"V0", "V43", "V86", "V129"}
    curve = p["figures"][2]["rows"][0]["curves"][1]  # u of V0
    idx = a[curve["x"]].astype(int)
    full = ds["nu"].values[:, 0, 0]
    assert idx[0] == 0 and idx[-1] == 20000 and np.all(np.diff(idx) > 0) and idx.size < 20001
    np.testing.assert_allclose(a[curve["y"]], full[idx].astype(np.float32))
    assert a[curve["y"]].max() == np.float32(full.max()) and a[curve["y"]].min() == np.float32(full.min())
    curve_bytes = sum(a[c[k]].nbytes for f in p["figures"] for r in f["rows"] for c in r["curves"] for k in ("x", "y"))
    assert curve_bytes <= report_data.SERIES_BYTES
    notes = re.search(r'<ul id="decimation">(.*?)</ul>', page).group(1)
    assert "248 frames of the 20001 logged samples: one in 81 (every 0.405 s) and the last" in notes
    assert "100 of the 130 vehicles" in notes and "4 of the 130 vehicles (V0, V43, V86, V129)" in notes
    assert "of each of" in notes and "equal time bins" in notes


def test_names_cannot_break_out_of_the_page():
    ds = synthetic(2, 50)
    ds = ds.assign_coords(vehicle_name=("vehicle", ["</script><b>x", "V1"]))
    page = render_run(ds, {"scenario": "</td><i>"}, 'name = "</pre><b>"\n')
    assert page.count("</script>") == 3  # plotly.js, the data block, the page's script
    assert "<b>x" not in page and "</pre><b>" not in page and "</td><i>" not in page
    assert payload_of(page)["names"][0] == "</script><b>x"


def test_metric_rows_flatten_metrics_json():
    rows = metric_rows({"a": 1.23456789, "b": {"c": None, "d": [1, 2.5]}, "e": "text", "f": True, "g": {}})
    assert rows == [("a", "1.23457"), ("b / c", "—"), ("b / d", "[1, 2.5]"), ("e", "text"), ("f", "true"), ("g", "{}")]


def test_every_kth_spaces_frames_evenly():
    assert report_data.every_kth(5, 10).tolist() == [0, 1, 2, 3, 4]
    assert report_data.every_kth(11, 6).tolist() == [0, 2, 4, 6, 8, 10]
    assert report_data.every_kth(12, 6).tolist() == [0, 3, 6, 9, 11]
    assert report_data.every_kth(10, 3).tolist() == [0, 5, 9]


def test_evenly_spaced_keeps_ends():
    assert report_data.evenly_spaced(5, 10).tolist() == [0, 1, 2, 3, 4]
    assert report_data.evenly_spaced(101, 5).tolist() == [0, 25, 50, 75, 100]


def test_shoal_report_remakes_the_page(paper_run, tmp_path):
    out = tmp_path / "again.html"
    res = invoke("report", paper_run, "--out", out)
    assert res.exit_code == 0, res.output
    assert res.output.strip() == f"wrote {out}"
    again = payload_of(out.read_text(encoding="utf-8"))
    first = payload_of((paper_run / REPORT_FILE).read_text(encoding="utf-8"))
    assert again["view"] == first["view"] and again["figures"] == first["figures"]
    assert all(np.array_equal(again["arrays"][k], first["arrays"][k]) for k in first["arrays"])


@pytest.mark.parametrize(
    ("setup", "needle"),
    [
        ("missing", "is not a folder"),
        ("empty", "has no result.nc, metrics.json, scenario.toml: not a finished output folder"),
        ("bad_metrics", "cannot read"),
        ("bad_result", "cannot read"),
    ],
)
def test_shoal_report_bad_input_is_one_line(paper_run, tmp_path, setup, needle):
    folder = tmp_path / "run"
    if setup != "missing":
        folder.mkdir()
    if setup in ("bad_metrics", "bad_result"):
        for name in ("result.nc", "metrics.json", "scenario.toml"):
            (folder / name).write_bytes((paper_run / name).read_bytes())
        (folder / ("metrics.json" if setup == "bad_metrics" else "result.nc")).write_text("{not json")
    res = invoke("report", folder)
    assert res.exit_code == 1
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.output
    assert not (folder / REPORT_FILE).exists()


def test_no_report_removes_an_older_one(tmp_path):
    out = tmp_path / "run"
    assert invoke("run", "paper", "--out", out, "--duration", 1, "--no-progress", "--no-figures").exit_code == 0
    assert (out / REPORT_FILE).is_file()
    res = invoke("run", "paper", "--out", out, "--duration", 1, "--no-progress", "--no-figures", "--no-report")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "result.nc", "scenario.toml"]
    assert "report.html" in res.output  # said removed


def test_write_report_default_path(paper_run, tmp_path):
    folder = tmp_path / "copy"
    folder.mkdir()
    for name in ("result.nc", "metrics.json", "scenario.toml"):
        (folder / name).write_bytes((paper_run / name).read_bytes())
    path = write_report(folder)
    assert path == folder / REPORT_FILE and path.stat().st_size > 4_000_000  # plotly.js itself is ~4.7 MB
