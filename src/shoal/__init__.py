"""Shoal: simulation and control of formations of autonomous underwater vehicles.

The public API, re-exported explicitly (and imported lazily, so that ``shoal --help`` and
``import shoal.errors`` do not pay for JAX)::

    import shoal
    sc = shoal.load_scenario("paper")
    ds = shoal.run(sc)                 # an xarray Dataset (see shoal.sim.result)
    shoal.metrics.compute(ds)
"""

from __future__ import annotations

import importlib
import os


def _expose_host_cores() -> None:
    """Let a vmapped batch use every core of this machine (:func:`shoal.sim.engine.batch_sharding`).

    XLA gives a process one CPU device, and one device runs a compiled loop on one core. With
    ``--xla_force_host_platform_device_count`` it makes one CPU device per core, and a batch
    split over them runs on all cores at once (a single run stays on the first device, as
    before). Set here, before anything starts JAX's backend; a count the user already gave in
    ``XLA_FLAGS`` wins, and ``SHOAL_HOST_DEVICES=1`` keeps one device.
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" in flags:
        return
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    wanted = os.environ.get("SHOAL_HOST_DEVICES", "").strip()
    count = cores
    if wanted:
        try:
            count = int(wanted)
        except ValueError:
            count = 0
        if count < 1:
            import sys

            print(
                f"shoal: SHOAL_HOST_DEVICES={wanted!r} is not a whole number >= 1; using one CPU device per core "
                f"({cores}). Give e.g. SHOAL_HOST_DEVICES=1 for one device.",
                file=sys.stderr,
            )
            count = cores
    if count > 1:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={count}".strip()


_expose_host_cores()

from shoal.errors import DivergenceError, KinematicsError, OutputError, ParameterError, ScenarioError, ShoalError

__version__ = "0.1.0"

#: Public name -> (module, attribute or None for the module itself).
_LAZY = {
    "kinematics": ("shoal.kinematics", None),
    "metrics": ("shoal.metrics", None),
    "registry": ("shoal.registry", None),
    "scenario": ("shoal.scenario", None),
    "run": ("shoal.runner", "run"),
    "Scenario": ("shoal.scenario.schema", "Scenario"),
    "build": ("shoal.scenario.build", "build"),
    "compile": ("shoal.compiled", "compile"),
    "check_component": ("shoal.contract", "check_component"),
    "load_scenario": ("shoal.scenario.loader", "load"),
    "SolverSettings": ("shoal.sim.engine", "SolverSettings"),
    "simulate": ("shoal.sim.engine", "simulate"),
    "solve": ("shoal.sim.engine", "solve"),
}


def __getattr__(name):
    try:
        module, attr = _LAZY[name]
    except KeyError:
        # a subpackage or module of shoal (shoal.paths, shoal.formation, ...), imported on first use
        from importlib.util import find_spec

        if not name.startswith("_") and find_spec(f"shoal.{name}") is not None:
            module, attr = f"shoal.{name}", None
        else:
            raise AttributeError(f"module 'shoal' has no attribute {name!r}") from None
    mod = importlib.import_module(module)
    value = mod if attr is None else getattr(mod, attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "DivergenceError",
    "KinematicsError",
    "OutputError",
    "ParameterError",
    "Scenario",
    "ScenarioError",
    "ShoalError",
    "SolverSettings",
    "build",
    "check_component",
    "compile",
    "kinematics",
    "load_scenario",
    "metrics",
    "registry",
    "run",
    "scenario",
    "simulate",
    "solve",
]
