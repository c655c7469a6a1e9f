"""shoal.losses: the metrics as JAX functions of a trajectory, against metrics.compute on real runs;
their gradients against central differences; jit and vmap against the plain call."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from shoal import losses, metrics
from shoal.runner import run
from shoal.scenario import load, validate

RTOL = 1e-9


def _short(name, duration, **tables):
    doc = load(name).model_dump()
    doc["simulation"]["duration"] = duration
    doc.update(tables)
    return run(validate(doc))


@pytest.fixture(scope="module")
def paper():
    """The paper's run, 5 s: settles at 2.5 s (every error within 0.05 m)."""
    return _short("paper", 5.0)


@pytest.fixture(scope="module")
def rov():
    """Four BlueROV2 Heavy on a helix through their thrusters, 5 s: does not settle."""
    return _short("bluerov2_helix", 5.0)


@pytest.fixture(scope="module")
def limited():
    """The paper's run, 5 s, with 20 kN / 10 kN m limits on the demand: about a third of the
    (time, vehicle) samples are saturated, all of them in the first 3.5 s."""
    return _short("paper", 5.0, actuators={"type": "limited", "limits": [2e4] * 3 + [1e4] * 3})


def _expected(m: dict, after_settling: bool) -> dict:
    """The metrics.json entry each loss of :func:`losses.compute` equals (module docstring's table)."""
    out = {}
    if m["tracking_error"] is not None:
        te = m["tracking_error"]
        out["tracking_final_max_m"] = te["final_max_m"]  # the last sample, whatever the window
        if after_settling:
            out["tracking_max_m"] = te["max_after_settling_m"]
        else:
            out["tracking_rms_m"] = te["rms_m"]
        for label in ("edges", "all_pairs"):
            f = m[f"formation_error_{label}"]
            if f is None:
                continue
            out[f"formation_{label}_final_rms_m"] = f["final_rms_m"]
            out[f"formation_{label}_final_max_m"] = f["final_max_m"]
            if after_settling:
                out[f"formation_{label}_max_m"] = f["max_after_settling_m"]
            else:
                out[f"formation_{label}_rms_m"] = f["rms_over_run_m"]
                out[f"formation_{label}_max_m"] = f["max_over_run_m"]
    if not after_settling:
        out["control_effort_total_N2s"] = m["control_effort_total_N2s"]
        out["max_abs_tau"] = max(v["max_abs_tau"] for v in m["vehicles"].values())
        out["min_separation_m"] = m["min_separation_m"]
        if "actuator_saturation_percent" in m:
            out["actuator_saturation_percent"] = m["actuator_saturation_percent"]
    return out


def _check_against_metrics(ds):
    m = metrics.compute(ds)
    values, t, spec = losses.from_result(ds)
    got = {k: float(v) for k, v in losses.compute(values, t, spec).items()}
    expect = _expected(m, after_settling=False)
    for name, value in expect.items():
        assert got[name] == pytest.approx(value, rel=RTOL, abs=1e-300), name
    # every key is either a metrics.json number, or a surrogate / windowed extra named here
    extras = {"tracking_max_m", "settling_time_s", "min_separation_smooth_m", "actuator_saturation_percent_smooth"}
    assert set(got) - set(expect) <= extras
    # the settling time (NaN for never); the *_max_m over t >= settling time: the after-settling entries
    settle = m["settling_time_s"]
    if settle is None:
        assert math.isnan(got["settling_time_s"])
    else:
        assert got["settling_time_s"] == pytest.approx(settle, rel=RTOL)
    after = float(t[-1]) if settle is None else settle
    late = {k: float(v) for k, v in losses.compute(values, t, spec, after=after).items()}
    for name, value in _expected(m, after_settling=True).items():
        assert late[name] == pytest.approx(value, rel=RTOL), name
    worst_edge = max(p["max_abs_distance_error_after_settling_m"] for p in m["neighbour_pairs"].values())
    assert late["formation_edges_max_m"] == pytest.approx(worst_edge, rel=RTOL)
    return m, got


def test_paper_losses_equal_the_metrics(paper):
    m, got = _check_against_metrics(paper)
    assert m["settling_time_s"] == pytest.approx(2.5)  # the settled branch is the one checked
    assert "actuator_saturation_percent" not in got
    # the soft minimum is below the minimum by at most T log K (K = 51 samples x 3 pairs)
    k = paper.sizes["time"] * 3
    assert got["min_separation_m"] - 0.1 * math.log(k) <= got["min_separation_smooth_m"] <= got["min_separation_m"]


def test_bluerov2_losses_equal_the_metrics(rov):
    m, got = _check_against_metrics(rov)
    assert m["settling_time_s"] is None and math.isnan(got["settling_time_s"])
    assert rov.sizes["vehicle"] == 4 and len(m["neighbour_pairs"]) == 3


def test_saturation_losses_equal_the_metrics_and_the_surrogate_is_close(limited):
    m, got = _check_against_metrics(limited)
    exact = m["actuator_saturation_percent"]
    assert 10.0 < exact < 60.0  # partly saturated: the count is not trivially 0 or 100
    assert got["actuator_saturation_percent"] == pytest.approx(exact, rel=RTOL)
    assert abs(got["actuator_saturation_percent_smooth"] - exact) < 0.5
    values, t, spec = losses.from_result(limited)
    assert spec.tau_limits == (2e4, 2e4, 2e4, 1e4, 1e4, 1e4)
    # from 3.5 s on nothing is saturated: the window leaves the transient out
    assert float(losses.saturation_percent(values, t, after=3.5)) == 0.0
    late = np.any(limited["saturated"].values[np.asarray(t) >= 1.0] > 0, axis=-1)
    assert float(losses.saturation_percent(values, t, after=1.0)) == pytest.approx(100.0 * late.mean(), rel=RTOL)
    assert 0.0 < 100.0 * late.mean() < exact


# -- windows --------------------------------------------------------------------------------------


def test_a_window_equals_the_metrics_of_the_cut_result(paper):
    """``after`` = t_k gives the metrics of the Result cut at sample k (NumPy slicing, independently)."""
    values, t, spec = losses.from_result(paper)
    k = 17
    cut = metrics.compute(paper.isel(time=slice(k, None)))
    got = losses.compute(values, t, spec, after=float(t[k]))
    assert float(got["tracking_rms_m"]) == pytest.approx(cut["tracking_error"]["rms_m"], rel=RTOL)
    edges = cut["formation_error_edges"]
    assert float(got["formation_edges_rms_m"]) == pytest.approx(edges["rms_over_run_m"], rel=RTOL)
    assert float(got["formation_edges_max_m"]) == pytest.approx(edges["max_over_run_m"], rel=RTOL)
    assert float(got["control_effort_total_N2s"]) == pytest.approx(cut["control_effort_total_N2s"], rel=RTOL)
    assert float(got["min_separation_m"]) == pytest.approx(cut["min_separation_m"], rel=RTOL)
    full = losses.compute(values, t, spec)
    assert float(got["control_effort_total_N2s"]) < 0.5 * float(full["control_effort_total_N2s"])  # the transient's
    # an empty window: NaN, not a number from no samples
    empty = losses.compute(values, t, spec, after=float(t[-1]) + 1.0)
    assert all(math.isnan(float(empty[k])) for k in ("tracking_rms_m", "control_effort_total_N2s", "min_separation_m"))


def test_soft_minimum_and_saturation_surrogate_on_known_signals():
    """Two vehicles a constant 4 m apart over 10 samples: soft-min = 4 - T log 10 exactly. One vehicle
    demanding exactly its X limit in one of two samples: sigmoid(0) = 1/2 of that sample."""
    t = jnp.arange(10.0)
    eta = jnp.zeros((10, 2, 6)).at[:, 1, 0].set(4.0)
    values = {"eta": eta}
    assert float(losses.min_separation(values, t)) == 4.0
    soft = losses.min_separation_smooth(values, t, temperature=0.5)
    assert float(soft) == pytest.approx(4.0 - 0.5 * math.log(10.0), rel=1e-14)
    soft = losses.min_separation_smooth(values, t, after=5.0, temperature=0.5)
    assert float(soft) == pytest.approx(4.0 - 0.5 * math.log(5.0), rel=1e-14)
    limits = (10.0, 10.0, 10.0, 5.0, 5.0, math.inf)
    spec = losses.LossSpec(n_vehicles=1, pairs=(), has_saturation=True, tau_limits=limits)
    cmd = jnp.zeros((2, 1, 6)).at[0, 0, 0].set(-10.0).at[:, 0, 5].set(1e9)  # N: no limit, never counts
    sat = jnp.zeros((2, 1, 6))
    v = {"tau_cmd": cmd, "saturated": sat}
    other = 1.0 / (1.0 + math.exp(20.0))  # a zero demand: sigmoid(-1 / 0.05)
    any_dof = lambda x: 1.0 - (1.0 - x) * (1.0 - other) ** 4  # X's count, and Y, Z, K, M at zero demand
    expect = 100.0 * (any_dof(0.5) + any_dof(other)) / 2.0
    assert float(losses.saturation_percent_smooth(v, jnp.arange(2.0), spec)) == pytest.approx(expect, rel=1e-12)
    assert float(losses.saturation_percent(v, jnp.arange(2.0))) == 0.0


# -- gradients ------------------------------------------------------------------------------------


def _fd_check(loss, x, seed, h=1e-5):
    """jax.grad of ``loss`` at ``x`` along a random direction against a central difference."""
    g = jax.grad(loss)(x)
    d = jnp.asarray(np.random.default_rng(seed).standard_normal(x.shape))
    fd = (loss(x + h * d) - loss(x - h * d)) / (2 * h)
    assert float(jnp.sum(g * d)) == pytest.approx(float(fd), rel=1e-6, abs=1e-9)
    assert float(jnp.max(jnp.abs(g))) > 0
    return g


SMOOTH = {
    "tracking_rms": lambda v, t, s, a: losses.tracking_rms(v, t, a),
    "formation_edges_rms": lambda v, t, s, a: losses.formation_rms(v, t, s, a),
    "formation_all_pairs_rms": lambda v, t, s, a: losses.formation_rms(v, t, s, a, all_pairs=True),
    "formation_final_rms": lambda v, t, s, a: losses.formation_final_rms(v, s),
    "min_separation_smooth": lambda v, t, s, a: losses.min_separation_smooth(v, t, a),
    # differentiable almost everywhere (the gradient of the extreme entry)
    "tracking_final_max": lambda v, t, s, a: losses.tracking_final_max(v),
    "tracking_max": lambda v, t, s, a: losses.tracking_max(v, t, a),
    "formation_max": lambda v, t, s, a: losses.formation_max(v, t, s, a),
    "min_separation": lambda v, t, s, a: losses.min_separation(v, t, a),
}


@pytest.mark.parametrize("name", sorted(SMOOTH))
def test_gradient_wrt_eta_matches_central_differences(paper, name):
    values, t, spec = losses.from_result(paper)
    after = 1.0
    f = SMOOTH[name]
    g = _fd_check(lambda eta: f({**values, "eta": eta}, t, spec, after), values["eta"], seed=len(name))
    if name not in ("formation_final_rms", "tracking_final_max"):
        # the samples before the window do not move a windowed loss
        assert float(jnp.max(jnp.abs(g[t < after]))) == 0.0
    assert float(jnp.max(jnp.abs(g[..., 3:]))) == 0.0  # angles: no position


def test_gradient_of_the_saturation_surrogate_and_of_the_effort(limited):
    values, t, spec = losses.from_result(limited)
    loss = lambda cmd: losses.saturation_percent_smooth({**values, "tau_cmd": cmd}, t, spec)
    _fd_check(loss, values["tau_cmd"], seed=3, h=0.1)  # N: the limits are 1e4-2e4 N
    # the exact count: zero gradient
    g = jax.grad(lambda s: losses.saturation_percent({**values, "saturated": s}, t))(values["saturated"])
    assert float(jnp.max(jnp.abs(g))) == 0.0
    # the effort is e[-1] - e[first sample in the window], summed over vehicles
    effort = lambda e: losses.control_effort_total({**values, "control_effort": e}, t, after=0.95)
    g = jax.grad(effort)(values["control_effort"])
    k = int(np.argmax(np.asarray(t) >= 0.95))
    expect = np.zeros(g.shape)
    expect[-1], expect[k] = 1.0, -1.0
    np.testing.assert_array_equal(np.asarray(g), expect)


# -- jit and vmap ---------------------------------------------------------------------------------


def test_jit_and_vmap_give_the_plain_numbers(paper):
    values, t, spec = losses.from_result(paper)
    other = {**values, "eta": values["eta"].at[..., 1].add(0.3 * jnp.sin(t)[:, None])}
    plain = [losses.compute(v, t, spec, after=1.0) for v in (values, other)]
    assert float(plain[0]["tracking_rms_m"]) != pytest.approx(float(plain[1]["tracking_rms_m"]), rel=1e-3)
    jitted = jax.jit(losses.compute)  # the spec is a static pytree: an ordinary argument
    batched = jax.vmap(losses.compute, in_axes=(0, None, None, None))
    stacked = jax.tree.map(lambda a, b: jnp.stack([a, b]), values, other)
    out_jit = [jitted(v, t, spec, 1.0) for v in (values, other)]
    out_vmap = jax.jit(batched)(stacked, t, spec, 1.0)
    assert set(out_vmap) == set(plain[0])
    for name in plain[0]:
        for b in range(2):
            want = float(plain[b][name])
            for have in (float(out_jit[b][name]), float(out_vmap[name][b])):
                if math.isnan(want):
                    assert math.isnan(have), name
                else:
                    assert have == pytest.approx(want, rel=1e-12, abs=1e-300), name
    # the window's start may be traced too (one compilation for every after)
    settle = jax.jit(lambda a: losses.tracking_max(values, t, a))
    expect = metrics.compute(paper)["tracking_error"]["max_after_settling_m"]
    assert float(settle(2.5)) == pytest.approx(expect, rel=RTOL)


def test_spec_from_result_reads_the_formation(paper):
    spec = losses.spec_from_result(paper, tolerance_m=0.1, softmin_temperature_m=0.2)
    assert spec.pairs == ((0, 1), (1, 2)) and spec.n_vehicles == 3
    assert spec.offsets == ((0.0, -10.0, 0.0), (0.0, 0.0, 0.0), (0.0, 10.0, 0.0))
    assert spec.has_reference and not spec.has_saturation and spec.tau_limits is None
    assert spec.tolerance_m == 0.1 and spec.softmin_temperature_m == 0.2
    assert hash(spec) == hash(losses.spec_from_result(paper, tolerance_m=0.1, softmin_temperature_m=0.2))
    values = losses.values_from_result(paper)
    assert set(values) == {"eta", "eta_ref", "tau", "tau_cmd", "control_effort"}  # no limits: no saturated
    assert values["eta"].dtype == jnp.float64 and values["eta"].shape == (51, 3, 6)
    # a spec without geometry takes the desired distances from the references, as the metrics do
    bare = paper.drop_vars(["formation_offset", "desired_distance"])
    v, t, s = losses.from_result(bare)
    assert s.offsets is None
    assert float(losses.compute(v, t, s)["formation_edges_rms_m"]) == pytest.approx(
        metrics.compute(bare)["formation_error_edges"]["rms_over_run_m"], rel=RTOL
    )


@pytest.mark.parametrize("name", ["paper", "bluerov2_helix"])
def test_spec_from_built_is_the_spec_of_the_result(name, paper, rov, limited):
    from shoal.scenario import build

    ds = {"paper": paper, "bluerov2_helix": rov}[name]
    doc = load(name).model_dump()
    doc["simulation"]["duration"] = 5.0
    assert losses.spec_from_built(build(validate(doc))) == losses.spec_from_result(ds)
    doc = load("paper").model_dump()
    doc["simulation"]["duration"] = 5.0
    doc["actuators"] = {"type": "limited", "limits": [2e4] * 3 + [1e4] * 3}
    assert losses.spec_from_built(build(validate(doc))) == losses.spec_from_result(limited)
