"""Metrics on Results with known answers, and the effort integral against quadrature."""

from __future__ import annotations

import numpy as np
import pytest

from shoal import metrics
from shoal.runner import run
from shoal.scenario import build, load, validate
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


# -- runs without a reference ---------------------------------------------------------------------


def _turning_doc():
    from shoal import manoeuvres as mv

    return mv.manoeuvre_document([(np.radians(15.0), 0.0, 1525.0), (0.0, 0.0, 1525.0)], duration=20.0, log_every=10)


@pytest.fixture(scope="module")
def turning():
    """Two REMUS 100 holding commands (open loop): R1 turns on 15 deg of rudder, R2 runs straight."""
    return run(validate(_turning_doc()))


def test_an_open_loop_run_reports_no_path_metrics(turning):
    """Its eta_ref is the default line it was built with, not a target: no tracking, formation or
    settling numbers, each with its note; the effort, separation and manoeuvre measures stay."""
    from shoal import losses
    from shoal import manoeuvres as mv

    assert not metrics.has_reference(turning) and metrics.controller_name(turning) == "open_loop"
    # against the invented reference the errors would be tens of metres
    assert np.max(metrics.position_error(turning)[-1]) > 10.0
    m = metrics.compute(turning)
    for key in ("tracking_error", "formation_error_edges", "formation_error_all_pairs", "settling_time_s"):
        assert m[key] is None, key
    for key in ("tracking_error_note", "formation_error_edges_note", "formation_error_all_pairs_note",
                "settling_time_note"):
        assert m[key] == "no reference path: open-loop run"
    for v in m["vehicles"].values():
        assert v["rms_position_error_m"] is None and v["final_position_error_m"] is None
        assert v["max_abs_tau"] > 0
    pair = m["neighbour_pairs"]["R1-R2"]
    assert pair["initial_distance_error_m"] is None and pair["max_abs_distance_error_after_settling_m"] is None
    p = turning["eta"].values[-1, :, :3]
    assert pair["final_distance_m"] == pytest.approx(float(np.linalg.norm(p[0] - p[1])), rel=1e-12)
    assert "distance_difference" not in m
    # what the run did is still measured
    effort = turning["control_effort"].values
    assert m["control_effort_total_N2s"] == pytest.approx(float(np.sum(effort[-1] - effort[0])), rel=1e-12)
    assert m["control_effort_total_N2s"] > 0
    assert m["min_separation_m"] == pytest.approx(metrics.min_separation(turning)) and m["min_separation_m"] < 500.0
    speed = mv.steady_speed(turning, after=10.0)
    assert speed[1] == pytest.approx(2.5536, rel=0.02)  # R2's straight run at 1525 rpm (test_manoeuvres: 2.5536 m/s)
    # the losses leave the same entries out
    values, t, spec = losses.from_result(turning)
    assert not spec.has_reference
    assert losses.spec_from_built(build(validate(_turning_doc()))) == spec
    got = losses.compute(values, t, spec)
    assert not any(k.startswith(("tracking", "formation", "settling")) for k in got)
    assert float(got["control_effort_total_N2s"]) == pytest.approx(m["control_effort_total_N2s"], rel=1e-9)
    assert float(got["min_separation_m"]) == pytest.approx(m["min_separation_m"], rel=1e-9)


def test_has_reference_reads_what_the_result_records(turning):
    ds = turning.copy()
    ds.attrs = dict(turning.attrs, tracks_reference=1)  # a Result that records it is believed
    assert metrics.has_reference(ds)
    ds.attrs = {k: v for k, v in turning.attrs.items() if k != "scenario_toml"}
    assert metrics.has_reference(ds)  # no scenario: a hand-made Result keeps its metrics
    assert metrics.controller_name(ds) is None
    ds.attrs = dict(turning.attrs, scenario_toml='[controller]\nname = "open_loop"\n')
    assert not metrics.has_reference(ds)
    ds.attrs = dict(turning.attrs, scenario_toml='[controller]\nname = "pd"\n')
    assert metrics.has_reference(ds)
    assert metrics.compute(ds)["tracking_error"]["final_max_m"] > 10.0


def test_the_template_scenario_settles_within_its_duration():
    """The scenario `shoal new` writes settles (every error within 0.05 m) well inside its 60 s."""
    import tomllib

    from shoal.scenario.template import template_toml

    sc = validate(tomllib.loads(template_toml("first_run")), "template.toml")
    m = metrics.compute(run(sc))
    duration = sc.simulation.duration
    assert m["settling_time_s"] is not None and 0.0 < m["settling_time_s"] < 0.5 * duration
    assert m["tracking_error"]["final_max_m"] < 0.01
    assert m["tracking_error"]["max_after_settling_m"] <= m["settling_tolerance_m"]
