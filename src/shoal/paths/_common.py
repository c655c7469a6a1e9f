"""Helpers shared by the paths: parameter validation and the time argument."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from shoal.errors import ParameterError


def validate(obj, **specs) -> None:
    """Check and normalise the fields of the frozen dataclass ``obj`` in place.

    Each keyword names a field and maps to ``(unit, kind)``: kind ``"finite"`` (any
    finite number), ``"positive"`` (finite and > 0) or an int ``n`` (``n`` finite
    numbers, stored as a tuple of floats). A bad value raises :class:`ParameterError`
    naming ``path.<key>``, the constraint and the value.
    """
    for key, (unit, kind) in specs.items():
        value = getattr(obj, key)
        if isinstance(kind, int):
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                arr = np.full(0, np.nan)
            if arr.shape != (kind,) or not np.all(np.isfinite(arr)):
                raise ParameterError(f"path.{key}: expected {kind} finite numbers ({unit}), got {value!r}")
            checked = tuple(float(x) for x in arr)
        else:
            try:
                checked = float(value)
            except (TypeError, ValueError):
                checked = math.nan
            if not math.isfinite(checked) or (kind == "positive" and checked <= 0):
                need = "a finite number > 0" if kind == "positive" else "a finite number"
                raise ParameterError(f"path.{key}: must be {need} ({unit}), got {value!r}")
        object.__setattr__(obj, key, checked)


def as_time(t):
    """``t`` (s) as a JAX float array (float64 when x64 is enabled)."""
    return jnp.asarray(t, dtype=jnp.result_type(float))
