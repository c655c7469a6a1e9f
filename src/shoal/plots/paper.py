"""The paper's Figs 5-13 (Subudhi & Sahu, ACODS-2012) drawn from a Shoal Result.

:func:`write_paper_figures` writes one PNG per figure:

=============================  ==========================================================================
file                           what it shows (units)
=============================  ==========================================================================
fig05_trajectories_3d.png      3-D paths of all vehicles, actual solid, desired (``eta_ref``) dashed;
                               x, y, z in m, z axis NED (down positive) drawn inverted, deeper is lower
fig06_position_heading.png     one vehicle: reference vs actual x, y, z (m) and heading psi (deg)
fig07_velocities.png           one vehicle: reference vs actual u, v, w (m/s) and yaw rate r (rad/s)
fig08_position_errors.png      one vehicle: x - x_ref, y - y_ref, z - z_ref (m), psi - psi_ref (deg),
                               the heading error wrapped to [-180, 180) deg
fig09_velocity_errors.png      one vehicle: u - u_ref, v - v_ref, w - w_ref (m/s), r - r_ref (rad/s)
fig10_forces.png               one vehicle: commanded X, Y, Z (N) and yaw moment N (N m)
fig11_distance_12.png          distance between the vehicles of ``pair_a`` (m), actual and desired
fig12_distance_23.png          the same for ``pair_b``
fig13_distance_error.png       d(pair_a) - d(pair_b) (m) with the zero line (and the desired difference
                               where that is not zero)
=============================  ==========================================================================

Distances are Euclidean over the position x, y, z only; the desired one is the formation
geometry's (:func:`shoal.metrics.distances`).
"Reference" velocities are the Result's ``nu_ref`` (the reference trajectory's body velocity).

The time-series figures (6-13) have two columns: the first :data:`TRANSIENT_S` seconds on the left,
where the fast (about 1-5 s) transient happens, and the rest of the run on the right, each with its own
y range so the steady state is readable too. A run no longer than :data:`TRANSIENT_S` gets one column.
The forces start near 1e6 N, so the transient panels of Fig 10 use a symmetric-log y axis (linear
within +-1 N).

matplotlib is imported lazily and used through :class:`matplotlib.figure.Figure` only (Agg canvas, no
pyplot state). Each PNG is written atomically (temporary file in the same folder, then renamed).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shoal.errors import ParameterError
from shoal.sim.result import write_atomic

__all__ = ["write_paper_figures"]

#: Seconds shown in the transient (left) column of the time-series figures.
TRANSIENT_S = 10.0
#: Resolution of the written PNGs.
DPI = 120
#: Linear range (N, N m) of the symmetric-log axis of the force panels.
FORCE_LINTHRESH = 1.0

_ROW_HEIGHT = 2.1  # inches per subplot row
_WIDTH = 11.0
_DESIRED = {"linestyle": "--", "linewidth": 1.6, "color": "tab:orange"}
_ACTUAL = {"linestyle": "-", "linewidth": 1.2, "color": "tab:blue"}
_ZERO = {"linestyle": "--", "linewidth": 1.0, "color": "0.4"}
_NU_UNITS = (("u", "m/s"), ("v", "m/s"), ("w", "m/s"), ("r", "rad/s"))


@dataclass(frozen=True)
class _Curve:
    values: np.ndarray
    label: str
    style: dict


@dataclass(frozen=True)
class _Row:
    ylabel: str
    curves: tuple[_Curve, ...]
    symlog: bool = False


def write_paper_figures(ds, folder, *, vehicle=0, pair_a=(0, 1), pair_b=(1, 2)) -> list[Path]:
    """Draw the paper's Figs 5-13 from the Result ``ds`` into the existing ``folder`` as PNGs.

    - Fig 5: 3-D trajectories of all vehicles (actual solid, desired ``eta_ref`` dashed), m, z down.
    - Fig 6: reference vs actual x, y, z (m) and psi (deg) of ``vehicle`` over time (s).
    - Fig 7: reference (``nu_ref``) vs actual (``nu``) u, v, w (m/s) and r (rad/s) of ``vehicle``.
    - Fig 8: position errors (m) and heading error psi - psi_ref (deg, wrapped to [-180, 180)).
    - Fig 9: velocity errors u, v, w (m/s) and r (rad/s) against ``nu_ref``.
    - Fig 10: commanded forces X, Y, Z (N) and yaw moment N (N m) from ``tau``.
    - Fig 11 / 12: distance (m) between the vehicles of ``pair_a`` / ``pair_b``, desired dashed.
    - Fig 13: d(pair_a) - d(pair_b) (m) with the zero line (and the desired difference if not zero).

    ``vehicle`` and the pairs are values of the ``vehicle`` coordinate. Returns the written paths in
    figure order. Raises :class:`~shoal.errors.ParameterError` for an unknown vehicle or a pair of one
    vehicle with itself.
    """
    from matplotlib.figure import Figure  # lazy: plotting is optional for the rest of Shoal

    folder = Path(folder)
    known = [int(v) for v in ds["vehicle"].values]
    for v in (vehicle, *pair_a, *pair_b):
        if int(v) not in known:
            raise ParameterError(f"vehicle {v} is not in the Result (vehicles: {known})")
    for pair in (pair_a, pair_b):
        if len(pair) != 2 or int(pair[0]) == int(pair[1]):
            raise ParameterError(f"a distance needs two different vehicles, got {tuple(pair)}")

    time = np.asarray(ds["time"].values, dtype=float)
    name = _name(ds, vehicle)
    eta, eta_ref = _dofs(ds, "eta", vehicle), _dofs(ds, "eta_ref", vehicle)
    nu, nu_ref = _dofs(ds, "nu", vehicle), _dofs(ds, "nu_ref", vehicle)
    tau = _dofs(ds, "tau", vehicle)
    (a1, a2), (b1, b2) = ((_name(ds, p[0]), _name(ds, p[1])) for p in (pair_a, pair_b))
    label_a, label_b = f"d({a1}-{a2})", f"d({b1}-{b2})"
    d_a, d_a_ref = _distance(ds, pair_a)
    d_b, d_b_ref = _distance(ds, pair_b)

    deg = np.degrees
    psi_err = deg(_wrap(eta["psi"] - eta_ref["psi"]))
    series = {
        "fig06_position_heading.png": (
            f"Fig. 6 - {name}: reference vs actual position and heading",
            [
                _compare("x (m)", eta_ref["x"], eta["x"], "x"),
                _compare("y (m)", eta_ref["y"], eta["y"], "y"),
                _compare("z (m, down)", eta_ref["z"], eta["z"], "z"),
                _compare("psi (deg)", deg(eta_ref["psi"]), deg(eta["psi"]), "psi"),
            ],
        ),
        "fig07_velocities.png": (
            f"Fig. 7 - {name}: reference vs actual body velocities",
            [_compare(f"{d} ({u})", nu_ref[d], nu[d], d) for d, u in _NU_UNITS],
        ),
        "fig08_position_errors.png": (
            f"Fig. 8 - {name}: position and heading errors",
            [_error(f"{d} - {d}_ref (m)", eta[d] - eta_ref[d]) for d in "xyz"]
            + [_error("psi - psi_ref (deg)", psi_err)],
        ),
        "fig09_velocity_errors.png": (
            f"Fig. 9 - {name}: velocity errors",
            [_error(f"{d} - {d}_ref ({u})", nu[d] - nu_ref[d]) for d, u in _NU_UNITS],
        ),
        "fig10_forces.png": (
            f"Fig. 10 - {name}: commanded forces and yaw moment",
            [
                _Row(f"{f} ({u})", (_Curve(tau[d], f"{f} (commanded)", _ACTUAL),), symlog=True)
                for d, f, u in (("u", "X", "N"), ("v", "Y", "N"), ("w", "Z", "N"), ("r", "N", "N m"))
            ],
        ),
        "fig11_distance_12.png": (
            f"Fig. 11 - distance between {a1} and {a2}",
            [_compare(f"{label_a} (m)", d_a_ref, d_a, label_a)],
        ),
        "fig12_distance_23.png": (
            f"Fig. 12 - distance between {b1} and {b2}",
            [_compare(f"{label_b} (m)", d_b_ref, d_b, label_b)],
        ),
        "fig13_distance_error.png": (
            f"Fig. 13 - error of distance between the pairs, {label_a} - {label_b}",
            [_distance_error(f"{label_a} - {label_b} (m)", d_a - d_b, d_a_ref - d_b_ref)],
        ),
    }

    written = [_save(_trajectories_3d(Figure, ds), folder / "fig05_trajectories_3d.png")]
    for filename, (title, rows) in series.items():
        written.append(_save(_series_figure(Figure, time, rows, title), folder / filename))
    return written


def _name(ds, vehicle) -> str:
    return str(ds["vehicle_name"].sel(vehicle=vehicle).item())


def _dofs(ds, var, vehicle) -> dict[str, np.ndarray]:
    """``{dof: time series}`` of variable ``var`` for one vehicle."""
    da = ds[var].sel(vehicle=vehicle)
    dof_dim = next(d for d in da.dims if d != "time")
    return {str(d): np.asarray(da.sel({dof_dim: d}).values, dtype=float) for d in da[dof_dim].values}


def _positions(ds, var, vehicle) -> np.ndarray:
    """(T, 3) x, y, z of ``var`` (``eta`` or ``eta_ref``) for one vehicle, m."""
    return np.asarray(ds[var].sel(vehicle=vehicle, eta_dof=["x", "y", "z"]).values, dtype=float)


def _distance(ds, pair) -> tuple[np.ndarray, np.ndarray]:
    """Actual and desired distance (m) of ``pair`` (:func:`shoal.metrics.distances`)."""
    from shoal.metrics import distances

    actual, desired = distances(ds, [(int(pair[0]), int(pair[1]))])
    return actual[:, 0], desired[:, 0]


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap angles (rad) to [-pi, pi)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _compare(ylabel: str, desired: np.ndarray, actual: np.ndarray, symbol: str) -> _Row:
    """A row with the actual (solid) and the desired (dashed, drawn on top) value of one quantity."""
    return _Row(ylabel, (_Curve(actual, f"{symbol} actual", _ACTUAL), _Curve(desired, f"{symbol} desired", _DESIRED)))


def _error(ylabel: str, error: np.ndarray) -> _Row:
    """A row with an error (solid) and the zero line (dashed)."""
    return _Row(ylabel, (_Curve(np.zeros_like(error), "zero", _ZERO), _Curve(error, "error", _ACTUAL)))


def _distance_error(ylabel: str, error: np.ndarray, desired: np.ndarray) -> _Row:
    """Fig 13's row: the error with the zero line, plus the desired difference where that is not zero
    (pairs that are not equally spaced in ``eta_ref``)."""
    row = _error(ylabel, error)
    if np.max(np.abs(desired), initial=0.0) > 1e-9:
        row = _Row(ylabel, row.curves + (_Curve(desired, "desired", _DESIRED),))
    return row


def _windows(time: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """(column title, time mask) for the transient and the steady-state columns."""
    t0, t1 = float(time[0]), float(time[-1])
    if t1 - t0 <= TRANSIENT_S:
        return [(f"whole run, {t0:g}-{t1:g} s", np.ones_like(time, dtype=bool))]
    split = t0 + TRANSIENT_S
    return [
        (f"transient, {t0:g}-{split:g} s", time <= split),
        (f"steady state, {split:g}-{t1:g} s", time >= split),
    ]


def _series_figure(Figure, time: np.ndarray, rows: list[_Row], title: str):
    """Stacked time-series rows, one column per time window, legends in the first column."""
    windows = _windows(time)
    fig = Figure(figsize=(_WIDTH, 1.2 + _ROW_HEIGHT * max(len(rows), 1.6)), dpi=DPI, layout="constrained")
    axes = fig.subplots(len(rows), len(windows), squeeze=False)
    fig.suptitle(title, fontsize=13)
    for i, row in enumerate(rows):
        for j, (window_title, mask) in enumerate(windows):
            ax = axes[i, j]
            for curve in row.curves:
                ax.plot(time[mask], curve.values[mask], label=curve.label, **curve.style)
            ax.set_xlim(time[mask][0], time[mask][-1])
            ax.grid(True, alpha=0.3)
            if row.symlog and j == 0:
                _symlog_axis(ax, [c.values[mask] for c in row.curves])
            else:
                _plain_ticks(ax)
            if i == 0:
                scale = (", symlog y" if j == 0 else ", linear y") if any(r.symlog for r in rows) else ""
                ax.set_title(window_title + scale, fontsize=10)
            if i == len(rows) - 1:
                ax.set_xlabel("time (s)")
            if j == 0:
                ax.set_ylabel(row.ylabel)
                ax.legend(loc="best", fontsize=8)
    return fig


def _symlog_axis(ax, values: list[np.ndarray]) -> None:
    """Symmetric-log y axis (linear within +-:data:`FORCE_LINTHRESH`) with ticks at 0 and every decade or
    every second decade, so that at most about 7 labels show."""
    ax.set_yscale("symlog", linthresh=FORCE_LINTHRESH)
    data = np.concatenate([np.ravel(v) for v in values])
    lo, hi = float(np.min(data, initial=0.0)), float(np.max(data, initial=0.0))
    top = int(np.ceil(np.log10(max(abs(lo), abs(hi), 10.0 * FORCE_LINTHRESH) / FORCE_LINTHRESH)))
    step = 1 if top <= 4 else 2
    decades = FORCE_LINTHRESH * 10.0 ** np.arange(step, top + 1, step)  # +-linthresh would crowd 0
    ticks = [-d for d in decades[::-1] if -d >= lo * 10.0] + [0.0] + [d for d in decades if d <= hi * 10.0]
    ax.set_yticks(ticks)
    ax.minorticks_off()


def _plain_ticks(ax) -> None:
    """Absolute tick values (no offset) and a y range of at least 1e-3 around near-constant data."""
    ax.ticklabel_format(axis="y", useOffset=False)
    lo, hi = ax.get_ylim()
    if hi - lo < 1e-3:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - 5e-4, mid + 5e-4)


def _trajectories_3d(Figure, ds):
    """Fig 5: actual (solid) and desired (dashed) 3-D paths of every vehicle, start marked."""
    fig = Figure(figsize=(9.0, 7.5), dpi=DPI, layout="constrained")
    ax = fig.add_subplot(projection="3d")
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
    per_vehicle = ds.sizes["vehicle"] <= len(colors)  # a legend entry per vehicle only for small fleets
    for k, v in enumerate(ds["vehicle"].values):
        color = colors[k % len(colors)] if per_vehicle else "tab:blue"
        name = f"{_name(ds, v)} " if per_vehicle else ""
        show = per_vehicle or k == 0
        actual, desired = _positions(ds, "eta", v), _positions(ds, "eta_ref", v)
        ax.plot(*actual.T, "-", linewidth=2.4, color=color, alpha=0.45, label=f"{name}actual" if show else None)
        ax.plot(
            *desired.T,
            "--",
            linewidth=1.0,
            color="tab:orange" if not per_vehicle else color,
            label=f"{name}desired" if show else None,
        )
        ax.scatter(*actual[0], color=color, marker="o", s=25, label=f"{name}start" if show else None)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m, down)")
    ax.invert_zaxis()
    ax.set_box_aspect((1.0, 1.0, 0.45))
    ax.legend(loc="upper left", fontsize=8, ncols=3)
    ax.set_title("Fig. 5 - 3-D trajectories: actual (solid) and desired (dashed) paths", fontsize=13)
    return fig


def _save(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically (``.<name>.part``, then rename) and free it.

    A failure removes the temporary file and leaves whatever was at ``path`` untouched.
    """
    try:
        write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI))
    finally:
        fig.clear()
    return path
