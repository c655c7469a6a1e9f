"""Metrics: pure functions of a Result (:mod:`shoal.sim.result`).

Definitions (all from the logged samples, so their time resolution is the log interval):

* position error of vehicle i: ``e_i(t) = ||p_i(t) - p_ref,i(t)||`` (m), p = (x, y, z);
* neighbour distance ``d_ij(t) = ||p_i - p_j||`` (m) for the formation's neighbour
  pairs; its error is ``d_ij - d_ij,desired`` with the desired distance taken from the
  references, ``||p_ref,i - p_ref,j||``;
* settling time: the earliest logged time from which on every position error and every
  neighbour-distance error stays within ``tolerance_m`` (default 0.05 m); ``None`` if the
  run never settles;
* control effort of vehicle i: ``integral ||tau_i||^2 dt`` (N^2 s) over the run, taken from
  the Result's ``control_effort``, which the solver integrates with the state (so the
  brief 10^6 N transient is resolved, not sampled at the log interval).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

DEFAULT_TOLERANCE_M = 0.05


def position_error(ds: xr.Dataset) -> np.ndarray:
    """``(T, N)`` Euclidean position error in m."""
    d = ds["eta"].values[..., :3] - ds["eta_ref"].values[..., :3]
    return np.linalg.norm(d, axis=-1)


def neighbour_pairs(ds: xr.Dataset) -> list[tuple[int, int]]:
    """Neighbour pairs (i, i+1): the pairs the formation constrains (eq 2)."""
    n = ds.sizes["vehicle"]
    return [(i, i + 1) for i in range(n - 1)]


def distances(ds: xr.Dataset, pairs=None) -> tuple[np.ndarray, np.ndarray]:
    """Actual and desired distances ``(T, n_pairs)`` in m."""
    pairs = neighbour_pairs(ds) if pairs is None else pairs
    p, r = ds["eta"].values[..., :3], ds["eta_ref"].values[..., :3]
    actual = np.stack([np.linalg.norm(p[:, i] - p[:, j], axis=-1) for i, j in pairs], axis=-1)
    desired = np.stack([np.linalg.norm(r[:, i] - r[:, j], axis=-1) for i, j in pairs], axis=-1)
    return actual, desired


def settling_index(ok: np.ndarray) -> int | None:
    """First index from which ``ok`` (T,) stays true, or None."""
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return 0 if bad.size == 0 else int(bad[-1] + 1)


def settling_time(ds: xr.Dataset, tolerance_m: float = DEFAULT_TOLERANCE_M) -> float | None:
    """Formation settling time in s (criterion in the module docstring)."""
    actual, desired = distances(ds)
    ok = np.all(position_error(ds) <= tolerance_m, axis=1)
    if actual.size:
        ok &= np.all(np.abs(actual - desired) <= tolerance_m, axis=1)
    i = settling_index(ok)
    return None if i is None else float(ds["time"].values[i])


def control_effort(ds: xr.Dataset) -> np.ndarray:
    """``(N,)`` integral of ||tau||^2 dt over the run, in N^2 s."""
    e = ds["control_effort"].values
    return e[-1] - e[0]


def compute(ds: xr.Dataset, tolerance_m: float = DEFAULT_TOLERANCE_M) -> dict:
    """All metrics as a JSON-ready dict."""
    t = ds["time"].values
    names = [str(n) for n in ds["vehicle_name"].values]
    err = position_error(ds)
    actual, desired = distances(ds)
    t_settle = settling_time(ds, tolerance_m)
    after = t >= (t_settle if t_settle is not None else t[-1])
    effort = control_effort(ds)
    vehicles = {
        name: {
            "rms_position_error_m": float(np.sqrt(np.mean(err[:, i] ** 2))),
            "final_position_error_m": float(err[-1, i]),
            "max_abs_tau": float(np.max(np.abs(ds["tau"].values[:, i]))),
            "control_effort_N2s": float(effort[i]),
        }
        for i, name in enumerate(names)
    }
    pairs = {}
    for k, (i, j) in enumerate(neighbour_pairs(ds)):
        derr = actual[:, k] - desired[:, k]
        pairs[f"{names[i]}-{names[j]}"] = {
            "desired_distance_m": float(desired[-1, k]),
            "final_distance_m": float(actual[-1, k]),
            "initial_distance_error_m": float(derr[0]),
            "max_abs_distance_error_after_settling_m": float(np.max(np.abs(derr[after]))),
        }
    out = {
        "scenario": str(ds.attrs.get("scenario_name", "")),
        "solver": str(ds.attrs.get("solver", "")),
        "duration_s": float(t[-1] - t[0]),
        "settling_tolerance_m": tolerance_m,
        "settling_time_s": t_settle,
        "settling_criterion": (
            f"earliest logged time after which every position error and every neighbour-distance "
            f"error stays within {tolerance_m} m"
        ),
        "vehicles": vehicles,
        "neighbour_pairs": pairs,
        "control_effort_total_N2s": float(np.sum(effort)),
        "wall_time_s": float(ds.attrs.get("wall_time_s", float("nan"))),
        "compile_time_s": float(ds.attrs.get("compile_time_s", float("nan"))),
        "steps": int(ds.attrs.get("steps", 0)),
    }
    if len(pairs) >= 2:
        d01 = actual[:, 0] - actual[:, 1]
        out["distance_difference"] = {
            "definition": "d(0,1) - d(1,2): the paper's Fig 13",
            "initial_m": float(d01[0]),
            "final_m": float(d01[-1]),
        }
    return out
