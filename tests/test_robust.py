"""The robust modifications of the adaptation law (control/robust.py): as functions, and on the paper's
mission with thrust limits and a current, where the plain law of eq 11 bursts."""

from __future__ import annotations

import tomllib

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shoal.control.robust import (
    dead_zone,
    e_modification,
    projection_function,
    sigma_modification,
    smooth_projection,
)
from shoal.errors import ScenarioError
from shoal.runner import run
from shoal.scenario import load, to_toml, validate

LO, HI, BAND = np.array([1.0, -5.0]), np.array([3.0, 5.0]), 0.1


def test_projection_function_marks_the_inner_box_and_the_bound():
    inner_edge = LO + BAND * (HI - LO)
    np.testing.assert_allclose(projection_function(inner_edge, LO, HI, BAND), 0.0, atol=1e-12)
    np.testing.assert_allclose(projection_function(HI, LO, HI, BAND), 1.0)
    np.testing.assert_allclose(projection_function(LO, LO, HI, BAND), 1.0)
    assert np.all(np.asarray(projection_function(0.5 * (LO + HI), LO, HI, BAND)) < 0)


def test_an_outward_update_never_takes_the_estimate_past_its_bound():
    # theta_dot = Proj(u) with a constant outward push: theta tends to the bound, never beyond.
    for u in (np.array([50.0, -50.0]), np.array([-50.0, 50.0])):
        sol = solve_ivp(
            lambda t, th, u=u: np.asarray(smooth_projection(jnp.asarray(u), jnp.asarray(th), LO, HI, BAND)),
            (0.0, 10.0), 0.5 * (LO + HI), rtol=1e-10, atol=1e-12, dense_output=True,
        )  # fmt: skip
        th = sol.y.T
        assert np.all(th >= LO - 1e-9) and np.all(th <= HI + 1e-9)
        bound = np.where(u > 0, HI, LO)
        np.testing.assert_allclose(th[-1], bound, atol=2e-2)  # it does approach the bound


def test_inward_updates_and_the_inner_box_are_untouched():
    rng = np.random.default_rng(0)
    theta = rng.uniform(LO + BAND * (HI - LO), HI - BAND * (HI - LO), size=(100, 2))
    u = rng.normal(size=(100, 2))
    np.testing.assert_array_equal(smooth_projection(u, theta, LO, HI, BAND), u)
    at_upper = np.tile(HI, (100, 1))
    inward = -np.abs(u) * np.sign(HI - 0.5 * (LO + HI))
    np.testing.assert_array_equal(smooth_projection(inward, at_upper, LO, HI, BAND), inward)


def test_projection_keeps_the_lyapunov_inequality():
    # For a true parameter inside the inner box: (theta - theta*)^T (Proj(u) - u) <= 0.
    rng = np.random.default_rng(1)
    true = rng.uniform(LO + BAND * (HI - LO), HI - BAND * (HI - LO), size=(2000, 2))
    theta = rng.uniform(LO, HI, size=(2000, 2))
    u = rng.normal(scale=10.0, size=(2000, 2))
    proj = np.asarray(smooth_projection(u, theta, LO, HI, BAND))
    assert np.all(np.sum((theta - true) * (proj - u), axis=-1) <= 1e-12)


def test_leaks_and_dead_zone():
    a, a0, u = jnp.array([[2.0, -1.0]]), jnp.array([1.0, 0.0]), jnp.array([[0.5, 0.5]])
    np.testing.assert_allclose(sigma_modification(u, a, a0, 0.1), [[0.4, 0.6]])
    s = jnp.array([[3.0, 4.0]])  # ||s|| = 5
    np.testing.assert_allclose(e_modification(u, a, a0, 0.1, s), [[0.0, 1.0]])
    np.testing.assert_allclose(dead_zone(u, s, 2.0), 0.6 * np.asarray(u))
    np.testing.assert_array_equal(dead_zone(u, s, 5.0), 0.0)
    np.testing.assert_array_equal(dead_zone(u, 0.0 * s, 0.1), 0.0)


# -- on the paper's mission with thrust limits and a current ---------------------------------

def _limited_paper(controller, duration=300.0):
    """The paper's start with 1000 N / 500 N m / 200 N m limits and a 0.3 m/s current flowing north-east."""
    doc = tomllib.loads(to_toml(load("paper")))
    doc["simulation"].update(duration=duration, log_every=100)
    doc["actuators"] = {"type": "limited", "limits": [1000.0, 1000.0, 1000.0, 500.0, 500.0, 200.0]}
    doc["environment"] = {"type": "constant", "speed": 0.3, "direction": 45.0}
    doc["controller"] = controller
    return run(validate(doc))


def _summary(ds):
    a, true = ds["alpha_hat"].values, ds["alpha_true"].values[None]
    after = ds.time.values > 100.0
    err = np.linalg.norm(ds.eta.values[after][:, :, :3] - ds.eta_ref.values[after][:, :, :3], axis=-1)
    return a, np.max(np.abs(a - true) / true), float(np.max(err))


@pytest.mark.slow
def test_under_saturation_the_plain_law_bursts_and_projection_holds_the_bounds():
    plain = _summary(_limited_paper({"name": "adaptive"}))
    projected_ds = _limited_paper({"name": "adaptive_projection"})
    projected = _summary(projected_ds)
    # measured: the plain law's d11 estimate reaches 9.0e5 (true 227.18), 3900 times off, while
    # the force is saturated in the transient, and stays there
    assert plain[1] > 1000.0
    from shoal.control.adaptive import PAPER_PROJECTION

    lo, hi = np.asarray(PAPER_PROJECTION[0]), np.asarray(PAPER_PROJECTION[1])
    assert np.all(projected[0] >= lo - 1e-6 * hi) and np.all(projected[0] <= hi * (1 + 1e-6))
    assert projected[2] < 0.02  # tracking error after 100 s: measured 0.0097 m (plain law 0.029 m)


@pytest.mark.slow
def test_leaks_bound_the_estimates_the_plain_law_lets_go():
    plain_final = np.abs(_limited_paper({"name": "adaptive"})["alpha_hat"].values[-1]).max()
    sigma_final = np.abs(_limited_paper({"name": "adaptive", "sigma_modification": 0.01})["alpha_hat"].values[-1]).max()
    e_mod = _summary(_limited_paper({"name": "adaptive", "e_modification": 0.1}))
    assert plain_final > 1e5  # measured 9.0e5
    assert sigma_final < 1e3  # the leak has pulled the burst back
    assert e_mod[1] < 10.0  # e-modification keeps every estimate within 10x of the truth (measured 6.9x)


@pytest.mark.parametrize(
    ("controller", "expected"),
    [
        ({"name": "adaptive", "projection_lower": [1.0] * 8}, "projection_lower needs projection_upper"),
        ({"name": "adaptive", "projection_lower": [1.0] * 8, "projection_upper": [0.5] * 8}, "projection_lower[0]"),
        ({"name": "adaptive", "projection_lower": [1.0] * 7, "projection_upper": [2.0] * 7}, "has 7 entries"),
        ({"name": "adaptive", "projection_band": 0.5}, "controller.projection_band"),
        ({"name": "adaptive", "sigma_modification": -1.0}, "controller.sigma_modification"),
        (
            {"name": "adaptive", "projection_lower": [60.0] * 8, "projection_upper": [1e4] * 8},
            "initial estimate of m11 = 49.5 is outside",
        ),
    ],
)
def test_bad_robust_options_name_the_key(controller, expected):
    doc = tomllib.loads(to_toml(load("paper")))
    doc["controller"] = controller
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    assert expected in str(err.value) and "\n" not in str(err.value)


def test_the_result_records_the_projection_bounds_only_where_the_law_projects():
    """``projection_lower``/``upper`` join the controller's constants (what result.nc stores) with the
    configured bounds, in alpha's order; the plain law records none."""
    from shoal.control.adaptive import PAPER_PROJECTION
    from shoal.scenario.build import build

    doc = tomllib.loads(to_toml(load("paper")))
    doc["controller"] = {"name": "adaptive_projection"}
    system = build(validate(doc)).system
    consts = system.constants()
    np.testing.assert_array_equal(consts["projection_lower"].values, PAPER_PROJECTION[0])
    np.testing.assert_array_equal(consts["projection_upper"].values, PAPER_PROJECTION[1])
    assert consts["projection_lower"].dims == ("param",)
    assert consts["projection_lower"].coords["param"][0] == tuple(system.model.param_names)
    doc["controller"] = {"name": "adaptive", "projection_lower": [1.0] * 8, "projection_upper": [1e4] * 8}
    np.testing.assert_array_equal(build(validate(doc)).system.constants()["projection_upper"].values, 1e4)
    doc["controller"] = {"name": "adaptive"}
    assert not {"projection_lower", "projection_upper"} & set(build(validate(doc)).system.constants())


def _noisy_paper_on_reference(controller, duration):
    """paper_realistic (limits, Gauss-Markov current, 10 Hz sensor noise) started on the references,
    so that what the estimates do comes from the noise and the disturbance, not the transient."""
    doc = tomllib.loads(to_toml(load("paper_realistic")))
    doc["simulation"].update(duration=duration, solver="rk4", dt=0.01, log_every=1000)
    for i, v in enumerate(doc["vehicles"]):
        v["eta0"] = [0.0, 10.0 * (i + 1), 10.0, 0.0, 0.0, np.pi / 3]
    doc["controller"] = {**doc["controller"], **controller}
    return run(validate(doc))


@pytest.mark.slow
def test_over_ten_thousand_seconds_of_noise_the_plain_law_drifts_and_projection_holds():
    def est_error(ds, until):
        keep = ds.time.values <= until
        a, true = ds["alpha_hat"].values[keep], ds["alpha_true"].values[None]
        return float(np.max(np.abs(a - true) / true))

    plain = _noisy_paper_on_reference({"name": "adaptive"}, 10_000.0)
    projected = _noisy_paper_on_reference({"name": "adaptive_projection"}, 10_000.0)
    # measured: the plain law's largest relative estimate error 9.1e3 at 300 s, 5.8e4 at 1000 s,
    # 2.9e5 at 3000 s, 1.6e6 at 10 000 s: it grows without bound, about linearly in time
    drift = [est_error(plain, t) for t in (1000.0, 3000.0, 10_000.0)]
    assert drift[0] > 1e4 and drift[1] > 2.5 * drift[0] and drift[2] > 2.5 * drift[1]
    # projection: every estimate inside [alpha / 4, 4 alpha] for the whole run
    from shoal.control.adaptive import PAPER_PROJECTION

    a = projected["alpha_hat"].values
    assert np.all(a >= np.asarray(PAPER_PROJECTION[0])) and np.all(a <= np.asarray(PAPER_PROJECTION[1]))
    # and the fleet tracks within 1 m after the first 100 s (measured 0.73 m; the plain law 44 m)
    after = projected.time.values > 100.0
    err = np.linalg.norm(projected.eta.values[after][..., :3] - projected.eta_ref.values[after][..., :3], axis=-1)
    assert err.max() < 1.0
    err_plain = np.linalg.norm(plain.eta.values[after][..., :3] - plain.eta_ref.values[after][..., :3], axis=-1)
    assert err_plain.max() > 10.0


def test_rk4_keeps_projected_estimates_inside_their_bounds_through_the_saturated_transient():
    # one RK4 step of the transient's update jumps past a bound (measured: m11 at -2.6e3 kg with
    # only the smooth projection); the projected integrator puts it back after every step
    doc = tomllib.loads(to_toml(load("paper_realistic")))
    doc["simulation"].update(duration=20.0, solver="rk4", dt=0.01, log_every=1)
    doc.pop("sensing")
    doc["controller"] = {**doc["controller"], "name": "adaptive_projection"}
    ds = run(validate(doc))
    from shoal.control.adaptive import PAPER_PROJECTION

    a = ds["alpha_hat"].values
    lo, hi = np.asarray(PAPER_PROJECTION[0]), np.asarray(PAPER_PROJECTION[1])
    assert np.all(a >= lo) and np.all(a <= hi)
    assert np.any(np.isclose(a, hi) | np.isclose(a, lo))  # the bounds are reached: the test bites
