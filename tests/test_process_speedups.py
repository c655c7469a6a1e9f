"""What the whole-process speed-ups of `shoal run` must not change: a finished run exits with every file
complete and its summary printed, leaving no process behind (it skips the interpreter's teardown and
draws half of the figures in a worker process); and a Result is built and written without importing
dask, which then still works as usual in the same process."""

from __future__ import annotations

import os
import subprocess
import sys
import uuid

import matplotlib.image
import pytest

from shoal.plots.paper import FIGURE_FILES
from shoal.sim.result import load

DASK_CHECK = """
import sys
import numpy as np
import xarray as xr
from shoal.sim.result import load, make_dataset, save
from shoal.sim.system import plant_variables

t = np.linspace(0.0, 1.0, 11)
values = {"eta": np.ones((11, 2, 6)), "nu": np.zeros((11, 2, 6))}
ds = make_dataset(t, values, plant_variables(), names=["a", "b"], attrs={"title": "x"})
save(ds, sys.argv[1])
back = load(sys.argv[1])
xr.testing.assert_identical(back, ds)
print("before", "dask.array" in sys.modules, "distributed" in sys.modules)

import dask.array as da

v = xr.Variable(("x",), da.ones(4, chunks=2))
print("dask array kept", type(v.data).__name__, v.chunks)
chunked = ds.chunk({"time": 5})
save(chunked, sys.argv[2])
xr.testing.assert_identical(load(sys.argv[2]), ds)
print("chunked round trip ok")
"""


def test_a_result_is_built_and_written_without_dask_and_dask_still_works(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", DASK_CHECK, str(tmp_path / "a.nc"), str(tmp_path / "b.nc")],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines == ["before False False", "dask array kept Array ((2, 2),)", "chunked round trip ok"]


def _processes_marked(mark: str) -> list[int]:
    psutil = pytest.importorskip("psutil")
    found = []
    for p in psutil.process_iter():
        try:
            if p.environ().get("SHOAL_TEST_MARK") == mark:
                found.append(p.pid)
        except (psutil.Error, OSError):
            continue
    return found


@pytest.mark.slow
def test_a_finished_run_exits_with_everything_written_and_nothing_left_running(tmp_path):
    mark = uuid.uuid4().hex
    env = {**os.environ, "SHOAL_TEST_MARK": mark, "SHOAL_JAX_CACHE_DIR": str(tmp_path / "cache")}
    env["SHOAL_FIGURE_WORKER"] = "1"  # the worker on, whatever the load
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "shoal.cli", "run", "paper", "--duration", "12", "--out", str(out), "--no-progress"]
    done = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr
    assert "wall time (compile + run)" in done.stdout  # the summary, printed before the quick exit
    assert _processes_marked(mark) == []  # no figure worker outlives the command
    ds = load(out / "result.nc")
    assert float(ds["time"][-1]) == pytest.approx(12.0)
    assert sorted(p.name for p in (out / "figures").iterdir()) == sorted(FIGURE_FILES)
    for name in FIGURE_FILES:
        assert matplotlib.image.imread(out / "figures" / name).shape[0] > 500, name
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
