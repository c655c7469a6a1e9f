"""Gradients through whole runs (``shoal.compile``): ``jax.grad`` against central finite differences.

Each check differentiates one loss of a short run with respect to scenario keys (a gain, a model
coefficient, an initial state, a current's speed) and compares every entry with the central
difference ``(L(v + h e_i) - L(v - h e_i)) / 2h``, ``h = 1e-5 max(|v_i|, 1)`` (the step is stated
because the agreement depends on it: truncation error ~ h^2 against round-off ~ eps L / h). The
relative error is the largest entry's difference over the largest finite difference of that key.

On RK4 the two are derivatives of the same discrete computation and agree to about 1e-8. On the
adaptive solvers the gradient is of the computation with its step sequence held (diffrax stops the
gradient through the step-size controller), while a finite difference also sees the controller
move the steps; the two differ by about the solver's tolerance over ``h``, hence the tighter
tolerances and larger step of that check.
"""

from __future__ import annotations

import numpy as np
import pytest

import jax

import shoal
from shoal.scenario import validate

pytestmark = pytest.mark.slow

REL_STEP = 1e-5


def finite_difference_errors(sim, loss: str, keys: list[str], rel_step: float = REL_STEP) -> dict:
    """``{key: relative error of jax.grad against central differences}`` (module docstring)."""
    value, grads = sim.gradient(loss, keys)
    p = sim.params
    f = jax.jit(lambda v: sim.loss(loss, p.replace(v)))
    base = {k: np.asarray(p[k], dtype=float) for k in keys}
    assert float(f(base)) == pytest.approx(float(value), rel=1e-12)  # the jitted loss is the gradient's
    errors = {}
    for k in keys:
        v0 = base[k].ravel()
        g = np.asarray(grads[k], dtype=float).ravel()
        fd = np.full(v0.size, np.nan)
        for i in range(v0.size):
            if np.isnan(g[i]):  # an entry that sets the run's structure (a level vehicle's roll)
                continue
            h = rel_step * max(abs(v0[i]), 1.0)
            up, down = v0.copy(), v0.copy()
            up[i] += h
            down[i] -= h
            shape = base[k].shape
            fd[i] = (float(f({**base, k: up.reshape(shape)})) - float(f({**base, k: down.reshape(shape)}))) / (2 * h)
        assert np.nanmax(np.abs(fd)) > 0, f"{k}: the loss does not depend on it; the check would prove nothing"
        errors[k] = float(np.nanmax(np.abs(g - fd)) / np.nanmax(np.abs(fd)))
    return errors


def _doc(name: str, duration: float) -> dict:
    doc = shoal.load_scenario(name).model_dump(mode="python", exclude_none=True)
    doc["simulation"]["duration"] = duration
    return doc


def test_paper_on_rk4_gradients_match_finite_differences():
    """The paper's run on RK4 (dt = 2 ms, 2 s) from starts 5 cm and 0.01 rad off the reference:
    K_D, Lambda, Gamma, the model's masses (which also set alpha_hat(0) = 0.5 alpha, an affine map
    the parameters follow) and AUV1's initial pose. (From its own starts, 2-3 m off, the paper's
    adaptation, Gamma Y^T Y / m of order 1e3 /s while the errors are large, is too stiff for any
    practical fixed step: the paper's run is adaptive, and so is the next check.)"""
    doc = _doc("paper", 2.0)
    doc["simulation"].update(solver="rk4", dt=0.002)
    ref = shoal.run(validate(_doc("paper", 0.1), "t"))["eta_ref"].values[0]  # the reference at t = 0
    for i, vehicle in enumerate(doc["vehicles"]):
        vehicle["eta0"] = (ref[i] + np.array([0.05, -0.03, 0.02, 0.0, 0.0, 0.01])).tolist()
    sim = shoal.compile(validate(doc, "paper on rk4"))
    keys = ["controller.K_D", "controller.Lambda", "controller.Gamma", "model.mass", "vehicles.0.eta0"]
    errors = finite_difference_errors(sim, "tracking_rms_m", keys)
    assert max(errors.values()) < 1e-5, errors
    # roll and pitch of a level (4-DOF) vehicle set its kinematics: no gradient, said as NaN
    _, grads = sim.gradient("tracking_rms_m", ["vehicles.0.eta0"])
    assert np.isnan(np.asarray(grads["vehicles.0.eta0"])[3:5]).all()


def test_paper_on_its_adaptive_solver_gradients_match_finite_differences():
    """The paper's run as written (tsit5), 2 s from its own starts, at rtol = atol = 1e-11 and a
    step of 1e-3: the gradient holds the step sequence, a difference moves it (module docstring)."""
    doc = _doc("paper", 2.0)
    doc["simulation"].update(rtol=1e-11, atol=1e-11)
    sim = shoal.compile(validate(doc, "paper, tight tolerances"))
    errors = finite_difference_errors(sim, "tracking_rms_m", ["controller.Lambda", "model.mass"], rel_step=1e-3)
    assert max(errors.values()) < 1e-4, errors


def test_bluerov2_helix_gradients_match_finite_differences():
    """The BlueROV2 Heavy fleet (RK4, 4 s) in a constant 0.2 m/s current: K_D, the mass, the fleet's
    start offset, the thrusters' time constant and the current's speed."""
    doc = _doc("bluerov2_helix", 4.0)
    doc["environment"] = {"type": "constant", "speed": 0.2, "direction": 30.0}
    sim = shoal.compile(validate(doc, "bluerov2_helix in a current"))
    keys = ["controller.K_D", "model.mass", "fleet.offset", "actuators.time_constant", "environment.speed"]
    errors = finite_difference_errors(sim, "tracking_rms_m", keys)
    assert max(errors.values()) < 1e-5, errors


def test_remus_survey_gradients_match_finite_differences():
    """The REMUS 100 survey (RK4, 10 s): the heading autopilot's derivative gain, the hull's drag
    coefficient, a vehicle's initial pose and the current's speed, on the cross-track-free tracking error."""
    sim = shoal.compile(validate(_doc("remus_survey", 10.0), "remus_survey"))
    keys = ["controller.heading_Kd", "model.drag_coefficient", "vehicles.0.eta0", "environment.speed"]
    errors = finite_difference_errors(sim, "tracking_rms_m", keys)
    assert max(errors.values()) < 1e-5, errors
