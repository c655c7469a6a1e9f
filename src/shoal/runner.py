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

    ``progress(fraction)`` (optional) is called after every chunk of the run.
    Raises :class:`shoal.errors.DivergenceError` if the run diverges, and
    :class:`shoal.errors.ParameterError` if ``scenario`` is not a Scenario.
    """
    from shoal.errors import ParameterError
    from shoal.scenario.schema import ScenarioBase

    if not isinstance(scenario, ScenarioBase):
        raise ParameterError(
            f"run() takes a Scenario, got {type(scenario).__name__}; load one first: "
            'shoal.run(shoal.load_scenario("paper")), or a file: shoal.load_scenario("my.toml")'
        )
    b = build(scenario)
    system = b.system
    traj = simulate(system, b.x0, system.args, b.settings, names=b.names, progress=progress)
    outputs = logged_outputs(system, traj.t, traj.x)
    return make_result(
        scenario,
        b,
        traj.x,
        outputs,
        solver=traj.solver,
        steps=traj.steps,
        rejected=traj.rejected,
        wall_time_s=traj.wall_time_s,
        compile_time_s=traj.compile_time_s,
    )


@jax.jit
def _outputs(system, ts, xs):
    return system.outputs_over_time(ts, xs)


def logged_outputs(system, ts, xs):
    """:meth:`ClosedLoop.outputs_over_time` compiled with the loop's numbers as arguments (a run
    with other gains reuses the program)."""
    return _outputs(system, jnp.asarray(ts), xs)


def make_result(scenario: Scenario, b, xs, outputs, *, solver, steps, rejected, wall_time_s, compile_time_s):
    """The Result of one run from its logged states ``xs`` and outputs (:meth:`ClosedLoop.outputs_over_time`).

    ``b``: the run's :class:`shoal.scenario.build.Built`. :func:`run` and the sweep's batches
    (:mod:`shoal.sweep.batch`, one run of a vmapped batch at a time) both build it here, so a
    run's Result and metrics are the same however it was run.
    """
    system = b.system
    values = {k: np.asarray(v) for k, v in system.logged(xs, outputs).items()}
    attrs = {
        "title": f"Shoal result: {scenario.name}",
        "scenario_name": scenario.name,
        "scenario_toml": to_toml(scenario),
        "solver": solver,
        "steps": int(steps),
        "rejected_steps": int(rejected),
        "wall_time_s": float(wall_time_s),
        "compile_time_s": float(compile_time_s),
        "actuators": scenario.actuators.type,
        "frames": "eta, eta_ref in earth-fixed NED {I}; nu, nu_ref, tau, tau_cmd, s in body {B}",
    }
    ds = result_mod.make_dataset(
        b.settings.log_times(),
        values,
        system.variables(),
        names=list(b.names),
        attrs=attrs,
        constants=system.constants(),
    )
    result_mod.add_formation(ds, b.pairs, np.asarray(system.formation.offsets))
    return ds
