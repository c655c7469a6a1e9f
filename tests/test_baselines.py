"""Baseline controllers: PD/PID with velocity feed-forward, computed torque, sliding mode.

Identities checked: PD with its default gains is the feedback part -K_D s of eq 9; the generic
inverse dynamics is eq 13 solved for tau; with the exact model computed torque makes the loop
linear, s(t) = s(0) exp(-K_s t) per DOF; sliding mode keeps s inside its boundary layer against a
model that is wrong by half.
"""

from __future__ import annotations

import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from shoal import metrics
from shoal.control import CONTROLLERS, PAPER_K_D, PAPER_LAMBDA, AdaptiveController, AdaptiveGains
from shoal.control.tracking import inverse_dynamics
from shoal.errors import ScenarioError
from shoal.formation.base import StrategyContext
from shoal.kinematics import Kinematics
from shoal.runner import run
from shoal.scenario import load, to_toml, validate
from shoal.vehicles import MODELS


@pytest.fixture(scope="module")
def model():
    return MODELS["subudhi_sahu_4dof"]()


def _paper(duration, controller, **simulation):
    doc = tomllib.loads(to_toml(load("paper")))
    doc["simulation"].update(duration=duration, **simulation)
    doc["controller"] = controller
    return doc


def _random_state(n, seed):
    rng = np.random.default_rng(seed)
    eta = np.zeros((n, 6))
    eta[:, :3] = rng.normal(0, 5, (n, 3))
    eta[:, 5] = rng.uniform(-3, 3, n)
    nu = np.zeros((n, 6))
    nu[:, [0, 1, 2, 5]] = rng.normal(0, 1, (n, 4))
    ref = tuple(jnp.asarray(rng.normal(0, 1, (n, 6)) * np.array([5, 5, 5, 0, 0, 1])) for _ in range(3))
    return jnp.asarray(eta), jnp.asarray(nu), ref


@pytest.mark.slow
def test_pd_with_default_gains_is_the_feedback_part_of_eq_9(model):
    # Exact where J = I (heading zero): the PD's stiffness acts on J^-1 e_p per body DOF, eq 9's
    # on Lambda e_p in {I}; the two differ by a rotation when Lambda_x != Lambda_y.
    eta, nu, ref = _random_state(7, 0)
    eta = eta.at[:, 5].set(0.0)
    pd = CONTROLLERS["pd"].from_config(CONTROLLERS["pd"].Config(), model)
    adaptive = AdaptiveController(model, AdaptiveGains())
    kin = Kinematics()
    tau_pd = pd.control(eta, nu, None, ref, kin).tau
    tau_adaptive = adaptive(eta, nu, jnp.zeros((7, 8)), ref, kin)["tau"]  # alpha_hat = 0: tau = -K_D s
    np.testing.assert_allclose(tau_pd, tau_adaptive, rtol=1e-12, atol=1e-9)


@pytest.mark.slow
def test_inverse_dynamics_is_eq_13_solved_for_tau(model):
    eta, nu, _ = _random_state(5, 1)
    params = model.stack_params([MODELS["subudhi_sahu_4dof"].Config()] * 5)
    accel = jnp.asarray(np.random.default_rng(2).normal(0, 1, (5, 6)))
    tau = inverse_dynamics(model, eta, nu, accel, params, model.active_dofs)
    m = np.array([99.0, 108.5, 126.5, 29.1])
    d_lin, d_quad = np.array([10.0, 0.0, 10.0, 1.603]), np.array([227.18, 405.42, 227.18, 12.937])
    a, v = np.asarray(accel)[:, [0, 1, 2, 5]], np.asarray(nu)[:, [0, 1, 2, 5]]
    expected = m * a + (d_lin + d_quad * np.abs(v)) * v
    np.testing.assert_allclose(np.asarray(tau)[:, [0, 1, 2, 5]], expected, rtol=1e-12)
    np.testing.assert_array_equal(np.asarray(tau)[:, 3:5], 0.0)
    # and the plant then accelerates as asked
    np.testing.assert_allclose(model.nu_dot(eta, nu, tau, params)[:, [0, 1, 2, 5]], a, rtol=1e-10, atol=1e-10)


def test_computed_torque_with_the_exact_model_makes_s_decay_exponentially():
    k_s = [2.0, 3.0, 4.0, 1.5]
    ds = run(validate(_paper(2.0, {"name": "computed_torque", "K_s": k_s}, solver="tsit5", log_every=10)))
    t, s = ds.time.values, ds["s"].values[:, :, [0, 1, 2, 5]]
    expected = s[0] * np.exp(-np.outer(t, k_s))[:, None, :]
    np.testing.assert_allclose(s, expected, atol=1e-6 * np.abs(s[0]).max())


@pytest.mark.slow
def test_computed_torque_exact_tracks_at_least_as_well_as_the_adaptive_law():
    results = {}
    for name in ("adaptive", "computed_torque"):
        results[name] = metrics.compute(run(validate(_paper(100.0, {"name": name}, solver="tsit5"))))
    ct, ad = results["computed_torque"], results["adaptive"]
    assert ct["tracking_error"]["final_max_m"] <= ad["tracking_error"]["final_max_m"]  # 2e-10 vs 2.3e-3 m
    assert ct["settling_time_s"] <= ad["settling_time_s"]  # 0.7 vs 2.5 s


@pytest.mark.slow
def test_sliding_mode_keeps_s_in_its_boundary_layer_against_a_wrong_model():
    phi = [0.05, 0.05, 0.05, 0.02]
    ctrl = {"name": "smc", "parameter_scale": 0.5, "boundary_layer": phi, "switching_gain": [400.0, 400.0, 400.0, 100.0]}
    ds = run(validate(_paper(60.0, ctrl, solver="tsit5")))
    s = np.abs(ds["s"].values[:, :, [0, 1, 2, 5]])
    after = ds.time.values >= 5.0
    assert np.all(s[after] <= np.array(phi))
    # a model error of half leaves computed torque with a larger steady tracking error than sliding mode
    ct = metrics.compute(run(validate(_paper(60.0, {"name": "computed_torque", "parameter_scale": 0.5}, solver="tsit5"))))
    assert metrics.compute(ds)["tracking_error"]["final_max_m"] < ct["tracking_error"]["final_max_m"]


@pytest.mark.slow
def test_integral_action_reduces_the_steady_error_of_pd():
    pd = metrics.compute(run(validate(_paper(100.0, {"name": "pd"}))))
    pid = metrics.compute(run(validate(_paper(100.0, {"name": "pd", "Ki": [10.0, 10.0, 10.0, 10.0]}))))
    assert pid["tracking_error"]["final_max_m"] < 0.5 * pd["tracking_error"]["final_max_m"]  # 0.019 vs 0.146 m


@pytest.mark.parametrize(
    ("controller", "expected"),
    [
        ({"name": "pd", "Kp": [1.0, 2.0]}, "controller.Kp: has 2 entries but model 'subudhi_sahu_4dof' has 4"),
        ({"name": "pd", "Kd": [1.0, 2.0, 3.0, -4.0]}, "controller.Kd[3]"),
        ({"name": "pd", "kp": [1.0] * 4}, "controller.kp: unknown key"),
        ({"name": "computed_torque", "parameter_scale": 0.0}, "controller.parameter_scale"),
        ({"name": "computed_torque", "K_s": [1.0] * 5}, "controller.K_s: has 5 entries"),
        ({"name": "smc", "boundary_layer": [0.1] * 3}, "controller.boundary_layer: has 3 entries"),
        ({"name": "computed_torqe"}, "did you mean 'computed_torque'"),
    ],
)
def test_bad_baseline_gains_name_the_key(controller, expected):
    with pytest.raises(ScenarioError) as err:
        validate(_paper(10.0, controller))
    assert expected in str(err.value) and "\n" not in str(err.value)


def test_the_baselines_default_to_the_papers_gains():
    pd = CONTROLLERS["pd"].Config()
    assert pd.Kd == list(PAPER_K_D)
    assert pd.Kp == [k * lam for k, lam in zip(PAPER_K_D, PAPER_LAMBDA, strict=True)]
    ct = CONTROLLERS["computed_torque"].from_config(CONTROLLERS["computed_torque"].Config(), MODELS["subudhi_sahu_4dof"]())
    assert ct.Lambda == ct.K_s == PAPER_LAMBDA


@pytest.mark.slow
def test_computed_torque_uses_the_plant_it_is_given():
    # The exact model is the plant's own parameter pytree, passed in (not captured at build time),
    # so each plant of a vmapped batch gets its own exact cancellation: s_dot = -K_s s for a plant
    # 1.5 times heavier too.
    from shoal.control.tracking import sliding_reference, to_six
    from shoal.scenario import build

    k_s = np.array([2.0, 3.0, 4.0, 1.5])
    b = build(validate(_paper(1.0, {"name": "computed_torque", "K_s": k_s.tolist()}, solver="tsit5")))
    system, x = b.system, b.x0
    heavy = jax.tree_util.tree_map(lambda leaf: 1.5 * jnp.asarray(leaf), system.params)
    for params in (system.params, heavy):
        dx = system.vector_field(0.0, x, params)
        ref = system.formation.references(StrategyContext(0.0, x, eta_dot=system.kin.eta_dot(x["eta"], x["nu"])))[0]
        _, nu_r, _ = sliding_reference(x["eta"], x["nu"], ref, to_six(PAPER_LAMBDA, (0, 1, 2, 5)), system.kin)
        s = np.asarray(x["nu"] - nu_r)[:, [0, 1, 2, 5]]
        # d/dt nu_r along the motion, by differentiating nu_r through the state derivative
        def nu_r_of(t, xx):
            r = system.formation.references(StrategyContext(t, xx, eta_dot=system.kin.eta_dot(xx["eta"], xx["nu"])))[0]
            return sliding_reference(xx["eta"], xx["nu"], r, to_six(PAPER_LAMBDA, (0, 1, 2, 5)), system.kin)[1]

        _, nu_r_dot = jax.jvp(nu_r_of, (jnp.float64(0.0), x), (jnp.float64(1.0), dx))  # total d/dt
        s_dot = np.asarray(dx["nu"] - nu_r_dot)[:, [0, 1, 2, 5]]
        np.testing.assert_allclose(s_dot, -k_s * s, rtol=1e-9, atol=1e-9)


def test_compare_specs_parse_names_keys_and_toml_values():
    from shoal.compare import parse_controller, with_controller

    assert parse_controller("pd") == ("pd", {})
    assert parse_controller("pd:Kd=[1, 2, 3, 4],Ki=[0.5,0.5,0.5,0.5]") == (
        "pd",
        {"Kd": [1, 2, 3, 4], "Ki": [0.5, 0.5, 0.5, 0.5]},
    )
    sc = with_controller(load("paper"), "computed_torque:parameter_scale=0.5")
    assert sc.controller.name == "computed_torque" and sc.controller.parameter_scale == 0.5
    assert sc.name == "paper-computed_torque-parameter_scale0.5"
    assert all(getattr(v, "alpha_hat0", None) is None for v in sc.vehicles)


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("pdd", "did you mean 'pd'"),
        ("pd:Kd", "expected NAME:key=value"),
        ("pd:Kd=[1,2", "not a TOML value"),
        ("pd:Kd=[1, 2]", "controller.Kd: has 2 entries"),
    ],
)
def test_bad_compare_specs_are_one_line_errors(spec, expected):
    from shoal.compare import with_controller

    with pytest.raises(ScenarioError) as err:
        with_controller(load("paper"), spec)
    assert expected in str(err.value) and "\n" not in str(err.value)
