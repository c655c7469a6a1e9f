"""Helpers shared by the paths: parameter validation and the time argument."""

from __future__ import annotations

import math
import numbers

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
            items = value if isinstance(value, (list, tuple)) else [value]
            try:
                arr = np.asarray(value, dtype=float) if all(_is_number(x) for x in items) else np.full(0, np.nan)
            except (TypeError, ValueError):
                arr = np.full(0, np.nan)
            if arr.shape != (kind,) or not np.all(np.isfinite(arr)):
                raise ParameterError(f"path.{key}: expected {kind} finite numbers ({unit}), got {value!r}")
            checked = tuple(float(x) for x in arr)
        else:
            checked = float(value) if _is_number(value) else math.nan
            if not math.isfinite(checked) or (kind == "positive" and checked <= 0):
                need = "a finite number > 0" if kind == "positive" else "a finite number"
                raise ParameterError(f"path.{key}: must be {need} ({unit}), got {value!r}")
        object.__setattr__(obj, key, checked)


def _is_number(value) -> bool:
    """A real number given as such: not a bool, not a string."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def as_time(t):
    """``t`` (s) as a JAX float array (float64 when x64 is enabled)."""
    return jnp.asarray(t, dtype=jnp.result_type(float))
