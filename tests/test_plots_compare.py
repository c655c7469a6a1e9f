"""The figures of ``shoal compare``: what each draws, from Results whose signals are known."""

from __future__ import annotations

import numpy as np
import pytest

from shoal.plots import compare as plots
from shoal.sim.result import make_dataset
from shoal.sim.system import plant_variables
from shoal.variables import Constant, Variable

PARAMS = ("m11", "d11", "m22")
TRUE = np.array([100.0, 200.0, 50.0])


def _result(duration=300.0, *, scale=1.0, estimates=None, gamma=(1.0, 1.0, 0.0), bounds=None):
    """Two vehicles at rest on their references except vehicle 1, displaced 2 exp(-t/50) m along y;
    delivered tau = scale * (3, 4, 0 | 0, 0, t / 100) on vehicle 0 and twice that on vehicle 1.
    ``estimates``: ``(T, 2, 3)`` alpha_hat, or a function of t for the (T, 2, 3) array."""
    t = np.linspace(0.0, duration, 301)
    n_t = t.size
    eta = np.zeros((n_t, 2, 6))
    eta[:, 1, 1] = 2.0 * np.exp(-t / 50.0)
    tau = np.zeros((n_t, 2, 6))
    tau[:, :, 0], tau[:, :, 1], tau[:, :, 5] = 3.0 * scale, 4.0 * scale, scale * t[:, None] / 100.0
    tau[:, 1] *= 2.0
    values = {"eta": eta, "nu": 0 * eta, "control_effort": np.zeros((n_t, 2)), "eta_ref": 0 * eta,
              "nu_ref": 0 * eta, "tau": tau}
    variables, constants = dict(plant_variables()), {}
    if estimates is not None:
        coords = {"param": (PARAMS, ("kg", "kg/m", "kg"))}
        values["alpha_hat"] = estimates(t) if callable(estimates) else estimates
        variables["alpha_hat"] = Variable("kg", "estimates", ("param",), coords)
        constants["alpha_true"] = Constant(np.tile(TRUE, (2, 1)), "kg", "true", ("vehicle", "param"), coords)
        constants["gamma"] = Constant(np.asarray(gamma), "1", "diag Gamma", ("param",), coords)
        if bounds is not None:
            constants["projection_lower"] = Constant(np.asarray(bounds[0]), "kg", "lo", ("param",), coords)
            constants["projection_upper"] = Constant(np.asarray(bounds[1]), "kg", "hi", ("param",), coords)
    return make_dataset(t, values, variables, names=["a", "b"], attrs={}, constants=constants)


def _converging(t):
    """alpha_hat = TRUE (1 + exp(-t/20) / 2) for both vehicles, vehicle 1 slightly above."""
    out = TRUE * (1.0 + 0.5 * np.exp(-t / 20.0))[:, None, None] * np.ones((1, 2, 1))
    out[:, 1] *= 1.01
    return out


def _by_gid(fig):
    return {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}


def test_traces_draw_each_runs_fleet_maxima():
    runs = [_result(), _result(scale=10.0)]
    fig = plots.traces_figure(runs, ["one", "ten"])
    lines = _by_gid(fig)
    t = runs[0]["time"].values
    for label, scale in (("one", 1.0), ("ten", 10.0)):
        # largest over the fleet: vehicle 1 (error 2 e^(-t/50) > 0, force 2 * 5 * scale, moment 2 t / 100 * scale)
        np.testing.assert_allclose(lines[f"error:{label}"].get_ydata(), np.maximum(2 * np.exp(-t / 50), 1e-6), rtol=1e-12)
        np.testing.assert_allclose(lines[f"force:{label}"].get_ydata(), 10.0 * scale, rtol=1e-12)
        np.testing.assert_allclose(
            lines[f"moment:{label}"].get_ydata(), np.maximum(2 * scale * t / 100.0, plots.TRACE_FLOOR), rtol=1e-12
        )
        # the left column holds the first 100 s only
        assert lines[f"transient:error:{label}"].get_xdata().max() <= plots.TRANSIENT_S
    assert len(fig.axes) == 6
    assert all(len(ax.get_lines()) == 2 and ax.get_yscale() == "log" for ax in fig.axes)
    short = plots.traces_figure([_result(duration=150.0)], ["short"])  # not over 2 x 100 s: one column
    assert len(short.axes) == 3 and not any(g.startswith("transient:") for g in _by_gid(short))


def test_estimates_panel_per_parameter_with_truth_and_bounds():
    lo, hi = TRUE / 4, TRUE * 4
    runs = [
        _result(estimates=_converging),
        _result(estimates=_converging, bounds=(lo, hi)),
        _result(),  # no estimates (a PD run): left out of this figure
    ]
    fig = plots.estimates_figure(runs, ["plain", "projected", "pd"])
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == len(PARAMS)
    for j, ax in enumerate(panels):
        gids = [ln.get_gid() for ln in ax.get_lines()]
        assert sorted(g for g in gids if g.startswith("estimate:")) == [
            "estimate:plain:0", "estimate:plain:1", "estimate:projected:0", "estimate:projected:1"
        ]
        true_lines = [ln for ln in ax.get_lines() if ln.get_gid() == "true"]
        assert len(true_lines) == 1 and np.all(true_lines[0].get_ydata() == TRUE[j])  # one value, both runs
        assert true_lines[0].get_linestyle() == "--"
        bounds = {ln.get_gid(): ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_gid()[:6] in ("lower:", "upper:")}
        assert bounds == {"lower:projected": lo[j], "upper:projected": hi[j]}
        est = {ln.get_gid(): ln.get_ydata() for ln in ax.get_lines()}
        np.testing.assert_allclose(est["estimate:projected:1"], runs[1]["alpha_hat"].values[:, 1, j], rtol=0)
        assert ax.get_title().startswith(PARAMS[j]) and ("frozen" in ax.get_title()) == (j == 2)  # Gamma_3 = 0
        assert not [t for t in ax.texts if t.get_gid() == "off-scale"]  # all within the reference range
    assert plots.estimates_figure([_result()], ["pd"]) is None


def test_an_estimate_burst_is_noted_and_the_axis_stays_near_the_truth():
    def burst(t):
        out = _converging(t)
        out[:, 0, 1] = 200.0 + 9.0e5 * (t > 10)  # d11 of vehicle 0 jumps to 9.0e5 (true 200)
        return out

    fig = plots.estimates_figure([_result(estimates=burst)], ["plain"])
    ax = next(a for a in fig.axes if a.get_title().startswith("d11"))
    # reference range [0, 2 x 200] = [0, 400]; the axis reaches half its width beyond, to 600, plus a 5 % pad
    assert ax.get_ylim() == pytest.approx((-30.0, 630.0), rel=1e-12)
    (note,) = [t for t in ax.texts if t.get_gid() == "off-scale"]
    assert "plain spans 200 to 9e+05" in note.get_text()
    m11 = next(a for a in fig.axes if a.get_title().startswith("m11"))
    assert not [t for t in m11.texts if t.get_gid() == "off-scale"]


def test_the_comparison_files_written(tmp_path):
    """``shoal compare``'s writer: every file of COMPARE_FILES, the estimates only where a run has them."""
    from shoal import compare
    from shoal.cli import COMPARE_FILES, _write_comparison

    rows = compare.table_rows(["x", "y"], [{}, {}])
    runs = [_result(estimates=_converging), _result()]
    (tmp_path / "with").mkdir()
    written = _write_comparison(tmp_path / "with", rows, runs, ["x", "y"])
    assert written == list(COMPARE_FILES)
    assert all((tmp_path / "with" / name).stat().st_size > 0 for name in written)
    (tmp_path / "without").mkdir()
    written = _write_comparison(tmp_path / "without", rows, runs[1:], ["y"])
    assert "compare_estimates.png" not in written and "compare_traces.png" in written
    assert sorted(p.name for p in (tmp_path / "without").iterdir()) == sorted(written)  # nothing else, no temporaries
