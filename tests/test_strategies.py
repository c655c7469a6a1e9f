"""Formation strategies: virtual structure, leader-follower, consensus, and collision avoidance.

Each strategy gives every vehicle a reference (eta_r, eta_r_dot, eta_r_ddot). The checks here
use facts that do not depend on the implementation: the virtual structure is the path point
plus the rotated offset (written out in the test), the references' velocity and acceleration
are the time derivatives of the reference (central differences along the simulated motion),
a follower's reference is its leader's *actual* pose plus the rotated offset difference, and
consensus converges to the planned slots from a scattered start.

All runs are small (2-4 vehicles), RK4 with dt = 0.02 s, a few tens of simulated seconds.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from shoal import metrics
from shoal.errors import ScenarioError
from shoal.formation.base import StrategyContext
from shoal.forces import Avoidance
from shoal.runner import run
from shoal.scenario import build, load, validate

# The mission the strategies share: a straight line at heading H, speed V, from START.
START = np.array([5.0, -3.0, 12.0])
H = 0.5  # rad
V = 1.0  # m/s
SPACING = 8.0  # m, line abreast
DT = 0.02  # s

STRATEGIES = ("virtual_structure", "leader_follower", "consensus")


def _rot(offsets, heading):
    """Path frame (along, cross to starboard, down) -> NED, written out independently."""
    o = np.asarray(offsets, dtype=float)
    c, s = np.cos(heading), np.sin(heading)
    x, y, z = np.broadcast_arrays(o[..., 0] * c - o[..., 1] * s, o[..., 0] * s + o[..., 1] * c, o[..., 2])
    return np.stack([x, y, z], axis=-1)


def _line_abreast(n, spacing):
    o = np.zeros((n, 3))
    o[:, 1] = (np.arange(n) - (n - 1) / 2.0) * spacing
    return o


def _line_point(t):
    t = np.asarray(t, dtype=float)[..., None]
    return START + V * t * np.array([math.cos(H), math.sin(H), 0.0])


def _doc(duration, log_every, formation, *, fleet=None, vehicles=None, path=None, avoidance=None):
    """A small scenario document, from the transect_line built-in (its gains), modified."""
    doc = load("transect_line").model_dump(exclude_none=True)
    doc["name"] = "strategy_test"
    doc["description"] = ""
    doc["simulation"].update(duration=duration, dt=DT, log_every=log_every)
    doc["path"] = path or {"type": "line", "start": START.tolist(), "heading": H, "speed": V, "descent_rate": 0.0}
    doc["formation"] = formation
    if vehicles is not None:
        doc.pop("fleet")
        doc["vehicles"] = vehicles
    else:
        doc["fleet"] = fleet
    if avoidance is not None:
        doc["avoidance"] = avoidance
    return doc


def _mission_formation(strategy):
    f = {"strategy": strategy, "geometry": "line_abreast", "spacing": SPACING, "heading": "tangent"}
    if strategy == "leader_follower":
        f["leaders"] = [-1, 0, 1]  # a chain (depth 2): vehicle 2 follows 1, which follows 0
    if strategy == "consensus":
        f.update(graph="line", informed=[0], gain=1.0)
    return f


MISSION_DURATION = 60.0
# Start about 2 m off the slots (1.2 m back, 1.2 m to starboard, 1 m deep), +-0.5 m per
# vehicle and coordinate, +-0.2 rad of heading.
MISSION_FLEET = {
    "count": 3,
    "initial": "on_reference",
    "offset": [-1.2, 1.2, 1.0],
    "position_spread": 0.5,
    "heading_spread": 0.2,
    "seed": 2,
}


@pytest.fixture(scope="module")
def mission():
    """strategy -> (scenario, result): the shared 3-vehicle mission, logged at every step."""
    out = {}
    for strategy in STRATEGIES:
        sc = validate(_doc(MISSION_DURATION, 1, _mission_formation(strategy), fleet=MISSION_FLEET))
        out[strategy] = (sc, run(sc))
    return out


def _logged_state(ds, strategy):
    """The simulated state pytree at every logged sample, from the Result."""
    x = {
        "eta": ds["eta"].values,
        "nu": ds["nu"].values,
        "controller": {"alpha_hat": ds["alpha_hat"].values},
        "effort": ds["control_effort"].values,
    }
    if strategy == "consensus":
        x["formation"] = ds["eta_ref"].values[..., :3]  # consensus: eta_r's position is the state r
    return x


def _references_along(sc, ts, xs):
    """(eta_r, eta_r_dot, eta_r_ddot) from ClosedLoop._references at each logged (t, x)."""
    system = build(sc).system
    f = jax.jit(jax.vmap(lambda t, x: system._references(t, x, system.params)[0][0]))
    return [np.asarray(a) for a in f(jnp.asarray(ts), xs)]


# -- virtual structure ------------------------------------------------------------------


@pytest.mark.slow
def test_virtual_structure_reference_is_path_point_plus_rotated_offset(mission):
    _, ds = mission["virtual_structure"]
    t = ds["time"].values
    idx = [0, 1, 500, 1777, len(t) - 1]
    expected = _line_point(t[idx])[:, None, :] + _rot(_line_abreast(3, SPACING), H)[None]
    ref = ds["eta_ref"].values[idx]
    np.testing.assert_allclose(ref[..., :3], expected, atol=1e-9, rtol=0)
    np.testing.assert_allclose(ref[..., 5], H, atol=1e-12)  # heading "tangent": the path's course
    np.testing.assert_allclose(ref[..., 3:5], 0.0, atol=0)
    # The slots are SPACING apart across the track: |p0 - p2| = 2 SPACING.
    np.testing.assert_allclose(np.linalg.norm(ref[:, 0, :3] - ref[:, 2, :3], axis=-1), 2 * SPACING, rtol=1e-12)


def test_virtual_structure_fixed_heading_turns_vehicles_not_offsets():
    heading_value = 1.0  # rad, not the path's course H
    formation = dict(_mission_formation("virtual_structure"), heading="fixed", heading_value=heading_value)
    sc = validate(_doc(MISSION_DURATION, 1, formation, fleet=MISSION_FLEET))
    vs = build(sc).system.formation
    for t in (0.0, 3.7, 41.0):
        pose = np.asarray(vs.pose(t))
        # Positions: the offsets still turn with the path's course H, not with heading_value.
        np.testing.assert_allclose(
            pose[:, :3], _line_point(t)[None] + _rot(_line_abreast(3, SPACING), H), atol=1e-9, rtol=0
        )
        np.testing.assert_allclose(pose[:, 5], heading_value, atol=1e-15)


def test_paper_pose_is_eq_33_34():
    vs = build(load("paper")).system.formation
    for t in (0.0, 1.0, 77.7, 157.08, 500.0, 1000.0):
        pose = np.asarray(vs.pose(t))
        for i, radius in enumerate((10.0, 20.0, 30.0)):
            np.testing.assert_allclose(pose[i, 0], radius * math.sin(0.01 * t), atol=1e-12, rtol=0)
            np.testing.assert_allclose(pose[i, 1], radius * math.cos(0.01 * t), atol=1e-12, rtol=0)
            assert pose[i, 2] == 10.0
            assert pose[i, 3] == 0.0 and pose[i, 4] == 0.0
            np.testing.assert_allclose(pose[i, 5], math.pi / 3, atol=1e-12, rtol=0)


# -- exact derivatives ------------------------------------------------------------------


def _check_derivatives(t, r, rd, rdd):
    """Central differences of r and rd against rd and rdd, to the O(h^2) truncation bound.

    The truncation error of a central difference of f is h^2/6 |f'''|, with f''' estimated
    by second differences: of rd (r''') for the velocity, of rdd (r'''') for the acceleration.
    Returns the measured errors and the tolerances.
    """
    h = t[1] - t[0]
    np.testing.assert_allclose(np.diff(t), h, rtol=1e-9)
    fd_v = (r[2:] - r[:-2]) / (2 * h)
    fd_a = (rd[2:] - rd[:-2]) / (2 * h)
    jerk = (rd[2:] - 2 * rd[1:-1] + rd[:-2]) / h**2  # r'''
    snap = (rdd[2:] - 2 * rdd[1:-1] + rdd[:-2]) / h**2  # r''''
    err_v = float(np.max(np.abs(fd_v - rd[1:-1])))
    err_a = float(np.max(np.abs(fd_a - rdd[1:-1])))
    tol_v = 2.0 * h**2 / 6 * float(np.max(np.abs(jerk))) + 1e-9
    tol_a = 2.0 * h**2 / 6 * float(np.max(np.abs(snap))) + 1e-9
    assert err_v <= tol_v, (err_v, tol_v)
    assert err_a <= tol_a, (err_a, tol_a)
    return err_v, err_a, tol_v, tol_a


def test_virtual_structure_derivatives_on_a_helix_with_tangent_heading():
    # A pure function of time: no simulation needed. On a helix the offsets turn (chi = -omega t).
    path = {"type": "helix", "radius": 30.0, "omega": 0.04, "centre": [0.0, 0.0], "depth": 10.0, "descent_rate": 0.1}
    sc = validate(_doc(MISSION_DURATION, 1, _mission_formation("virtual_structure"), fleet=MISSION_FLEET, path=path))
    vs = build(sc).system.formation
    t = np.arange(0.0, 20.0, 0.01)
    r, rd, rdd = (np.asarray(a) for a in jax.jit(jax.vmap(lambda tt: vs.references(StrategyContext(tt, None))[0]))(t))
    _check_derivatives(t, r, rd, rdd)
    # Analytic: the heading turns at chi_dot = -omega; the formation turns rigidly about the
    # helix axis, so vehicle i (cross-track offset c_i, starboard = outward on this clockwise
    # circle) runs a circle of radius R + c_i at speed (R + c_i) omega, with centripetal
    # acceleration (R + c_i) omega^2, and descends at the helix's rate.
    w = 0.04
    np.testing.assert_allclose(rd[:, :, 5], -w, rtol=1e-12)
    np.testing.assert_allclose(rdd[:, :, 5], 0.0, atol=1e-15)
    radii = 30.0 + _line_abreast(3, SPACING)[:, 1]  # 22, 30, 38 m
    np.testing.assert_allclose(
        np.linalg.norm(rd[:, :, :2], axis=-1), np.broadcast_to(radii * w, (len(t), 3)), rtol=1e-9
    )
    np.testing.assert_allclose(
        np.linalg.norm(rdd[:, :, :2], axis=-1), np.broadcast_to(radii * w**2, (len(t), 3)), rtol=1e-9
    )
    np.testing.assert_allclose(rd[:, :, 2], 0.1, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(r[:, :, :2], axis=-1), np.broadcast_to(radii, (len(t), 3)), rtol=1e-12)


@pytest.mark.parametrize("strategy", ["leader_follower", "consensus"])
@pytest.mark.slow
def test_reference_derivatives_along_the_simulated_motion(mission, strategy):
    """Leader-follower and consensus references depend on the state: difference along the run."""
    sc, ds = mission[strategy]
    t = ds["time"].values
    xs = _logged_state(ds, strategy)
    r, rd, rdd = _references_along(sc, t, xs)
    # The recomputed references are those the run logged.
    np.testing.assert_allclose(r, ds["eta_ref"].values, atol=1e-12, rtol=0)
    err_v, err_a, _, _ = _check_derivatives(t, r, rd, rdd)
    # The signals are not trivial: the references accelerate during the transient, and the
    # derivatives would be caught if they were those of the plan (a straight line at 1 m/s).
    assert np.max(np.abs(rdd[:, :, :3])) > 0.3
    plan_v = np.array([V * math.cos(H), V * math.sin(H), 0.0])
    assert np.max(np.abs(rd[:, 1:, :3] - plan_v)) > 100 * err_v
    assert np.max(np.abs(rdd[:, 1:, :3])) > 100 * err_a


# -- leader-follower --------------------------------------------------------------------

CHAIN_DURATION = 150.0
CHAIN_SPACING = 8.0


@pytest.fixture(scope="module")
def chain():
    """A 3-vehicle column, leaders [-1, 0, 1]; the leader starts 5 m to starboard of its plan,
    the followers exactly on their planned slots, all at rest on the path's heading."""
    starboard = np.array([-math.sin(H), math.cos(H), 0.0])
    forward = np.array([math.cos(H), math.sin(H), 0.0])
    vehicles = []
    for i in range(3):
        p = START - i * CHAIN_SPACING * forward + (5.0 * starboard if i == 0 else 0.0)
        vehicles.append({"name": f"AUV{i + 1}", "eta0": [*p.tolist(), 0.0, 0.0, H]})
    formation = {
        "strategy": "leader_follower",
        "geometry": "column",
        "spacing": CHAIN_SPACING,
        "leaders": [-1, 0, 1],
        "heading": "tangent",
    }
    sc = validate(_doc(CHAIN_DURATION, 5, formation, vehicles=vehicles))
    return sc, run(sc)


@pytest.mark.slow
def test_followers_track_the_leaders_actual_pose(chain):
    _, ds = chain
    t = ds["time"].values
    eta, ref = ds["eta"].values, ds["eta_ref"].values
    o = np.zeros((3, 3))
    o[:, 0] = -np.arange(3) * CHAIN_SPACING  # the column's slots, written out
    plan = _line_point(t)[:, None, :] + _rot(o, H)[None]
    for k in np.flatnonzero(t <= 10.0):
        for f, lead in ((1, 0), (2, 1)):
            expected = eta[k, lead, :3] + _rot(o[f] - o[lead], eta[k, lead, 5])
            np.testing.assert_allclose(ref[k, f, :3], expected, atol=1e-9, rtol=0)
            np.testing.assert_allclose(ref[k, f, 5], eta[k, lead, 5], atol=1e-12, rtol=0)
    # ... and not the plan: at t = 0 follower 1's reference is its slot moved with the
    # leader, exactly 5 m; follower 2 inherits follower 1's motion later.
    dev = np.linalg.norm(ref[..., :3] - plan, axis=-1)
    np.testing.assert_allclose(dev[0, 1], 5.0, rtol=1e-12)
    assert np.all(dev[t <= 1.0, 1] > 3.0)  # the leader closes in on its plan: 3.55 m left at 1 s
    assert np.max(dev[t <= 10.0, 2]) > 0.5
    # The root tracks its plan.
    np.testing.assert_allclose(ref[:, 0, :3], plan[:, 0], atol=1e-9, rtol=0)


@pytest.mark.slow
def test_leader_follower_chain_formation_error_settles(chain):
    _, ds = chain
    t = ds["time"].values
    _, worst = metrics.formation_error(ds)
    assert worst[0] > 1.0  # the leader 5 m off: the first link is ~1.4 m too long
    # Below 0.05 m for every t >= 110 s (measured: from about 102 s; the lag is the
    # followers' own along-track tracking error while their damping estimates adapt).
    assert np.max(worst[t >= 110.0]) < 0.05
    assert worst[-1] < 0.03


# -- consensus --------------------------------------------------------------------------

CONSENSUS_DURATION = 80.0
RING_RADIUS = 8.0
HELIX = {"type": "helix", "radius": 40.0, "omega": 0.025, "centre": [0.0, 0.0], "depth": 12.0, "descent_rate": 0.05}


def _consensus_doc(**formation_overrides):
    formation = {
        "strategy": "consensus",
        "geometry": "ring",
        "radius": RING_RADIUS,
        "graph": "line",
        "informed": [0],
        "gain": 1.0,
        "heading": "tangent",
    }
    formation.update(formation_overrides)
    fleet = {
        "count": 4,
        "initial": "uniform_box",
        "low": [-12.0, 28.0, 8.0],  # around the helix's start (0, 40, 12)
        "high": [12.0, 52.0, 16.0],
        "heading_spread": 0.3,
        "seed": 5,
    }
    return _doc(CONSENSUS_DURATION, 1, formation, fleet=fleet, path=HELIX)


@pytest.fixture(scope="module")
def consensus4():
    sc = validate(_consensus_doc())
    return sc, run(sc)


def _helix_slots(t):
    """Planned slots c(t) + R(chi) o_i on the helix, chi = -omega t, ring offsets (written out)."""
    w, radius = HELIX["omega"], HELIX["radius"]
    c = np.stack([radius * np.sin(w * t), radius * np.cos(w * t), HELIX["depth"] + HELIX["descent_rate"] * t], -1)
    theta = 2 * np.pi * np.arange(4) / 4
    o = np.stack([RING_RADIUS * np.cos(theta), RING_RADIUS * np.sin(theta), np.zeros(4)], -1)
    return c[:, None, :] + _rot(o[None], -w * t[:, None])


@pytest.mark.slow
def test_consensus_converges_from_a_scattered_start(consensus4):
    _, ds = consensus4
    t = ds["time"].values
    _, worst = metrics.formation_error(ds)  # over the line graph's edges 0-1, 1-2, 2-3
    assert list(zip(ds["pair_i"].values, ds["pair_j"].values)) == [(0, 1), (1, 2), (2, 3)]
    assert worst[0] > 5.0
    assert np.max(worst[t >= 50.0]) < 0.05  # measured 0.028
    # Every vehicle, informed or not, ends on its planned slot around the helix point.
    slot_err = np.linalg.norm(ds["eta"].values[..., :3] - _helix_slots(t), axis=-1)
    assert np.all(slot_err[0] > 2.0)
    assert np.max(slot_err[-1]) < 0.1  # measured 0.039 m (vehicle 3, three links from vehicle 0)
    assert np.max(slot_err[-1, 1:]) >= np.max(slot_err[-1, :1])  # the uninformed lag the informed


@pytest.mark.slow
def test_consensus_derivatives_on_a_turning_path(consensus4):
    # On the helix the offsets turn, so d/dt R(chi) o_i is part of r_dot and r_ddot.
    sc, ds = consensus4
    t = ds["time"].values
    r, rd, rdd = _references_along(sc, t, _logged_state(ds, "consensus"))
    np.testing.assert_allclose(r, ds["eta_ref"].values, atol=1e-12, rtol=0)
    _check_derivatives(t, r, rd, rdd)


def test_consensus_rejects_a_disconnected_graph():
    with pytest.raises(ScenarioError, match="disconnected"):
        validate(_consensus_doc(graph=[[0, 1], [2, 3]]))


def test_consensus_needs_an_informed_vehicle():
    with pytest.raises(ScenarioError, match="informed"):
        validate(_consensus_doc(informed=[]))


# -- collision avoidance ----------------------------------------------------------------

SAFETY_RADIUS = 3.0
AVOID_GAIN = 200.0


def _pair_force_at(pi, pj):
    """The documented pair force on i from j (written out)."""
    d = np.linalg.norm(pi - pj)
    if d >= SAFETY_RADIUS:
        return np.zeros(3)
    return AVOID_GAIN * (1 - d**2 / SAFETY_RADIUS**2) ** 2 * (pi - pj) / d


def _avoidance_run(enabled):
    """Two vehicles abreast with slots 1 m apart (inside the 3 m safety radius), starting 4 m apart."""
    starboard = np.array([-math.sin(H), math.cos(H), 0.0])
    vehicles = [
        {"name": "A", "eta0": [*(START - 2.0 * starboard).tolist(), 0.0, 0.0, H]},
        {"name": "B", "eta0": [*(START + 2.0 * starboard).tolist(), 0.0, 0.0, H]},
    ]
    formation = {"strategy": "virtual_structure", "geometry": "line_abreast", "spacing": 1.0, "heading": "tangent"}
    avoidance = {"enabled": enabled, "safety_radius": SAFETY_RADIUS, "gain": AVOID_GAIN}
    sc = validate(_doc(40.0, 10, formation, vehicles=vehicles, avoidance=avoidance))
    return run(sc)


@pytest.mark.slow
def test_avoidance_keeps_vehicles_apart():
    without = metrics.min_separation(_avoidance_run(False))
    ds = _avoidance_run(True)
    with_ = metrics.min_separation(ds)
    assert without == pytest.approx(1.0, abs=0.02)  # the formation asks for 1 m
    # With avoidance: the repulsion balances the position loop (K_D Lambda = 100 N/m per
    # vehicle) near d = 2 m. Measured 1.97 m.
    assert with_ > 1.8
    assert with_ - without > 0.7
    d, _ = metrics.distances(ds)
    assert d[-1, 0] < SAFETY_RADIUS  # inside the radius: a balance, not a flight apart


@pytest.mark.slow
def test_avoidance_force_profile():
    av = Avoidance(safety_radius=SAFETY_RADIUS, gain=AVOID_GAIN)
    u = np.array([0.6, -0.8, 0.0])  # unit vector
    force = jax.jit(av.inertial_force)

    def pair_force(d):
        p = jnp.asarray(np.stack([np.zeros(3), d * u]))
        return np.asarray(force(p))

    # Analytic value inside the radius, on vehicle 1 (pushed along +u, away from vehicle 0).
    for d in (0.5, 1.0, 2.0, 2.9):
        f = pair_force(d)
        np.testing.assert_allclose(f[1], AVOID_GAIN * (1 - d**2 / SAFETY_RADIUS**2) ** 2 * u, rtol=1e-12)
        np.testing.assert_allclose(f[0], -f[1], atol=1e-12)  # antisymmetric
    # Zero at and beyond the radius.
    for d in (3.0, 3.0 + 1e-9, 3.5, 100.0):
        assert np.all(pair_force(d) == 0.0)
    # Bounded by gain, approaching it as d -> 0.
    mags = [np.linalg.norm(pair_force(d)[1]) for d in np.linspace(1e-6, 3.5, 200)]
    assert max(mags) <= AVOID_GAIN
    assert max(mags) > 0.999 * AVOID_GAIN
    # C1 at the radius: zero outside, and just inside |f(r - eps)| = gain (2 eps/r - eps^2/r^2)^2,
    # so the one-sided slope |f(r - eps)| / eps ~ 4 gain eps / r^2 -> 0 (a profile that is only
    # continuous there, such as gain (1 - d^2/r^2), would keep the slope 2 gain / r).
    for eps in (1e-3, 1e-5):
        slope = np.linalg.norm(pair_force(SAFETY_RADIUS - eps)[1]) / eps
        assert slope == pytest.approx(4 * AVOID_GAIN * eps / SAFETY_RADIUS**2, rel=1e-3)
    assert np.linalg.norm(pair_force(SAFETY_RADIUS - 1e-5)[1]) / 1e-5 < 1e-3
    # ... while inside the slope is of order gain / r (here at d = 1.5 m).
    d0, h = 1.5, 1e-6
    inner = (np.linalg.norm(pair_force(d0 - h)[1]) - np.linalg.norm(pair_force(d0 + h)[1])) / (2 * h)
    assert inner == pytest.approx(AVOID_GAIN * 2 * (1 - d0**2 / 9) * 2 * d0 / 9, rel=1e-6)
    # Several vehicles: the forces sum to zero (Newton's third law, pair by pair).
    rng = np.random.default_rng(0)
    p = rng.uniform(-2.0, 2.0, size=(6, 3))
    f = np.asarray(av.inertial_force(jnp.asarray(p)))
    assert np.max(np.abs(f)) > 1.0
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-10)
    # Superposition: each vehicle's force is the sum of its pair forces.
    for i in range(6):
        expected = sum(_pair_force_at(p[i], p[j]) for j in range(6) if j != i)
        np.testing.assert_allclose(f[i], expected, rtol=1e-10, atol=1e-10)


def test_avoidance_force_is_finite_for_coincident_vehicles():
    av = Avoidance(safety_radius=SAFETY_RADIUS, gain=AVOID_GAIN)
    p = jnp.asarray([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [5.0, 2.0, 3.0]])
    f = np.asarray(jax.jit(av.inertial_force)(p))
    assert np.all(np.isfinite(f))
    assert np.all(np.linalg.norm(f, axis=-1) <= AVOID_GAIN)
    # the coincident pair is pushed apart, equally and oppositely
    np.testing.assert_allclose(f[0], -f[1], atol=1e-9)
    assert np.linalg.norm(f[0]) > 0.9 * AVOID_GAIN


# -- every strategy converges on the same mission ---------------------------------------


@pytest.mark.parametrize("strategy", STRATEGIES)
@pytest.mark.slow
def test_every_strategy_converges(mission, strategy):
    sc, ds = mission[strategy]
    assert sc.formation.strategy == strategy
    t = ds["time"].values
    _, worst = metrics.formation_error(ds)
    assert worst[0] > 0.3  # the spread start: the edges are off by up to 0.5 m
    # Edge formation error below 1 cm for t >= 30 s (measured: VS 3e-6 m, LF 2.6e-3 m,
    # consensus 2.0e-3 m).
    assert np.max(worst[t >= 30.0]) < 0.01
    # Tracking: every vehicle within 0.2 m of its reference at the end (measured about
    # 0.11 m: the along-track lag while the damping estimates adapt).
    assert np.max(metrics.position_error(ds)[-1]) < 0.2
    plan = _line_point(t[-1])[None] + _rot(_line_abreast(3, SPACING), H)
    slot_err = np.linalg.norm(ds["eta"].values[-1, :, :3] - plan, axis=-1)
    if strategy == "leader_follower":
        # Down the chain 0 <- 1 <- 2 each vehicle adds its own lag to its leader's:
        # measured 0.10, 0.20, 0.31 m.
        assert np.all(np.diff(slot_err) > 0.05)
        assert np.max(slot_err) < 0.4
    else:
        assert np.max(slot_err) < 0.2
