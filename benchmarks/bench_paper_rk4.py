"""Benchmark: the paper scenario (3 AUVs, 1000 s, dt = 0.01 s) on the compiled RK4 engine.

The paper's own start (metres off the references) is stiff and needs the implicit solver;
this benchmark starts every AUV on its reference at rest, with alpha_hat(0) = 0.5 * alpha,
a start that fixed-step RK4 integrates at dt = 0.01 s. Compilation and run are timed
apart; the run is repeated and its median quoted, with vehicle-steps per second.

    python benchmarks/bench_paper_rk4.py [--repeats 7] [--vehicles 3]

With ``--vehicles N`` the fleet is N AUVs on circles of radius 10, 20, ... m.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import jax
import numpy as np

from shoal.formation import ConcentricCircles
from shoal.scenario import build, load
from shoal.sim.engine import SolverSettings, make_rk4_runner


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--vehicles", type=int, default=3)
    ap.add_argument("--duration", type=float, default=1000.0)
    args = ap.parse_args()

    b = build(load("paper"))
    n = args.vehicles
    system = b.system
    if n != 3:
        formation = ConcentricCircles(radii=tuple(10.0 * (i + 1) for i in range(n)))
        params = jax.tree_util.tree_map(lambda a: np.repeat(np.asarray(a)[:1], n, axis=0), system.params)
        system = dataclasses.replace(system, formation=formation, params=params)
    eta0 = np.asarray(system.formation.pose(0.0))
    alpha0 = 0.5 * np.asarray(system.model.true_alpha(system.params))
    x0 = {"eta": eta0, "nu": np.zeros((n, 6)), "alpha_hat": alpha0}
    settings = SolverSettings(duration=args.duration, dt=0.01, log_every=10, solver="rk4")

    runner = make_rk4_runner(system.vector_field, settings)
    t = time.perf_counter()
    compiled = runner.lower(x0, system.params).compile()
    compile_s = time.perf_counter() - t
    times = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        out = jax.block_until_ready(compiled(x0, system.params))
        times.append(time.perf_counter() - t)
    xs, code = out[0], int(out[1])
    assert code == 0, "the benchmark run diverged"
    err = np.linalg.norm(
        np.asarray(xs["eta"])[-1, :, :3] - np.asarray(system.formation.pose(settings.log_times()[-1]))[:, :3], axis=-1
    )
    med = statistics.median(times)
    steps = settings.n_steps
    print(
        f"paper scenario, RK4, {n} AUVs, {args.duration:g} s, dt = {settings.dt} s, {steps} steps, log every {settings.log_every}"
    )
    print(f"compile: {compile_s:.2f} s")
    print(f"run: median {med:.3f} s over {args.repeats} (min {min(times):.3f}, max {max(times):.3f})")
    print(f"vehicle-steps per second: {n * steps / med:.3g}")
    print(f"final position errors (m): {np.array2string(err, precision=4)}")


if __name__ == "__main__":
    main()
