"""What the figure modules share: drawing a Figure to pixels, writing them as PNG, and which degrees of
freedom a Result's vehicles move.

Only the standard library and NumPy are imported at module level (the figure worker,
:mod:`shoal.plots.worker`, imports the figure modules without jax or xarray); matplotlib, the vehicle
models and the kinematics are imported where they are used.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from shoal.files import write_atomic

__all__ = ["active_dofs", "model_name", "pixels", "write_png"]

#: The Result's variables whose values the fallback of :func:`active_dofs` reads.
_MOTION = ("eta", "nu", "eta_ref", "nu_ref")


def pixels(fig) -> np.ndarray:
    """Draw ``fig`` on an Agg canvas and return a copy of its RGBA pixels (H, W, 4)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return np.array(canvas.buffer_rgba(), copy=True)


def write_png(image: np.ndarray, path: Path, *, dpi: float, compress_level: int) -> None:
    """Encode the RGBA ``image`` as PNG (``dpi`` in its metadata, zlib level ``compress_level``) into
    ``path`` atomically (the bytes ``savefig`` writes). A failure leaves whatever was at ``path``
    untouched."""
    from matplotlib.image import imsave

    def write(tmp):
        imsave(tmp, image, format="png", dpi=dpi, pil_kwargs={"compress_level": compress_level})

    write_atomic(Path(path), write)


def model_name(ds) -> str | None:
    """The vehicle model of the run (``[model] name`` of the scenario the Result carries in its attribute
    ``scenario_toml``), or ``None`` for a Result without one (or with a scenario that does not parse)."""
    text = ds.attrs.get("scenario_toml")
    if not isinstance(text, str) or not text:
        return None
    try:
        model = tomllib.loads(text).get("model")
    except tomllib.TOMLDecodeError:
        return None
    name = model.get("name") if isinstance(model, dict) else None
    return name if isinstance(name, str) else None


def active_dofs(ds) -> tuple[int, ...]:
    """Indices (in the 6-DOF layout, :data:`shoal.kinematics.ETA_DOFS` / ``NU_DOFS``) of the degrees of
    freedom the Result's vehicles move, ascending.

    The run's vehicle model (:func:`model_name`) declares them (``active_dofs`` of its class in
    :data:`shoal.vehicles.MODELS`): (0, 1, 2, 5), x y z psi / u v w r, for the paper's 4-DOF model, all six
    for the REMUS 100 and the BlueROV2 Heavy. A Result that does not name a model this Shoal knows (a file
    written without the scenario, a plugin model not installed) gets the DOFs whose values in ``eta``,
    ``nu``, ``eta_ref`` or ``nu_ref`` are not all zero, or all six when none is.
    """
    name = model_name(ds)
    if name is not None:
        from shoal.errors import ShoalError
        from shoal.vehicles import MODELS

        try:
            declared = getattr(MODELS[name], "active_dofs", range(6))  # a model that does not say moves all six
        except ShoalError:  # not registered here: read the values instead
            declared = None
        if declared is not None:
            return tuple(sorted({int(i) for i in declared}))
    moved = np.zeros(6, dtype=bool)
    for var in _MOTION:
        if var in ds and ds[var].ndim >= 1 and ds[var].shape[-1] == 6:
            values = np.asarray(ds[var].values).reshape(-1, 6)
            moved |= np.any(values != 0, axis=0)  # NaN counts as moved: it is drawn
    return tuple(int(i) for i in np.flatnonzero(moved)) or tuple(range(6))
