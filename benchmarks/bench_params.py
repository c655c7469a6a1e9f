"""Benchmark: every number is data. A sweep over a gain against one over a mass; a gradient against its run.

Two parts, each timed side by side in one process (``--only sweep`` or ``--only grad`` for one):

* ``sweep``: a Monte Carlo study of the built-in ``paper`` scenario (Tsit5, its own start,
  ``--duration`` s, ``--runs`` draws) over ``controller.K_D`` (each entry x (1 + U(-0.2, 0.2)))
  and the same study over ``model.mass``, each run through :func:`shoal.sweep.driver.run_sweep`
  in this process (``--workers 0``, ``--batch-size``), as ``shoal sweep`` runs it: planning
  (every run validated and built), compiling, integrating, each run's Result and metrics,
  the Parquet parts. Before the refactor that made gains data, a gain compiled once per value.
  Printed: the wall time of each study, its batches and compiled programs, and the ratio.
* ``grad``: the paper's closed loop on RK4 (dt = 0.01 s, ``--grad-duration`` s, every AUV
  starting on its reference at rest, as ``bench_paper_rk4.py``), through :func:`shoal.compile`:
  the forward run's loss (RMS tracking error) against ``jax.value_and_grad`` of it with respect
  to K_D, Lambda, Gamma and the model's masses (20 numbers), and forward mode (``jax.jacfwd``,
  the 20 tangents carried along the run) as the alternative, all compiled first and timed,
  interleaved, as the median of ``--repeats``. Memory: XLA's own account of each compiled program
  (``memory_analysis``: its temporary buffers), against what keeping every step's state would
  take.

    python benchmarks/bench_params.py [--runs 1000] [--duration 100] [--grad-duration 1000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import textwrap
import time
from pathlib import Path

os.environ.setdefault("SHOAL_JAX_CACHE_DIR", "0")  # time compilation, not the cache
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import jax
import numpy as np

import shoal
from shoal.scenario import load, validate
from shoal.sweep import batch as batch_mod
from shoal.sweep.driver import run_sweep
from shoal.sweep.spec import load_spec


def _study(folder: Path, key: str, runs: int, duration: float, seed: int = 1):
    spec = folder / f"{key.replace('.', '_')}.toml"
    spec.write_text(
        textwrap.dedent(
            f"""\
            name = "bench_{key.replace('.', '_')}"
            scenario = "paper"
            seed = {seed}
            [set]
            "simulation.duration" = {duration}
            "outputs.figures" = false
            [monte_carlo]
            runs = {runs}
            "{key}" = {{ relative = 0.2 }}
            """
        )
    )
    return load_spec(spec)


def bench_sweep(args):
    print(f"## sweep: paper, {args.duration:g} s, {args.runs} Monte Carlo runs, batch size {args.batch_size}, in-process")
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for key in ("controller.K_D", "model.mass"):
            batch_mod._COMPILED.clear()
            spec = _study(folder, key, args.runs, args.duration)
            start = time.perf_counter()
            outcome = run_sweep(spec, folder / key, workers=0, batch_size=args.batch_size)
            wall = time.perf_counter() - start
            rows = outcome.table.to_pylist()
            compile_s = sum({r["batch"] + str(r["compile_time_s"]): r["compile_time_s"] for r in rows}.values())
            out[key] = wall
            print(
                f"{key:16s} {wall:8.1f} s  runs ok {outcome.counts.get('ok', 0)}/{len(rows)}  "
                f"programs {len({r['batch'] for r in rows})}  compiling {compile_s:.1f} s"
            )
    print(f"ratio K_D / mass: {out['controller.K_D'] / out['model.mass']:.2f}")


def _on_reference(duration: float):
    doc = load("paper").model_dump(exclude_none=True)
    del doc["vehicles"]
    doc["fleet"] = {"count": 3, "initial": "on_reference"}  # on the references, at rest
    doc["simulation"] = {"duration": duration, "dt": 0.01, "solver": "rk4", "log_every": 10}
    return validate(doc, "paper on RK4, on its references")


def bench_grad(args):
    sim = shoal.compile(_on_reference(args.grad_duration))
    steps = sim.settings.n_steps
    keys = ["controller.K_D", "controller.Lambda", "controller.Gamma", "model.mass"]
    p = sim.params
    start = {k: np.asarray(p[k], dtype=float) for k in keys}
    forward = jax.jit(lambda v: sim.loss("tracking_rms_m", p.replace(v)))
    gradient = jax.jit(jax.value_and_grad(lambda v: sim.loss("tracking_rms_m", p.replace(v))))
    forward_mode = jax.jit(jax.jacfwd(lambda v: sim.loss("tracking_rms_m", p.replace(v))))
    print(f"## grad: paper, RK4, 3 AUVs, {args.grad_duration:g} s, dt = 0.01 s, {steps} steps, d/d {len(keys)} keys (20 numbers)")
    programs = {}
    for name, fn in (("forward", forward), ("gradient", gradient), ("jacfwd", forward_mode)):
        t = time.perf_counter()
        programs[name] = fn.lower(start).compile()
        print(f"{name:9s} compile {time.perf_counter() - t:6.1f} s")
    times = {name: [] for name in programs}
    for _ in range(args.repeats):  # interleaved, so that the machine's load falls on both alike
        for name, prog in programs.items():
            t = time.perf_counter()
            jax.block_until_ready(prog(start))
            times[name].append(time.perf_counter() - t)
    med = {name: statistics.median(v) for name, v in times.items()}
    for name, v in times.items():
        print(f"{name:9s} run median {med[name]:.3f} s over {args.repeats} (min {min(v):.3f}, max {max(v):.3f})")
    print(f"ratio gradient / forward: {med['gradient'] / med['forward']:.2f}")
    state_bytes = sum(np.asarray(leaf).nbytes for leaf in jax.tree_util.tree_leaves(sim.built.x0))
    for name, prog in programs.items():
        mem = prog.memory_analysis()
        temp = getattr(mem, "temp_size_in_bytes", None)
        if temp is not None:
            print(f"{name:9s} temporary buffers {temp / 2**20:.1f} MiB")
    print(
        f"one state: {state_bytes} B; every step's state kept ({steps} steps x 4 RK4 stages): "
        f"{steps * 4 * state_bytes / 2**20:.1f} MiB"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--grad-duration", type=float, default=1000.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", choices=("sweep", "grad"))
    args = ap.parse_args()
    print(f"CPU: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; jax {jax.__version__}; devices {jax.devices()}")
    if args.only in (None, "grad"):
        bench_grad(args)
    if args.only in (None, "sweep"):
        bench_sweep(args)


if __name__ == "__main__":
    main()
