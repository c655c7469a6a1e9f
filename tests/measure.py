"""Measurements the tests share: what a real run holds, counted from its own arrays."""

from __future__ import annotations

import jax
import numpy as np


def log_bytes_per_sample(sc) -> float:
    """Bytes per logged sample a real run of ``sc`` holds, counted from its arrays: the logged
    states, the outputs derived from them and the Result's time series (what the pre-flight
    check's log estimate sizes from the built loop)."""
    from shoal.runner import logged_outputs, make_result
    from shoal.scenario import build
    from shoal.sim.engine import simulate

    b = build(sc)
    traj = simulate(b.system, b.x0, b.system.args, b.settings, names=b.names)
    outputs = logged_outputs(b.system, traj.t, traj.x)
    ds = make_result(sc, b, traj.x, outputs, solver=traj.solver, steps=traj.steps, rejected=traj.rejected,
                     wall_time_s=0.0, compile_time_s=0.0)
    series = [v.values for v in ds.data_vars.values() if "time" in v.dims]
    arrays = [*jax.tree_util.tree_leaves(traj.x), *jax.tree_util.tree_leaves(outputs), *series]
    return sum(np.asarray(a).nbytes for a in arrays) / ds.sizes["time"]
