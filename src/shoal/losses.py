"""Metrics as JAX functions of a logged trajectory: differentiable, jit- and vmap-able losses.

The same definitions as :mod:`shoal.metrics` (which reads a Result with NumPy), written in
``jax.numpy`` (float64) on a dict ``values`` of logged arrays with the Result's variable names
and shapes, the log times ``t`` (T,) and a small static :class:`LossSpec`:

* ``eta``, ``eta_ref`` (T, N, 6): pose and reference pose (m; rad), earth-fixed NED;
* ``tau`` (T, N, 6): the delivered force (N; N m);
* ``control_effort`` (T, N): ``integral ||tau||^2 dt`` from the start (N^2 s);
* where the actuators have limits (``LossSpec.has_saturation``): ``saturated`` (T, N, 6), 1 where
  the demand exceeds the DOF's limit, and ``tau_cmd`` (T, N, 6), the demand (N; N m).

Every function is pure: no Python control flow on values, so ``jax.grad``, ``jax.jit`` and
``jax.vmap`` apply. The spec is static (a hashable frozen dataclass registered as a static
pytree), so it may be passed to a jitted function as an ordinary argument.

Windows: the functions that take ``after`` (s) use only the logged samples with ``t >= after``
(a mask, so ``after`` may be traced), to leave out the initial transient; ``after = 0`` is the
whole run. A window that holds no sample gives NaN. The ``final_*`` losses read the last sample
whatever ``after`` is, and :func:`settling_time` always reads the whole run.

Exact and smooth: the exact maxima and minima (``*_max_m``, ``min_separation``) have gradients
almost everywhere (that of the extreme entry), the counts (:func:`saturation_percent`) and
:func:`settling_time` have zero gradient almost everywhere; :func:`min_separation_smooth` and
:func:`saturation_percent_smooth` are smooth surrogates for optimising them, not the metrics.

:func:`compute` gives every loss at once; its names and units are in its docstring. Its numbers
equal :func:`shoal.metrics.compute`'s (metrics.json) to rounding: the table in the docstring of
:func:`compute` says which entry each one is.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

#: Default temperature (m) of :func:`min_separation_smooth`'s soft minimum.
DEFAULT_SOFTMIN_TEMPERATURE_M = 0.1
#: Default width of :func:`saturation_percent_smooth`'s sigmoid, as a fraction of the limit.
DEFAULT_SATURATION_WIDTH = 0.05
#: The Result variables a loss reads (:func:`values_from_result` takes those present).
VALUE_NAMES = ("eta", "eta_ref", "tau", "control_effort", "saturated", "tau_cmd")


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class LossSpec:
    """What a trajectory's losses need besides its arrays; static (hashable, no arrays).

    Attributes:
        n_vehicles: N.
        pairs: the formation's edges ``((i, j), ...)`` (the Result's ``pair_i``/``pair_j``).
        offsets: the formation's slots ``((along, cross, down), ...)`` (N of them, m), from which
            the desired distances ``||o_i - o_j||`` are computed; ``None``: the desired distance
            of a pair is ``||p_ref,i - p_ref,j||`` at each logged time (a Result without geometry).
        has_reference: whether ``eta_ref`` is a reference the vehicles were steered to (False for
            an open-loop run: :func:`shoal.metrics.has_reference`); without one, :func:`compute`
            leaves out the tracking, formation and settling losses, as metrics.json does.
        has_saturation: whether ``values`` holds ``saturated`` (actuators with limits).
        tau_limits: the demand's per-DOF limits (6 entries, N; N m; ``inf`` for none), for
            :func:`saturation_percent_smooth`; ``None`` where the Result has none (or no ``tau_cmd``).
        tolerance_m: the settling tolerance (m).
        all_pairs: whether :func:`compute` gives the formation error over all pairs too
            (:func:`spec_from_result`: where metrics.json does, up to ``metrics.ALL_PAIRS_BUDGET``).
        softmin_temperature_m: :func:`min_separation_smooth`'s temperature (m).
        saturation_width: :func:`saturation_percent_smooth`'s sigmoid width (fraction of a limit).
    """

    n_vehicles: int
    pairs: tuple[tuple[int, int], ...]
    offsets: tuple[tuple[float, float, float], ...] | None = None
    has_reference: bool = True
    has_saturation: bool = False
    tau_limits: tuple[float, ...] | None = None
    tolerance_m: float = 0.05
    all_pairs: bool = True
    softmin_temperature_m: float = DEFAULT_SOFTMIN_TEMPERATURE_M
    saturation_width: float = DEFAULT_SATURATION_WIDTH

    def every_pair(self) -> tuple[tuple[int, int], ...]:
        """Every pair ``(i, j)``, i < j."""
        n = self.n_vehicles
        return tuple((i, j) for i in range(n) for j in range(i + 1, n))


# -- from a Result --------------------------------------------------------------------------------


def spec_from_result(ds, tolerance_m: float | None = None, **overrides) -> LossSpec:
    """The :class:`LossSpec` of a Result ``ds`` (what :func:`shoal.run` returns); ``overrides``: its
    other fields (``softmin_temperature_m=...``)."""
    from shoal import metrics

    offsets = None
    if "formation_offset" in ds:
        offsets = tuple(tuple(float(c) for c in row) for row in np.asarray(ds["formation_offset"].values))
    limits = None
    if "tau_cmd" in ds and "tau_limits" in ds:
        limits = tuple(float(v) for v in np.broadcast_to(np.asarray(ds["tau_limits"].values, dtype=float), (6,)))
    n = int(ds.sizes["vehicle"])
    fields = {
        "n_vehicles": n,
        "pairs": tuple(metrics.edge_pairs(ds)),
        "offsets": offsets,
        "has_reference": metrics.has_reference(ds),
        "has_saturation": "saturated" in ds,
        "tau_limits": limits,
        "tolerance_m": float(metrics.DEFAULT_TOLERANCE_M if tolerance_m is None else tolerance_m),
        # as metrics.json: no all-pairs error beyond the distances the metrics compute
        "all_pairs": ds.sizes["time"] * n * (n - 1) // 2 <= metrics.ALL_PAIRS_BUDGET,
    }
    fields.update(overrides)
    return LossSpec(**fields)


def spec_from_built(b, tolerance_m: float | None = None, **overrides) -> LossSpec:
    """The :class:`LossSpec` of a built run (:class:`shoal.scenario.build.Built`), before it runs:
    the same as :func:`spec_from_result` of its Result (the losses of ``shoal.compile``)."""
    from shoal import metrics

    system = b.system
    n = len(b.names)
    variables, constants = system.variables(), system.constants()
    limits = None
    if "tau_cmd" in variables and "tau_limits" in constants:
        limits = tuple(float(v) for v in np.broadcast_to(np.asarray(constants["tau_limits"].values, dtype=float), (6,)))
    fields = {
        "n_vehicles": n,
        "pairs": tuple((int(i), int(j)) for i, j in b.pairs),
        "offsets": tuple(tuple(float(c) for c in row) for row in np.asarray(system.formation.offsets, dtype=float)),
        # what metrics.has_reference reads from a Result's scenario: the controller's class says
        "has_reference": bool(system.controller.tracks_reference),
        "has_saturation": "saturated" in variables,
        "tau_limits": limits,
        "tolerance_m": float(metrics.DEFAULT_TOLERANCE_M if tolerance_m is None else tolerance_m),
        "all_pairs": len(b.settings.log_times()) * n * (n - 1) // 2 <= metrics.ALL_PAIRS_BUDGET,
    }
    fields.update(overrides)
    return LossSpec(**fields)


def values_from_result(ds) -> dict:
    """``{name: jnp array}`` of the Result's variables a loss reads (:data:`VALUE_NAMES`), float64."""
    return {k: jnp.asarray(np.asarray(ds[k].values, dtype=float)) for k in VALUE_NAMES if k in ds}


def from_result(ds, tolerance_m: float | None = None, **overrides):
    """``(values, t, spec)`` of a Result: the arguments of :func:`compute`."""
    return values_from_result(ds), jnp.asarray(np.asarray(ds["time"].values, dtype=float)), spec_from_result(
        ds, tolerance_m, **overrides
    )


# -- building blocks ------------------------------------------------------------------------------


def _window(t, after):
    """``(T,)`` float weights: 1 at the logged samples with ``t >= after``, else 0."""
    return (jnp.asarray(t) >= after).astype(jnp.float64)


def _mean_over(x, w):
    """Weighted mean over the first axis (time) and the mean over the rest; NaN for an empty window."""
    per_t = jnp.mean(x.reshape(x.shape[0], -1), axis=1)
    return jnp.sum(w * per_t) / jnp.sum(w)


def _max_over(x, w):
    """Largest entry over the window's samples; NaN for an empty window."""
    per_t = jnp.max(x.reshape(x.shape[0], -1), axis=1)
    inside = jnp.where(w > 0, per_t, -jnp.inf)
    return jnp.where(jnp.any(w > 0), jnp.max(inside), jnp.nan)


def _min_over(x, w):
    return -_max_over(-x, w)


def _first_in_window(x, w):
    """``x`` at the first sample of the window (first axis); NaN for an empty window."""
    k = jnp.argmax(w > 0)
    return jnp.where(jnp.any(w > 0), jnp.take(x, k, axis=0), jnp.nan)


def _pair_index(pairs):
    i, j = np.asarray(pairs, dtype=int).reshape(-1, 2).T
    return i, j


def position_error_sq(values) -> jnp.ndarray:
    """``(T, N)`` squared tracking error ``||p - p_ref||^2`` (m^2), p = (x, y, z)."""
    d = values["eta"][..., :3] - values["eta_ref"][..., :3]
    return jnp.sum(d**2, axis=-1)


def position_error(values) -> jnp.ndarray:
    """``(T, N)`` tracking error ``||p - p_ref||`` (m) (:func:`shoal.metrics.position_error`)."""
    return jnp.sqrt(position_error_sq(values))


def pair_distances(values, pairs) -> jnp.ndarray:
    """``(T, P)`` distances ``||p_i - p_j||`` (m) of ``pairs``."""
    i, j = _pair_index(pairs)
    p = values["eta"][..., :3]
    return jnp.sqrt(jnp.sum((p[:, i] - p[:, j]) ** 2, axis=-1))


def desired_distances(values, spec: LossSpec, pairs) -> jnp.ndarray:
    """``(T, P)`` or ``(P,)`` desired distances (m): ``||o_i - o_j||`` of the spec's offsets, else
    ``||p_ref,i - p_ref,j||`` at each logged time."""
    i, j = _pair_index(pairs)
    if spec.offsets is not None:
        o = jnp.asarray(spec.offsets, dtype=jnp.float64)
        return jnp.sqrt(jnp.sum((o[i] - o[j]) ** 2, axis=-1))
    r = values["eta_ref"][..., :3]
    return jnp.sqrt(jnp.sum((r[:, i] - r[:, j]) ** 2, axis=-1))


def distance_error(values, spec: LossSpec, pairs=None) -> jnp.ndarray:
    """``(T, P)`` signed distance error ``d_ij - d*_ij`` (m) of ``pairs`` (default: the edges)."""
    pairs = spec.pairs if pairs is None else tuple(pairs)
    return pair_distances(values, pairs) - desired_distances(values, spec, pairs)


def _pairs(spec: LossSpec, all_pairs: bool):
    return spec.every_pair() if all_pairs else spec.pairs


# -- the losses -----------------------------------------------------------------------------------


def tracking_rms(values, t, after=0.0):
    """RMS tracking error over the window's samples and all vehicles (m): ``tracking_error.rms_m``."""
    return jnp.sqrt(_mean_over(position_error_sq(values), _window(t, after)))


def tracking_max(values, t, after=0.0):
    """Largest tracking error over the window and all vehicles (m); ``after`` = the settling time
    gives ``tracking_error.max_after_settling_m``."""
    return jnp.sqrt(_max_over(position_error_sq(values), _window(t, after)))  # sqrt after max: finite gradients


def tracking_final_max(values):
    """Largest tracking error at the last logged sample (m): ``tracking_error.final_max_m``."""
    return jnp.sqrt(jnp.max(position_error_sq(values)[-1]))


def formation_rms(values, t, spec: LossSpec, after=0.0, all_pairs: bool = False):
    """RMS of ``d_ij - d*_ij`` over the window and the edges (or all pairs) (m):
    ``formation_error_edges.rms_over_run_m`` (``formation_error_all_pairs``)."""
    err = distance_error(values, spec, _pairs(spec, all_pairs))
    return jnp.sqrt(_mean_over(err**2, _window(t, after)))


def formation_max(values, t, spec: LossSpec, after=0.0, all_pairs: bool = False):
    """Largest ``|d_ij - d*_ij|`` over the window and the edges (or all pairs) (m):
    ``max_over_run_m``, or ``max_after_settling_m`` with ``after`` = the settling time."""
    err = distance_error(values, spec, _pairs(spec, all_pairs))
    return _max_over(jnp.abs(err), _window(t, after))


def formation_final_rms(values, spec: LossSpec, all_pairs: bool = False):
    """RMS of ``d_ij - d*_ij`` over the edges (or all pairs) at the last sample (m): ``final_rms_m``."""
    err = distance_error(values, spec, _pairs(spec, all_pairs))[-1]
    return jnp.sqrt(jnp.mean(err**2))


def formation_final_max(values, spec: LossSpec, all_pairs: bool = False):
    """Largest ``|d_ij - d*_ij|`` over the edges (or all pairs) at the last sample (m): ``final_max_m``."""
    return jnp.max(jnp.abs(distance_error(values, spec, _pairs(spec, all_pairs))[-1]))


def settling_time(values, t, spec: LossSpec):
    """The earliest logged time from which every tracking error and every edge's distance error stays
    within ``spec.tolerance_m`` (s); NaN if it never settles (metrics.json: ``null``).

    Exact, a step function of the trajectory: its gradient is zero almost everywhere.
    """
    tol = spec.tolerance_m
    ok = jnp.all(position_error(values) <= tol, axis=1)
    if spec.pairs:  # static: the spec's edges
        ok = ok & jnp.all(jnp.abs(distance_error(values, spec)) <= tol, axis=1)
    stays = jnp.flip(jnp.cumprod(jnp.flip(ok.astype(jnp.int32)))) > 0
    return jnp.where(stays[-1], jnp.asarray(t)[jnp.argmax(stays)], jnp.nan)


def control_effort_total(values, t, after=0.0):
    """``sum_i integral ||tau_i||^2 dt`` over the window, from its first logged sample to the end
    (N^2 s): ``control_effort_total_N2s``. Linear in ``control_effort``."""
    e = values["control_effort"]
    return jnp.sum(e[-1] - _first_in_window(e, _window(t, after)))


def max_abs_tau(values, t, after=0.0):
    """Largest |tau| entry over the window, vehicles and DOFs (N or N m): the largest of the
    vehicles' ``max_abs_tau``."""
    return _max_over(jnp.abs(values["tau"]), _window(t, after))


def saturation_percent(values, t, after=0.0):
    """Percentage (0-100) of the window's (time, vehicle) samples with some DOF saturated:
    ``actuator_saturation_percent``.

    Exact, a count: its gradient is zero almost everywhere (use :func:`saturation_percent_smooth`).
    """
    sat = values["saturated"]
    hit = jnp.any(sat.reshape(sat.shape[0], sat.shape[1], -1) > 0, axis=-1).astype(jnp.float64)
    return 100.0 * _mean_over(hit, _window(t, after))


def saturation_percent_smooth(values, t, spec: LossSpec, after=0.0, width=None):
    """Smooth surrogate of :func:`saturation_percent` (0-100) from the demand ``tau_cmd`` and the
    spec's ``tau_limits``: DOF k of a sample counts ``sigmoid((|tau_cmd_k| / L_k - 1) / width)``
    (``width``: fraction of the limit, default ``spec.saturation_width``; a DOF without a limit
    counts 0), and a sample ``1 - prod_k (1 - that)`` (a smooth "any DOF"). It tends to the exact
    percentage as ``width -> 0`` away from demands at the limit; it is a surrogate for gradients,
    not the metric.
    """
    if spec.tau_limits is None:
        raise ValueError("saturation_percent_smooth needs the demand's limits (LossSpec.tau_limits) and tau_cmd")
    width = spec.saturation_width if width is None else width
    lim = np.asarray(spec.tau_limits, dtype=float)
    limited = np.isfinite(lim)
    util = jnp.abs(values["tau_cmd"]) / jnp.asarray(np.where(limited, lim, 1.0))
    part = jnp.where(jnp.asarray(limited), jax.nn.sigmoid((util - 1.0) / width), 0.0)
    soft_any = 1.0 - jnp.prod(1.0 - part, axis=-1)
    return 100.0 * _mean_over(soft_any, _window(t, after))


def min_separation(values, t, after=0.0):
    """Smallest distance between any two vehicles over the window (m): ``min_separation_m``.
    Needs two vehicles."""
    n = values["eta"].shape[1]
    pairs = tuple((i, j) for i in range(n) for j in range(i + 1, n))
    return _min_over(pair_distances(values, pairs), _window(t, after))


def min_separation_smooth(values, t, after=0.0, temperature=DEFAULT_SOFTMIN_TEMPERATURE_M):
    """Smooth surrogate of :func:`min_separation` (m): the soft minimum
    ``-T log sum exp(-d / T)`` over the window's samples and all pairs, at temperature ``T`` (m).

    A lower bound: ``min d - T log K <= soft-min <= min d`` for the K (time, pair) distances in the
    window, so it is within ``T log K`` of the exact minimum (0.1 m x log(3000) = 0.8 m for three
    vehicles and 1000 samples); its gradient weighs every near-minimal distance, not only the
    smallest. A surrogate for gradients, not the metric.
    """
    n = values["eta"].shape[1]
    pairs = tuple((i, j) for i in range(n) for j in range(i + 1, n))
    d = pair_distances(values, pairs)
    w = _window(t, after)
    z = jnp.where(w[:, None] > 0, -d / temperature, -jnp.inf)
    return jnp.where(jnp.any(w > 0), -temperature * jax.scipy.special.logsumexp(z), jnp.nan)


# -- everything at once ---------------------------------------------------------------------------


def compute(values, t, spec: LossSpec, after=0.0) -> dict:
    """Every loss of a trajectory as ``{name: scalar}`` (jnp float64); windowed ones over ``t >= after``.

    Names, units and the metrics.json entry each equals (``after = 0``; with ``after`` = the
    settling time the ``*_max_m`` ones equal the ``max_after_settling_m`` entries):

    =====================================  ======  ===============================================
    ``tracking_rms_m``                     m       ``tracking_error.rms_m``
    ``tracking_max_m``                     m       largest tracking error in the window
    ``tracking_final_max_m``               m       ``tracking_error.final_max_m``
    ``formation_edges_rms_m``              m       ``formation_error_edges.rms_over_run_m``
    ``formation_edges_max_m``              m       ``formation_error_edges.max_over_run_m``
    ``formation_edges_final_rms_m``        m       ``formation_error_edges.final_rms_m``
    ``formation_edges_final_max_m``        m       ``formation_error_edges.final_max_m``
    ``formation_all_pairs_*``              m       the same four of ``formation_error_all_pairs``
    ``settling_time_s``                    s       ``settling_time_s`` (NaN for never: ``null``)
    ``control_effort_total_N2s``           N^2 s   ``control_effort_total_N2s``
    ``max_abs_tau``                        N, N m  largest of ``vehicles.*.max_abs_tau``
    ``min_separation_m``                   m       ``min_separation_m``
    ``min_separation_smooth_m``            m       soft minimum (surrogate, a lower bound)
    ``actuator_saturation_percent``        %       ``actuator_saturation_percent``
    ``actuator_saturation_percent_smooth`` %       sigmoid surrogate (needs ``tau_limits``)
    =====================================  ======  ===============================================

    Left out where the run lacks them, as metrics.json: the tracking, formation and settling entries
    without a reference (``spec.has_reference`` False, an open-loop run), the formation entries
    without pairs, the separation with one vehicle, the saturation without limits (the surrogate
    also without ``tau_limits``), the all-pairs ones with ``spec.all_pairs`` False.
    """
    out = {}
    if spec.has_reference:
        out["tracking_rms_m"] = tracking_rms(values, t, after)
        out["tracking_max_m"] = tracking_max(values, t, after)
        out["tracking_final_max_m"] = tracking_final_max(values)
        groups = [("edges", False)] if spec.pairs else []
        if spec.all_pairs and spec.n_vehicles >= 2:
            groups.append(("all_pairs", True))
        for label, every in groups:
            out[f"formation_{label}_rms_m"] = formation_rms(values, t, spec, after, every)
            out[f"formation_{label}_max_m"] = formation_max(values, t, spec, after, every)
            out[f"formation_{label}_final_rms_m"] = formation_final_rms(values, spec, every)
            out[f"formation_{label}_final_max_m"] = formation_final_max(values, spec, every)
        out["settling_time_s"] = settling_time(values, t, spec)
    out["control_effort_total_N2s"] = control_effort_total(values, t, after)
    out["max_abs_tau"] = max_abs_tau(values, t, after)
    if spec.n_vehicles >= 2:
        out["min_separation_m"] = min_separation(values, t, after)
        out["min_separation_smooth_m"] = min_separation_smooth(values, t, after, spec.softmin_temperature_m)
    if spec.has_saturation:
        out["actuator_saturation_percent"] = saturation_percent(values, t, after)
        if spec.tau_limits is not None:
            out["actuator_saturation_percent_smooth"] = saturation_percent_smooth(values, t, spec, after)
    return out
