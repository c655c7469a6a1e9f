"""The paper's Figs 5-13 (Subudhi & Sahu, ACODS-2012) drawn from a Shoal Result.

:func:`write_paper_figures` writes one PNG per figure:

=============================  ==========================================================================
file                           what it shows (units)
=============================  ==========================================================================
fig05_trajectories_3d.png      3-D paths of the vehicles, actual solid, desired (``eta_ref``) dashed;
                               x, y, z in m, z axis NED (down positive) drawn inverted, deeper is lower
fig06_position_heading.png     one vehicle: reference vs actual x, y, z (m) and the angles (deg): heading
                               psi for the paper's 4-DOF model, roll phi, pitch theta and psi for a 6-DOF one
fig07_velocities.png           one vehicle: reference vs actual u, v, w (m/s) and the angular rates
                               (rad/s): yaw rate r, or p, q, r
fig08_position_errors.png      one vehicle: x - x_ref, y - y_ref, z - z_ref (m) and the angle errors (deg),
                               psi - psi_ref (and phi, theta) wrapped to [-180, 180) deg
fig09_velocity_errors.png      one vehicle: u - u_ref, v - v_ref, w - w_ref (m/s), r - r_ref (and p, q)
                               (rad/s)
fig10_forces.png               one vehicle: commanded X, Y, Z (N) and the moments (N m): yaw moment N, or
                               K, M, N; with actuators that limit or lag the demand, the delivered force
                               (solid), the demand (``tau_cmd``, dashed) and the limits (dotted)
fig11_distance_12.png          distance between the vehicles of ``pair_a`` (m), actual and desired
fig12_distance_23.png          the same for ``pair_b``
fig13_distance_error.png       d(pair_a) - d(pair_b) (m) with the zero line (and the desired difference
                               where that is not zero)
=============================  ==========================================================================

Figs 6-10 have one row per degree of freedom the vehicle model moves (its ``active_dofs``, in the 6-DOF
order; :func:`shoal.plots.common.active_dofs` reads the model from the scenario the Result carries, and a
Result without one gets the DOFs whose values are not all zero): the paper's model x, y, z, psi / u, v, w,
r (the paper's layout, four rows), the REMUS 100 and the BlueROV2 Heavy all six (six rows).

Which figures a Result gets:

- Figs 5-10 always (one vehicle included).
- The pairs default to the formation's edges (:func:`shoal.metrics.edge_pairs`): ``pair_a`` is the first
  edge and ``pair_b`` the first edge other than ``pair_a``. Fig 11 needs ``pair_a``; Figs 12 and 13 need a
  ``pair_b`` different from ``pair_a``. So one vehicle, or a formation without edges, gets no distance
  figure, and a formation with one edge gets Fig 11 only.
- Fig 5 draws at most :data:`MAX_TRAJECTORIES` vehicles; a larger fleet is drawn through that many
  vehicles evenly spaced in index order, and the figure's title says how many of how many.

Distances are Euclidean over the position x, y, z only; the desired one is the formation
geometry's (:func:`shoal.metrics.distances`).
"Reference" velocities are the Result's ``nu_ref`` (the reference trajectory's body velocity).

The time-series figures (6-13) have two columns: the first :data:`TRANSIENT_S` seconds on the left,
where the fast (about 1-5 s) transient happens, and the rest of the run on the right, each with its own
y range so the steady state is readable too. A run no longer than :data:`TRANSIENT_S` gets one column.
The forces start near 1e6 N, so the transient panels of Fig 10 use a symmetric-log y axis (linear
within +-1 N).

A series with more samples than its panel has pixel columns is drawn through its envelope: in each
half-pixel column the first, last, smallest and largest sample, in time order (:func:`envelope_indices`).
Every column keeps its exact minimum and maximum, so spikes stay visible and the drawn line covers the
same pixels; only the count of points handed to the renderer drops.

matplotlib is imported lazily and used through :class:`matplotlib.figure.Figure` only (Agg canvas, no
pyplot state). The panels are placed at fixed margins (no layout engine; a figure whose y tick labels are
too wide for them is drawn again with constrained layout), and time-series figures of the
same shape are drawn on one reused Figure, cleared between figures (the pixels are the same as on a new
one); the PNGs are encoded and written on a background thread while the next figure is drawn. Each PNG is
written atomically (temporary file in the same folder, then renamed).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shoal.errors import ParameterError
from shoal.plots.common import active_dofs, write_png
from shoal.plots.common import pixels as _pixels  # a Figure's RGBA pixels, drawn on an Agg canvas

__all__ = ["FIGURE_FILES", "envelope_indices", "start_paper_figures", "write_paper_figures"]

#: Seconds shown in the transient (left) column of the time-series figures.
TRANSIENT_S = 10.0
#: Resolution of the written PNGs.
DPI = 120
#: Linear range (N, N m) of the symmetric-log axis of the force panels.
FORCE_LINTHRESH = 1.0
#: Most vehicles whose paths Fig 5 draws (larger fleets: this many, evenly spaced in index order).
MAX_TRAJECTORIES = 50
#: zlib level of the PNGs: 1 is the fastest; every level gives the same pixels.
PNG_COMPRESS_LEVEL = 1
#: Bins per pixel column of the envelope decimation (2: half-pixel columns).
ENVELOPE_BINS_PER_PIXEL = 2
# Switches of the speed-ups, for benchmarks/bench_figures.py and the tests: time-series figures of one
# shape drawn on one reused Figure, and PNGs encoded on a background thread.
_REUSE_FIGURES = True
_BACKGROUND_PNG = True

#: Every file :func:`write_paper_figures` can write, in figure order.
FIGURE_FILES = (
    "fig05_trajectories_3d.png",
    "fig06_position_heading.png",
    "fig07_velocities.png",
    "fig08_position_errors.png",
    "fig09_velocity_errors.png",
    "fig10_forces.png",
    "fig11_distance_12.png",
    "fig12_distance_23.png",
    "fig13_distance_error.png",
)

_ROW_HEIGHT = 2.1  # inches per subplot row
_WIDTH = 11.0
# Fixed margins of the time-series figures, inches: room for the suptitle and column titles (top), the
# x label (bottom), y label and tick labels of up to about 9 characters (left, and between the columns).
_LEFT, _RIGHT, _TOP, _BOTTOM = 0.85, 0.23, 0.56, 0.48
_SUPTITLE_TOP = 0.05  # inches from the top edge to the top of the suptitle
_COLUMN_GAP, _ROW_GAP = 0.95, 0.32
_DESIRED = {"linestyle": "--", "linewidth": 1.6, "color": "tab:orange"}
_ACTUAL = {"linestyle": "-", "linewidth": 1.2, "color": "tab:blue"}
_ZERO = {"linestyle": "--", "linewidth": 1.0, "color": "0.4"}
_LIMIT = {"linestyle": ":", "linewidth": 1.2, "color": "tab:red"}
#: Symbols of the body forces and moments, in the 6-DOF layout (the force of ``NU_DOFS[i]``).
_FORCES = ("X", "Y", "Z", "K", "M", "N")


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
    ylim: tuple[float, float] | None = None  # of the linear (steady-state) panels only


def write_paper_figures(ds, folder, *, vehicle=None, pair_a=None, pair_b=None) -> list[Path]:
    """Draw the paper's Figs 5-13 from the Result ``ds`` into the existing ``folder`` as PNGs.

    - Fig 5: 3-D trajectories (actual solid, desired ``eta_ref`` dashed), m, z down; at most
      :data:`MAX_TRAJECTORIES` vehicles.
    - Fig 6: reference vs actual x, y, z (m) and psi (deg) of ``vehicle`` over time (s).
    - Fig 7: reference (``nu_ref``) vs actual (``nu``) u, v, w (m/s) and r (rad/s) of ``vehicle``.
    - Fig 8: position errors (m) and heading error psi - psi_ref (deg, wrapped to [-180, 180)).
    - Fig 9: velocity errors u, v, w (m/s) and r (rad/s) against ``nu_ref``.
    - Fig 10: commanded forces X, Y, Z (N) and yaw moment N (N m) from ``tau``.
    - Figs 6-10 add roll and pitch (phi, theta / p, q / K, M) for a model that moves them (see the
      module docstring).
    - Fig 11 / 12: distance (m) between the vehicles of ``pair_a`` / ``pair_b``, desired dashed.
    - Fig 13: d(pair_a) - d(pair_b) (m) with the zero line (and the desired difference if not zero).

    ``vehicle`` (default: the first) and the pairs are values of the ``vehicle`` coordinate. A pair not
    given is taken from the formation's edges (see the module docstring); Figs 11-13 are skipped where
    there is no pair to draw, and Figs 12-13 where ``pair_b`` is missing or the same pair as ``pair_a``.
    A Result with a ``current`` (a run in a current) also gets ``current_field.png``, the field seen from
    above with the tracks (:func:`shoal.plots.currents.write_current_figure`), and one with thrusters
    ``thruster_usage.png`` (:func:`shoal.plots.thrusters.write_thruster_usage`: ``vehicle`` where given,
    else every vehicle of a small fleet or the most saturated of a larger one), written last.
    Returns the paths written, in figure order (their names are among :data:`FIGURE_FILES`,
    ``current_field.png`` and ``thruster_usage.png``); nothing else
    in ``folder`` is touched. Raises :class:`~shoal.errors.ParameterError` for a Result without vehicles
    or samples, an unknown vehicle, or a pair of one vehicle with itself.
    """
    return start_paper_figures(ds, folder, vehicle=vehicle, pair_a=pair_a, pair_b=pair_b)()


def start_paper_figures(ds, folder, *, vehicle=None, pair_a=None, pair_b=None, worker=None):
    """:func:`write_paper_figures` in two steps: returns ``finish()``, which draws and returns the paths.

    With a :class:`shoal.plots.worker.FigureWorker`, the second half of the figures (by count; all of them
    time-series figures) is handed to it now, so the caller can do other work (write the NetCDF) while it
    draws; ``finish()`` draws the first half here, then waits for the worker, and draws the worker's share
    itself if the worker failed. The files, their pixels and the returned list are the same either way.
    Errors in the arguments (:class:`~shoal.errors.ParameterError`) are raised here, before anything is
    drawn.
    """
    figures = _figure_specs(ds, vehicle, pair_a, pair_b)
    folder = Path(folder)
    split = len(figures)
    if worker is not None and len(figures) > 1:
        split = max(1, len(figures) // 2)
        if any(kind != "series" for _, kind, _ in figures[split:]) or not worker.submit(
            figures[split:], folder, reuse=_REUSE_FIGURES
        ):
            split = len(figures)

    def finish() -> list[Path]:
        from matplotlib.figure import Figure  # lazy: plotting is optional for the rest of Shoal

        written = _render(Figure, figures[:split], folder, reuse=_REUSE_FIGURES)
        if split < len(figures):
            theirs = worker.result()
            expected = [folder / name for name, _, _ in figures[split:]]
            if theirs != expected:  # the worker failed: draw its share here
                theirs = _render(Figure, figures[split:], folder, reuse=_REUSE_FIGURES)
            written += theirs
        return written + _extra_figures(ds, folder, vehicle)

    return finish


def _extra_figures(ds, folder: Path, vehicle) -> list[Path]:
    """The figures beyond the paper's that some Results get (a current field, thruster usage)."""
    written = []
    if "current" in ds:  # a run in a current: the field seen from above (shoal.plots.currents)
        from shoal.plots.currents import write_current_figure

        written.append(write_current_figure(ds, Path(folder)))
    if "thrust" in ds and "thrust_cmd" in ds:  # thrusters: thrust against command and limits
        from shoal.plots.thrusters import THRUSTER_FIGURE, write_thruster_usage

        written.append(write_thruster_usage(ds, Path(folder) / THRUSTER_FIGURE, vehicle))
    return written


def envelope_indices(x: np.ndarray, y: np.ndarray, n_bins: int) -> np.ndarray:
    """Indices (ascending) of the samples that keep the look of the line ``(x, y)`` drawn ``n_bins`` wide.

    ``[x[0], x[-1]]`` is cut into ``n_bins`` equal columns; from each one the first, last, smallest and
    largest sample are kept (NaN samples are all kept, so gaps stay gaps). The kept samples' minimum and
    maximum in every column are the column's own. ``x`` must be non-decreasing; otherwise, and when there
    are no more than ``4 * n_bins`` samples, every index is returned.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = x.shape[0]
    if n <= 4 * n_bins or not x[-1] > x[0] or np.any(np.diff(x) < 0):
        return np.arange(n)
    column = np.minimum(((x - x[0]) * (n_bins / (x[-1] - x[0]))).astype(np.int64), n_bins - 1)
    starts = np.flatnonzero(np.r_[True, column[1:] != column[:-1]])
    ends = np.r_[starts[1:], n] - 1
    lengths = ends - starts + 1
    segment = np.repeat(np.arange(starts.size), lengths)
    keep = np.zeros(n, dtype=bool)
    keep[starts] = keep[ends] = True
    nan = np.isnan(y)
    keep |= nan
    for reduce in (np.fmin, np.fmax):  # NaN-ignoring extremes of each column
        extreme = np.repeat(reduce.reduceat(y, starts), lengths)
        hit = np.flatnonzero(y == extreme)
        first = np.unique(segment[hit], return_index=True)[1]  # first hit of each column
        keep[hit[first]] = True
    return np.flatnonzero(keep)


# --- what to draw -----------------------------------------------------------------------------------


def _figure_specs(ds, vehicle, pair_a, pair_b) -> list[tuple[str, str, object]]:
    """``[(file name, kind, payload)]`` of every figure this Result gets, in figure order."""
    known = [int(v) for v in ds["vehicle"].values]
    if not known:
        raise ParameterError("the Result has no vehicles to draw")
    time = np.asarray(ds["time"].values, dtype=float)
    if time.size == 0:
        raise ParameterError("the Result has no samples to draw")
    vehicle = known[0] if vehicle is None else vehicle
    if int(vehicle) not in known:
        raise ParameterError(f"vehicle {vehicle} is not in the Result (vehicles: {known})")
    pair_a, pair_b = _choose_pairs(ds, known, pair_a, pair_b)

    name = _name(ds, vehicle)
    dofs = active_dofs(ds)
    eta, eta_ref = _dofs(ds, "eta", vehicle), _dofs(ds, "eta_ref", vehicle)
    nu, nu_ref = _dofs(ds, "nu", vehicle), _dofs(ds, "nu_ref", vehicle)
    tau = _dofs(ds, "tau", vehicle)
    poses, velocities = _eta_rows(dofs), _nu_rows(dofs)
    attitude = _attitude_words(dofs)
    series = {
        "fig06_position_heading.png": (
            f"Fig. 6 - {name}: reference vs actual {attitude}",
            [_compare(label, scale(eta_ref[d]), scale(eta[d]), d) for d, label, scale, _ in poses],
        ),
        "fig07_velocities.png": (
            f"Fig. 7 - {name}: reference vs actual body velocities",
            [_compare(f"{d} ({u})", nu_ref[d], nu[d], d) for d, u in velocities],
        ),
        "fig08_position_errors.png": (
            f"Fig. 8 - {name}: {attitude} errors",
            [_error(f"{d} - {d}_ref ({u})", error(eta[d], eta_ref[d])) for d, error, u in _eta_errors(dofs)],
        ),
        "fig09_velocity_errors.png": (
            f"Fig. 9 - {name}: velocity errors",
            [_error(f"{d} - {d}_ref ({u})", nu[d] - nu_ref[d]) for d, u in velocities],
        ),
        "fig10_forces.png": _force_figure(ds, vehicle, name, tau, dofs),
    }
    if pair_a is not None:
        a1, a2 = _name(ds, pair_a[0]), _name(ds, pair_a[1])
        label_a = f"d({a1}-{a2})"
        d_a, d_a_ref = _distance(ds, known, pair_a)
        series["fig11_distance_12.png"] = (
            f"Fig. 11 - distance between {a1} and {a2}",
            [_compare(f"{label_a} (m)", d_a_ref, d_a, label_a)],
        )
    if pair_a is not None and pair_b is not None:
        b1, b2 = _name(ds, pair_b[0]), _name(ds, pair_b[1])
        label_b = f"d({b1}-{b2})"
        d_b, d_b_ref = _distance(ds, known, pair_b)
        series["fig12_distance_23.png"] = (
            f"Fig. 12 - distance between {b1} and {b2}",
            [_compare(f"{label_b} (m)", d_b_ref, d_b, label_b)],
        )
        series["fig13_distance_error.png"] = (
            f"Fig. 13 - error of distance between the pairs, {label_a} - {label_b}",
            [_distance_error(f"{label_a} - {label_b} (m)", d_a - d_b, d_a_ref - d_b_ref)],
        )
    figures = [("fig05_trajectories_3d.png", "3d", ds)]
    figures += [(filename, "series", (time, rows, title)) for filename, (title, rows) in series.items()]
    return figures


def _force_figure(ds, vehicle, name, tau, active):
    """Fig 10: the forces and moments on the vehicle in its ``active`` DOFs. With actuators that change
    the demand (limits, lags), the delivered force (solid), the controller's demand (dashed) and the
    limits (dotted)."""
    from shoal.kinematics import NU_DOFS

    dofs = [(NU_DOFS[i], _FORCES[i], "N" if i < 3 else "N m") for i in active]
    moments = _moment_words(active)
    demand = _dofs(ds, "tau_cmd", vehicle) if "tau_cmd" in ds else None
    if demand is None or all(np.array_equal(demand[d], tau[d]) for d, _, _ in dofs):
        rows = [_Row(f"{f} ({u})", (_Curve(tau[d], f"{f} (commanded)", _ACTUAL),), symlog=True) for d, f, u in dofs]
        return f"Fig. 10 - {name}: commanded {moments}", rows
    limits = {}
    if "tau_limits" in ds:
        da = ds["tau_limits"]
        da = da.sel(vehicle=vehicle) if "vehicle" in da.dims else da
        limits = {str(d): float(v) for d, v in zip(da["nu_dof"].values, np.asarray(da.values), strict=True)}
    rows = []
    for d, f, u in dofs:
        curves = [_Curve(tau[d], f"{f} delivered", _ACTUAL), _Curve(demand[d], f"{f} demanded", _DESIRED)]
        ylim = None
        if np.isfinite(limits.get(d, np.inf)):
            bound = np.full_like(tau[d], limits[d])
            curves += [_Curve(bound, f"{f} limit", _LIMIT), _Curve(-bound, "_nolegend_", _LIMIT)]
            ylim = (-1.3 * limits[d], 1.3 * limits[d])  # the delivered force stays readable
        rows.append(_Row(f"{f} ({u})", tuple(curves), symlog=True, ylim=ylim))
    title = f"Fig. 10 - {name}: demanded and delivered {moments} (limits dotted"
    return title + "; right: y range 1.3x the limit)", rows


# The rows of Figs 6-10 are the DOFs the vehicle model moves (shoal.plots.common.active_dofs), in the
# 6-DOF order; the names are shoal.kinematics' ETA_DOFS and NU_DOFS. Angles are drawn in degrees, angle
# errors wrapped to [-180, 180).


def _eta_rows(active) -> list[tuple[str, str, object, str]]:
    """``(dof, y label, to the drawn unit, unit)`` of each active pose DOF: m, z down; angles in deg."""
    from shoal.kinematics import ETA_DOFS

    rows = []
    for i in active:
        d = ETA_DOFS[i]
        if i < 3:
            rows.append((d, f"{d} (m, down)" if d == "z" else f"{d} (m)", _same, "m"))
        else:
            rows.append((d, f"{d} (deg)", np.degrees, "deg"))
    return rows


def _eta_errors(active) -> list[tuple[str, object, str]]:
    """``(dof, error(actual, reference) in the drawn unit, unit)`` of each active pose DOF."""
    return [(d, _angle_error if unit == "deg" else np.subtract, unit) for d, _, _, unit in _eta_rows(active)]


def _nu_rows(active) -> list[tuple[str, str]]:
    """``(dof, unit)`` of each active body-velocity DOF: m/s, rad/s."""
    from shoal.kinematics import NU_DOFS

    return [(NU_DOFS[i], "m/s" if i < 3 else "rad/s") for i in active]


def _attitude_words(active) -> str:
    """What Figs 6 and 8 show: "position and heading" where yaw is the only angle, else attitude."""
    angles = [i for i in active if i >= 3]
    if not angles:
        return "position"
    return "position and heading" if angles == [5] else "position and attitude"


def _moment_words(active) -> str:
    """What Fig 10 shows: "forces and yaw moment" where yaw is the only moment, else moments."""
    moments = [i for i in active if i >= 3]
    if not moments:
        return "forces"
    return "forces and yaw moment" if moments == [5] else "forces and moments"


def _same(values: np.ndarray) -> np.ndarray:
    return values


def _angle_error(actual: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``actual - reference`` (rad) wrapped to [-pi, pi), in degrees."""
    return np.degrees(_wrap(actual - reference))


def _choose_pairs(ds, known, pair_a, pair_b):
    """The two pairs to draw (``None`` where there is none): the given ones, checked, and the missing
    ones from the formation's edges (those of known vehicles), each different from the other pair."""
    given = []
    for pair in (pair_a, pair_b):
        if pair is None:
            given.append(None)
            continue
        pair = tuple(int(v) for v in pair)
        if len(pair) != 2 or pair[0] == pair[1]:
            raise ParameterError(f"a distance needs two different vehicles, got {pair}")
        for v in pair:
            if v not in known:
                raise ParameterError(f"vehicle {v} is not in the Result (vehicles: {known})")
        given.append(pair)
    pair_a, pair_b = given
    if pair_a is None or pair_b is None:
        from shoal.metrics import edge_pairs

        members = set(known)  # a set: a fleet of 10^5 has as many edges
        edges = [e for e in edge_pairs(ds) if e[0] != e[1] and e[0] in members and e[1] in members]
        if pair_a is None:
            pair_a = next((e for e in edges if not _same_pair(e, pair_b)), None)
        if pair_b is None:
            pair_b = next((e for e in edges if not _same_pair(e, pair_a)), None)
    if pair_a is None:
        pair_a, pair_b = pair_b, None
    if _same_pair(pair_a, pair_b):
        pair_b = None  # Fig 12 would repeat Fig 11 and Fig 13 would be zero
    return pair_a, pair_b


def _same_pair(p, q) -> bool:
    return p is not None and q is not None and set(p) == set(q)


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


def _distance(ds, known, pair) -> tuple[np.ndarray, np.ndarray]:
    """Actual and desired distance (m) of ``pair`` (:func:`shoal.metrics.distances`, which indexes
    vehicles by position)."""
    from shoal.metrics import distances

    actual, desired = distances(ds, [(known.index(pair[0]), known.index(pair[1]))])
    return actual[:, 0], desired[:, 0]


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap to [-pi, pi) with Shoal's one implementation (:func:`shoal.kinematics.wrap_angle`)."""
    from shoal.kinematics import wrap_angle

    return np.asarray(wrap_angle(np.asarray(angle)))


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
    if np.nanmax(np.abs(desired), initial=0.0) > 1e-9:
        row = _Row(ylabel, row.curves + (_Curve(desired, "desired", _DESIRED),))
    return row


# --- drawing ----------------------------------------------------------------------------------------


def _render(Figure, figures, folder: Path, *, reuse: bool) -> list[Path]:
    """Draw ``figures`` (from :func:`_figure_specs`) and write them into ``folder``; returns the paths.

    Each figure is drawn on the main thread; its pixels are copied and encoded as PNG and written on one
    background thread meanwhile (zlib releases the GIL). ``reuse=False`` draws every time-series figure on
    a new Figure (the tests check that both give the same pixels).
    """
    sheets = _Sheets(Figure, reuse)
    written = []
    try:
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="shoal-png") as pool:
            submit = pool.submit if _BACKGROUND_PNG else _run_now
            pending = []
            for filename, kind, payload in figures:
                if kind == "3d":
                    fig = _trajectories_3d(Figure, payload)
                else:
                    fig = _series_figure(sheets, *payload)
                pixels = _pixels(fig)
                if kind == "series" and not _labels_fit(fig):  # wider tick labels than the margins hold
                    fig = _series_figure(_Sheets(Figure, reuse=False, constrained=True), *payload)
                    pixels = _pixels(fig)
                    fig.clear()
                if kind == "3d" or not reuse:
                    fig.clear()
                path = folder / filename
                pending.append(submit(_write_png, pixels, path))
                written.append(path)
            for job in pending:
                job.result()  # re-raises a failed write
    finally:
        sheets.close()
    return written


def _run_now(fn, *args):
    """``fn(*args)`` now, as a completed future (the PNGs written on the calling thread)."""
    from concurrent.futures import Future

    done = Future()
    done.set_result(fn(*args))
    return done


def _write_png(image: np.ndarray, path: Path) -> None:
    """Encode ``image`` as PNG at :data:`DPI` into ``path`` atomically (the bytes ``savefig`` writes at
    :data:`PNG_COMPRESS_LEVEL`). A failure leaves whatever was at ``path`` untouched."""
    write_png(image, path, dpi=DPI, compress_level=PNG_COMPRESS_LEVEL)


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


def _series_height(n_rows: int) -> float:
    return 1.2 + _ROW_HEIGHT * max(n_rows, 1.6)


def _column_width(n_cols: int) -> float:
    """Width (inches) of one panel of a time-series figure with ``n_cols`` columns."""
    return (_WIDTH - _LEFT - _RIGHT - _COLUMN_GAP * (n_cols - 1)) / n_cols


class _Sheets:
    """The Figures the time-series figures are drawn on: one per (rows, columns), reused and cleared
    between figures when ``reuse`` (creating the panels and their ticks costs more than drawing them)."""

    def __init__(self, Figure, reuse: bool, constrained: bool = False):
        self._Figure, self._reuse, self._open = Figure, reuse, {}
        self.constrained = constrained  # constrained layout instead of the fixed margins

    def get(self, n_rows: int, n_cols: int):
        key = (n_rows, n_cols)
        if self._reuse and key in self._open:
            fig, axes = self._open[key]
            for ax in axes.flat:
                _clear_panel(ax)
            return fig, axes
        height = _series_height(n_rows)
        if self.constrained:
            fig = self._Figure(figsize=(_WIDTH, height), dpi=DPI, layout="constrained")
            return fig, fig.subplots(n_rows, n_cols, squeeze=False)
        fig = self._Figure(figsize=(_WIDTH, height), dpi=DPI)
        fig.subplots_adjust(
            left=_LEFT / _WIDTH,
            right=1.0 - _RIGHT / _WIDTH,
            top=1.0 - _TOP / height,
            bottom=_BOTTOM / height,
            wspace=_COLUMN_GAP / _column_width(n_cols),
            hspace=_ROW_GAP / ((height - _TOP - _BOTTOM - _ROW_GAP * (n_rows - 1)) / n_rows),
        )
        axes = fig.subplots(n_rows, n_cols, squeeze=False)
        if self._reuse:
            self._open[key] = (fig, axes)
        return fig, axes

    def close(self) -> None:
        for fig, _ in self._open.values():
            fig.clear()
        self._open.clear()


def _labels_fit(fig) -> bool:
    """Whether the drawn ``fig``'s y tick labels and y labels lie inside it and clear of the panel to
    their left (the fixed margins hold tick labels of about 9 characters)."""
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        # the draw placed the y label (empty in the right column) just left of the tick labels
        label = ax.yaxis.label
        x0 = label.get_window_extent(renderer).x0
        if not label.get_text():
            x0 += ax.yaxis.labelpad * fig.dpi / 72.0
        row = [o.bbox for o in fig.axes if o.bbox.y0 < ax.bbox.y1 and o.bbox.y1 > ax.bbox.y0]
        limit = max((b.x1 for b in row if b.x1 <= ax.bbox.x0), default=0.0)  # the panel to the left, or the edge
        if x0 < limit:
            return False
    return True


def _clear_panel(ax) -> None:
    """Return a drawn panel to the state of a new one, as far as :func:`_series_figure` sets it."""
    for artist in (*ax.lines, *ax.collections):
        artist.remove()
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    ax.set_yscale("linear")  # new default locators and formatters
    ax.set_title("")
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.relim()
    ax.set_autoscale_on(True)


def _series_figure(sheets: _Sheets, time: np.ndarray, rows: list[_Row], title: str):
    """Stacked time-series rows, one column per time window, legends in the first column."""
    windows = _windows(time)
    fig, axes = sheets.get(len(rows), len(windows))
    if sheets.constrained:
        fig.suptitle(title, fontsize=13)  # placed by the layout engine
    else:
        fig.suptitle(title, fontsize=13, y=1.0 - _SUPTITLE_TOP / fig.get_figheight(), va="top")
    n_bins = int(_column_width(len(windows)) * DPI * ENVELOPE_BINS_PER_PIXEL)
    for i, row in enumerate(rows):
        for j, (window_title, mask) in enumerate(windows):
            ax = axes[i, j]
            t = time[mask]
            for curve in row.curves:
                y = curve.values[mask]
                keep = envelope_indices(t, y, n_bins)
                ax.plot(t[keep], y[keep], label=curve.label, **curve.style)
            lo, hi = float(t[0]), float(t[-1])
            ax.set_xlim((lo, hi) if hi > lo else (lo - 0.5, hi + 0.5))  # one sample: a 1 s wide window
            ax.grid(True, alpha=0.3)
            if row.symlog and j == 0:
                _symlog_axis(ax, [c.values[mask] for c in row.curves])
            else:
                _plain_ticks(ax)
                if row.ylim is not None:
                    ax.set_ylim(row.ylim)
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
    data = data[np.isfinite(data)]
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
    """Fig 5: actual (solid) and desired (dashed) 3-D paths of the vehicles (at most
    :data:`MAX_TRAJECTORIES`, evenly spaced in index order), start marked."""
    vehicles = ds["vehicle"].values
    n = len(vehicles)
    drawn = np.unique(np.linspace(0, n - 1, min(n, MAX_TRAJECTORIES)).round().astype(int))
    fig = Figure(figsize=(9.0, 7.5), dpi=DPI)
    # the panel where constrained layout put it, lowered by a title line when the title has two
    fig.subplots_adjust(left=0.1, right=0.9, bottom=0.005, top=0.964 if drawn.size == n else 0.934)
    ax = fig.add_subplot(projection="3d")
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
    per_vehicle = n <= len(colors)  # a legend entry per vehicle only for small fleets
    for k in drawn:
        v = vehicles[k]
        color = colors[k % len(colors)] if per_vehicle else "tab:blue"
        name = f"{_name(ds, v)} " if per_vehicle else ""
        show = per_vehicle or k == drawn[0]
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
    title = "Fig. 5 - 3-D trajectories: actual (solid) and desired (dashed) paths"
    if drawn.size < n:
        title += f"\n{drawn.size} of {n} vehicles drawn (evenly spaced by index)"
    ax.set_title(title, fontsize=13)
    return fig
