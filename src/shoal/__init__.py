"""Shoal: simulation and control of formations of autonomous underwater vehicles.

The public API, re-exported explicitly::

    import shoal
    sc = shoal.load_scenario("paper")
    ds = shoal.run(sc)                 # an xarray Dataset (see shoal.sim.result)
    shoal.metrics.compute(ds)
"""

from shoal import errors, kinematics, metrics
from shoal.errors import DivergenceError, KinematicsError, OutputError, ParameterError, ScenarioError, ShoalError
from shoal.runner import run
from shoal.scenario import Scenario, build
from shoal.scenario import load as load_scenario
from shoal.sim.engine import SolverSettings, simulate

__version__ = "0.1.0"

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
    "errors",
    "kinematics",
    "load_scenario",
    "metrics",
    "run",
    "simulate",
]
