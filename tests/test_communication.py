"""Communication: the delay buffer, seeded loss, range, and the strategies on what they heard."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from measure import log_bytes_per_sample
from shoal.errors import ScenarioError
from shoal.runner import run
from shoal.scenario import build, validate
from shoal.sim.engine import SolverSettings, solve


def _doc(strategy="leader_follower", link=None, duration=60.0, dt=0.02, log_every=5, solver="rk4"):
    doc = {
        "name": "links",
        "simulation": {"duration": duration, "dt": dt, "solver": solver, "log_every": log_every},
        "controller": {"K_D": [200.0, 200.0, 200.0, 50.0], "Lambda": [0.5, 0.5, 0.5, 1.0]},
        "path": {"type": "line"},
        "formation": {"strategy": strategy, "geometry": "line_abreast", "heading": "tangent"},
        "fleet": {"count": 3, "initial": "on_reference", "offset": [-1.0, 0.5, 0.2]},
    }
    if strategy == "leader_follower":
        doc["formation"]["leaders"] = [-1, 0, 1]
    else:
        doc["formation"]["graph"] = "line"
    if link is not None:
        doc["communication"] = link
    return doc


def _solve(doc):
    b = build(validate(doc, "test"))
    s = b.settings
    raw = solve(b.system, b.x0, b.system.params, SolverSettings(**s.model_dump()))
    assert int(raw.code) == 0
    return b, s.log_times(), raw.xs


def test_a_message_arrives_exactly_delay_seconds_after_it_was_sent():
    # broadcasts every 0.5 s, 1.5 s late, no loss, held (not extrapolated); logs every 0.1 s
    link = {"type": "acoustic", "period": 0.5, "delay": 1.5, "extrapolate": False}
    _b, t, xs = _solve(_doc(link=link, duration=20.0))
    last = np.asarray(xs["links"]["last"])  # (T, N, K, 13): pose, pose rate, send time
    sent = last[..., 12]
    follower = 1  # follows vehicle 0
    # what vehicle 1 holds at time t was sent at the last broadcast at or before t - delay
    expect_sent = np.where(t >= 1.5, np.floor((t - 1.5) / 0.5 + 1e-9) * 0.5, 0.0)
    np.testing.assert_allclose(sent[:, follower, 0], expect_sent, atol=1e-12)
    # and it is the leader's pose at that instant, exactly (perfect sensing)
    eta = np.asarray(xs["eta"])
    idx = np.rint(expect_sent / 0.1).astype(int)
    np.testing.assert_array_equal(last[:, follower, 0, :6], eta[idx, 0])
    # the age the strategy sees is t - sent, between delay and delay + period once messages flow
    age = t - sent[:, follower, 0]
    assert np.all((age[t >= 1.5] >= 1.5 - 1e-9) & (age[t >= 1.5] < 2.0))


def test_the_packet_loss_rate_over_a_long_run_matches_its_setting():
    link = {"type": "acoustic", "period": 0.1, "loss": 0.25, "seed": 11}
    ds = run(validate(_doc(link=link, duration=300.0, dt=0.05, log_every=20), "test"))
    due = ds["messages_due"].values[-1]
    got = ds["messages_received"].values[-1]
    n = due[1:, 0].sum()  # two followers, a message at t = 0, 0.1, ..., 300 s each
    assert n == 2 * 3001
    frac = got[1:, 0].sum() / n
    assert abs(frac - 0.75) < 4 * np.sqrt(0.25 * 0.75 / n)
    assert due[0, 0] == 0  # the root listens to no one


@pytest.mark.slow
def test_seeded_links_reproduce_bit_for_bit_and_two_seeds_differ():
    runs = [
        run(validate(_doc(link={"type": "acoustic", "period": 0.2, "loss": 0.5, "seed": s}, duration=20.0), "t"))
        for s in (1, 1, 2)
    ]
    np.testing.assert_array_equal(runs[0]["eta"].values, runs[1]["eta"].values)
    np.testing.assert_array_equal(runs[0]["messages_received"].values, runs[1]["messages_received"].values)
    assert not np.array_equal(runs[0]["messages_received"].values, runs[2]["messages_received"].values)
    assert np.abs(runs[0]["eta"].values - runs[2]["eta"].values).max() > 1e-6


@pytest.mark.slow
def test_messages_beyond_range_never_arrive():
    # the fleet's slots are 10 m apart: a 5 m range hears nothing, a 15 m range hears every neighbour
    short = run(validate(_doc(link={"type": "acoustic", "period": 0.5, "max_range": 5.0}, duration=10.0), "t"))
    far = run(validate(_doc(link={"type": "acoustic", "period": 0.5, "max_range": 15.0}, duration=10.0), "t"))
    assert short["messages_received"].values[-1].sum() == 0
    age = short["message_age"].values[:, 1:, 0]
    np.testing.assert_allclose(age, np.broadcast_to(short["time"].values[:, None], age.shape))
    assert far["messages_received"].values[-1][1:, 0].tolist() == far["messages_due"].values[-1][1:, 0].tolist()


@pytest.mark.slow
def test_an_ideal_acoustic_link_converges_to_perfect_communication():
    # no delay, no loss, dead reckoning between messages: consensus (which uses its neighbours'
    # positions and velocities) approaches the perfectly informed run as the period shrinks. A
    # follower hears its leader's pose and rate but not its acceleration, so leader-follower
    # approaches the perfect run only down to the missing acceleration feed-forward.
    errs = {}
    for strategy in ("leader_follower", "consensus"):
        ref = run(validate(_doc(strategy, duration=30.0), "t"))["eta"].values
        errs[strategy] = [
            np.abs(run(validate(_doc(strategy, {"type": "acoustic", "period": p}, duration=30.0), "t"))["eta"].values - ref).max()
            for p in (0.4, 0.1)
        ]
    assert errs["consensus"][1] < 0.4 * errs["consensus"][0], errs
    assert errs["leader_follower"][1] < 0.7 * errs["leader_follower"][0], errs


@pytest.mark.slow
def test_delay_and_loss_cost_formation_accuracy():
    def formation_rms(link):
        ds = run(validate(_doc("consensus", link, duration=60.0), "t"))
        return float(np.sqrt(np.mean((ds["eta"] - ds["eta_ref"]).values[-100:, :, :2] ** 2)))

    good = formation_rms({"type": "acoustic", "period": 0.2})
    bad = formation_rms({"type": "acoustic", "period": 2.0, "delay": 4.0, "loss": 0.5, "extrapolate": False})
    assert bad > good


@pytest.mark.parametrize(
    ("strategy", "link", "message"),
    [
        ("virtual_structure", {"type": "acoustic"}, "exchanges no messages"),
        ("leader_follower", {"type": "acoustic", "period": 0.03}, "communication.period = 0.03 s is not a whole"),
        ("leader_follower", {"type": "acoustic", "delay": 0.01}, "communication.delay = 0.01 s is not a whole"),
        ("leader_follower", {"type": "acoustic", "loss": 1.0}, "communication.loss"),
        ("leader_follower", {"type": "acoustic", "max_range": 0.0}, "communication.max_range"),
        ("leader_follower", {"type": "acustic"}, "acustic"),
    ],
)
def test_bad_communication_tables_get_one_line_errors(strategy, link, message):
    doc = _doc(strategy if strategy != "virtual_structure" else "consensus", link)
    if strategy == "virtual_structure":
        doc["formation"] = {"strategy": "virtual_structure", "geometry": "line_abreast"}
    with pytest.raises(ScenarioError) as info:
        validate(doc, "test")
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_delay_of_too_many_periods_is_refused_before_anything_runs():
    from shoal.scenario.preflight import preflight

    sc = validate(_doc(link={"type": "acoustic", "period": 0.02, "delay": 100.0}), "test")
    with pytest.raises(ScenarioError, match=r"communication.delay = 100 s is 5000 periods of 0.02 s"):
        preflight(sc)


def test_the_log_estimate_counts_the_links_and_sensors_state():
    import math

    from shoal.scenario.preflight import estimate, sample_sizes

    plain = validate(_doc(duration=1.0), "t")
    linked = validate(_doc(link={"type": "acoustic", "period": 0.5, "delay": 1.2}, duration=1.0), "t")
    for sc in (plain, linked):
        measured = log_bytes_per_sample(sc)
        assert sample_sizes(sc).sample_bytes == measured
        assert estimate(sc)["floats"] == math.ceil(measured / (8 * sc.n_vehicles))
    # the link's ring buffer and last messages are counted once per sample, with the rest of the state
    b = build(linked)
    link_state = sum(np.asarray(a).nbytes for a in jax.tree_util.tree_leaves(b.x0["links"]))
    assert link_state > 0
    assert sample_sizes(linked).state_bytes - sample_sizes(plain).state_bytes == link_state


def test_switching_strategies_keeps_links_where_messages_flow_and_drops_them_where_none_do():
    from shoal.compare import with_strategy
    from shoal.scenario import load

    sc = load("paper_realistic_links")
    assert with_strategy(sc, "virtual_structure").communication.type == "perfect"
    kept = with_strategy(sc, "consensus")
    assert kept.communication.type == "acoustic" and kept.communication.loss == sc.communication.loss


def test_a_period_beyond_any_run_is_a_one_line_error():
    with pytest.raises(ScenarioError, match=r"communication.period = 1e\+300 s is more than 1e\+09 steps"):
        validate(_doc(link={"type": "acoustic", "period": 1e300}), "test")
