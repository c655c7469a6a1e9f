"""What a run's report draws, as plain numbers: the 3-D view's frames and the figures' curves, decimated.

:func:`run_payload` returns ``(payload, arrays)``: ``payload`` a JSON-ready dict that names arrays by
key, ``arrays`` ``{key: numpy array}`` (sent as little-endian base64, :mod:`shoal.report.page`).

Decimation (each one is stated in the page, ``payload["notes"]``):

- 3-D view: at most :data:`MAX_FRAMES` frames, every k-th sample (the last included); at most :data:`MAX_VIEW_VEHICLES` vehicles, evenly spaced in index order (the edges drawn
  are those between drawn vehicles); the reference paths through at most :data:`REFERENCE_POINTS`
  points in all.
- Figures: at most :data:`MAX_SERIES_VEHICLES` vehicles, evenly spaced in index order. Every curve gets
  all samples when they fit :data:`SERIES_BYTES` (float32 values); otherwise each curve keeps, of each of
  ``bins`` equal time bins, its first, last, smallest and largest sample
  (:func:`shoal.plots.paper.envelope_indices`), so its extremes and spikes stay, and carries the indices
  of the samples it kept into the shared time array.
"""

from __future__ import annotations

import numpy as np

from shoal.kinematics import ETA_DOFS, NU_DOFS
from shoal.plots.common import active_dofs

#: Most frames of the 3-D view.
MAX_FRAMES = 250
#: Most vehicles the 3-D view draws (a larger fleet: this many, evenly spaced in index order).
MAX_VIEW_VEHICLES = 100
#: Most points of all reference paths of the 3-D view together.
REFERENCE_POINTS = 100_000
#: Most vehicles the figures draw (one colour each).
MAX_SERIES_VEHICLES = 4
#: Bytes of the figures' curves (float32 values plus kept-sample indices) above which curves are decimated.
SERIES_BYTES = 2_500_000
#: Shortest axis of the 3-D view's box, as a fraction of the longest.
MIN_ASPECT = 0.3
#: Frames of the 3-D view a trail spans.
TRAIL_FRAMES = 20
#: Symbols of the body forces and moments, in the 6-DOF layout.
FORCES = ("X", "Y", "Z", "K", "M", "N")


def evenly_spaced(n: int, most: int) -> np.ndarray:
    """``min(n, most)`` indices of ``range(n)`` evenly spaced, first and last included, ascending."""
    if n <= most:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, most)).astype(np.int64))


def every_kth(n: int, most: int) -> np.ndarray:
    """At most ``most`` (>= 2) indices of ``range(n)``: every k-th from 0, k as small as allows, and ``n - 1``
    (so the spacing is even, except before the last where it may be shorter)."""
    if n <= most:
        return np.arange(n)
    k = -(-(n - 1) // (most - 1))
    idx = np.arange(0, n, k)
    if idx[-1] != n - 1:
        idx = np.append(idx if idx.size < most else idx[:-1], n - 1)
    return idx


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


class _Arrays:
    """The arrays of a payload, keyed ``a0``, ``a1``, ... in the order added."""

    def __init__(self):
        self.values: dict[str, np.ndarray] = {}

    def add(self, values, dtype) -> str:
        key = f"a{len(self.values)}"
        self.values[key] = np.ascontiguousarray(values, dtype=dtype)
        return key


def run_payload(ds, metrics: dict | None = None) -> tuple[dict, dict[str, np.ndarray]]:
    """The payload and arrays of a run's report from the Result ``ds`` (see the module docstring)."""
    from shoal.errors import ParameterError

    time = np.asarray(ds["time"].values, dtype=float)
    n_vehicles = int(ds.sizes.get("vehicle", 0))
    if time.size == 0 or n_vehicles == 0:
        raise ParameterError("the Result has no samples or no vehicles to report")
    for var in ("eta", "nu", "tau", "eta_ref", "nu_ref"):
        if var not in ds:
            raise ParameterError(f"the Result has no `{var}`: not a result of `shoal run`")
    names = [str(n) for n in ds["vehicle_name"].values] if "vehicle_name" in ds.coords else [
        f"vehicle {i}" for i in range(n_vehicles)
    ]
    arrays = _Arrays()
    notes: list[str] = []
    dofs = active_dofs(ds)
    payload = {
        "time": arrays.add(time, "<f8"),
        "samples": int(time.size),
        "names": names,
        "view": _view(ds, time, names, dofs, arrays, notes),
        "figures": _figures(ds, time, names, dofs, arrays, notes),
        "notes": notes,
    }
    return payload, arrays.values


# --- the 3-D view -----------------------------------------------------------------------------------


def _view(ds, time, names, dofs, arrays: _Arrays, notes: list[str]) -> dict:
    from shoal.metrics import distances, edge_pairs

    n_t, n = time.size, len(names)
    frames = every_kth(n_t, MAX_FRAMES)
    drawn = evenly_spaced(n, MAX_VIEW_VEHICLES)
    if frames.size < n_t:
        notes.append(
            f"3-D view: {frames.size} frames of the {n_t} logged samples: one in {frames[1] - frames[0]} "
            f"(every {time[frames[1]] - time[0]:.4g} s) and the last."
        )
    if drawn.size < n:
        notes.append(f"3-D view: {drawn.size} of the {n} vehicles, evenly spaced in index order.")
    eta = np.asarray(ds["eta"].values)[frames][:, drawn]
    nu = np.asarray(ds["nu"].values)[frames][:, drawn]
    state = np.concatenate([eta, nu], axis=-1)  # (F, N, 12): x y z phi theta psi u v w p q r

    position = {int(v): k for k, v in enumerate(drawn)}
    edges = [(a, b) for a, b in edge_pairs(ds) if a != b and a in position and b in position]
    if edges:
        actual, desired = distances(ds, edges)
        edge_error = (actual - desired)[frames]  # (F, E) m
    else:
        edge_error = np.zeros((frames.size, 0))
    finite = edge_error[np.isfinite(edge_error)]
    error_scale = float(np.max(np.abs(finite))) if finite.size else 0.0

    ref = np.asarray(ds["eta_ref"].values)[:, drawn, :3]
    ref_samples = evenly_spaced(n_t, max(2, REFERENCE_POINTS // max(drawn.size, 1)))
    ref = ref[ref_samples]
    if ref_samples.size < n_t:
        notes.append(f"3-D view: each reference path through {ref_samples.size} of its {n_t} samples.")

    extent = [eta[..., :3], ref]
    lo = np.min([np.nanmin(e.reshape(-1, 3), axis=0) for e in extent], axis=0)
    hi = np.max([np.nanmax(e.reshape(-1, 3), axis=0) for e in extent], axis=0)
    span = float(np.max(hi - lo)) if np.all(np.isfinite(hi - lo)) else 1.0
    span = span if span > 0 else 1.0
    pad = np.maximum(0.05 * (hi - lo), 0.5)  # m, each axis by its own extent
    lo, hi = lo - pad, hi + pad
    span = float(np.max(hi - lo))
    # The box keeps the run's proportions, except that an axis shorter than MIN_ASPECT of the longest is
    # drawn that long (a formation a few metres deep on a path 60 m wide would be a flat sheet).
    aspect = np.maximum((hi - lo) / span, MIN_ASPECT)
    stretched = [ETA_DOFS[k] for k in range(3) if (hi[k] - lo[k]) / span < MIN_ASPECT]
    aspect_note = (
        f"The {' and '.join(stretched)} axis is drawn stretched, to {MIN_ASPECT:g} of the longest axis."
        if stretched
        else "The axes are drawn to scale."
    )
    return {
        "frames": int(frames.size),
        "frame_time": arrays.add(time[frames], "<f8"),
        "vehicles": [names[int(v)] for v in drawn],
        "state": arrays.add(state, "<f4"),
        "reference": arrays.add(np.transpose(ref, (1, 0, 2)), "<f4"),  # (N, R, 3)
        "reference_samples": int(ref_samples.size),
        "edges": [[position[a], position[b]] for a, b in edges],
        "edge_names": [f"{names[a]}-{names[b]}" for a, b in edges],
        "edge_error": arrays.add(edge_error, "<f4"),
        "error_scale": error_scale,
        "range": [[float(lo[k]), float(hi[k])] for k in range(3)],
        "aspect": [float(a) for a in aspect],
        "aspect_note": aspect_note,
        "heading_length": 0.04 * span,
        "trail_frames": TRAIL_FRAMES,
        "eta_dofs": [ETA_DOFS[i] for i in dofs],
        "nu_dofs": [NU_DOFS[i] for i in dofs],
        "dofs": list(dofs),
    }


# --- the figures ------------------------------------------------------------------------------------


def _figures(ds, time, names, dofs, arrays: _Arrays, notes: list[str]) -> list[dict]:
    from shoal.metrics import distances, edge_pairs

    n = len(names)
    chosen = [int(v) for v in evenly_spaced(n, MAX_SERIES_VEHICLES)]
    if len(chosen) < n:
        notes.append(
            f"Figures: {len(chosen)} of the {n} vehicles ({', '.join(names[v] for v in chosen)}), evenly spaced "
            "in index order."
        )
    eta, eta_ref = np.asarray(ds["eta"].values), np.asarray(ds["eta_ref"].values)
    nu, nu_ref = np.asarray(ds["nu"].values), np.asarray(ds["nu_ref"].values)
    tau = np.asarray(ds["tau"].values)
    tau_cmd = np.asarray(ds["tau_cmd"].values) if "tau_cmd" in ds else None
    if tau_cmd is not None and np.array_equal(tau_cmd, tau):
        tau_cmd = None

    def pose(values, i):
        return np.degrees(values) if i >= 3 else values

    def pose_error(i, v):
        d = eta[:, v, i] - eta_ref[:, v, i]
        return np.degrees(wrap(d)) if i >= 3 else d

    def eta_label(i, suffix=""):
        d = ETA_DOFS[i]
        unit = "deg" if i >= 3 else ("m, down" if d == "z" else "m")
        return f"{d}{suffix} ({unit})"

    def nu_label(i, suffix=""):
        return f"{NU_DOFS[i]}{suffix} ({'m/s' if i < 3 else 'rad/s'})"

    def per_vehicle(rows_spec):
        """``rows_spec``: [(ylabel, [(kind, values(v)) ...])] -> rows of curves, one colour per vehicle."""
        rows = []
        for ylabel, curves in rows_spec:
            row = []
            for v in chosen:
                for kind, values in curves:
                    row.append({"vehicle": names[v], "kind": kind, "values": values(v)})
            rows.append({"ylabel": ylabel, "curves": row})
        return rows

    attitude = "heading" if [i for i in dofs if i >= 3] == [5] else "attitude"
    figures = [
        {
            "id": "fig-pose",
            "title": f"Position and {attitude}: actual (solid) and reference (dashed), Fig. 6",
            "rows": per_vehicle(
                [
                    (
                        eta_label(i),
                        [
                            ("reference", lambda v, i=i: pose(eta_ref[:, v, i], i)),
                            ("actual", lambda v, i=i: pose(eta[:, v, i], i)),
                        ],
                    )
                    for i in dofs
                ]
            ),
        },
        {
            "id": "fig-pose-errors",
            "title": f"Position and {attitude} errors, angles wrapped to [-180, 180) deg, Fig. 8",
            "rows": per_vehicle(
                [(eta_label(i, f" - {ETA_DOFS[i]}_ref"), [("error", lambda v, i=i: pose_error(i, v))]) for i in dofs]
            ),
        },
        {
            "id": "fig-velocities",
            "title": "Body velocities: actual (solid) and reference (dashed), Fig. 7",
            "rows": per_vehicle(
                [
                    (
                        nu_label(i),
                        [("reference", lambda v, i=i: nu_ref[:, v, i]), ("actual", lambda v, i=i: nu[:, v, i])],
                    )
                    for i in dofs
                ]
            ),
        },
        {
            "id": "fig-velocity-errors",
            "title": "Body velocity errors, Fig. 9",
            "rows": per_vehicle(
                [
                    (nu_label(i, f" - {NU_DOFS[i]}_ref"), [("error", lambda v, i=i: nu[:, v, i] - nu_ref[:, v, i])])
                    for i in dofs
                ]
            ),
        },
    ]
    force_curves = [("delivered" if tau_cmd is not None else "commanded", lambda v, i: tau[:, v, i])]
    if tau_cmd is not None:
        force_curves.append(("demanded", lambda v, i: tau_cmd[:, v, i]))
    figures.append(
        {
            "id": "fig-forces",
            "title": "Forces and moments"
            + (": delivered (solid) and demanded (dashed)" if tau_cmd is not None else ", commanded")
            + ", Fig. 10",
            "rows": per_vehicle(
                [
                    (
                        f"{FORCES[i]} ({'N' if i < 3 else 'N m'})",
                        [(kind, lambda v, i=i, f=f: f(v, i)) for kind, f in force_curves],
                    )
                    for i in dofs
                ]
            ),
        }
    )
    edges = [(a, b) for a, b in edge_pairs(ds) if a != b]
    if edges:
        actual, desired = distances(ds, edges)
        pair_b = next((k for k, e in enumerate(edges) if e != edges[0]), None)
        rows = []
        for k in [0] + ([pair_b] if pair_b is not None else []):
            a, b = edges[k]
            label = f"d({names[a]}-{names[b]})"
            rows.append(
                {
                    "ylabel": f"{label} (m)",
                    "curves": [
                        {"vehicle": None, "kind": "reference", "name": f"{label} desired", "values": desired[:, k]},
                        {"vehicle": None, "kind": "actual", "name": label, "values": actual[:, k]},
                    ],
                }
            )
        if pair_b is not None:
            a, b = edges[pair_b]
            diff = f"d({names[edges[0][0]]}-{names[edges[0][1]]}) - d({names[a]}-{names[b]})"
            rows.append(
                {
                    "ylabel": f"{diff} (m)",
                    "curves": [{"vehicle": None, "kind": "actual", "name": diff, "values": actual[:, 0] - actual[:, pair_b]}],
                }
            )
        with np.errstate(invalid="ignore"):
            worst = np.max(np.abs(actual - desired), axis=1)
        rows.append(
            {
                "ylabel": "max |d - d*| (m)",
                "curves": [
                    {"vehicle": None, "kind": "actual", "name": f"largest distance error over the {len(edges)} edges",
                     "values": worst}
                ],
            }
        )
        figures.append(
            {"id": "fig-distances", "title": "Formation distances, Figs. 11-13, and the largest edge error", "rows": rows}
        )
    _encode_curves(figures, time, arrays, notes)
    return figures


def _encode_curves(figures: list[dict], time: np.ndarray, arrays: _Arrays, notes: list[str]) -> None:
    """Replace each curve's ``values`` by array keys ``y`` (and ``x``, indices into the time array, where
    the curve is decimated), within :data:`SERIES_BYTES` (see the module docstring)."""
    from shoal.plots.paper import envelope_indices

    curves = [c for f in figures for r in f["rows"] for c in r["curves"]]
    n_t = time.size
    index_dtype = "<u2" if n_t < 2**16 else "<u4"
    index_bytes = 2 if n_t < 2**16 else 4
    full = len(curves) * n_t * 4
    bins = None
    if full > SERIES_BYTES:
        points = SERIES_BYTES // max(len(curves) * (4 + index_bytes), 1)
        bins = max(points // 4, 16)
    kept = []
    for c in curves:
        values = np.asarray(c.pop("values"), dtype=float)
        if bins is None:
            c["y"] = arrays.add(values, "<f4")
            continue
        idx = envelope_indices(time, values, bins)
        kept.append(idx.size)
        c["y"] = arrays.add(values[idx], "<f4")
        c["x"] = arrays.add(idx, index_dtype)
    if bins is not None:
        notes.append(
            f"Figures: each curve through at most {4 * bins} of the {n_t} logged samples: the first, last, smallest "
            f"and largest of each of {bins} equal time bins, so extremes and spikes stay "
            f"(on average {np.mean(kept):.0f} samples kept per curve)."
        )
