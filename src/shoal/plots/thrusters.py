"""Thruster usage: each thruster's command and thrust against time, with its limits drawn.

For a Result of a run with a thruster set that logs ``thrust_cmd``, ``thrust`` (N, dims
``(time, vehicle, thruster)``) and the constant ``thrust_limit`` (``bluerov2_thrusters``):
one panel per group of thrusters (the BlueROV2 Heavy's four horizontal and four vertical),
each thrust solid and its command dashed in the thruster's colour, the limits
``+-thrust_limit`` dotted, and a last panel with the allocation's common scale factor
(``thrust_scale``: 1 inside the limits, below 1 while the demand is scaled down to keep its
direction). The first ``transient_s`` seconds are drawn on their own (left column) when the
run is longer, as in the paper's figures.

Which vehicles (:func:`chosen_vehicles`): the one asked for; else every vehicle of a fleet of up to
:data:`MAX_VEHICLES`, one block of panels each, stacked; else, of a larger fleet, the most saturated
vehicle: the one whose commands reach a thruster's limit in the largest share of the logged samples
(:func:`saturation`); between equal shares, the one whose demand the allocation scaled down furthest
(the smallest ``thrust_scale``), then the one with the largest command relative to its limit
(:func:`peak_usage`; what decides in a fleet that never reaches a limit). The title names each drawn
vehicle and why it was drawn.

matplotlib is imported lazily and used through :class:`matplotlib.figure.Figure` (Agg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shoal.errors import ParameterError, ShoalError

#: Seconds drawn in the left (transient) column.
TRANSIENT_S = 10.0
#: Fleets of up to this many vehicles get every vehicle drawn; a larger one its most saturated vehicle.
MAX_VEHICLES = 4
#: A command counts as at its limit from this fraction of the limit on (the allocation puts the largest
#: command exactly at the limit, to round-off).
AT_LIMIT = 1.0 - 1e-9


def _check(ds) -> None:
    for name in ("thrust", "thrust_cmd", "thrust_limit"):
        if name not in ds:
            raise ShoalError(
                f"thruster usage: the Result has no '{name}'; it needs a run with a thruster set "
                '([actuators] type = "bluerov2_thrusters")'
            )


def _names(ds) -> list[str]:
    return [str(v) for v in (ds["vehicle_name"].values if "vehicle_name" in ds.coords else ds["vehicle"].values)]


def _usage(ds) -> np.ndarray:
    """``|thrust_cmd| / thrust_limit``, (T, N, thrusters); NaN where a command is not finite."""
    cmd = np.asarray(ds["thrust_cmd"].values, dtype=float)
    limit = np.broadcast_to(np.asarray(ds["thrust_limit"].values, dtype=float), cmd.shape[-1:])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.abs(cmd) / limit


def saturation(ds) -> np.ndarray:
    """Per vehicle (N,), the share (0-1) of the logged samples in which some thruster's command is at its
    limit (``|thrust_cmd| >= AT_LIMIT * thrust_limit``)."""
    _check(ds)
    at_limit = np.any(_usage(ds) >= AT_LIMIT, axis=-1)  # (T, N); NaN compares False
    return at_limit.mean(axis=0) if at_limit.shape[0] else np.zeros(at_limit.shape[1])


def peak_usage(ds) -> np.ndarray:
    """Per vehicle (N,), the largest ``|thrust_cmd| / thrust_limit`` of the run (1: at a limit)."""
    _check(ds)
    usage = _usage(ds)
    usage = np.where(np.isfinite(usage), usage, 0.0)
    return usage.max(axis=(0, 2)) if usage.shape[0] else np.zeros(usage.shape[1])


def _scaled_down(ds) -> np.ndarray:
    """Per vehicle (N,), how far the allocation scaled the demand down at most (``1 - min thrust_scale``;
    zeros without ``thrust_scale``, as with ``allocation = "clip"``)."""
    if "thrust_scale" not in ds or ds["thrust_scale"].shape[0] == 0:
        return np.zeros(ds["thrust_cmd"].shape[1])
    scale = np.asarray(ds["thrust_scale"].values, dtype=float)
    return 1.0 - np.nanmin(np.where(np.isfinite(scale), scale, 1.0), axis=0)


def _percent(share: float) -> str:
    return f"{100.0 * share:.3g} %"


def chosen_vehicles(ds, vehicle=None) -> list[tuple[int, str]]:
    """``[(vehicle index, why it is drawn)]``, in index order: see the module docstring.

    ``vehicle``: an index or a name to draw that one only; ``None`` to choose.
    """
    _check(ds)
    names = _names(ds)
    share = saturation(ds)
    n = len(names)
    if n == 0:
        raise ParameterError("thruster usage: the Result has no vehicles to draw")
    if vehicle is not None:
        if isinstance(vehicle, str):
            if vehicle not in names:
                raise ParameterError(f"thruster usage: no vehicle '{vehicle}' in the Result (vehicles: {names})")
            k = names.index(vehicle)
        else:
            k = int(vehicle)
            if not 0 <= k < n:
                raise ParameterError(f"thruster usage: vehicle {vehicle} is not in the Result (0 to {n - 1})")
        return [(k, f"asked for; a thruster at its limit in {_percent(share[k])} of the logged samples")]
    if n == 1:
        return [(0, f"the only vehicle; a thruster at its limit in {_percent(share[0])} of the logged samples")]
    if n <= MAX_VEHICLES:
        return [
            (k, f"one of {n} vehicles, all drawn (up to {MAX_VEHICLES} are); a thruster at its limit in "
                f"{_percent(share[k])} of the logged samples")
            for k in range(n)
        ]  # fmt: skip
    peak, depth = peak_usage(ds), _scaled_down(ds)
    k = max(range(n), key=lambda i: (share[i], depth[i], peak[i]))  # the first of equals
    if share[k] > 0:
        why = (
            f"the most saturated of {n} vehicles: a thruster at its limit in {_percent(share[k])} of the logged "
            f"samples (fleets of more than {MAX_VEHICLES} show that one)"
        )
    else:
        why = (
            f"the closest to its limits of {n} vehicles, none of which reached one: largest command "
            f"{_percent(peak[k])} of the limit (fleets of more than {MAX_VEHICLES} show the most saturated)"
        )
    return [(k, why)]


def _groups(n_thr: int):
    if n_thr == 8:
        return [("horizontal thrusters", [0, 1, 2, 3]), ("vertical thrusters", [4, 5, 6, 7])]
    return [(f"thrusters {i + 1}-{min(i + 4, n_thr)}", list(range(i, min(i + 4, n_thr)))) for i in range(0, n_thr, 4)]


def thruster_usage_figure(ds, vehicle=None, *, transient_s: float = TRANSIENT_S, groups=None):
    """The thruster-usage :class:`~matplotlib.figure.Figure` of the vehicles :func:`chosen_vehicles` picks.

    ``vehicle``: an index or a name to draw that vehicle only. ``groups``: ``[(title, [thruster
    indices]), ...]``, one panel each (default: thrusters 1-4 "horizontal" and 5-8 "vertical" for an
    eight-thruster set, else one panel per four). One vehicle fills the figure and the title names it and
    why it was drawn; several are stacked, one block (subfigure) each, titled the same way.
    """
    _check(ds)
    from matplotlib.figure import Figure

    chosen = chosen_vehicles(ds, vehicle)
    names = _names(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    n_thr = ds["thrust"].shape[-1]
    limit = np.broadcast_to(np.asarray(ds["thrust_limit"].values, dtype=float), (n_thr,))
    groups = _groups(n_thr) if groups is None else groups
    windows = [(f"first {transient_s:g} s", t <= transient_s), ("whole run", np.ones_like(t, dtype=bool))]
    if t.size == 0 or t[-1] <= transient_s:
        windows = windows[1:]
    has_scale = "thrust_scale" in ds
    block = 2.3 * len(groups) + 1.6 * has_scale
    what = f"thrust (solid) and command (dashed); limits +-{limit.max():.3g} N dotted"
    if len(chosen) == 1:
        (k, why), = chosen
        fig = Figure(figsize=(5.2 * len(windows), block + 0.9), layout="constrained")
        _draw_vehicle(fig, ds, k, t, windows, groups, limit, has_scale)
        fig.suptitle(f"{names[k]}, {why}\n{what}", fontsize=10)
        return fig
    fig = Figure(figsize=(5.2 * len(windows), (block + 0.6) * len(chosen) + 0.5), layout="constrained")
    fig.suptitle(f"Thruster usage of every vehicle ({len(chosen)} of {len(names)}): {what}", fontsize=11)
    for sub, (k, why) in zip(fig.subfigures(len(chosen), 1), chosen, strict=True):
        _draw_vehicle(sub, ds, k, t, windows, groups, limit, has_scale)
        sub.suptitle(f"{names[k]}, {why}", fontsize=10)
    return fig


def _draw_vehicle(fig, ds, k, t, windows, groups, limit, has_scale) -> None:
    """The panels of vehicle ``k`` on ``fig`` (a Figure or a SubFigure): a row per group (and the scale),
    a column per time window."""
    thrust, cmd = ds["thrust"].values[:, k, :], ds["thrust_cmd"].values[:, k, :]
    labels = [str(x) for x in ds["thruster"].values]
    n_rows = len(groups) + has_scale
    axes = fig.subplots(n_rows, len(windows), sharex="col", squeeze=False)
    for col, (title, sel) in enumerate(windows):
        for row, (group_title, members) in enumerate(groups):
            ax = axes[row, col]
            for j, i in enumerate(members):
                colour = f"C{j}"
                ax.plot(t[sel], thrust[sel, i], color=colour, lw=1.3, label=labels[i])
                ax.plot(t[sel], cmd[sel, i], color=colour, lw=0.9, ls="--", label="_nolegend_")
            lim = float(np.max(limit[members]))
            for sign in (1.0, -1.0):
                ax.axhline(sign * lim, color="0.25", lw=0.9, ls=":")
            ax.set_ylim(-1.15 * lim, 1.15 * lim)
            ax.set_ylabel(f"{group_title}\n(N)")
            if col == len(windows) - 1:
                ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=7, frameon=False)
        if has_scale:
            ax = axes[-1, col]
            ax.plot(t[sel], ds["thrust_scale"].values[sel, k], color="C4", lw=1.1)
            ax.set_ylim(0.0, 1.05)
            ax.set_ylabel("allocation\nscale")
        axes[0, col].set_title(title)
        axes[-1, col].set_xlabel("t (s)")


#: The file ``shoal run`` writes for a Result with thrusters (:func:`shoal.plots.paper.write_paper_figures`).
THRUSTER_FIGURE = "thruster_usage.png"


def write_thruster_usage(ds, path, vehicle=None) -> Path:
    """Write :func:`thruster_usage_figure` (``vehicle``: that one only; ``None``: chosen, see the module
    docstring) as a PNG to ``path`` atomically; returns the path."""
    from shoal.files import write_atomic

    path = Path(path)
    fig = thruster_usage_figure(ds, vehicle)
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    return path


__all__ = [
    "AT_LIMIT",
    "MAX_VEHICLES",
    "THRUSTER_FIGURE",
    "TRANSIENT_S",
    "chosen_vehicles",
    "peak_usage",
    "saturation",
    "thruster_usage_figure",
    "write_thruster_usage",
]
