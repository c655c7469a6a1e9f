"""The figures: which files each kind of Result gets, that they are valid PNGs of the right size, and the
properties the speed-ups must keep (the envelope keeps every column's extremes; a reused Figure draws the
same pixels as a new one)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shoal.errors import ParameterError
from shoal.plots import paper
from shoal.plots.compare import write_overlay
from shoal.plots.paper import FIGURE_FILES, envelope_indices, write_paper_figures
from shoal.sim.result import add_formation, make_dataset
from shoal.sim.system import plant_variables

PER_VEHICLE = list(FIGURE_FILES[:6])  # Figs 5-10
# (height, width) in pixels at 120 dpi: 3-D 9 x 7.5 in; time series 11 in wide, 1.2 + 2.1 * rows in high
SHAPE_3D = (900, 1080)
SHAPE_4_ROWS = (1152, 1320)
SHAPE_1_ROW = (547, 1320)


def synthetic(n_vehicles=3, duration=20.0, n_t=201, pairs="chain", seed=0, moved=(0, 1, 2, 5)):
    """A small Result: vehicles on concentric circles converging from an offset start, tau from 1e5 N.

    Only the DOFs ``moved`` (default the paper's x, y, z, psi / u, v, w, r) are not zero; the Result names
    no model, so the figures draw those (:func:`shoal.plots.common.active_dofs`)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n_t)
    k = np.arange(n_vehicles)
    radius = 10.0 * (k + 1)
    phase = 0.05 * t[:, None] + 0.0 * k
    eta_ref = np.zeros((n_t, n_vehicles, 6))
    eta_ref[..., 0] = radius * np.cos(phase)
    eta_ref[..., 1] = radius * np.sin(phase)
    eta_ref[..., 2] = 10.0
    eta_ref[..., 5] = 1.0
    decay = np.exp(-t / 1.5)[:, None, None]
    eta = eta_ref + decay * rng.normal(0.0, 1.0, (1, n_vehicles, 6))
    nu_ref = np.zeros((n_t, n_vehicles, 6))
    nu_ref[..., 0] = 0.05 * radius
    nu = nu_ref + decay * rng.normal(0.0, 0.2, (1, n_vehicles, 6))
    tau = 1e5 * decay * rng.normal(0.0, 1.0, (1, n_vehicles, 6)) + 0.1 * np.sin(t)[:, None, None]
    still = [i for i in range(6) if i not in moved]
    for values in (eta, nu, tau, eta_ref, nu_ref):
        values[..., still] = 0.0
    values = {
        "eta": eta,
        "nu": nu,
        "control_effort": np.cumsum(np.ones((n_t, n_vehicles)), axis=0),
        "tau": tau,
        "eta_ref": eta_ref,
        "nu_ref": nu_ref,
    }
    names = [f"AUV{i + 1}" for i in k]
    # The figures need only what every Result has: the plant's variables.
    ds = make_dataset(t, values, plant_variables(), names=names, attrs={"title": "synthetic"})
    if pairs == "chain":
        pairs = [(i, i + 1) for i in range(n_vehicles - 1)]
    if pairs is not None:
        offsets = np.stack([np.zeros(n_vehicles), radius - radius.mean(), np.zeros(n_vehicles)], axis=1)
        add_formation(ds, pairs, offsets)
    return ds


def check_pngs(folder: Path, written, expected):
    """``written`` are the paths of exactly ``expected`` in ``folder``, the only files there, each a PNG
    of the figure's size."""
    assert [Path(p) for p in written] == [folder / name for name in expected]
    assert sorted(p.name for p in folder.iterdir()) == sorted(expected)  # no temporary file left behind
    for name in expected:
        path = folder / name
        assert path.stat().st_size > 0
        image = matplotlib.image.imread(path)
        if name.startswith("fig05"):
            shape = SHAPE_3D
        elif name.startswith(("fig11", "fig12", "fig13")):
            shape = SHAPE_1_ROW
        else:
            shape = SHAPE_4_ROWS
        assert image.shape[:2] == shape, name
        assert image[..., :3].min() < 0.5, f"{name} is blank"  # something dark was drawn


@pytest.mark.slow
def test_three_vehicles_two_edges_get_all_nine(tmp_path):
    written = write_paper_figures(synthetic(), tmp_path)
    check_pngs(tmp_path, written, FIGURE_FILES)


@pytest.mark.slow
def test_one_vehicle_gets_the_per_vehicle_figures(tmp_path):
    written = write_paper_figures(synthetic(n_vehicles=1, pairs=None), tmp_path)
    check_pngs(tmp_path, written, PER_VEHICLE)


@pytest.mark.slow
def test_formation_without_edges_skips_the_distances(tmp_path):
    ds = synthetic(n_vehicles=3, pairs=[])
    assert ds.sizes["pair"] == 0
    written = write_paper_figures(ds, tmp_path)
    check_pngs(tmp_path, written, PER_VEHICLE)


@pytest.mark.slow
def test_one_edge_gets_fig_11_only(tmp_path):
    written = write_paper_figures(synthetic(n_vehicles=2), tmp_path)
    check_pngs(tmp_path, written, PER_VEHICLE + ["fig11_distance_12.png"])


@pytest.mark.slow
def test_the_same_pair_twice_is_drawn_once(tmp_path):
    # what `shoal run` passes for a formation with one edge
    written = write_paper_figures(synthetic(n_vehicles=2), tmp_path, pair_a=(0, 1), pair_b=(1, 0))
    check_pngs(tmp_path, written, PER_VEHICLE + ["fig11_distance_12.png"])


@pytest.mark.slow
def test_pairs_default_to_the_edges_and_can_be_given(tmp_path):
    ds = synthetic(n_vehicles=4, pairs=[(0, 2), (2, 3)])
    assert paper._choose_pairs(ds, [0, 1, 2, 3], None, None) == ((0, 2), (2, 3))
    assert paper._choose_pairs(ds, [0, 1, 2, 3], (2, 3), None) == ((2, 3), (0, 2))
    assert paper._choose_pairs(ds, [0, 1, 2, 3], (1, 3), (0, 1)) == ((1, 3), (0, 1))
    written = write_paper_figures(ds, tmp_path, vehicle=3, pair_a=(1, 3))
    check_pngs(tmp_path, written, FIGURE_FILES)


@pytest.mark.slow
def test_run_shorter_than_the_transient_window(tmp_path):
    ds = synthetic(duration=3.0, n_t=31)
    assert ds["time"].values[-1] < paper.TRANSIENT_S
    written = write_paper_figures(ds, tmp_path)
    check_pngs(tmp_path, written, FIGURE_FILES)
    assert [title for title, _ in paper._windows(ds["time"].values)] == ["whole run, 0-3 s"]


@pytest.mark.parametrize("n_t, duration", [(1, 0.0), (2, 10.05)])  # one sample; a one-sample right column
@pytest.mark.slow
def test_degenerate_time_axes(tmp_path, n_t, duration):
    ds = synthetic(duration=duration, n_t=n_t)
    written = write_paper_figures(ds, tmp_path)
    check_pngs(tmp_path, written, FIGURE_FILES)


@pytest.mark.slow
def test_large_fleet_draws_a_capped_selection(tmp_path):
    n = 1000
    ds = synthetic(n_vehicles=n, duration=2.0, n_t=21)
    from matplotlib.figure import Figure

    fig = paper._trajectories_3d(Figure, ds)
    (ax,) = fig.axes
    assert len(ax.lines) == 2 * paper.MAX_TRAJECTORIES  # actual and desired of each drawn vehicle
    assert f"{paper.MAX_TRAJECTORIES} of {n} vehicles drawn" in ax.get_title()
    written = write_paper_figures(ds, tmp_path)
    check_pngs(tmp_path, written, FIGURE_FILES)


def test_small_fleet_title_has_no_cap_note():
    from matplotlib.figure import Figure

    (ax,) = paper._trajectories_3d(Figure, synthetic()).axes
    assert len(ax.lines) == 6 and "drawn" not in ax.get_title()


def test_bad_arguments_are_parameter_errors(tmp_path):
    ds = synthetic()
    with pytest.raises(ParameterError, match="vehicle 7"):
        write_paper_figures(ds, tmp_path, vehicle=7)
    with pytest.raises(ParameterError, match="vehicle 9"):
        write_paper_figures(ds, tmp_path, pair_a=(0, 9))
    with pytest.raises(ParameterError, match="two different vehicles"):
        write_paper_figures(ds, tmp_path, pair_b=(1, 1))
    with pytest.raises(ParameterError, match="no samples"):
        write_paper_figures(ds.isel(time=slice(0, 0)), tmp_path)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("order", [1, -1])  # reversed: a symlog panel (Fig 10) is reused for linear ones
@pytest.mark.slow
def test_a_reused_figure_draws_the_same_pixels_as_a_new_one(tmp_path, order):
    from matplotlib.figure import Figure

    figures = paper._figure_specs(synthetic(), None, None, None)[1:][::order]  # the time-series figures
    (tmp_path / "new").mkdir()
    (tmp_path / "reused").mkdir()
    paper._render(Figure, figures, tmp_path / "new", reuse=False)
    paper._render(Figure, figures, tmp_path / "reused", reuse=True)
    for name, _, _ in figures:
        new = matplotlib.image.imread(tmp_path / "new" / name)
        reused = matplotlib.image.imread(tmp_path / "reused" / name)
        assert np.array_equal(new, reused), name


@pytest.mark.slow
def test_tick_labels_too_wide_for_the_margins_get_constrained_layout(tmp_path):
    from matplotlib.figure import Figure

    wide = synthetic()
    for var in ("eta", "eta_ref"):
        wide[var].values[..., 0] = 123456.789 + 1e-4 * wide[var].values[..., 0]  # labels like 123456.7898
    for ds, fits in ((synthetic(), True), (wide, False)):
        _, _, payload = paper._figure_specs(ds, None, None, None)[1]  # Fig 6
        fig = paper._series_figure(paper._Sheets(Figure, reuse=False), *payload)
        paper._pixels(fig)
        assert paper._labels_fit(fig) is fits
    fig = paper._series_figure(paper._Sheets(Figure, reuse=False, constrained=True), *payload)
    paper._pixels(fig)
    assert paper._labels_fit(fig)
    check_pngs(tmp_path, write_paper_figures(wide, tmp_path), FIGURE_FILES)


def column_extremes(x, y, n_bins):
    column = np.minimum(((x - x[0]) * (n_bins / (x[-1] - x[0]))).astype(int), n_bins - 1)
    return {c: (np.nanmin(y[column == c]), np.nanmax(y[column == c])) for c in np.unique(column)}


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(min_value=50, max_value=5000),
    n_bins=st.integers(min_value=1, max_value=300),
    seed=st.integers(min_value=0, max_value=2**31),
    spikes=st.integers(min_value=0, max_value=10),
)
def test_envelope_keeps_every_columns_min_and_max(n, n_bins, seed, spikes):
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(0.0, 100.0, n))
    y = np.cumsum(rng.normal(0.0, 1.0, n))
    y[rng.integers(0, n, spikes)] += rng.choice([-1e3, 1e3], spikes)  # one-sample spikes
    keep = envelope_indices(x, y, n_bins)
    assert np.all(np.diff(keep) > 0) and keep[0] == 0 and keep[-1] == n - 1
    assert keep.size <= max(4 * n_bins, n)
    if n > 4 * n_bins:
        assert keep.size <= 4 * n_bins
    full = column_extremes(x, y, n_bins)
    # the kept samples' columns, on the full series' grid (x[0] and x[-1] are kept, so it is the same)
    assert column_extremes(x[keep], y[keep], n_bins) == full


def test_envelope_keeps_nans_and_leaves_short_series_alone():
    x = np.linspace(0.0, 1.0, 1000)
    y = np.sin(20 * x)
    y[500:510] = np.nan
    keep = envelope_indices(x, y, 50)
    assert keep.size < 300 and set(range(500, 510)) <= set(keep.tolist())
    assert np.array_equal(envelope_indices(x[:200], y[:200], 50), np.arange(200))
    assert np.array_equal(envelope_indices(x[::-1], y, 10), np.arange(1000))  # not sorted: all kept


def test_overlay_with_runs_without_edges(tmp_path):
    runs = [synthetic(), synthetic(n_vehicles=1, pairs=None), synthetic(pairs=[])]
    path = write_overlay(runs, ["chain", "single", "no-edges"], tmp_path / "compare.png")
    assert path == tmp_path / "compare.png" and matplotlib.image.imread(path).shape[:2] == (605, 1430)
    path = write_overlay(runs[1:], ["single", "no-edges"], tmp_path / "none.png")
    assert matplotlib.image.imread(path).shape[:2] == (605, 1430)
