"""The current field seen from above, with the fleet's tracks: ``current_field.png``.

:func:`write_current_figure` draws, for a Result that logged a ``current`` (a run in an
environment with a current), up to three panels at the run's start, middle and end. Each shows,
north up and east to the right (m, {I}):

* grey arrows: the environment's current on a 15 x 15 grid over the area the fleet covered (its
  horizontal extent over the whole run, plus a margin), evaluated at that time and at the fleet's
  mean depth then (the field of a depth profile changes with depth; the title says which depth);
* each vehicle's track (thin, whole run; bold up to that time) and its position at that time;
* red arrows: the current each vehicle saw there (the Result's ``current``, horizontal part).

The environment is rebuilt from the scenario stored in the Result (``scenario_toml``) and bound
to the run like the simulation's (:func:`shoal.scenario.build.bind_environment`), so the grid shows
the same field the vehicles flew through. A current that is not a field in space (a Gauss-Markov
current with ``per_vehicle = true``: one independent realisation per vehicle) gets the vehicles'
arrows only. All arrows share one scale, shown by the key arrow. The vertical component is not
drawn (a panel subtitle gives its range when it is not zero).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shoal.errors import ParameterError, ShoalError
from shoal.plots.common import pixels, write_png

#: The file name :func:`write_current_figure` writes.
CURRENT_FIGURE = "current_field.png"
#: Resolution of the PNG, and its zlib level (1, the fastest; every level gives the same pixels).
DPI = 120
PNG_COMPRESS_LEVEL = 1
#: Grid points per side of the quiver of the field.
GRID = 15
#: Margin around the fleet's area, as a fraction of its larger side (and at least 2 m).
MARGIN = 0.12

__all__ = ["CURRENT_FIGURE", "current_field_figure", "write_current_figure"]


def write_current_figure(ds, folder) -> Path:
    """Draw :data:`CURRENT_FIGURE` from the Result ``ds`` (which must have ``current``) into ``folder``."""
    from matplotlib.figure import Figure

    fig = current_field_figure(Figure, ds)
    path = Path(folder) / CURRENT_FIGURE
    write_png(pixels(fig), path, dpi=DPI, compress_level=PNG_COMPRESS_LEVEL)
    fig.clear()
    return path


def _environment(ds):
    """The run's environment, bound as in the run, or ``None`` when the Result does not carry its scenario."""
    import tomllib

    from shoal.scenario import validate
    from shoal.scenario.build import bind_environment

    text = ds.attrs.get("scenario_toml")
    if not text:
        return None
    scenario = validate(tomllib.loads(text), "the Result's scenario")
    return bind_environment(scenario)


def _field(env, t: float, xs, ys, depth: float):
    """The current (north, east) on the grid ``xs`` x ``ys`` at time ``t`` and ``depth``, or ``None``."""
    import jax.numpy as jnp

    if env is None:
        return None
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    eta = np.zeros((gx.size, 6))
    eta[:, 0], eta[:, 1], eta[:, 2] = gx.ravel(), gy.ravel(), depth
    try:
        v = env.current(jnp.asarray(float(t)), jnp.asarray(eta))
    except ShoalError:  # not a field in space (one realisation per vehicle)
        return None
    v = np.asarray(v)
    return gx, gy, v[:, 0].reshape(gx.shape), v[:, 1].reshape(gx.shape)


def current_field_figure(Figure, ds):
    """The figure (see the module docstring) as a :class:`matplotlib.figure.Figure`."""
    if "current" not in ds:
        raise ParameterError("the Result has no current to draw (the run was in still water)")
    time = np.asarray(ds["time"].values, dtype=float)
    if time.size == 0:
        raise ParameterError("the Result has no samples to draw")
    pos = np.asarray(ds["eta"].values[..., :3], dtype=float)  # (T, N, 3)
    cur = np.asarray(ds["current"].values, dtype=float)  # (T, N, 3)
    env = _environment(ds)

    lo, hi = pos[..., :2].reshape(-1, 2).min(0), pos[..., :2].reshape(-1, 2).max(0)
    pad = max(MARGIN * float(np.max(hi - lo)), 2.0)
    lo, hi = lo - pad, hi + pad
    xs, ys = np.linspace(lo[0], hi[0], GRID), np.linspace(lo[1], hi[1], GRID)

    picks = sorted({0, time.size // 2, time.size - 1})
    fields = [_field(env, time[k], xs, ys, float(pos[k, :, 2].mean())) for k in picks]
    speeds = [np.hypot(cur[..., 0], cur[..., 1]).max()]
    speeds += [np.hypot(f[2], f[3]).max() for f in fields if f is not None]
    top = max(float(max(speeds)), 1e-12)
    # arrows of speed `top` are 0.9 grid cells long, in data units (m)
    cell = float(max(hi - lo)) / (GRID - 1)
    scale = top / (0.9 * cell)

    # panels as wide as the area's aspect asks (north up), within bounds
    ratio = float((hi[1] - lo[1]) / (hi[0] - lo[0]))
    panel = min(max(4.4 * ratio, 2.6), 6.5)
    fig = Figure(figsize=(panel * len(picks) + 0.9, 5.6), dpi=DPI, layout="constrained")
    axes = fig.subplots(1, len(picks), squeeze=False)[0]
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:olive")
    n = pos.shape[1]
    for ax, k, field in zip(axes, picks, fields, strict=True):
        q = None
        if field is not None:
            gx, gy, vn, ve = field
            # x axis east, y axis north: arrows (east, north)
            q = ax.quiver(gy, gx, ve, vn, color="0.55", angles="xy", scale_units="xy", scale=scale, width=0.004)
        for i in range(n):
            c = colors[i % len(colors)] if n <= len(colors) else "tab:blue"
            ax.plot(pos[:, i, 1], pos[:, i, 0], "-", color=c, linewidth=0.8, alpha=0.35)
            ax.plot(pos[: k + 1, i, 1], pos[: k + 1, i, 0], "-", color=c, linewidth=1.8)
        qv = ax.quiver(
            pos[k, :, 1], pos[k, :, 0], cur[k, :, 1], cur[k, :, 0],
            color="tab:red", angles="xy", scale_units="xy", scale=scale, width=0.007, zorder=5,
        )  # fmt: skip
        ax.plot(pos[k, :, 1], pos[k, :, 0], "o", color="k", markersize=2, zorder=4)
        key = q if q is not None else qv
        ax.set_xlim(lo[1], hi[1])
        ax.set_ylim(lo[0], hi[0])
        ax.set_aspect("equal")
        ax.set_xlabel("y, east (m)")
        where = f"t = {time[k]:g} s"
        if field is not None:
            where += f", field at z = {pos[k, :, 2].mean():.3g} m"
        w = cur[k, :, 2]
        if np.any(w != 0):
            where += f"\nvertical {w.min():.2g} to {w.max():.2g} m/s (down +)"
        ax.set_title(where, fontsize=10, loc="left")
    axes[0].set_ylabel("x, north (m)")
    title = "Current seen from above: field (grey), what each vehicle saw (red), tracks"
    if fields[0] is None:
        title = "Current each vehicle saw (red; one realisation per vehicle, no field), tracks"
    fig.suptitle(title, fontsize=12, x=0.01, ha="left")
    axes[-1].quiverkey(key, 0.93, 0.965, top, f"{top:.2g} m/s", labelpos="W", coordinates="figure")
    return fig
