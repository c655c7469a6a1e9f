"""Shared test set-up: float64 JAX, and a compilation cache shared by the tests of one run."""

from __future__ import annotations

import os
import tempfile

import jax

import shoal.sim.engine  # noqa: F401  (enables float64)

# Identical programs compiled by several tests (the same scenario run twice, say) are
# compiled once per test session.
jax.config.update("jax_compilation_cache_dir", os.path.join(tempfile.gettempdir(), f"shoal-jax-cache-{os.getuid()}"))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
