"""report.html of `shoal compare`: the page's data equal the comparison's files (compare.csv and each run's
result.nc), one colour per run, `shoal report DIR` recognises a comparison folder, --no-report."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from test_report import invoke, payload_of

from shoal.metrics import formation_error, position_error
from shoal.plots.compare import TRACE_FLOOR
from shoal.report import REPORT_FILE, charts, write_report
from shoal.sim import result as result_mod

LABELS = ["paper-pd", "paper-adaptive"]


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    res = invoke("compare", "paper", "-c", "pd", "-c", "adaptive", "--duration", 8, "--out", out)
    assert res.exit_code == 0, res.output
    return out


def resolved(payload: dict, value):
    """A trace field with its array references replaced by the decoded arrays."""
    if isinstance(value, dict):
        if "$a" in value:
            return payload["arrays"][value["$a"]]
        return {k: resolved(payload, v) for k, v in value.items()}
    if isinstance(value, list):
        return [resolved(payload, v) for v in value]
    return value


def figures(page: str) -> dict:
    payload = payload_of(page)
    return {f["id"]: {"data": resolved(payload, f["data"]), "layout": f["layout"]} for f in payload["figures"]}


def test_metrics_side_by_side_equal_compare_csv(comparison):
    page = (comparison / REPORT_FILE).read_text(encoding="utf-8")
    rows = list(csv.reader((comparison / "compare.csv").read_text(encoding="utf-8").splitlines()))
    assert rows[0] == ["metric", *LABELS]
    bars = figures(page)["fig-metrics"]["data"]
    numeric = [r for r in rows[1:] if any(c not in ("-",) for c in r[1:])]
    assert [b["name"] for b in bars] == [r[0] for r in numeric]
    for bar, row in zip(bars, numeric, strict=True):
        assert bar["x"] == LABELS
        assert bar["y"] == [None if c == "-" else float(c) for c in row[1:]], row[0]
        assert bar["marker"]["color"] == list(charts.COLOURS[:2])  # one colour per run
    # the parameter error of pd (no estimates) is "-" in the file and no bar in the page
    pe = next(b for b in bars if b["name"].startswith("parameter-estimate error, adapted parameters, final"))
    assert pe["y"][0] is None and pe["y"][1] > 0
    # the table as written in the file
    for row in rows[1:]:
        assert "<tr><th>" + row[0].replace("&", "&amp;") + "</th>" + "".join(f"<td>{c}</td>" for c in row[1:]) in page


def test_traces_overlaid_equal_each_runs_result(comparison):
    page = (comparison / REPORT_FILE).read_text(encoding="utf-8")
    traces = figures(page)["fig-traces"]["data"]
    assert {t["meta"] for t in traces} == {f"{k}:{label}" for k, _ in charts.TRACE_ROWS for label in LABELS}
    for label, colour in zip(LABELS, charts.COLOURS, strict=False):
        ds = result_mod.load(comparison / label / "result.nc")
        t = ds["time"].values
        tau = ds["tau"].values
        expected = {
            "error": np.max(position_error(ds), axis=1),
            "formation": formation_error(ds)[1],
            "force": np.max(np.linalg.norm(tau[..., :3], axis=-1), axis=1),
            "moment": np.max(np.linalg.norm(tau[..., 3:], axis=-1), axis=1),
        }
        for key, values in expected.items():
            (trace,) = [tr for tr in traces if tr["meta"] == f"{key}:{label}"]
            assert trace["line"]["color"] == colour
            np.testing.assert_array_equal(trace["x"], t)  # short run: every sample
            np.testing.assert_allclose(trace["y"], np.maximum(values, TRACE_FLOOR), rtol=1e-6)
        paths = [tr for tr in figures(page)["fig-paths"]["data"] if tr["name"] == label]
        assert len(paths) == ds.sizes["vehicle"]
        np.testing.assert_allclose(paths[1]["x"], ds["eta"].values[:, 1, 1], rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(paths[1]["y"], ds["eta"].values[:, 1, 0], rtol=1e-6, atol=1e-5)
    assert f"values below {TRACE_FLOOR:g} drawn at it" in page


def test_shoal_report_remakes_the_comparison_page(comparison, tmp_path):
    out = tmp_path / "again.html"
    res = invoke("report", comparison, "--out", out)
    assert res.exit_code == 0, res.output
    a = figures((comparison / REPORT_FILE).read_text(encoding="utf-8"))
    b = figures(out.read_text(encoding="utf-8"))
    assert a.keys() == b.keys() == {"fig-metrics", "fig-traces", "fig-paths"}
    for key in a:
        for ta, tb in zip(a[key]["data"], b[key]["data"], strict=True):
            for field in ("x", "y"):
                np.testing.assert_array_equal(np.asarray(ta[field], dtype=object), np.asarray(tb[field], dtype=object))


def test_long_runs_are_decimated_keeping_extremes():
    t = np.linspace(0, 1000, 100_001)
    y = np.sin(t) + (t == t[5000]) * 50  # a spike
    idx = charts.decimated(t, y)
    assert idx.size <= charts.TRACE_POINTS + 4 and y[idx].max() == y.max() and idx[0] == 0 and idx[-1] == t.size - 1


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        ("column", "has no paper-adaptive/result.nc for the column 'paper-adaptive' of compare.csv"),
        ("table", "is not a table of `shoal compare`"),
    ],
)
def test_shoal_report_of_a_damaged_comparison_is_one_line(comparison, tmp_path, damage, needle):
    folder = tmp_path / "c"
    folder.mkdir()
    (folder / "compare.csv").write_text((comparison / "compare.csv").read_text() if damage == "column" else "x\n")
    (folder / "paper-pd").mkdir()
    (folder / "paper-pd" / "result.nc").write_bytes((comparison / "paper-pd" / "result.nc").read_bytes())
    res = invoke("report", folder)
    assert res.exit_code == 1
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.output
    assert not (folder / REPORT_FILE).exists()
    with pytest.raises(Exception, match="run `shoal compare` again"):
        write_report(folder)


def test_no_report_removes_an_older_one(comparison, tmp_path):
    out = tmp_path / "c"
    args = ["compare", "paper", "-s", "virtual_structure", "--duration", 1, "--out", out]
    assert invoke(*args).exit_code == 0 and (out / REPORT_FILE).is_file()
    res = invoke(*args, "--no-report")
    assert res.exit_code == 0, res.output
    assert not (out / REPORT_FILE).exists() and "report.html" in res.output
