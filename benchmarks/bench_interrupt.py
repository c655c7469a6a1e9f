"""Benchmark: how soon a real ``shoal run`` stops after Ctrl-C (SIGINT), at three moments.

The timing that ``tests/test_fuzz.py::test_sigint_on_a_real_run`` used to assert (under 5 s) lives
here, since it depends on the machine's load; the test keeps the behaviour (exit 130, one
``interrupted`` line, ``--out`` as it was). The moments follow the measured import time: just after
the imports (loading and building), a second later (compiling) and well into the integration of a
20-vehicle, 20000 s run. Prints, per moment, the seconds from SIGINT to the process's exit
(median of ``--repeats``) and the exit codes.

    python benchmarks/bench_interrupt.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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


def import_seconds() -> float:
    started = time.perf_counter()
    code = "import shoal.cli, shoal.runner, shoal.metrics, h5netcdf"  # what a run imports before it loads
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
    return time.perf_counter() - started


def stop_latency(delay: float) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "long.toml").write_text(LONG_RUN)
        proc = subprocess.Popen(
            [sys.executable, "-m", "shoal.cli", "run", "long.toml", "--out", "out", "--no-progress"],
            cwd=work,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(delay)
        sent = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=600)
        return time.perf_counter() - sent, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    start = import_seconds()
    print(f"imports: {start:.2f} s")
    for moment, delay in (("loading", start + 0.3), ("compiling", start + 1.5), ("integrating", start + 8.0)):
        runs = [stop_latency(delay) for _ in range(args.repeats)]
        took = statistics.median(t for t, _ in runs)
        print(f"{moment:12s} SIGINT -> exit {took:.2f} s (median of {args.repeats}), exit codes {[c for _, c in runs]}")


if __name__ == "__main__":
    main()
