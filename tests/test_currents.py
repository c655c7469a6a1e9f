"""Ocean currents (src/shoal/environment/): each model against an independent computation.

* a constant current carries a vehicle with zero thrust at the current's velocity, along the
  closed-form solution of eq 13 for the relative velocity (a Bernoulli equation per DOF);
* the Gauss-Markov current's mean, variance and lag autocorrelation are the process's (mu,
  sigma^2, exp(-h/T)) on two grids h, and the current a run sees does not depend on the solver's dt;
* the depth profile and the schedule interpolate their tables exactly at the rows and linearly
  between, and hold outside;
* seeds, validation messages, and the Result's ``current`` variable (only with a current).
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import jax.numpy as jnp
import numpy as np
import pytest
from pydantic import Field

from shoal.control import CONTROLLERS, Controller, ControllerConfig, ControlOutput
from shoal.environment import ConstantCurrent, DepthProfile, GaussMarkovCurrent, ScheduledCurrent, StillWater
from shoal.environment.base import unwrap_degrees
from shoal.environment.gauss_markov import cubic_weights, interpolate, interpolated_variance
from shoal.errors import ParameterError, ScenarioError
from shoal.runner import run
from shoal.scenario import build, validate
from shoal.vehicles.subudhi_sahu import FourDOFParams

# -- a zero-thrust controller (test-local, registered like any plug-in) --------------------------


class ZeroThrustConfig(ControllerConfig):
    name: Literal["zero_thrust_for_test"] = Field("zero_thrust_for_test", description="controller")


class ZeroThrust(Controller):
    """tau = 0: the vehicle drifts."""

    name: ClassVar[str] = "zero_thrust_for_test"
    Config: ClassVar[type] = ZeroThrustConfig

    @classmethod
    def from_config(cls, config, model):
        return cls()

    def control(self, eta, nu, state, ref, kin):
        return ControlOutput(jnp.zeros_like(nu), None, {})


@pytest.fixture(scope="module")
def zero_thrust():
    CONTROLLERS.register(ZeroThrust)
    try:
        yield ZeroThrust.name
    finally:
        CONTROLLERS.unregister(ZeroThrust.name)


def _doc(environment, *, controller=None, duration=20.0, dt=0.05, vehicles=None, log_every=20):
    doc = {
        "name": "currents-test",
        "simulation": {"duration": duration, "dt": dt, "solver": "rk4", "log_every": log_every},
        "path": {"type": "line"},
        "formation": {"strategy": "virtual_structure", "geometry": "line_abreast", "heading": "tangent"},
        "environment": environment,
    }
    if controller is not None:
        doc["controller"] = {"name": controller}
    else:
        doc["controller"] = {"K_D": [200.0, 200.0, 200.0, 50.0], "Lambda": [0.5, 0.5, 0.5, 1.0]}
    if vehicles is None:
        doc["fleet"] = {"count": 3, "initial": "on_reference", "offset": [-1.0, 0.5, 0.2]}
    else:
        doc["vehicles"] = vehicles
    return doc


def _relative_decay(v0, d_lin, d_q, m, t):
    """Closed-form solution of m v' = -(d_lin + d_q |v|) v from v(0) = v0 (eq 13 with tau = 0).

    Bernoulli: 1/|v| = (1/|v0| + d_q/d_lin) exp(d_lin t / m) - d_q/d_lin, and with d_lin = 0,
    v = v0 / (1 + d_q |v0| t / m).
    """
    a = np.abs(v0)
    if a == 0:
        return np.zeros_like(t)
    if d_lin == 0:
        return v0 / (1.0 + d_q * a * t / m)
    k = d_q / d_lin
    return np.sign(v0) / ((1.0 / a + k) * np.exp(d_lin * t / m) - k)


def test_a_constant_current_carries_a_vehicle_with_zero_thrust_at_its_own_speed(zero_thrust):
    """Paper's 4-DOF model (Table 1 damping), at rest in a 0.5 m/s current flowing 60 deg, 0.05 m/s down.

    The heading stays 30 deg (no yaw force, the current has no rotation), so the current is constant
    in {B} and each DOF's relative velocity nu - nu_c follows its closed form from -nu_c: surge and
    heave exponentially (linear damping 10 kg/s), sway as 1/t (no linear damping in Table 1).
    """
    c, beta, w_c, psi = 0.5, 60.0, 0.05, math.radians(30.0)
    env = {"type": "constant", "speed": c, "direction": beta, "vertical": w_c}
    vehicles = [{"name": "drifter", "eta0": [0.0, 0.0, 10.0, 0.0, 0.0, psi]}]
    ds = run(validate(_doc(env, controller=zero_thrust, duration=600.0, dt=0.025, vehicles=vehicles, log_every=40)))
    t = ds["time"].values
    v_c = np.array([c * math.cos(math.radians(beta)), c * math.sin(math.radians(beta)), w_c])
    np.testing.assert_allclose(ds["current"].values[:, 0], np.broadcast_to(v_c, (t.size, 3)), rtol=0, atol=1e-15)
    # the current in {B}: R_z(psi)^T v_c
    nu_c = np.array([math.cos(psi) * v_c[0] + math.sin(psi) * v_c[1], -math.sin(psi) * v_c[0] + math.cos(psi) * v_c[1]])
    nu_c = np.array([nu_c[0], nu_c[1], w_c])
    p = FourDOFParams()
    nu = ds["nu"].values[:, 0]
    for dof, k in ((0, 0), (1, 1), (2, 2)):
        expected = nu_c[dof] + _relative_decay(-nu_c[dof], p.linear_damping[k], p.quadratic_damping[k], p.mass[k], t)
        np.testing.assert_allclose(nu[:, dof], expected, rtol=0, atol=1e-8)  # RK4 at dt = 0.025 s: 9e-10
    assert np.max(np.abs(nu[:, 5])) == 0.0 and np.max(np.abs(ds["eta"].values[:, 0, 5] - psi)) == 0.0
    # over ground: the vehicle moves with the current once the transient has decayed
    ground = np.gradient(ds["eta"].values[:, 0, :3], t, axis=0)[-1]
    np.testing.assert_allclose(ground, v_c, atol=5e-4)  # sway still lags by m22 / (d22 t) = 4.5e-4 m/s
    assert np.linalg.norm(ground[:2]) == pytest.approx(c, abs=5e-4)


# -- Gauss-Markov ---------------------------------------------------------------------------------

MU, SIGMA, TAU = 0.4, 0.08, 10.0


@pytest.mark.slow
@pytest.mark.parametrize("h_over_t", [0.5, 0.05])
def test_gauss_markov_statistics_are_the_processes_on_any_grid(h_over_t):
    """Over 20 000 time constants: mean mu, variance sigma^2 (at random instants, between grid points
    too) and the lag autocorrelation exp(-lag/T) at the grid, within 4 standard errors."""
    h = h_over_t * TAU
    length = 20_000 * TAU
    env = GaussMarkovCurrent(mean=MU, std=SIGMA, time_constant=TAU, min_speed=0.0, sample_interval=h, seed=7).bind(
        1, length
    )
    rng = np.random.default_rng(1)
    times = rng.uniform(0.0, length, 400_000)
    speed = np.asarray(jnp.vectorize(lambda t: env.speed(t)[0])(jnp.asarray(times)))
    n_eff = length / (2 * TAU)  # independent stretches of the run
    se_mean, se_var = SIGMA / math.sqrt(n_eff), SIGMA**2 * math.sqrt(1 / n_eff)
    assert abs(speed.mean() - MU) < 4 * se_mean, (speed.mean(), MU, se_mean)
    assert abs(speed.var() - SIGMA**2) < 4 * se_var, (speed.var(), SIGMA**2, se_var)
    # autocorrelation on the grid (the samples themselves) at lags h and T
    x = MU + SIGMA * env.speed_dev[:, 0]
    d = x - x.mean()
    for lag in (1, round(1 / h_over_t)):
        r = np.dot(d[:-lag], d[lag:]) / np.dot(d, d)
        rho1 = math.exp(-h / TAU)
        rho = rho1**lag
        # Bartlett's variance of the lag-k sample autocorrelation of an AR(1) sequence
        var = ((1 + rho1**2) * (1 - rho**2) / (1 - rho1**2) - 2 * lag * rho**2) / len(d)
        assert abs(r - rho) < 4 * math.sqrt(var), (lag, r, rho, math.sqrt(var))


@pytest.mark.slow
def test_the_interpolation_keeps_the_variance_exactly():
    """Between grid points the current is the Catmull-Rom cubic over the square root of its variance:
    its variance is 1 at every s (over an ensemble of 20 000 independent realisations), where the cubic
    alone has (164 + 126 rho - 36 rho^2 + 2 rho^3) / 256 at mid-interval (docs/currents.md)."""
    h, tau = 5.0, 10.0  # rho = 0.61: the cubic alone would lose 11 % of the variance mid-way
    env = GaussMarkovCurrent(mean=0.0, std=1.0, time_constant=tau, min_speed=0.0, sample_interval=h, per_vehicle=True)
    field = env.bind(20_000, 20.0)
    rho = math.exp(-h / tau)
    assert float(interpolated_variance(0.5, rho)) == pytest.approx((164 + 126 * rho - 36 * rho**2 + 2 * rho**3) / 256)
    tol = 4 * math.sqrt(2 / 20_000)  # 4 standard errors of a sample variance: 0.04
    for s in (0.0, 0.25, 0.5):
        dev = np.asarray(interpolate(field.speed_dev, rho, h, (1 + s) * h))
        assert dev.var() == pytest.approx(1.0, abs=tol)
        plain = np.asarray(cubic_weights(s)) @ field.speed_dev[1:5]  # samples at t = 0, h, 2h, 3h
        assert plain.var() == pytest.approx(float(interpolated_variance(s, rho)), abs=tol)  # what it corrects
    assert float(interpolated_variance(0.5, rho)) < 1 - 2.5 * tol  # so the check above can tell
    # at the grid points the interpolant is the sample itself
    np.testing.assert_allclose(np.asarray(interpolate(field.speed_dev, rho, h, 2 * h)), field.speed_dev[3], atol=1e-15)


@pytest.mark.slow
def test_gauss_markov_current_of_a_run_does_not_depend_on_the_solver_dt():
    """The same scenario at dt = 0.05 s and 0.2 s: the logged current is identical (1e-15) at the common
    log times, and is the bound field's value there."""
    env = {"type": "gauss_markov", "mean": 0.3, "std": 0.1, "time_constant": 5.0, "direction_std": 20.0, "seed": 3}
    a = run(validate(_doc(env, duration=10.0, dt=0.05, log_every=20)))  # logs every 1 s
    b = run(validate(_doc(env, duration=10.0, dt=0.2, log_every=5)))
    np.testing.assert_array_equal(a["time"].values, b["time"].values)
    np.testing.assert_allclose(a["current"].values, b["current"].values, rtol=0, atol=1e-15)
    field = build(validate(_doc(env, duration=10.0))).system.environment
    t = a["time"].values[7]
    expected = np.asarray(field.current(t, jnp.zeros((3, 6))))
    np.testing.assert_allclose(a["current"].values[7], expected, rtol=0, atol=1e-15)
    speed = np.hypot(expected[:, 0], expected[:, 1])
    assert np.all(speed == speed[0])  # one realisation for the fleet by default
    assert len(np.unique(a["current"].values[:, 0, 0])) == a["time"].size  # and it does vary


@pytest.mark.slow
def test_same_seed_same_current_other_seed_other_current():
    base = GaussMarkovCurrent(mean=0.3, std=0.1, time_constant=20.0, direction_std=10.0, per_vehicle=True, seed=11)
    t = jnp.linspace(0.0, 100.0, 57)

    def series(cfg, n=4, duration=100.0):
        f = cfg.bind(n, duration)
        return np.stack([np.asarray(f.current(tk, jnp.zeros((n, 6)))) for tk in t])

    one = series(base)
    np.testing.assert_array_equal(one, series(base))  # same seed: the same numbers
    other = series(base.model_copy(update={"seed": 12}))
    assert np.max(np.abs(one - other)) > 0.05
    assert np.max(np.abs(one[:, 0] - one[:, 1])) > 0.05  # per_vehicle: independent realisations
    # vehicle i's current does not depend on the fleet's size or the run's length
    np.testing.assert_array_equal(series(base, n=2, duration=300.0), one[:, :2])


def test_runs_that_differ_only_in_the_current_seed_share_one_program_and_batch():
    """The Gauss-Markov samples are leaves of the closed loop (data), not constants: two seeds and
    a changed mean give one shape key, and one vmapped batch over the stacked loops gives each run's
    own trajectory, equal to the run alone."""
    import jax

    from shoal.sim.engine import SolverSettings, solve
    from shoal.sweep.batch import shape_key

    env = {"type": "gauss_markov", "mean": 0.3, "std": 0.1, "time_constant": 5.0, "direction_std": 20.0,
           "per_vehicle": True}
    built = [build(validate(_doc({**env, "seed": s}, duration=10.0), "t")) for s in (3, 8)]
    assert built[0].system.args is built[0].system  # the loop is its own argument
    assert shape_key(built[0]) == shape_key(built[1])  # one compiled program for both seeds
    other = build(validate(_doc({**env, "seed": 3, "mean": 0.31}, duration=10.0), "t"))
    assert shape_key(other) == shape_key(built[0])  # the process's settings are data too
    longer = build(validate(_doc({**env, "seed": 3}, duration=20.0), "t"))
    assert shape_key(longer) != shape_key(built[0])  # more samples: another structure
    system, settings = built[0].system, SolverSettings(**built[0].settings.model_dump())
    stack = lambda trees: jax.tree_util.tree_map(lambda *a: np.stack(a), *trees)
    batch = jax.vmap(lambda x, a: solve(system, x, a, settings))(
        stack([b.x0 for b in built]), stack([b.system for b in built])
    )
    for k, b in enumerate(built):
        alone = solve(b.system, b.x0, b.system, settings)
        np.testing.assert_allclose(np.asarray(batch.xs["eta"][k]), np.asarray(alone.xs["eta"]), rtol=1e-12, atol=1e-12)
    assert np.abs(np.asarray(batch.xs["eta"][0] - batch.xs["eta"][1])).max() > 1e-3  # the seeds matter


@pytest.mark.slow
def test_gauss_markov_limits_clip_the_speed():
    f = GaussMarkovCurrent(mean=0.3, std=0.2, time_constant=5.0, min_speed=0.2, max_speed=0.35, seed=1).bind(1, 500.0)
    v = np.asarray(jnp.vectorize(lambda t: f.speed(t)[0])(jnp.linspace(0.0, 500.0, 5001)))
    assert v.min() == 0.2 and v.max() == 0.35  # the process leaves [0.2, 0.35] often at sigma = 0.2


# -- depth profile and schedule --------------------------------------------------------------------


def _numpy_velocity(speed, direction_deg, vertical):
    speed, b, vertical = np.broadcast_arrays(speed, np.radians(direction_deg), vertical)
    return np.stack([speed * np.cos(b), speed * np.sin(b), vertical], axis=-1)


def test_the_depth_profile_is_exact_at_rows_linear_between_and_held_outside():
    table = [[0.0, 0.5, 350.0, 0.0], [20.0, 0.3, 10.0, 0.02], [50.0, 0.1, 100.0, -0.01]]
    env = DepthProfile(table=table)
    at = np.array([-5.0, 0.0, 5.0, 20.0, 35.0, 50.0, 80.0])
    eta = jnp.zeros((at.size, 6)).at[:, 2].set(at)
    got = np.asarray(env.current(0.0, eta))
    # by hand: 350 -> 10 turns through north (+20 deg), 10 -> 100 through east (+90 deg)
    speed = np.array([0.5, 0.5, 0.45, 0.3, 0.2, 0.1, 0.1])
    direction = np.array([350.0, 350.0, 355.0, 10.0, 55.0, 100.0, 100.0])
    vertical = np.array([0.0, 0.0, 0.005, 0.02, 0.005, -0.01, -0.01])
    np.testing.assert_allclose(got, _numpy_velocity(speed, direction, vertical), rtol=0, atol=1e-15)
    # linear between rows: midpoint of each component of (speed, direction, vertical)
    np.testing.assert_allclose(unwrap_degrees([350.0, 10.0, 100.0]), [350.0, 370.0, 460.0])
    # one row: the same current at every depth, and it does not change with time
    one = DepthProfile(table=[[10.0, 0.2, 45.0]])
    np.testing.assert_allclose(np.asarray(one.current(3.0, eta)), _numpy_velocity(0.2, 45.0, 0.0)[None].repeat(7, 0))


def test_each_vehicle_sees_the_current_at_its_own_depth_in_a_run():
    env = {"type": "depth_profile", "table": [[0.0, 0.4, 0.0], [40.0, 0.0, 0.0]]}
    vehicles = [{"name": f"v{k}", "eta0": [0.0, 5.0 * k, z, 0.0, 0.0, 0.0]} for k, z in enumerate((0.0, 10.0, 30.0))]
    ds = run(validate(_doc(env, duration=2.0, dt=0.05, vehicles=vehicles, log_every=10)))
    z = ds["eta"].values[..., 2]
    np.testing.assert_allclose(ds["current"].values[..., 0], 0.4 * (1 - z / 40.0), rtol=0, atol=1e-14)
    np.testing.assert_allclose(ds["current"].values[..., 1:], 0.0, atol=1e-16)
    assert ds["current"].dims == ("time", "vehicle", "ned") and ds["current"].attrs["units"] == "m/s"
    assert list(ds["ned"].values) == ["north", "east", "down"]


@pytest.mark.parametrize("interpolation", ["step", "linear"])
def test_the_schedule_at_and_between_its_switch_times(interpolation):
    table = [[10.0, 0.2, 0.0], [20.0, 0.6, 90.0], [40.0, 0.4, 270.0]]
    env = ScheduledCurrent(table=table, interpolation=interpolation)
    t = np.array([0.0, 10.0, 15.0, 20.0 - 1e-9, 20.0, 30.0, 40.0, 100.0])
    got = np.stack([np.asarray(env.current(tk, jnp.zeros((2, 6))))[1] for tk in t])
    if interpolation == "step":  # the row from its time on (inclusive), the first before it
        speed = np.array([0.2, 0.2, 0.2, 0.2, 0.6, 0.6, 0.4, 0.4])
        direction = np.array([0.0, 0.0, 0.0, 0.0, 90.0, 90.0, 270.0, 270.0])
    else:  # ramps; 90 -> 270 is 180 deg either way: the short-way rule takes -180 (through north)
        speed = np.array([0.2, 0.2, 0.4, 0.6 - 0.4e-10, 0.6, 0.5, 0.4, 0.4])
        direction = np.array([0.0, 0.0, 45.0, 90.0 - 9e-9, 90.0, 0.0, -90.0, -90.0])
    np.testing.assert_allclose(got, _numpy_velocity(speed, direction, 0.0), rtol=0, atol=1e-12)


# -- the Result and validation ---------------------------------------------------------------------


def test_only_a_run_with_a_current_logs_it():
    still = build(validate(_doc({"type": "still_water"}))).system
    assert not still.has_current and "current" not in still.variables()
    assert "current" not in still.outputs(0.0, build(validate(_doc({"type": "still_water"}))).x0)
    moving = build(validate(_doc({"type": "constant"}))).system
    assert moving.has_current and "current" in moving.variables()
    assert StillWater().bind(3, 10.0) is not None and not StillWater().has_current
    assert ConstantCurrent().has_current


@pytest.mark.parametrize(
    ("environment", "message"),
    [
        ({"type": "constant", "speeed": 0.3}, r"environment\.speeed: unknown key \(did you mean 'speed'\?\)"),
        ({"type": "constant", "speed": -0.3}, r"environment\.speed: Input should be greater than or equal to 0"),
        ({"type": "gauss_markov", "time_constant": -5.0}, r"environment\.time_constant: Input should be greater than 0"),
        ({"type": "gauss_markov", "time_constnt": 5.0}, r"environment\.time_constnt: unknown key \(did you mean 'time_constant'"),
        ({"type": "gauss_markov", "min_speed": 0.5, "max_speed": 0.2}, r"environment: max_speed = 0\.2 m/s is below min_speed"),
        ({"type": "gauss_markov", "seed": -1}, r"environment\.seed: Input should be greater than or equal to 0"),
        ({"type": "gauss_markov", "direction_std": -2.0}, r"environment\.direction_std: Input should be greater than or equal"),
        ({"type": "depth_profile", "table": [[10.0, 0.3, 0.0], [5.0, 0.2, 0.0]]},
         r"environment\.table: .*row 1 \(depth 5\.0 m\) does not come after row 0 \(depth 10\.0 m\); sort the rows by depth"),
        ({"type": "depth_profile", "table": [[0.0, 0.3, 0.0], [0.0, 0.2, 0.0]]}, r"environment\.table: .*each depth once"),
        ({"type": "depth_profile", "table": []}, r"environment\.table: .*at least one row"),
        ({"type": "depth_profile", "table": [[0.0, 0.3]]}, r"environment\.table: .*row 0 has 2 values"),
        ({"type": "depth_profile", "table": [[0.0, 0.3, 0.0], [5.0, 0.3, 0.0, 0.1]]}, r"environment\.table: .*same columns"),
        ({"type": "depth_profile", "table": [[0.0, -0.3, 0.0]]}, r"environment\.table: .*speed -0\.3 m/s is negative"),
        ({"type": "depth_profile", "table": [[0.0, math.nan, 0.0]]}, r"environment\.table\[0\]\[1\]: Input should be a finite number"),
        ({"type": "scheduled", "table": [[5.0, 0.3, 0.0], [5.0, 0.2, 0.0]]}, r"environment\.table: .*sort the rows by time"),
        ({"type": "scheduled", "interpolation": "cubic"}, r"environment\.interpolation: 'cubic' is not allowed; expected 'step' or 'linear'"),
        ({"type": "constnt"}, r"environment\.type: .*constant"),
        # faster than any ocean current: refused at the key, not left to diverge
        ({"type": "constant", "speed": 1e200}, r"environment\.speed: speed 1e\+200 m/s is faster than any ocean current"),
        ({"type": "constant", "vertical": -25.0}, r"environment\.vertical: vertical -25 m/s is faster than any"),
        ({"type": "gauss_markov", "std": 1e300}, r"environment\.std: std 1e\+300 m/s is faster than any ocean current"),
        ({"type": "gauss_markov", "mean": 30.0}, r"environment\.mean: mean 30 m/s is faster"),
        ({"type": "depth_profile", "table": [[0.0, 0.3, 0.0, 1e300]]}, r"environment\.table: row 0: vertical speed 1e\+300 m/s"),
        ({"type": "scheduled", "table": [[0.0, 0.3, 0.0], [5.0, 21.0, 0.0]]}, r"environment\.table: row 1: speed 21 m/s is faster"),
    ],
)  # fmt: skip
def test_every_current_key_is_validated_with_a_key_naming_message(environment, message):
    with pytest.raises(ScenarioError, match=message) as info:
        validate(_doc(environment), "scenario")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "environment, key",
    [
        ({"time_constant": 0.01}, "time_constant"),
        ({"time_constant": 1e-300}, "time_constant"),  # no 300-digit sample count in the message
        ({"direction_std": 10.0, "direction_time_constant": 1e-3}, "direction_time_constant"),
        ({"sample_interval": 1e-4}, "sample_interval"),
    ],
)
def test_a_grid_too_fine_for_the_run_names_the_key_that_set_it(environment, key):
    doc = _doc({"type": "gauss_markov", **environment}, duration=2000.0, dt=0.5)
    with pytest.raises(ParameterError, match=rf"^environment\.{key} = .*give a longer {key}") as info:
        build(validate(doc))
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 300, msg


# -- the figure ---------------------------------------------------------------------------------------


@pytest.mark.slow  # nine paper figures and the current's: about 8 s
def test_a_run_in_a_current_gets_the_current_field_figure_and_still_water_does_not(tmp_path):
    from shoal import cli
    from shoal.plots.currents import CURRENT_FIGURE, _environment, _field
    from shoal.plots.paper import FIGURE_FILES, write_paper_figures
    from shoal.plots.thrusters import THRUSTER_FIGURE

    assert set(cli.SHOAL_FIGURES) == set(FIGURE_FILES) | {CURRENT_FIGURE, THRUSTER_FIGURE}  # the CLI removes stale ones
    env = {"type": "scheduled", "table": [[0.0, 0.2, 0.0], [1.0, 0.4, 90.0]], "interpolation": "linear"}
    ds = run(validate(_doc(env, duration=2.0, dt=0.05, log_every=5)))
    written = write_paper_figures(ds, tmp_path)
    assert [p.name for p in written][-1] == CURRENT_FIGURE and len(written) == len(FIGURE_FILES) + 1
    import matplotlib.image

    image = matplotlib.image.imread(tmp_path / CURRENT_FIGURE)
    assert image.shape[0] > 400 and image[..., :3].min() < 0.5
    # the grid is the field the vehicles flew through: rebuilt from the Result, at a vehicle's position
    field = _environment(ds)
    k = 3  # t = 0.75 s, on the ramp (logged every 0.25 s)
    x, y, z = ds["eta"].values[k, 1, :3]
    _, _, vn, ve = _field(field, float(ds["time"][k]), np.array([x]), np.array([y]), z)
    np.testing.assert_allclose([vn[0, 0], ve[0, 0]], ds["current"].values[k, 1, :2], rtol=0, atol=1e-15)
    still = run(validate(_doc({"type": "still_water"}, duration=2.0, dt=0.05, log_every=10)))
    other = tmp_path / "still"
    other.mkdir()
    assert CURRENT_FIGURE not in [p.name for p in write_paper_figures(still, other)]


@pytest.mark.slow
def test_a_current_of_one_realisation_per_vehicle_is_drawn_without_a_field(tmp_path):
    from shoal.plots.currents import _environment, _field, write_current_figure

    env = {"type": "gauss_markov", "per_vehicle": True, "time_constant": 5.0}
    ds = run(validate(_doc(env, duration=2.0, dt=0.05, log_every=10)))
    assert _field(_environment(ds), 0.0, np.zeros(3), np.zeros(3), 10.0) is None
    assert write_current_figure(ds, tmp_path).stat().st_size > 0
