"""Sensing: seeded Gaussian noise, zero-order hold, the Kalman filter, and what the controller sees."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from shoal.errors import ScenarioError
from shoal.runner import run
from shoal.scenario import validate
from shoal.sensing import kalman

ZERO = {"position_std": 0, "depth_std": 0, "attitude_std": 0, "heading_std": 0, "velocity_std": 0, "angular_rate_std": 0}


def _doc(duration=60.0, dt=0.02, solver="rk4", sensing=None, log_every=5):
    """Three paper AUVs on a gentle line (the adaptive law's contract gains), sensed as given."""
    doc = {
        "name": "sensing",
        "simulation": {"duration": duration, "dt": dt, "solver": solver, "log_every": log_every},
        "controller": {"K_D": [200.0, 200.0, 200.0, 50.0], "Lambda": [0.5, 0.5, 0.5, 1.0]},
        "path": {"type": "line"},
        "formation": {"strategy": "virtual_structure", "geometry": "line_abreast", "heading": "tangent"},
        "fleet": {"count": 3, "initial": "on_reference", "offset": [-1.0, 0.5, 0.2]},
    }
    if sensing is not None:
        doc["sensing"] = sensing
    return doc


def _run(**kw):
    return run(validate(_doc(**kw), "test"))


def test_measurement_noise_has_the_configured_spread_and_none_on_fixed_coordinates():
    cfg = {"type": "noisy", "sample_period": 0.1, "position_std": 0.4, "depth_std": 0.03, "heading_std": 0.05, "velocity_std": 0.1,
               "angular_rate_std": 0.01, "seed": 5}
    ds = _run(duration=120.0, sensing=cfg)
    t = ds["time"].values
    at_sample = np.isclose((t / 0.1) % 1, 0) | np.isclose((t / 0.1) % 1, 1)
    d_eta = (ds["eta_meas"] - ds["eta"]).values[at_sample]
    d_nu = (ds["nu_meas"] - ds["nu"]).values[at_sample]
    n = d_eta.shape[0] * d_eta.shape[1]  # about 3600 samples per coordinate
    tol = 4 * np.sqrt(1 / (2 * n))  # 4 sigma of a sample standard deviation's relative error
    for dof, std in ((0, 0.4), (1, 0.4), (2, 0.03), (5, 0.05)):
        assert np.std(d_eta[..., dof]) == pytest.approx(std, rel=tol)
        assert abs(np.mean(d_eta[..., dof])) < 4 * std / np.sqrt(n)
    for dof, std in ((0, 0.1), (1, 0.1), (2, 0.1), (5, 0.01)):
        assert np.std(d_nu[..., dof]) == pytest.approx(std, rel=tol)
    # the 4-DOF model does not move roll or pitch: measured exactly (0), so the fleet stays level
    assert np.all(ds["eta_meas"].values[..., 3:5] == 0) and np.all(ds["nu_meas"].values[..., 3:5] == 0)
    # x and y noise are independent
    assert abs(np.corrcoef(d_eta[..., 0].ravel(), d_eta[..., 1].ravel())[0, 1]) < 4 / np.sqrt(n)


def test_the_measurement_is_held_between_samples_and_taken_at_the_sample_instant():
    # no noise, samples every 0.5 s, logs every 0.1 s: the measurement is the true state at the
    # last sample instant, exactly
    ds = _run(duration=20.0, sensing=dict(type="noisy", sample_period=0.5, **ZERO))
    t = ds["time"].values
    last_sample = np.floor(t / 0.5 + 1e-9) * 0.5
    idx = np.searchsorted(t, last_sample - 1e-9)
    np.testing.assert_array_equal(ds["eta_meas"].values, ds["eta"].values[idx])
    np.testing.assert_array_equal(ds["nu_meas"].values, ds["nu"].values[idx])
    assert not np.array_equal(ds["eta_meas"].values, ds["eta"].values)


@pytest.mark.slow
def test_zero_noise_sampling_converges_to_perfect_sensing_as_the_period_shrinks():
    ref = _run(duration=30.0, dt=0.005, log_every=20)
    errs = []
    for period in (0.08, 0.04, 0.02):
        ds = _run(duration=30.0, dt=0.005, log_every=20, sensing=dict(type="noisy", sample_period=period, **ZERO))
        errs.append(np.abs(ds["eta"].values - ref["eta"].values).max())
    # a zero-order hold is first order in its period
    assert errs[0] / errs[1] == pytest.approx(2, rel=0.3) and errs[1] / errs[2] == pytest.approx(2, rel=0.3)


@pytest.mark.slow
def test_seeded_noise_reproduces_bit_for_bit_and_two_seeds_differ():
    a = _run(duration=10.0, sensing={"type": "noisy", "seed": 1})
    b = _run(duration=10.0, sensing={"type": "noisy", "seed": 1})
    c = _run(duration=10.0, sensing={"type": "noisy", "seed": 2})
    np.testing.assert_array_equal(a["eta"].values, b["eta"].values)
    np.testing.assert_array_equal(a["eta_meas"].values, b["eta_meas"].values)
    assert np.abs(a["eta_meas"].values - c["eta_meas"].values).max() > 0.1


@pytest.mark.slow
def test_the_noise_sequence_does_not_depend_on_the_step_or_the_solver():
    # the noise of sample k comes from (seed, k) alone: logged at every sample (0.1 s), the
    # measurement errors are the same at any dt and with any solver, to the integration error
    sensing = {"type": "noisy", "sample_period": 0.1, "seed": 3}
    fine = _run(duration=10.0, dt=0.01, log_every=10, sensing=sensing)
    noise = (fine["eta_meas"] - fine["eta"]).values
    assert np.abs(noise[..., :2]).max() > 0.5  # noise of 0.5 m std: clearly there
    for dt, solver in ((0.05, "rk4"), (0.05, "tsit5")):
        other = _run(duration=10.0, dt=dt, log_every=round(0.1 / dt), solver=solver, sensing=sensing)
        np.testing.assert_allclose((other["eta_meas"] - other["eta"]).values, noise, atol=1e-5)


def test_an_adaptive_solver_integrates_the_sampled_loop_like_fine_rk4():
    sensing = {"type": "noisy", "sample_period": 0.1, "seed": 4}
    rk4 = _run(duration=20.0, dt=0.002, log_every=50, sensing=sensing)
    tsit5 = _run(duration=20.0, dt=0.1, log_every=1, solver="tsit5", sensing=sensing)
    # the held measurement jumps only at sample instants, where the adaptive solver restarts
    assert np.abs(rk4["eta"].values - tsit5["eta"].values).max() < 1e-6
    np.testing.assert_allclose(rk4["eta_meas"].values, tsit5["eta_meas"].values, atol=1e-6)


def test_kalman_covariance_converges_to_the_discrete_riccati_solution():
    t, q, r_pos, r_vel = 0.2, 0.3, 0.5, 0.05
    f = np.array([[1.0, t], [0.0, 1.0]])
    qm = q**2 * np.array([[t**3 / 3, t**2 / 2], [t**2 / 2, t]])
    r = np.diag([r_pos**2, r_vel**2])
    # the a-priori steady state P- solves P = F P F^T - F P (P + R)^-1 P F^T + Q (H = I)
    p_prior = scipy.linalg.solve_discrete_are(f.T, np.eye(2), qm, r)
    x = np.zeros((1, 2))
    p = np.array([[r_pos**2, 0.0, r_vel**2]])
    qe = kalman.process_covariance(q, t)
    for _ in range(400):
        x_pred, p_pred = kalman.predict(x, p, qe, t)
        x, p = kalman.update(x_pred, p_pred, np.zeros((1, 2)), np.array([[r_pos**2, r_vel**2]]))
    np.testing.assert_allclose(np.asarray(p_pred)[0], [p_prior[0, 0], p_prior[0, 1], p_prior[1, 1]], rtol=1e-7)


@pytest.mark.slow
def test_the_kalman_filter_estimates_better_than_the_raw_measurement():
    cfg = {"type": "noisy", "sample_period": 0.1, "position_std": 0.5, "seed": 8}
    raw = _run(duration=60.0, sensing=cfg)
    kf = _run(duration=60.0, sensing={**cfg, "filter": "kalman", "process_noise": 0.05})
    late = raw["time"].values > 20
    e_raw = (raw["eta_meas"] - raw["eta"]).values[late][..., :2].std()
    e_kf = (kf["eta_est"] - kf["eta"]).values[late][..., :2].std()
    assert e_raw == pytest.approx(0.5, rel=0.1)
    assert e_kf < 0.4 * e_raw


@pytest.mark.parametrize(
    ("sensing", "message"),
    [
        ({"type": "noisy", "sample_period": 0.03}, "sensing.sample_period = 0.03 s is not a whole number of"),
        ({"type": "noisy", "position_std": -1.0}, "sensing.position_std"),
        ({"type": "noisy", "filter": "ekf"}, "sensing.filter"),
        ({"type": "noisy", "sample_rate": 1.0}, "sample_rate"),
        ({"type": "sonar"}, "sonar"),
    ],
)
def test_bad_sensing_tables_get_one_line_errors(sensing, message):
    with pytest.raises(ScenarioError) as info:
        validate(_doc(sensing=sensing), "test")
    assert message in str(info.value) and "\n" not in str(info.value)


def test_runs_that_differ_only_in_their_seeds_share_one_program_and_batch():
    import jax

    from shoal.scenario import build
    from shoal.sim.engine import SolverSettings, solve
    from shoal.sweep.batch import shape_key

    docs = [_doc(duration=5.0, sensing={"type": "noisy", "seed": s}) for s in (4, 9)]
    for d in docs:
        d["formation"] = {"strategy": "leader_follower", "geometry": "line_abreast", "leaders": [-1, 0, 1]}
        d["communication"] = {"type": "acoustic", "period": 0.2, "loss": 0.5, "seed": d["sensing"]["seed"] + 1}
    built = [build(validate(d, "t")) for d in docs]
    assert shape_key(built[0]) == shape_key(built[1])  # one compiled program for both
    system, settings = built[0].system, SolverSettings(**built[0].settings.model_dump())
    x0 = jax.tree_util.tree_map(lambda *a: np.stack(a), *(b.x0 for b in built))
    batch = jax.vmap(lambda x: solve(system, x, system.params, settings))(x0)
    for k, b in enumerate(built):
        one = solve(b.system, b.x0, b.system.params, settings)
        # the same numbers to rounding (vmap lets XLA fuse and order the arithmetic differently)
        np.testing.assert_allclose(np.asarray(batch.xs["eta"][k]), np.asarray(one.xs["eta"]), rtol=1e-12, atol=1e-12)
    assert np.abs(np.asarray(batch.xs["eta"][0] - batch.xs["eta"][1])).max() > 1e-6  # the seeds matter
