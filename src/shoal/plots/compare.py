"""The figures of ``shoal compare``: runs overlaid, one colour per run.

* ``compare.png`` (:func:`write_overlay`): trajectories seen from above and the edge formation error;
* ``compare_traces.png`` (:func:`write_traces`): tracking error, delivered force and moment;
* ``compare_estimates.png`` (:func:`write_estimates`, only when some run logs estimates): each
  estimated parameter with its true value and the projection bounds.

matplotlib is imported lazily and used through :class:`matplotlib.figure.Figure` (Agg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shoal.metrics import edge_pairs, formation_error, position_error
from shoal.sim.result import write_atomic

#: Formation errors below this (m) are drawn at it: the error panel has a log y axis.
ERROR_FLOOR_M = 1e-9


def write_overlay(results: list, labels: list[str], path: Path) -> Path:
    """Draw every run's trajectories (x-y, m) and its edge formation error (m) vs time (s).

    A run without formation edges (one vehicle, or a formation without pairs) has no formation error:
    it is drawn in the trajectory panel only, and its legend entry in the error panel says so. Returns
    ``path``.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 5.5), layout="constrained")
    ax_xy, ax_err = fig.subplots(1, 2)
    colours = [f"C{k % 10}" for k in range(len(results))]
    any_error = False
    for ds, label, colour in zip(results, labels, colours, strict=True):
        eta = ds["eta"].values
        for v in range(eta.shape[1]):
            ax_xy.plot(eta[:, v, 1], eta[:, v, 0], color=colour, linewidth=0.9, label=label if v == 0 else None)
        if not edge_pairs(ds):
            ax_err.plot([], [], color=colour, linestyle=":", label=f"{label} (no formation edges)")
            continue
        _, worst = formation_error(ds)
        t = ds["time"].values
        ax_err.semilogy(t, np.maximum(worst, ERROR_FLOOR_M), color=colour, label=label)
        any_error = True
    ax_xy.set_xlabel("y, east (m)")
    ax_xy.set_ylabel("x, north (m)")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_title("trajectories, seen from above")
    ax_xy.legend(fontsize=8)
    ax_err.set_xlabel("time (s)")
    ax_err.set_ylabel("largest edge distance error (m)")
    ax_err.set_title("formation error over the formation's edges")
    if any_error:
        ax_err.grid(True, which="both", alpha=0.3)
    else:
        ax_err.set_yticks([])
        ax_err.text(0.5, 0.5, "no run has formation edges", transform=ax_err.transAxes, ha="center", va="center")
    ax_err.legend(fontsize=8)
    fig.suptitle("shoal compare: " + ", ".join(labels))
    write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    return path


# -- error and force traces ---------------------------------------------------------------------

#: Errors (m), forces (N) and moments (N m) below this are drawn at it (log y axes).
TRACE_FLOOR = 1e-6
#: How far beyond its reference range (zero, the truths, twice the truths, the bounds), in widths of
#: that range, an estimates panel's y axis reaches; farther estimates are noted on the panel.
ESTIMATE_WINDOW = 0.5
#: Seconds drawn in the traces' left (transient) column.
TRANSIENT_S = 100.0


def _fleet_max(values: np.ndarray) -> np.ndarray:
    """``(T,)`` largest over the vehicle axis (axis 1) of a ``(T, N)`` array."""
    return np.max(values, axis=1)


def traces_figure(results: list, labels: list[str], *, transient_s: float = TRANSIENT_S):
    """Every run's largest tracking error, force and moment over its fleet vs time, one colour per run.

    Rows: ``max_i ||p_i - p_ref,i||`` (m, :func:`shoal.metrics.position_error`); ``max_i ||(X, Y, Z)_i||``
    (N) and ``max_i ||(K, M, N)_i||`` (N m) of the delivered ``tau`` (body frame); all on log axes
    (values below :data:`TRACE_FLOOR` drawn at it). The first ``transient_s`` seconds get their own
    (left) column when the longest run lasts more than twice that. Each line's gid is
    ``"error:LABEL"``, ``"force:LABEL"`` or ``"moment:LABEL"`` (in the whole-run column; the
    transient column's are the same with ``"transient:"`` in front). Returns the
    :class:`~matplotlib.figure.Figure`.
    """
    from matplotlib.figure import Figure

    t_end = max(float(ds["time"].values[-1]) for ds in results)
    split = t_end > 2 * transient_s
    fig = Figure(figsize=(15 if split else 11, 9), layout="constrained")
    grid = fig.subplots(3, 2 if split else 1, squeeze=False, sharex="col")
    columns = [("", grid[:, -1], None)]
    if split:
        columns.insert(0, ("transient:", grid[:, 0], transient_s))
    for k, (ds, label) in enumerate(zip(results, labels, strict=True)):
        colour, t = f"C{k % 10}", ds["time"].values
        tau = ds["tau"].values
        series = (
            ("error", _fleet_max(position_error(ds))),
            ("force", _fleet_max(np.linalg.norm(tau[..., :3], axis=-1))),
            ("moment", _fleet_max(np.linalg.norm(tau[..., 3:], axis=-1))),
        )
        for prefix, axes, until in columns:
            keep = slice(None) if until is None else t <= until
            for ax, (what, values) in zip(axes, series, strict=True):
                ax.semilogy(t[keep], np.maximum(values[keep], TRACE_FLOOR), color=colour, linewidth=0.9,
                            label=label, gid=f"{prefix}{what}:{label}")
    for prefix, axes, until in columns:
        window = f"first {until:g} s" if until is not None else "whole run"
        axes[0].set_title(f"tracking error ||p - p_ref||, largest over the fleet ({window})", fontsize=10)
        axes[1].set_title(f"delivered force, largest over the fleet, body frame ({window})", fontsize=10)
        axes[2].set_title(f"delivered moment, largest over the fleet ({window})", fontsize=10)
        axes[2].set_xlabel("time (s)")
        for ax in axes:
            ax.grid(True, which="major", alpha=0.3)
    grid[0, 0].set_ylabel("tracking error (m)")
    grid[1, 0].set_ylabel("||(X, Y, Z)|| (N)")
    grid[2, 0].set_ylabel("||(K, M, N)|| (N m)")
    fig.legend(*grid[0, -1].get_legend_handles_labels(), loc="outside lower center", ncols=min(len(labels), 4),
               fontsize=8)
    fig.suptitle("shoal compare: error and force traces")
    return fig


def write_traces(results: list, labels: list[str], path: Path) -> Path:
    """:func:`traces_figure` written to ``path`` (PNG, atomically). Returns ``path``."""
    fig = traces_figure(results, labels)
    write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    return path


# -- parameter estimates ------------------------------------------------------------------------


def has_estimates(ds) -> bool:
    """Whether a Result logs parameter estimates with their true values (the adaptive law's)."""
    return "alpha_hat" in ds and "alpha_true" in ds


def estimates_figure(results: list, labels: list[str]):
    """Each estimated parameter against time, for every run that has estimates; None if none has.

    One panel per parameter (by name, over all runs): each vehicle's estimate in the run's colour
    (gid ``"estimate:LABEL:VEHICLE"``), each distinct true value dashed black (gid ``"true"``), and
    the projection bounds, where the run's controller has them, dotted in its colour (gids
    ``"lower:LABEL"``, ``"upper:LABEL"``). The y axis is linear; where an estimate bursts far
    beyond the truth and the bounds (the plain law under saturation) the axis stops at
    :data:`ESTIMATE_WINDOW` and the panel states the estimate's range (gid ``"off-scale"``).
    """
    runs = [(k, ds, label) for k, (ds, label) in enumerate(zip(results, labels, strict=True)) if has_estimates(ds)]
    if not runs:
        return None
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    names: list[str] = []
    units: dict[str, str] = {}
    for _, ds, _ in runs:
        unit_labels = ds["param_units"].values if "param_units" in ds.coords else [""] * ds.sizes["param"]
        for name, unit in zip(ds["param"].values, unit_labels, strict=True):
            if str(name) not in units:
                names.append(str(name))
                units[str(name)] = str(unit)
    ncols = min(4, len(names))
    nrows = -(-len(names) // ncols)
    fig = Figure(figsize=(3.6 * ncols + 1.0, 2.9 * nrows + 1.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, squeeze=False)).ravel()
    for ax in axes[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(axes, names, strict=False):
        frozen, drawn_true, reference, extents = True, [], [0.0], []
        for k, ds, label in runs:
            if name not in [str(p) for p in ds["param"].values]:
                continue
            colour, t = f"C{k % 10}", ds["time"].values
            est = ds["alpha_hat"].sel(param=name).values  # (T, N)
            true = np.broadcast_to(ds["alpha_true"].sel(param=name).values, est.shape[1:])
            if "gamma" not in ds or float(np.asarray(ds["gamma"].sel(param=name).values)) > 0:
                frozen = False
            for v in range(est.shape[1]):
                ax.plot(t, est[:, v], color=colour, linewidth=0.9, gid=f"estimate:{label}:{v}")
            extents.append((label, float(np.min(est)), float(np.max(est))))
            for value in true:
                if not any(np.isclose(value, d, rtol=1e-12, atol=0.0) for d in drawn_true):
                    drawn_true.append(float(value))
                    ax.axhline(value, color="black", linestyle="--", linewidth=1.0, gid="true")
            reference += [float(np.min(true)), 2.0 * float(np.max(true))]
            for side in ("lower", "upper"):
                if f"projection_{side}" in ds:
                    bound = float(ds[f"projection_{side}"].sel(param=name).values)
                    ax.axhline(bound, color=colour, linestyle=":", linewidth=1.2, gid=f"{side}:{label}")
                    reference.append(bound)
        _clip_to_reference(ax, min(reference), max(reference), extents)
        ax.set_title(f"{name} ({units[name]})" + (": frozen (Gamma = 0)" if frozen else ""), fontsize=9)
        ax.grid(True, which="major", alpha=0.3)
    for ax in axes[max(0, len(names) - ncols):len(names)]:
        ax.set_xlabel("time (s)")
    handles = [Line2D([], [], color=f"C{k % 10}", label=label) for k, _, label in runs]
    handles.append(Line2D([], [], color="black", linestyle="--", label="true value"))
    if any("projection_lower" in ds for _, ds, _ in runs):
        handles.append(Line2D([], [], color="grey", linestyle=":", label="projection bounds (run's colour)"))
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4), fontsize=8)
    fig.suptitle("shoal compare: parameter estimates (every vehicle) against their true values")
    return fig


def _clip_to_reference(ax, lo: float, hi: float, extents) -> None:
    """Keep the y axis within :data:`ESTIMATE_WINDOW` widths of ``[lo, hi]`` (zero, the truths, twice
    the truths, the bounds): an estimate that leaves it (a burst) is drawn to the edge and its range
    written on the panel."""
    width = max(hi - lo, abs(hi), 1e-12)
    w_lo, w_hi = lo - ESTIMATE_WINDOW * width, hi + ESTIMATE_WINDOW * width
    data_lo = min([lo] + [e[1] for e in extents])
    data_hi = max([hi] + [e[2] for e in extents])
    if data_lo >= w_lo and data_hi <= w_hi:
        return
    y_lo, y_hi = max(w_lo, data_lo), min(w_hi, data_hi)
    pad = 0.05 * (y_hi - y_lo)
    ax.set_ylim(y_lo - pad, y_hi + pad)
    notes = [f"{label} spans {e_lo:.3g} to {e_hi:.3g}" for label, e_lo, e_hi in extents if e_lo < y_lo or e_hi > y_hi]
    ax.text(0.98, 0.97, "off scale:\n" + "\n".join(notes), transform=ax.transAxes, ha="right", va="top",
            fontsize=7, bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"}, gid="off-scale")


def write_estimates(results: list, labels: list[str], path: Path) -> Path | None:
    """:func:`estimates_figure` written to ``path`` (PNG, atomically); None (nothing written) when no run has estimates."""
    fig = estimates_figure(results, labels)
    if fig is None:
        return None
    write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    return path
