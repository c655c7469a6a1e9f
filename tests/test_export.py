"""shoal export: the tidy long tables (CSV, Parquet) and the MCAP file read back equal result.nc."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.csv as pcsv
import pyarrow.parquet as pq
import pytest
from test_report import invoke, paper_run  # noqa: F401 - the fixture

from shoal.export import component_units, logged
from shoal.sim import result as result_mod


def test_parquet_and_csv_are_tidy_tables_equal_to_result_nc(paper_run, tmp_path):  # noqa: F811
    ds = result_mod.load(paper_run / "result.nc")
    for fmt in ("parquet", "csv"):
        path = tmp_path / f"r.{fmt}"
        res = invoke("export", paper_run, "--format", fmt, "--out", path)
        assert res.exit_code == 0, res.output
        table = pq.read_table(path) if fmt == "parquet" else pcsv.read_csv(path)
        time = "time" if fmt == "parquet" else "time_s"
        assert table.num_rows == sum(ds[k].size for k in logged(ds))
        rows = table.to_pandas()
        sel = rows[(rows["variable"] == "tau") & (rows["component"] == "N") & (rows["vehicle"] == "AUV2")]
        np.testing.assert_array_equal(sel[time].to_numpy(), ds["time"].values)
        np.testing.assert_array_equal(sel["value"].to_numpy(), ds["tau"].values[:, 1, 5])
        assert set(sel["unit"]) == {"N m"}
        psi = rows[(rows["variable"] == "eta") & (rows["component"] == "psi")]
        assert set(psi["unit"]) == {"rad"}
    assert pq.read_schema(tmp_path / "r.parquet").field("time").metadata == {b"unit": b"s"}
    assert component_units(ds["tau"])[3] == ("K", "N m")


def test_mcap_topics_counts_stamps_and_values(paper_run, tmp_path):  # noqa: F811
    pytest.importorskip("mcap", reason="needs mcap (pip install -e '.[export]')")
    from mcap.reader import make_reader

    ds = result_mod.load(paper_run / "result.nc")
    path = tmp_path / "r.mcap"
    assert invoke("export", paper_run, "-f", "mcap", "--out", path).exit_code == 0
    names = [str(n) for n in ds["vehicle_name"].values]
    got: dict = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        topics = {c.topic for c in reader.get_summary().channels.values()}
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            got.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    assert topics == {f"/{n}/{t}" for n in names for t in ("pose", "state", "controls")}
    n_t = ds.sizes["time"]
    t = ds["time"].values
    for topic, messages in got.items():
        assert len(messages) == n_t, topic
        stamps = np.array([s for s, _ in messages])
        assert np.all(np.diff(stamps) > 0)
        np.testing.assert_array_equal(stamps, np.round((t - t[0]) * 1e9).astype(np.int64))
    pose = [m for _, m in got[f"/{names[2]}/pose"]]
    np.testing.assert_array_equal([m["eta"]["psi"] for m in pose], ds["eta"].values[:, 2, 5])
    controls = [m for _, m in got[f"/{names[0]}/controls"]]
    np.testing.assert_array_equal([m["tau"]["X"] for m in controls], ds["tau"].values[:, 0, 0])


def test_bad_format_and_folder_are_one_line(paper_run, tmp_path):  # noqa: F811
    for args, needle in (([paper_run, "-f", "xls"], "--format xls: not one of csv, parquet, mcap"),
                         ([tmp_path, "-f", "csv"], "has no result.nc")):
        res = invoke("export", *args)
        lines = res.output.strip().splitlines()
        assert res.exit_code == 1 and len(lines) == 1 and needle in lines[0], res.output
