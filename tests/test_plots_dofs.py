"""The figures draw what the components declare: every DOF the vehicle model moves (roll and pitch for the
6-DOF models, exactly x, y, z, psi for the paper's), and the thruster figure the vehicles it says it
draws (every one of a small fleet, the most saturated of a larger one, named in its title)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure
from test_plots import SHAPE_3D, synthetic

import shoal
from shoal.plots import paper
from shoal.plots.common import active_dofs, model_name
from shoal.plots.thrusters import (
    MAX_VEHICLES,
    chosen_vehicles,
    saturation,
    thruster_usage_figure,
    write_thruster_usage,
)
from shoal.scenario.loader import to_toml

SIX = ("x", "y", "z", "phi", "theta", "psi")
PAPER_ROWS = {
    "fig06_position_heading.png": ["x (m)", "y (m)", "z (m, down)", "psi (deg)"],
    "fig07_velocities.png": ["u (m/s)", "v (m/s)", "w (m/s)", "r (rad/s)"],
    "fig08_position_errors.png": ["x - x_ref (m)", "y - y_ref (m)", "z - z_ref (m)", "psi - psi_ref (deg)"],
    "fig09_velocity_errors.png": ["u - u_ref (m/s)", "v - v_ref (m/s)", "w - w_ref (m/s)", "r - r_ref (rad/s)"],
    "fig10_forces.png": ["X (N)", "Y (N)", "Z (N)", "N (N m)"],
}
SIX_ROWS = {
    "fig06_position_heading.png": [
        "x (m)", "y (m)", "z (m, down)", "phi (deg)", "theta (deg)", "psi (deg)",
    ],
    "fig07_velocities.png": ["u (m/s)", "v (m/s)", "w (m/s)", "p (rad/s)", "q (rad/s)", "r (rad/s)"],
    "fig08_position_errors.png": [
        "x - x_ref (m)", "y - y_ref (m)", "z - z_ref (m)",
        "phi - phi_ref (deg)", "theta - theta_ref (deg)", "psi - psi_ref (deg)",
    ],
    "fig09_velocity_errors.png": [
        "u - u_ref (m/s)", "v - v_ref (m/s)", "w - w_ref (m/s)",
        "p - p_ref (rad/s)", "q - q_ref (rad/s)", "r - r_ref (rad/s)",
    ],
    "fig10_forces.png": ["X (N)", "Y (N)", "Z (N)", "K (N m)", "M (N m)", "N (N m)"],
}  # fmt: skip

_TOML = {}


def scenario_toml(name: str) -> str:
    """The resolved TOML of a built-in scenario, as ``shoal run`` stores it in the Result."""
    if name not in _TOML:
        _TOML[name] = to_toml(shoal.load_scenario(name))
    return _TOML[name]


def of_scenario(name: str, moved=tuple(range(6)), **kwargs):
    """A synthetic Result (moving ``moved``) that carries the built-in scenario ``name``."""
    ds = synthetic(moved=moved, **kwargs)
    ds.attrs["scenario_toml"] = scenario_toml(name)
    return ds


def drawn_ylabels(ds) -> dict[str, list[str]]:
    """``{file: y labels of the first column}`` of Figs 6-10, read from the drawn matplotlib Figures."""
    out = {}
    for filename, kind, payload in paper._figure_specs(ds, None, None, None):
        if filename not in PAPER_ROWS:
            continue
        assert kind == "series"
        fig = paper._series_figure(paper._Sheets(Figure, reuse=False), *payload)
        n_cols = len(paper._windows(ds["time"].values))
        out[filename] = [ax.get_ylabel() for ax in fig.axes[::n_cols]]
        fig.clear()
    return out


def test_the_model_of_the_stored_scenario_names_the_dofs():
    assert model_name(of_scenario("paper")) == "subudhi_sahu_4dof"
    assert active_dofs(of_scenario("paper")) == (0, 1, 2, 5)
    for name, model in (("remus_survey", "remus100"), ("bluerov2_helix", "bluerov2_heavy")):
        assert model_name(of_scenario(name)) == model
        assert active_dofs(of_scenario(name, moved=(0, 1, 2, 5))) == tuple(range(6))  # declared, not read


@pytest.mark.parametrize("scenario", ["remus_survey", "bluerov2_helix"])
def test_a_6dof_vehicle_gets_roll_and_pitch_in_every_per_vehicle_figure(scenario):
    ds = of_scenario(scenario)
    assert drawn_ylabels(ds) == SIX_ROWS
    specs = {f: payload for f, _, payload in paper._figure_specs(ds, None, None, None)}
    assert "attitude" in specs["fig06_position_heading.png"][2] and "moments" in specs["fig10_forces.png"][2]
    # the drawn roll is the vehicle's roll, in degrees
    fig = paper._series_figure(paper._Sheets(Figure, reuse=False), *specs["fig06_position_heading.png"])
    roll = fig.axes[2 * 3]  # row 3 (phi), left column
    actual = next(line for line in roll.lines if line.get_label() == "phi actual")
    mask = ds["time"].values <= paper.TRANSIENT_S
    expected = np.degrees(ds["eta"].sel(vehicle=0, eta_dof="phi").values[mask])
    np.testing.assert_array_equal(actual.get_ydata(), expected)  # 101 samples: no decimation
    fig.clear()


def test_the_paper_draws_exactly_its_four_dofs_even_where_roll_is_not_zero():
    # the paper's model declares x, y, z, psi; values in roll and pitch (here noise) are not drawn
    ds = of_scenario("paper", moved=tuple(range(6)))
    assert drawn_ylabels(ds) == PAPER_ROWS
    specs = {f: payload for f, _, payload in paper._figure_specs(ds, None, None, None)}
    assert specs["fig06_position_heading.png"][2].endswith("reference vs actual position and heading")
    assert specs["fig10_forces.png"][2].endswith("commanded forces and yaw moment")


def test_a_result_without_a_known_model_draws_the_dofs_that_are_not_zero():
    assert drawn_ylabels(synthetic()) == PAPER_ROWS  # no scenario: x, y, z, psi move
    assert drawn_ylabels(synthetic(moved=tuple(range(6)))) == SIX_ROWS
    ds = synthetic(moved=(0, 1, 2, 3, 5))
    ds.attrs["scenario_toml"] = '[model]\nname = "not_a_model_here"\n'  # a plugin not installed
    assert model_name(ds) == "not_a_model_here" and active_dofs(ds) == (0, 1, 2, 3, 5)
    labels = drawn_ylabels(ds)["fig06_position_heading.png"]
    assert labels == ["x (m)", "y (m)", "z (m, down)", "phi (deg)", "psi (deg)"]
    ds.attrs["scenario_toml"] = "not = [toml"
    assert model_name(ds) is None and active_dofs(ds) == (0, 1, 2, 3, 5)
    still = synthetic(moved=())
    assert active_dofs(still) == tuple(range(6))  # nothing moves: all six, rather than empty figures


@pytest.mark.slow
def test_a_6dof_result_writes_six_row_figures(tmp_path):
    import matplotlib.image

    ds = of_scenario("bluerov2_helix", n_vehicles=2, duration=3.0, n_t=31)
    written = paper.write_paper_figures(ds, tmp_path)
    assert [p.name for p in written] == list(paper.FIGURE_FILES[:7])
    for path in written:
        shape = matplotlib.image.imread(path).shape[:2]
        if path.name.startswith("fig05"):
            assert shape == SHAPE_3D
        elif path.name.startswith("fig11"):
            assert shape == (547, 1320)
        else:
            assert shape == (round(120 * paper._series_height(6)), 1320), path.name


# -- the thruster figure --------------------------------------------------------------------------------


def thruster_result(n_vehicles, saturated_share, n_t=100, duration=19.8, limit=30.4):
    """Eight thrusters per vehicle; vehicle k's thruster 2 is at its limit in the first
    ``saturated_share[k]`` of the samples, every other command stays inside."""
    t = np.linspace(0.0, duration, n_t)
    rng = np.random.default_rng(1)
    cmd = rng.uniform(-0.8 * limit, 0.8 * limit, (n_t, n_vehicles, 8))
    for k, share in enumerate(saturated_share):
        cmd[: round(share * n_t), k, 2] = -limit
    return xr.Dataset(
        {
            "thrust": (("time", "vehicle", "thruster"), 0.99 * cmd),
            "thrust_cmd": (("time", "vehicle", "thruster"), cmd),
            "thrust_scale": (("time", "vehicle"), np.ones((n_t, n_vehicles))),
            "thrust_limit": (("thruster",), np.full(8, limit)),
        },
        coords={
            "time": t,
            "vehicle": np.arange(n_vehicles),
            "vehicle_name": ("vehicle", [f"ROV{k + 1}" for k in range(n_vehicles)]),
            "thruster": [f"T{i + 1}" for i in range(8)],
        },
    )


def test_a_large_fleet_draws_its_most_saturated_vehicle_named_in_the_title():
    shares = [0.1, 0.0, 0.3, 0.5, 0.2, 0.4]  # ROV4 is at a limit longest
    ds = thruster_result(6, shares)
    np.testing.assert_allclose(saturation(ds), shares)
    ((k, why),) = chosen_vehicles(ds)
    assert k == 3 and "most saturated of 6" in why
    fig = thruster_usage_figure(ds)
    title = fig.get_suptitle()
    assert title.startswith("ROV4, the most saturated of 6 vehicles") and "in 50 % of the logged samples" in title
    assert len(fig.axes) == 3 * 2  # one vehicle's panels: horizontal, vertical, scale x two windows
    horizontal_first = fig.axes[0]
    np.testing.assert_array_equal(horizontal_first.lines[4].get_ydata(), ds["thrust"].values[:51, 3, 2])


def test_a_fleet_that_never_saturates_names_the_vehicle_closest_to_its_limits():
    ds = thruster_result(5, [0.0] * 5)
    ds["thrust_cmd"].values[40, 1, 6] = 0.95 * 30.4
    ((k, why),) = chosen_vehicles(ds)
    assert k == 1 and "closest to its limits" in why and "95 %" in why


def test_a_small_fleet_draws_every_vehicle_each_titled():
    ds = thruster_result(MAX_VEHICLES, [0.0, 0.2, 0.0, 0.1])
    assert [k for k, _ in chosen_vehicles(ds)] == list(range(MAX_VEHICLES))
    fig = thruster_usage_figure(ds)
    subs = fig.subfigs
    assert [s.get_suptitle().split(",")[0] for s in subs] == ["ROV1", "ROV2", "ROV3", "ROV4"]
    assert "in 20 % of" in subs[1].get_suptitle() and "all drawn" in subs[1].get_suptitle()
    assert "every vehicle (4 of 4)" in fig.get_suptitle()
    for k, sub in enumerate(subs):  # each block draws its own vehicle
        np.testing.assert_array_equal(sub.axes[1].lines[0].get_ydata(), ds["thrust"].values[:, k, 0])


def test_a_vehicle_asked_for_is_drawn_alone(tmp_path):
    ds = thruster_result(6, [0.1, 0.0, 0.3, 0.5, 0.2, 0.4])
    assert chosen_vehicles(ds, "ROV2")[0][0] == 1 and chosen_vehicles(ds, 4)[0][0] == 4
    assert thruster_usage_figure(ds, "ROV2").get_suptitle().startswith("ROV2, asked for")
    with pytest.raises(shoal.errors.ParameterError, match="ROV9"):
        chosen_vehicles(ds, "ROV9")
    path = write_thruster_usage(ds, tmp_path / "t.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_between_equal_shares_the_vehicle_scaled_down_furthest_is_the_most_saturated():
    ds = thruster_result(6, [0.1, 0.3, 0.0, 0.3, 0.2, 0.0])  # ROV2 and ROV4 at a limit equally long
    ds["thrust_scale"].values[:30, 1] = 0.9
    ds["thrust_scale"].values[:30, 3] = 0.7  # ROV4's demand was scaled down further
    assert chosen_vehicles(ds)[0][0] == 3
    ds["thrust_scale"].values[:30, 1] = 0.6
    assert chosen_vehicles(ds)[0][0] == 1
