"""Metrics: pure functions of a Result (:mod:`shoal.sim.result`), for any fleet and formation.

Definitions (from the logged samples, so their time resolution is the log interval):

* tracking (position) error of vehicle i: ``e_i(t) = ||p_i(t) - p_ref,i(t)||`` (m), p = (x, y, z),
  against the reference its strategy gave it;
* distance of a pair: ``d_ij(t) = ||p_i - p_j||`` (m); its desired value ``d*_ij`` is the
  formation geometry's ``||o_i - o_j||`` (rigid formations), or, for a Result without
  geometry, ``||p_ref,i - p_ref,j||``; its error is ``d_ij - d*_ij``;
* formation error at time t over a set of pairs: the RMS and the largest |d_ij - d*_ij|; the
  sets are the formation's **edges** (the Result's ``pair_i``/``pair_j``: consecutive vehicles for
  a virtual structure, leader links for leader-follower, graph edges for consensus) and **all
  pairs**;
* settling time: the earliest logged time from which on every tracking error and every edge's
  distance error stays within ``tolerance_m`` (default 0.05 m); ``None`` if it never settles;
* control effort of vehicle i: ``integral ||tau_i||^2 dt`` (N^2 s), from the Result's
  ``control_effort``, which the solver integrates with the state;
* minimum separation: the smallest distance between any two vehicles over the run (m);
* parameter-estimate error of vehicle i, for a controller that logs estimates (``alpha_hat``,
  with the plant's true ``alpha_true`` among the Result's constants):
  ``r_i(t) = ||alpha_hat_i(t) - alpha_true_i|| / ||alpha_true_i||`` (dimensionless, Euclidean over
  the parameters, each in its own units), at the end of the run and as its RMS over the logged
  samples; over all parameters, and over the adapted ones only (``gamma_j > 0``: an entry with
  Gamma_j = 0 stays at its initial value, so its error is set by the initial estimate, not the law).

A run without a reference (an open-loop run: the ``open_loop`` controller holds commands, and its
``eta_ref`` is only the default path it was built with; :func:`has_reference`) has no tracking
error, formation error or settling time: those entries are ``None``, each with a ``*_note``
saying why (and so are the vehicles' position errors and the edges' distance errors, which
``tracking_error_note`` and ``formation_error_edges_note`` cover); the effort, the separation
and the saturation are reported as for any run, and the manoeuvre measures are
:mod:`shoal.manoeuvres`'.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from shoal.formation.geometry import desired_distances

DEFAULT_TOLERANCE_M = 0.05
#: The note of the entries a run without a reference leaves out (:func:`has_reference`).
NO_REFERENCE_NOTE = "no reference path: open-loop run"


def controller_name(ds: xr.Dataset) -> str | None:
    """The run's controller, from the resolved scenario the Result carries (``scenario_toml``), or None."""
    text = ds.attrs.get("scenario_toml")
    if not isinstance(text, str) or not text:
        return None
    import tomllib

    try:
        name = tomllib.loads(text).get("controller", {}).get("name")
    except (tomllib.TOMLDecodeError, AttributeError):
        return None
    return name if isinstance(name, str) else None


def has_reference(ds: xr.Dataset) -> bool:
    """Whether the Result's ``eta_ref`` is a reference its vehicles were steered to.

    A Result that records it says so (``attrs["tracks_reference"]``). Otherwise the run's
    controller decides, read from the ``scenario_toml`` the Result carries (nothing else in a
    Result records it): a controller class with ``tracks_reference = False`` (``open_loop``,
    which holds a table of commands whatever the reference) has none, and so does a controller
    named ``open_loop`` that is not registered in this process. A Result without a scenario
    (a hand-made Dataset) is taken to have one.
    """
    recorded = ds.attrs.get("tracks_reference")
    if isinstance(recorded, str):
        return recorded.strip().lower() not in ("0", "false", "no")
    if recorded is not None:
        return bool(recorded)
    name = controller_name(ds)
    if name is None:
        return True
    from shoal.control.base import CONTROLLERS

    if name in CONTROLLERS:
        return bool(CONTROLLERS[name].tracks_reference)
    return name != "open_loop"


def position_error(ds: xr.Dataset) -> np.ndarray:
    """``(T, N)`` Euclidean tracking error in m."""
    d = ds["eta"].values[..., :3] - ds["eta_ref"].values[..., :3]
    return np.linalg.norm(d, axis=-1)


def edge_pairs(ds: xr.Dataset) -> list[tuple[int, int]]:
    """The formation's edges: the Result's ``pair_i``/``pair_j``, else consecutive vehicles."""
    if "pair_i" in ds.coords:
        return [(int(i), int(j)) for i, j in zip(ds["pair_i"].values, ds["pair_j"].values, strict=True)]
    n = ds.sizes["vehicle"]
    return [(i, i + 1) for i in range(n - 1)]


def all_pairs(ds: xr.Dataset) -> list[tuple[int, int]]:
    """Every pair ``(i, j)``, i < j, as a list: for small fleets (the metrics use index arrays)."""
    n = ds.sizes["vehicle"]
    return [(i, j) for i in range(n) for j in range(i + 1, n)]


#: Most (time sample x pair) distances the all-pairs formation error computes; above it the
#: metric is reported as null with the reason (its cost grows with the square of the fleet).
ALL_PAIRS_BUDGET = 50_000_000
#: Distances computed at once by the chunked all-pairs computations (bounds their memory).
_CHUNK = 1_000_000


def distances(ds: xr.Dataset, pairs=None) -> tuple[np.ndarray, np.ndarray]:
    """Actual ``(T, P)`` and desired distances (m) of ``pairs`` (default: the edges)."""
    pairs = edge_pairs(ds) if pairs is None else list(pairs)
    p = ds["eta"].values[..., :3]
    n_t = p.shape[0]
    if not pairs:
        return np.zeros((n_t, 0)), np.zeros((n_t, 0))
    i, j = np.array(pairs).T
    actual = np.linalg.norm(p[:, i] - p[:, j], axis=-1)
    if "formation_offset" in ds:
        desired = np.broadcast_to(desired_distances(ds["formation_offset"].values, pairs), actual.shape)
    else:
        r = ds["eta_ref"].values[..., :3]
        desired = np.linalg.norm(r[:, i] - r[:, j], axis=-1)
    return actual, desired


def formation_error(ds: xr.Dataset, pairs=None) -> tuple[np.ndarray, np.ndarray]:
    """``(rms, max)`` over ``pairs`` of |d_ij - d*_ij| at every logged time, each ``(T,)`` m."""
    actual, desired = distances(ds, pairs)
    if actual.shape[1] == 0:
        zero = np.zeros(actual.shape[0])
        return zero, zero
    err = np.abs(actual - desired)
    return np.sqrt(np.mean(err**2, axis=1)), np.max(err, axis=1)


def _time_chunks(n_t: int, per_sample: int):
    step = max(1, _CHUNK // max(per_sample, 1))
    for start in range(0, n_t, step):
        yield slice(start, min(start + step, n_t))


def min_separation(ds: xr.Dataset) -> float | None:
    """Smallest distance between any two vehicles over the run (m); None for one vehicle.

    Memory stays bounded for any fleet: small fleets by index arrays over time chunks, large
    ones by a k-d tree per logged sample (nearest neighbour, O(N log N) each).
    """
    p = np.asarray(ds["eta"].values[..., :3], dtype=float)
    n_t, n = p.shape[0], p.shape[1]
    if n < 2:
        return None
    n_pairs = n * (n - 1) // 2
    best = np.inf
    if n_t * n_pairs <= ALL_PAIRS_BUDGET:
        i, j = np.triu_indices(n, k=1)
        for sl in _time_chunks(n_t, n_pairs):
            best = min(best, float(np.min(np.linalg.norm(p[sl, i] - p[sl, j], axis=-1))))
        return best
    from scipy.spatial import cKDTree

    for k in range(n_t):
        dist, _ = cKDTree(p[k]).query(p[k], k=2)
        best = min(best, float(np.min(dist[:, 1])))
    return best


def _all_pairs_summary(ds, after) -> tuple[dict | None, str | None]:
    """The all-pairs formation error summary, or ``(None, reason)`` when it is not affordable."""
    n_t, n = ds.sizes["time"], ds.sizes["vehicle"]
    n_pairs = n * (n - 1) // 2
    if n_pairs == 0:
        return None, "one vehicle: no pairs"
    if n_t * n_pairs > ALL_PAIRS_BUDGET:
        return None, (
            f"not computed: {n_pairs} pairs x {n_t} samples is more than the {ALL_PAIRS_BUDGET:.0e} distances "
            "the metrics compute; see formation_error_edges"
        )
    p = ds["eta"].values[..., :3]
    i, j = np.triu_indices(n, k=1)
    if "formation_offset" in ds:
        o = ds["formation_offset"].values
        desired = np.linalg.norm(o[i] - o[j], axis=-1)
    else:
        desired = None
        r = ds["eta_ref"].values[..., :3]
    rms, worst = np.empty(n_t), np.empty(n_t)
    for sl in _time_chunks(n_t, n_pairs):
        d_star = desired if desired is not None else np.linalg.norm(r[sl, i] - r[sl, j], axis=-1)
        err = np.abs(np.linalg.norm(p[sl, i] - p[sl, j], axis=-1) - d_star)
        rms[sl], worst[sl] = np.sqrt(np.mean(err**2, axis=1)), np.max(err, axis=1)
    return {
        "pairs": n_pairs,
        "rms_over_run_m": float(np.sqrt(np.mean(rms**2))),
        "max_over_run_m": float(np.max(worst)),
        "final_rms_m": float(rms[-1]),
        "final_max_m": float(worst[-1]),
        "max_after_settling_m": float(np.max(worst[after])),
    }, None


def settling_index(ok: np.ndarray) -> int | None:
    """First index from which ``ok`` (T,) stays true, or None."""
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return 0 if bad.size == 0 else int(bad[-1] + 1)


def settling_time(ds: xr.Dataset, tolerance_m: float = DEFAULT_TOLERANCE_M) -> float | None:
    """Formation settling time in s (criterion in the module docstring)."""
    ok = np.all(position_error(ds) <= tolerance_m, axis=1) & (formation_error(ds)[1] <= tolerance_m)
    i = settling_index(ok)
    return None if i is None else float(ds["time"].values[i])


def control_effort(ds: xr.Dataset) -> np.ndarray:
    """``(N,)`` integral of ||tau||^2 dt over the run, in N^2 s."""
    e = ds["control_effort"].values
    return e[-1] - e[0]


def _formation_summary(ds, pairs, after) -> dict | None:
    if not pairs:
        return None
    rms, worst = formation_error(ds, pairs)
    return {
        "pairs": len(pairs),
        "rms_over_run_m": float(np.sqrt(np.mean(rms**2))),
        "max_over_run_m": float(np.max(worst)),
        "final_rms_m": float(rms[-1]),
        "final_max_m": float(worst[-1]),
        "max_after_settling_m": float(np.max(worst[after])),
    }


def saturation_percent(ds: xr.Dataset) -> float:
    """Percentage (0-100) of logged (time, vehicle) samples with some DOF saturated (``saturated``)."""
    sat = np.asarray(ds["saturated"].values)
    return float(100.0 * np.mean(np.any(sat.reshape(sat.shape[0], sat.shape[1], -1) > 0, axis=-1)))


def parameter_error(ds: xr.Dataset, adapted_only: bool = False) -> np.ndarray | None:
    """``(T, N)`` relative estimate error ``||alpha_hat - alpha_true|| / ||alpha_true||`` (1), or None.

    None for a Result without estimates (no ``alpha_hat`` or no ``alpha_true``), and, with
    ``adapted_only`` (only the parameters with ``gamma > 0``), when none is adapted; a vehicle whose
    true parameters are all zero has no relative error and gets NaN.
    """
    if "alpha_hat" not in ds or "alpha_true" not in ds:
        return None
    est = np.asarray(ds["alpha_hat"].values, dtype=float)  # (T, N, P)
    true = np.broadcast_to(np.asarray(ds["alpha_true"].values, dtype=float), est.shape[1:])
    if adapted_only:
        if "gamma" not in ds:
            return None
        keep = np.broadcast_to(np.asarray(ds["gamma"].values) > 0, est.shape[-1:])
        if not np.any(keep):
            return None
        est, true = est[..., keep], true[..., keep]
    scale = np.linalg.norm(true, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(scale > 0, np.linalg.norm(est - true, axis=-1) / np.where(scale > 0, scale, 1.0), np.nan)


def _parameter_summary(ds, adapted_only: bool) -> dict | None:
    rel = parameter_error(ds, adapted_only)
    if rel is None:
        return None
    final, rms = rel[-1], np.sqrt(np.mean(rel**2, axis=0))
    n_params = ds.sizes["param"]
    if adapted_only:
        n_params = int(np.count_nonzero(np.broadcast_to(ds["gamma"].values > 0, (n_params,))))
    number = lambda v: None if not np.isfinite(v) else float(v)
    return {
        "parameters": n_params,
        "final_mean": number(np.mean(final)),
        "final_max": number(np.max(final)),
        "rms_over_run_mean": number(np.mean(rms)),
        "rms_over_run_max": number(np.max(rms)),
    }


def compute(ds: xr.Dataset, tolerance_m: float = DEFAULT_TOLERANCE_M) -> dict:
    """All metrics as a JSON-ready dict of a Result ``ds`` (what :func:`shoal.run` returns)."""
    if not isinstance(ds, xr.Dataset) or "time" not in ds.coords or "eta" not in ds:
        from shoal.errors import ParameterError

        raise ParameterError(
            f"metrics.compute() takes a Result (the xarray Dataset shoal.run returns, or result.nc opened with "
            f"xarray), got {type(ds).__name__}"
        )
    t = ds["time"].values
    names = [str(n) for n in ds["vehicle_name"].values]
    tracked = has_reference(ds)
    err = position_error(ds)
    edges = edge_pairs(ds)
    actual, desired = distances(ds, edges)
    t_settle = settling_time(ds, tolerance_m) if tracked else None
    after = t >= (t_settle if t_settle is not None else t[-1])
    effort = control_effort(ds)
    if tracked:
        all_pairs_summary, all_pairs_note = _all_pairs_summary(ds, after)
    else:
        all_pairs_summary, all_pairs_note = None, NO_REFERENCE_NOTE
    # Without a reference, eta_ref is no target: no entry measured against it.
    tracking = lambda v: float(v) if tracked else None
    # Column-wise over the fleet and the edges (one pass each, not one per vehicle: a fleet of
    # 10^5 vehicles has as many entries), then listed; the same numbers as entry by entry.
    rms = np.sqrt(np.mean(err**2, axis=0))
    peak_tau = np.max(np.abs(ds["tau"].values), axis=(0, 2))
    vehicles = {
        name: {
            "rms_position_error_m": tracking(r),
            "final_position_error_m": tracking(f),
            "max_abs_tau": float(p),
            "control_effort_N2s": float(e),
        }
        for name, r, f, p, e in zip(names, rms.tolist(), err[-1].tolist(), peak_tau.tolist(), np.asarray(effort).tolist())
    }
    derr = actual - desired
    worst_after = np.max(np.abs(derr[after]), axis=0) if len(edges) else np.zeros(0)
    pairs = {
        f"{names[i]}-{names[j]}": {
            "desired_distance_m": d,
            "final_distance_m": a,
            "initial_distance_error_m": tracking(e0),
            "max_abs_distance_error_after_settling_m": tracking(w),
        }
        for (i, j), d, a, e0, w in zip(
            edges, desired[-1].tolist(), actual[-1].tolist(), derr[0].tolist(), worst_after.tolist()
        )
    }
    out = {
        "scenario": str(ds.attrs.get("scenario_name", "")),
        "solver": str(ds.attrs.get("solver", "")),
        "vehicles_count": len(names),
        "duration_s": float(t[-1] - t[0]),
        "settling_tolerance_m": tolerance_m,
        "settling_time_s": t_settle,
        "settling_criterion": (
            f"earliest logged time after which every tracking error and every edge's distance "
            f"error stays within {tolerance_m} m"
        ),
        "tracking_error": {
            "rms_m": float(np.sqrt(np.mean(err**2))),
            "final_max_m": float(np.max(err[-1])),
            "max_after_settling_m": float(np.max(err[after])),
        }
        if tracked
        else None,
        "formation_error_edges": _formation_summary(ds, edges, after) if tracked else None,
        "formation_error_all_pairs": all_pairs_summary,
        "min_separation_m": min_separation(ds),
        "vehicles": vehicles,
        "neighbour_pairs": pairs,
        "control_effort_total_N2s": float(np.sum(effort)),
        "wall_time_s": float(ds.attrs.get("wall_time_s", float("nan"))),
        "compile_time_s": float(ds.attrs.get("compile_time_s", float("nan"))),
        "steps": int(ds.attrs.get("steps", 0)),
    }
    if not tracked:
        for key in ("settling_time", "tracking_error", "formation_error_edges"):
            out[f"{key}_note"] = NO_REFERENCE_NOTE
    if all_pairs_note is not None:
        out["formation_error_all_pairs_note"] = all_pairs_note
    out["parameter_error"] = _parameter_summary(ds, adapted_only=False)
    out["parameter_error_adapted"] = _parameter_summary(ds, adapted_only=True)
    if out["parameter_error"] is not None:
        out["parameter_error_definition"] = (
            "||alpha_hat - alpha_true|| / ||alpha_true|| per vehicle (1), at the end and RMS over the logged "
            "samples, mean and max over vehicles; _adapted: over the parameters with gamma > 0 only"
        )
        final = parameter_error(ds)[-1]
        for i, name in enumerate(names):
            vehicles[name]["parameter_error_final"] = None if not np.isfinite(final[i]) else float(final[i])
    if "saturated" in ds:
        out["actuator_saturation_percent"] = saturation_percent(ds)
        out["actuator_saturation_definition"] = (
            "percentage of logged samples, over all vehicles, in which the demand exceeds a limit in some DOF"
        )
    if tracked and len(edges) >= 2 and edges[0][1] == edges[1][0]:
        d01 = actual[:, 0] - actual[:, 1]
        a, b, c = names[edges[0][0]], names[edges[0][1]], names[edges[1][1]]
        out["distance_difference"] = {
            "definition": f"d({a},{b}) - d({b},{c}) - its desired value: the paper's Fig 13",
            "initial_m": float(d01[0] - (desired[0, 0] - desired[0, 1])),
            "final_m": float(d01[-1] - (desired[-1, 0] - desired[-1, 1])),
        }
    return out
