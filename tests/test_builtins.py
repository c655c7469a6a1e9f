"""The built-in scenarios: what they contain, and the thresholds their descriptions state.

Each non-paper built-in's description ends with "edge formation error < X m after Y s"; the
full runs here check exactly that (the largest edge distance error, metrics.formation_error's
second output, over every logged t >= Y), and a test parses the descriptions so the numbers
asserted and the numbers documented cannot drift apart.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from shoal import metrics
from shoal.formation import Consensus, LeaderFollower, VirtualStructure
from shoal.runner import run
from shoal.scenario import build, builtin_names, load, with_overrides

#: name -> (threshold X in m, from time Y in s): "edge formation error < X m after Y s".
THRESHOLDS = {
    "wedge_survey": (0.25, 150.0),
    "helix_ring": (0.1, 100.0),
    "transect_line": (0.05, 60.0),
    "remus_survey": (1.5, 150.0),
    "bluerov2_helix": (0.01, 60.0),
}
RUNNABLE = tuple(THRESHOLDS)
MIN_SEPARATION_M = 0.5

_THRESHOLD_RE = re.compile(r"edge formation error < ([0-9]*\.?[0-9]+) m after ([0-9]*\.?[0-9]+) s")


@pytest.fixture(scope="module")
def results():
    """name -> Result of the full run of each non-paper built-in (RK4, a few seconds each)."""
    return {name: run(load(name)) for name in RUNNABLE}


def test_builtin_names():
    names = builtin_names()
    assert {"paper", "wedge_survey", "helix_ring", "transect_line", "bluerov2_helix", "remus_survey", "paper_realistic",
            "paper_realistic_links"} <= set(names)
    assert names == sorted(names)


@pytest.mark.parametrize(
    "name", ["paper", pytest.param("wedge_survey", marks=pytest.mark.slow), "helix_ring", "transect_line"]
)
def test_builtin_validates_and_builds(name):
    sc = load(name)
    assert sc.name == name
    b = build(sc)
    n = sc.n_vehicles
    assert b.x0["eta"].shape == (n, 6)
    assert np.asarray(b.system.formation.offsets).shape == (n, 3)
    assert len(b.names) == n and len(set(b.names)) == n
    assert np.all(np.isfinite(b.x0["eta"]))
    assert b.settings.duration == sc.simulation.duration and b.settings.solver == sc.simulation.solver
    fleet = sc.fleet
    if fleet is not None and fleet.initial == "on_reference":
        # Each start is the planned slot + offset, within +-position_spread per coordinate.
        plan = np.asarray(VirtualStructure(b.system.formation.frame, b.system.formation.offsets).pose(0.0))
        dev = b.x0["eta"][:, :3] - plan[:, :3] - np.asarray(fleet.offset)
        assert np.all(np.abs(dev) <= fleet.position_spread + 1e-12)
        assert np.all(np.abs(b.x0["eta"][:, 5] - plan[:, 5]) <= fleet.heading_spread + 1e-12)
    elif fleet is not None:
        assert np.all(b.x0["eta"][:, :3] >= np.asarray(fleet.low))
        assert np.all(b.x0["eta"][:, :3] <= np.asarray(fleet.high))


@pytest.mark.slow
def test_wedge_survey_contents():
    sc = load("wedge_survey")
    assert sc.n_vehicles == 5
    assert sc.formation.geometry == "wedge"
    assert sc.path.type == "lawnmower"
    assert sc.formation.strategy == "leader_follower"
    f = build(sc).system.formation
    assert isinstance(f, LeaderFollower)
    assert f.leaders == (None, 0, 0, 1, 2)  # two chains from the apex
    assert f.depth == 2
    # Wedge: apex at the path point, arms 8 m apart along each arm at 45 deg.
    o = np.asarray(f.offsets)
    np.testing.assert_array_equal(o[0], 0.0)
    np.testing.assert_allclose(np.linalg.norm(o[1:3], axis=1), 8.0, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(o[3:5], axis=1), 16.0, rtol=1e-12)
    np.testing.assert_allclose(np.abs(o[1:, 1]), -o[1:, 0], rtol=1e-12)  # 45 deg half-angle


def test_helix_ring_contents():
    sc = load("helix_ring")
    assert sc.n_vehicles == 10
    assert sc.formation.geometry == "ring"
    assert sc.path.type == "helix"
    assert sc.path.descent_rate > 0
    assert sc.formation.strategy == "consensus"
    assert sc.formation.graph == "ring"
    f = build(sc).system.formation
    assert isinstance(f, Consensus)
    assert f.edges == tuple(sorted([(i, i + 1) for i in range(9)] + [(0, 9)]))  # the cycle C_10
    # The helix goes deeper: z(t) increases.
    assert float(f.frame.path.position(100.0)[2]) > float(f.frame.path.position(0.0)[2])
    np.testing.assert_allclose(np.linalg.norm(np.asarray(f.offsets), axis=1), 12.0, rtol=1e-12)


def test_transect_line_contents():
    sc = load("transect_line")
    assert sc.n_vehicles == 20
    assert sc.formation.geometry == "line_abreast"
    assert sc.path.type == "line"
    assert sc.formation.strategy == "virtual_structure"
    f = build(sc).system.formation
    assert isinstance(f, VirtualStructure)
    o = np.asarray(f.offsets)
    np.testing.assert_allclose(np.diff(o[:, 1]), 10.0, rtol=1e-12)
    np.testing.assert_allclose(o[:, [0, 2]], 0.0, atol=0)


def test_descriptions_state_the_thresholds_asserted():
    for name in builtin_names():
        sc = load(name)
        found = _THRESHOLD_RE.findall(sc.description)
        if name in THRESHOLDS:
            assert len(found) == 1, (name, sc.description)
            x, y = (float(v) for v in found[0])
            assert (x, y) == THRESHOLDS[name], (name, sc.description)
            # The description's fleet size is the scenario's.
            count = re.match(r"(\d+) (?:AUVs|BlueROV2s)", sc.description)
            assert count is not None and int(count.group(1)) == sc.n_vehicles
        else:
            assert not found, f"{name} states a threshold that no test asserts: {sc.description}"
    assert set(THRESHOLDS) <= set(builtin_names())


@pytest.mark.slow
@pytest.mark.parametrize("name", RUNNABLE)
def test_builtin_meets_its_stated_threshold(results, name):
    ds = results[name]
    sc = load(name)
    threshold, after = THRESHOLDS[name]
    t = ds["time"].values
    assert t[-1] == pytest.approx(sc.simulation.duration)
    assert t[-1] > after + 100.0  # enough of the run lies after the transient
    _, worst = metrics.formation_error(ds)
    assert worst.shape == t.shape
    assert ds.sizes["pair"] >= sc.n_vehicles - 1  # the edges: a spanning tree at least
    assert np.max(worst[t >= after]) < threshold
    # Not vacuous: the run starts far outside the threshold.
    assert worst[0] > 5.0 * threshold
    assert metrics.min_separation(ds) > MIN_SEPARATION_M
    assert np.all(np.isfinite(ds["eta"].values))


@pytest.mark.slow
def test_runs_are_reproducible():
    """Same scenario and seed, same numbers (a scattered, seeded start with consensus and avoidance)."""
    sc = with_overrides(load("helix_ring"), duration=10.0)
    first, again = run(sc), run(sc)
    np.testing.assert_array_equal(again["eta"].values, first["eta"].values)
    np.testing.assert_array_equal(again["eta_ref"].values, first["eta_ref"].values)
    np.testing.assert_array_equal(again["control_effort"].values, first["control_effort"].values)


def _rms_tracking_after(ds, after):
    t = ds["time"].values
    err = np.linalg.norm((ds["eta"].values - ds["eta_ref"].values)[t > after][..., :3], axis=-1)
    return float(np.sqrt(np.mean(err**2))), float(np.max(np.linalg.norm((ds["eta"] - ds["eta_ref"]).values[0, :, :3], axis=-1)))


@pytest.mark.slow
def test_paper_realistic_the_plain_law_drifts_and_projection_tracks():
    # its description: "the plain law's estimates drift past 1000 times their true values; under
    # -c adaptive_projection the RMS tracking error after 300 s is < 0.3 m"
    from shoal.compare import with_controller

    sc = load("paper_realistic")
    assert "drift past 1000 times" in sc.description and "after 300 s is < 0.3 m" in sc.description
    plain = run(sc)
    ratio = np.abs(plain["alpha_hat"].values[-1] / plain["alpha_true"].values)
    assert ratio.max() > 1000.0  # measured 3.9e4
    rms, start = _rms_tracking_after(run(with_controller(sc, "adaptive_projection")), 300.0)
    assert rms < 0.3  # measured 0.21 m
    assert start > 5 * 0.3  # not vacuous: the fleet starts 2-3 m off


@pytest.mark.slow
def test_paper_realistic_links_tracks_over_lossy_links():
    sc = load("paper_realistic_links")
    assert "RMS tracking error < 1 m after 300 s" in sc.description
    ds = run(sc)
    rms, start = _rms_tracking_after(ds, 300.0)
    assert rms < 1.0  # measured 0.60 m
    assert start > 2.5  # the fleet starts about 3 m off
    # the followers lost about one message in five
    due, got = ds["messages_due"].values[-1], ds["messages_received"].values[-1]
    followers = [0, 2]
    n = due[followers, 0].sum()
    assert abs(got[followers, 0].sum() / n - 0.8) < 4 * np.sqrt(0.2 * 0.8 / n)
