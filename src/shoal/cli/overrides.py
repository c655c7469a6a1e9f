"""Loading a scenario with the command line's overrides."""

from __future__ import annotations


def _load(scenario: str, duration: float | None, dt: float | None):
    from shoal.scenario import load, with_overrides
    from shoal.scenario.preflight import preflight

    sc = load(scenario)
    if duration is not None or dt is not None:
        sc = with_overrides(sc, duration=duration, dt=dt)
    preflight(sc)
    return sc
