"""Metrics on Results with known answers, and the effort integral against quadrature."""

from __future__ import annotations

import numpy as np
import pytest

from shoal import metrics
from shoal.runner import run
from shoal.scenario import load, validate
from shoal.sim.result import make_dataset
from shoal.sim.system import plant_variables


def _synthetic(t, offsets):
    """Three vehicles 10 m apart on the x axis; vehicle i is displaced by offsets[i](t) along y."""
    n_t = len(t)
    ref = np.zeros((n_t, 3, 6))
    ref[:, :, 0] = [0.0, 10.0, 20.0]
    eta = ref.copy()
    for i, f in enumerate(offsets):
        eta[:, i, 1] = f(t)
    zeros6 = np.zeros((n_t, 3, 6))
    values = {
        "eta": eta,
        "nu": zeros6,
        "control_effort": np.outer(t, [1.0, 2.0, 3.0]),
        "eta_ref": ref,
        "nu_ref": zeros6,
        "tau": zeros6,
    }
    # Only the plant's variables: the metrics need no controller state.
    return make_dataset(t, values, plant_variables(), names=["a", "b", "c"], attrs={})


def test_position_error_and_settling_time_on_known_signals():
    t = np.linspace(0.0, 10.0, 1001)
    ds = _synthetic(t, [lambda t: np.exp(-t), lambda t: 0 * t, lambda t: 0 * t])
    np.testing.assert_allclose(metrics.position_error(ds)[:, 0], np.exp(-t), rtol=1e-12)
    # |e^-t| <= 0.05 from t = ln 20; the distance a-b is sqrt(100 + e^-2t) - 10 ~ e^-2t / 20: smaller.
    assert metrics.settling_time(ds, 0.05) == pytest.approx(np.log(20.0), abs=0.01)
    actual, desired = metrics.distances(ds)
    np.testing.assert_allclose(desired, 10.0)
    np.testing.assert_allclose(actual[:, 0], np.sqrt(100.0 + np.exp(-2 * t)), rtol=1e-12)
    m = metrics.compute(ds, 0.05)
    assert m["vehicles"]["a"]["rms_position_error_m"] == pytest.approx(np.sqrt(np.mean(np.exp(-2 * t))), rel=1e-12)
    assert m["vehicles"]["b"]["final_position_error_m"] == 0.0
    np.testing.assert_allclose(metrics.control_effort(ds), [10.0, 20.0, 30.0])


def test_settling_time_is_none_when_the_error_returns():
    t = np.linspace(0.0, 10.0, 101)
    ds = _synthetic(t, [lambda t: np.where(t > 9.5, 1.0, 0.0), lambda t: 0 * t, lambda t: 0 * t])
    assert metrics.settling_time(ds) is None
    ds = _synthetic(t, [lambda t: np.where((t > 2) & (t < 3), 1.0, 0.0), lambda t: 0 * t, lambda t: 0 * t])
    assert metrics.settling_time(ds) == pytest.approx(3.0)


def test_effort_integral_matches_quadrature_of_logged_tau():
    """control_effort is integrated with the state; on a finely logged gentle run it equals
    Simpson's rule on the logged ||tau||^2 to that rule's accuracy (and the trapezoidal rule,
    one order lower, is further off on the 0.02 s transient)."""
    from scipy.integrate import simpson

    doc = load("paper").model_dump()
    doc["simulation"].update(solver="rk4", duration=20.0, dt=0.01, log_every=1)
    # A gentle start that RK4 integrates: 5 cm off the references, at rest.
    for v, r in zip(doc["vehicles"], (10.0, 20.0, 30.0)):
        v["eta0"] = [0.05, r, 10.0, 0.0, 0.0, np.pi / 3]
    ds = run(validate(doc))
    tau2 = np.sum(ds["tau"].values ** 2, axis=-1)
    simp = simpson(tau2, x=ds["time"].values, axis=0)
    trap = np.trapezoid(tau2, ds["time"].values, axis=0)
    effort = metrics.control_effort(ds)
    np.testing.assert_allclose(effort, simp, rtol=1e-4)
    assert np.all(np.abs(effort - simp) < np.abs(effort - trap))
    assert np.all(simp > 0)


def _with_estimates(alpha_hat, alpha_true, gamma):
    """A Result with the plant's variables at rest plus logged estimates and the constants the adaptive law records."""
    from shoal.variables import Constant, Variable

    alpha_hat = np.asarray(alpha_hat, dtype=float)
    n_t, n, p = alpha_hat.shape
    t = np.arange(float(n_t))
    zeros6 = np.zeros((n_t, n, 6))
    values = {"eta": zeros6, "nu": zeros6, "control_effort": np.zeros((n_t, n)), "eta_ref": zeros6,
              "nu_ref": zeros6, "tau": zeros6, "alpha_hat": alpha_hat}
    coords = {"param": (tuple(f"a{j}" for j in range(p)), ("kg",) * p)}
    variables = {**plant_variables(), "alpha_hat": Variable("kg", "estimates", ("param",), coords)}
    constants = {
        "alpha_true": Constant(np.asarray(alpha_true, dtype=float), "kg", "true", ("vehicle", "param"), coords),
        "gamma": Constant(np.asarray(gamma, dtype=float), "1", "diag Gamma", ("param",), coords),
    }
    return make_dataset(t, values, variables, names=[f"v{i}" for i in range(n)], attrs={}, constants=constants)


def test_parameter_error_against_a_hand_computation():
    """Vehicle 0's estimates shrink linearly onto the truth (error 1, 0.75, ..., 0); vehicle 1's are
    twice the truth in the adapted entries and off by 5 in the frozen one (Gamma = 0)."""
    true = np.array([[1.0, 2.0, 2.0], [3.0, 0.0, 4.0]])  # norms 3 and 5; adapted entries [1, 2], [3, 4]
    c = np.array([1.0, 0.75, 0.5, 0.25, 0.0])
    est = np.empty((5, 2, 3))
    est[:, 0] = true[0] * (1.0 + c[:, None])
    est[:, 1] = 2.0 * true[1] + [0.0, 5.0, 0.0]
    ds = _with_estimates(est, true, gamma=[1.0, 0.0, 2.0])
    np.testing.assert_allclose(metrics.parameter_error(ds)[:, 0], c, rtol=1e-12)
    np.testing.assert_allclose(metrics.parameter_error(ds)[:, 1], np.sqrt(50.0) / 5.0, rtol=1e-12)  # ||(3,5,4)||/5
    np.testing.assert_allclose(metrics.parameter_error(ds, adapted_only=True)[:, 1], 1.0, rtol=1e-12)
    m = metrics.compute(ds)
    rms0 = np.sqrt(np.mean(c**2))  # sqrt(0.375)
    assert m["parameter_error"] == pytest.approx(
        {"parameters": 3, "final_mean": np.sqrt(2.0) / 2, "final_max": np.sqrt(2.0),
         "rms_over_run_mean": (rms0 + np.sqrt(2.0)) / 2, "rms_over_run_max": np.sqrt(2.0)}, rel=1e-12
    )
    assert m["parameter_error_adapted"] == pytest.approx(
        {"parameters": 2, "final_mean": 0.5, "final_max": 1.0, "rms_over_run_mean": (rms0 + 1.0) / 2,
         "rms_over_run_max": 1.0}, rel=1e-12
    )
    assert m["vehicles"]["v0"]["parameter_error_final"] == 0.0
    # the sweep's Parquet columns carry it
    from shoal.sweep.batch import flat_metrics

    flat = flat_metrics(m)
    assert flat["metric.parameter_error.final_max"] == pytest.approx(np.sqrt(2.0))
    assert flat["metric.parameter_error_adapted.final_mean"] == pytest.approx(0.5)
    # estimates equal to the truth: no error; a frozen-only Gamma: no adapted error to report
    exact = metrics.compute(_with_estimates(np.broadcast_to(true, (5, 2, 3)), true, gamma=[0.0, 0.0, 0.0]))
    assert exact["parameter_error"]["final_max"] == 0.0 and exact["parameter_error"]["rms_over_run_max"] == 0.0
    assert exact["parameter_error_adapted"] is None


def test_parameter_error_is_absent_without_estimates_and_the_table_shows_a_dash():
    from shoal import compare

    t = np.linspace(0.0, 1.0, 3)
    plain = metrics.compute(_synthetic(t, [lambda t: 0 * t] * 3))
    assert metrics.parameter_error(_synthetic(t, [lambda t: 0 * t] * 3)) is None
    assert plain["parameter_error"] is None and plain["parameter_error_adapted"] is None
    assert "parameter_error_final" not in plain["vehicles"]["a"]
    true = np.array([[3.0, 4.0]])
    doubled = metrics.compute(_with_estimates(np.broadcast_to(2 * true, (3, 1, 2)), true, gamma=[1.0, 1.0]))
    rows = {r[0]: r[1:] for r in compare.table_rows(["pd", "adaptive"], [plain, doubled])}
    assert rows["parameter-estimate error, final, mean over vehicles (1)"] == ["-", "1"]
    assert rows["parameter-estimate error, adapted parameters, RMS over run, mean over vehicles (1)"] == ["-", "1"]
