"""Run a scenario end to end: build, simulate, derive the logged signals."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from shoal.scenario import Scenario, build, to_toml
from shoal.sim import result as result_mod
from shoal.sim.engine import simulate


def run(scenario: Scenario, *, progress=None):
    """Simulate ``scenario`` and return its Result (:mod:`shoal.sim.result`).

    ``progress(fraction)`` (optional) is called about 100 times during the run.
    Raises :class:`shoal.errors.DivergenceError` if the run diverges.
    """
    b = build(scenario)
    traj = simulate(
        b.system.vector_field,
        b.x0,
        b.system.params,
        b.settings,
        names=b.names,
        progress=progress,
        plan=b.system.plan,
    )
    outputs = jax.jit(b.system.outputs_over_time)(jnp.asarray(traj.t), traj.x)
    outputs = {k: np.asarray(v) for k, v in outputs.items()}
    attrs = {
        "title": f"Shoal result: {scenario.name}",
        "scenario_name": scenario.name,
        "scenario_toml": to_toml(scenario),
        "solver": traj.solver,
        "steps": int(traj.steps),
        "wall_time_s": float(traj.wall_time_s),
        "compile_time_s": float(traj.compile_time_s),
        "frames": "eta, eta_ref in earth-fixed NED {I}; nu, nu_ref, tau, s in body {B}",
    }
    ds = result_mod.make_dataset(
        traj.t, traj.x, outputs, names=list(b.names), param_names=list(b.system.model.param_names), attrs=attrs
    )
    ds["alpha_true"] = (
        ("vehicle", "param"),
        np.asarray(b.system.model.true_alpha(b.system.params)),
        {"units": ds["alpha_hat"].attrs["units"], "long_name": "true parameters of the simulated plant"},
    )
    ds["gamma"] = (("param",), np.asarray(b.system.controller.gains.Gamma), {"units": "1", "long_name": "diag Gamma"})
    result_mod.add_formation(ds, b.pairs, np.asarray(b.system.formation.offsets))
    return ds
