"""Benchmark: the whole ``shoal`` process, as a user starts it, first and second run.

Times, wall clock from process start to exit, medians of ``--repeats`` runs:

- ``shoal --help``;
- ``shoal run SCENARIO --out DIR`` on a first run: a new, empty JAX compilation cache folder
  (``SHOAL_JAX_CACHE_DIR``) for every repeat;
- the second run: the same command again with that folder, now filled by the first;
- with ``--cache-off``: the run with ``SHOAL_JAX_CACHE_DIR=0`` (no persistent cache);
- with ``--without-figures``: the second run with ``--no-figures``, so the figures' share shows;
- with ``--worker-both``: the second run with the figure worker off and on whatever the load
  (``SHOAL_FIGURE_WORKER=0`` and ``=1``; by default ``shoal run`` starts it where the load average is
  below the core count), so its effect shows side by side.

    python benchmarks/bench_cli.py [--repeats 5] [--scenario paper] [--cache-off] [--without-figures] [--worker-both]
    python benchmarks/bench_cli.py --compare BEFORE/src AFTER/src [...] [--repeats 5]

``--compare`` runs each source tree (put first on ``PYTHONPATH``, same Python and venv otherwise; a
``DIR1:DIR2`` list puts both first, e.g. another version of a package before the tree) in turn,
run after run, so that a change in the machine's load falls on all of them alike: per repeat and tree, a
first run on a new cache folder, then a second run on it.

Besides the wall clock, the CPU time of each run (user + system, the process and the children it waited
for, the figure worker among them) is printed: on a machine shared with other work it is the steadier
number, and it shows what the worker costs in CPU for what it saves in wall clock.

Every run writes into its own new folder and is checked: exit status 0 and, where figures are drawn,
the nine PNGs. ``JAX_COMPILATION_CACHE_DIR`` is removed from the runs' environment so that only
``SHOAL_JAX_CACHE_DIR`` decides the cache (where Shoal has no such variable, every run is a first run).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FIGURES = 9  # Figs 5-13 of a three-vehicle formation with two edges


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", default="paper", help="built-in name or .toml file (default: paper)")
    ap.add_argument("--shoal", help="the shoal executable (default: the one next to this Python)")
    ap.add_argument("--cache-off", action="store_true", help="also time runs with SHOAL_JAX_CACHE_DIR=0")
    ap.add_argument("--without-figures", action="store_true", help="also time second runs with --no-figures")
    ap.add_argument("--worker-both", action="store_true", help="also time second runs with the figure worker off/on")
    ap.add_argument("--compare", nargs="+", metavar="SRC", help="source trees to time side by side, alternating")
    args = ap.parse_args()

    shoal = args.shoal or _find_shoal()
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    if args.compare:
        return _compare(shoal, args, env)
    rows = {"shoal --help": []}
    rows[f"run {args.scenario}, first (empty cache)"] = []
    rows[f"run {args.scenario}, second (warm cache)"] = []
    if args.without_figures:
        rows[f"run {args.scenario}, second, --no-figures"] = []
    if args.worker_both:
        rows[f"run {args.scenario}, second, worker off (=0)"] = []
        rows[f"run {args.scenario}, second, worker on (=1)"] = []
    if args.cache_off:
        rows[f"run {args.scenario}, cache off (=0)"] = []
    names = list(rows)

    with tempfile.TemporaryDirectory(prefix="shoal-bench-cli-") as tmp:
        tmp = Path(tmp)
        for k in range(args.repeats):
            rows[names[0]].append(_timed([shoal, "--help"], env))
            cache = tmp / f"cache-{k}"
            cache.mkdir()
            warm = {**env, "SHOAL_JAX_CACHE_DIR": str(cache)}
            rows[names[1]].append(_run(shoal, args.scenario, tmp / f"first-{k}", warm))
            rows[names[2]].append(_run(shoal, args.scenario, tmp / f"second-{k}", warm))
            if args.without_figures:
                rows[names[3]].append(_run(shoal, args.scenario, tmp / f"nofig-{k}", warm, figures=False))
            if args.worker_both:
                for flag in ("0", "1"):
                    name = next(n for n in names if n.endswith(f"(={flag})") and "worker" in n)
                    forced = {**warm, "SHOAL_FIGURE_WORKER": flag}
                    rows[name].append(_run(shoal, args.scenario, tmp / f"worker{flag}-{k}", forced))
            if args.cache_off:
                off = {**env, "SHOAL_JAX_CACHE_DIR": "0"}
                rows[names[-1]].append(_run(shoal, args.scenario, tmp / f"off-{k}", off))
            filled = sum(1 for p in cache.rglob("*") if p.is_file())
            print(f"repeat {k + 1}/{args.repeats} done ({filled} files in its cache folder)", file=sys.stderr)

    print(f"`{shoal}`, {args.repeats} runs each, {os.cpu_count()} CPUs, wall clock of the whole process")
    print(f"load average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    width = max(len(n) for n in names)
    print(f"{'command':{width}s} {'median':>9s} {'min':>8s} {'max':>8s} {'cpu median':>11s}")
    for name in names:
        t = [w for w, _ in rows[name]]
        cpu = statistics.median(c for _, c in rows[name])
        print(f"{name:{width}s} {statistics.median(t):7.2f} s {min(t):6.2f} s {max(t):6.2f} s {cpu:9.2f} s")


def _compare(shoal, args, env) -> None:
    """First and second runs of every tree in ``args.compare``, alternating tree by tree, run after run."""
    trees = [os.pathsep.join(str(Path(p).resolve()) for p in t.split(os.pathsep)) for t in args.compare]
    rows = {(t, kind): [] for t in trees for kind in ("first", "second")}
    with tempfile.TemporaryDirectory(prefix="shoal-bench-cli-") as tmp:
        tmp = Path(tmp)
        for k in range(args.repeats):
            for i, tree in enumerate(trees):
                cache = tmp / f"cache-{k}-{i}"
                cache.mkdir()
                run_env = {**env, "SHOAL_JAX_CACHE_DIR": str(cache)}
                run_env["PYTHONPATH"] = os.pathsep.join(p for p in (tree, env.get("PYTHONPATH")) if p)
                for kind in ("first", "second"):
                    rows[tree, kind].append(_run(shoal, args.scenario, tmp / f"{kind}-{k}-{i}", run_env))
            print(f"repeat {k + 1}/{args.repeats} done", file=sys.stderr)
    print(f"`{shoal} run {args.scenario}`, {args.repeats} runs each, alternating, {os.cpu_count()} CPUs")
    print(f"load average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for (tree, kind), got in rows.items():
        t = [w for w, _ in got]
        cpu = statistics.median(c for _, c in got)
        print(
            f"{tree} {kind:6s} median {statistics.median(t):6.2f} s  min {min(t):6.2f} s  max {max(t):6.2f} s  cpu {cpu:6.2f} s"
        )


def _find_shoal() -> str:
    here = Path(sys.executable).with_name("shoal")
    found = str(here) if here.exists() else shutil.which("shoal")
    if not found:
        raise SystemExit("no `shoal` executable found; install Shoal (pip install -e .) or pass --shoal")
    return found


def _timed(cmd, env) -> tuple[float, float]:
    """(wall clock, CPU time) of one run of ``cmd``, from its start to its exit."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t = time.perf_counter()
        proc = subprocess.Popen([str(c) for c in cmd], env=env, stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        elapsed = time.perf_counter() - t
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            out.seek(0)
            err.seek(0)
            raise SystemExit(
                f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{out.read().decode()}\n{err.read().decode()}"
            )
    return elapsed, usage.ru_utime + usage.ru_stime


def _run(shoal, scenario, out: Path, env, figures: bool = True) -> tuple[float, float]:
    cmd = [shoal, "run", scenario, "--out", out] + ([] if figures else ["--no-figures"])
    elapsed = _timed(cmd, env)
    pngs = sorted((out / "figures").glob("*.png")) if (out / "figures").is_dir() else []
    if not (out / "result.nc").is_file() or (figures and len(pngs) != FIGURES and scenario == "paper"):
        raise SystemExit(f"{' '.join(map(str, cmd))} did not write its outputs (found {[p.name for p in pngs]})")
    return elapsed


if __name__ == "__main__":
    main()
