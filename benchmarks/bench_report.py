"""Benchmark: the size of report.html and the time to write it, for the paper's run and a 100-vehicle run.

    python benchmarks/bench_report.py [--repeats 5] [--keep DIR]

Runs (with ``--no-figures --no-report``, into a temporary folder or ``--keep DIR``):

- ``paper``: the paper's full run (1000 s, 10001 logged samples, 3 vehicles);
- ``fleet100``: ``transect_line`` with 100 vehicles for 100 s, logged every 0.1 s (1001 samples);
- ``fleet100_fine``: the same logged at every step (0.02 s, 5001 samples).

For each it prints the report's size (MB) and two times, median (min-max) of ``--repeats``:

- ``render+write``: :func:`shoal.report.render_run` on the Result in memory and writing the file, what
  ``shoal run`` adds to a run (it has the Result in memory);
- ``shoal report``: :func:`shoal.report.write_report` on the folder, reading ``result.nc``,
  ``metrics.json`` and ``scenario.toml`` first (imports warm).

Targets (issue 21): the paper's report at most 10 MB and written in at most 1 s; a 100-vehicle, 100 s run's
report at most 20 MB.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RUNS = {
    "paper": ["paper"],
    "fleet100": ["transect_line", "--set", "fleet.count=100", "--duration", "100", "--set", "simulation.log_every=5"],
    "fleet100_fine": ["transect_line", "--set", "fleet.count=100", "--duration", "100", "--set",
                      "simulation.log_every=1"],  # fmt: skip
}


def _timed(f, repeats: int) -> dict:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return {"median": statistics.median(times), "min": min(times), "max": max(times)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--keep", type=Path, default=None, help="Folder for the runs (default: a temporary one).")
    parser.add_argument("--runs", nargs="*", default=list(RUNS), choices=list(RUNS))
    args = parser.parse_args()
    base = args.keep or Path(tempfile.mkdtemp(prefix="shoal-bench-report-"))

    from shoal.report import render_run, write_report
    from shoal.report.page import read_run

    rows = {}
    for name in args.runs:
        folder = base / name
        if not (folder / "result.nc").is_file():
            cmd = [sys.executable, "-m", "shoal.cli", "run", *RUNS[name], "--out", str(folder), "--no-figures",
                   "--no-report", "--no-progress"]  # fmt: skip
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        ds, metrics, scenario, when = read_run(folder)  # also warms the imports
        out = folder / "report.html"

        def render_and_write(ds=ds, metrics=metrics, scenario=scenario, when=when, out=out):
            out.write_text(render_run(ds, metrics, scenario, run_date=when), encoding="utf-8")

        render = _timed(render_and_write, args.repeats)
        remake = _timed(lambda folder=folder: write_report(folder), args.repeats)
        rows[name] = {
            "vehicles": int(ds.sizes["vehicle"]),
            "samples": int(ds.sizes["time"]),
            "result_nc_mb": (folder / "result.nc").stat().st_size / 1e6,
            "report_mb": out.stat().st_size / 1e6,
            "render_write_s": render,
            "shoal_report_s": remake,
        }
        r = rows[name]
        print(
            f"{name:14s} {r['vehicles']:4d} vehicles {r['samples']:6d} samples  report {r['report_mb']:6.2f} MB  "
            f"render+write {render['median']:.3f} s ({render['min']:.3f}-{render['max']:.3f})  "
            f"shoal report {remake['median']:.3f} s ({remake['min']:.3f}-{remake['max']:.3f})"
        )
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
