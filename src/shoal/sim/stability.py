"""Linear stability of the fixed-step explicit solvers: refuse a ``dt`` beyond it, before running.

An explicit Runge-Kutta method of s stages and order p = s <= 4 applied to the test equation
y' = lambda y advances y by the factor R(z) = sum_{k <= p} z^k / k!, z = lambda dt (its Taylor
polynomial of exp(z): the method integrates y' = lambda y exactly to order p). A mode of the
system, linearised, is then followed stably only if |R(lambda dt)| <= 1; outside that region
its error grows by |R| > 1 every step. A stiff mode does not blow up in a Shoal run the way the
linear picture says: the actuators' rate limits and saturations clip it, so it oscillates from
step to step at its limit instead, and the run "succeeds" with nonsense (a REMUS 100 at dt =
0.5 s: peak roll rate 3.5 rad/s against 0.031 rad/s at dt = 0.05 s).

On the negative real axis (a first-order lag x' = (u - x) / T, lambda = -1/T) the region ends
where R(-x) returns to 1 (R(-x) stays positive for RK4: it has its minimum 0.27 near x = 1.6):

* Euler (R = 1 + z) and Heun / RK2 (R = 1 + z + z^2/2): x = 2;
* RK4: R(-x) - 1 = -x (1 - x/2 + x^2/6 - x^3/24) = 0, i.e. x^3 - 4 x^2 + 12 x - 24 = 0,
  x = 2.7853 (the cubic's one real root), so dt <= 2.785 T.

On the imaginary axis (an undamped oscillation) RK4's |R(iy)|^2 = 1 - y^6/72 + y^8/576 <= 1
for |y| <= 2 sqrt 2 = 2.83; a damped oscillation's ray lies between. :func:`ray_limit` finds
the boundary along any ray numerically (bisection on |R| = 1).

What is checked (:func:`check`, called by :func:`shoal.scenario.preflight.preflight`):

* every actuator time constant (a config field named ``time_constant`` or ``*_time_constant``,
  > 0: the REMUS 100's fins and propeller, the BlueROV2's thrusters, the ``limited`` set's
  lag), lambda = -1/T;
* a controller's own lags (``time_constants()`` of its config, e.g. the ``open_loop``
  zig-zag switch);
* the vehicle model's modes at rest (``rest_modes(params)`` of the model, the REMUS 100's
  roll and pitch oscillations and damping).

Only the linear modes the components know are checked: passing is necessary, not sufficient
(a controller's gains add modes of their own).
"""

from __future__ import annotations

import cmath
import functools
import math

from shoal.errors import ScenarioError


def amplification(coeffs, z: complex) -> complex:
    """R(z) = sum_k coeffs[k] z^k (Horner)."""
    out = 0j
    for c in reversed(coeffs):
        out = out * z + c
    return out


@functools.lru_cache(maxsize=1024)  # a sweep checks the same hull's modes once per run
def ray_limit(coeffs, angle: float, r_max: float = 20.0) -> float:
    """Largest r such that |R(rho e^{i angle})| <= 1 for every rho in (0, r]: the stability
    region's extent along the ray at ``angle`` (rad; pi = the negative real axis)."""
    d = cmath.exp(1j * angle)
    n = 4000
    lo = 0.0
    for k in range(1, n + 1):
        r = r_max * k / n
        if abs(amplification(coeffs, r * d)) > 1.0 + 1e-12:
            hi = r
            break
        lo = r
    else:
        return r_max
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if abs(amplification(coeffs, mid * d)) > 1.0 + 1e-12:
            hi = mid
        else:
            lo = mid
    return lo


def real_axis_limit(coeffs) -> float:
    """The stability region's extent on the negative real axis (RK4: 2.7853, Euler and Heun: 2)."""
    return ray_limit(tuple(coeffs), math.pi)


def _lags(scenario) -> list[tuple[float, str]]:
    """``[(T (s), key), ...]``: the first-order lags of the actuators and the controller."""
    out = []
    act = scenario.actuators
    for key in type(act).model_fields:
        if key == "time_constant" or key.endswith("_time_constant"):
            value = getattr(act, key)
            if isinstance(value, (int, float)) and value > 0:
                out.append((float(value), f"actuators.{key}"))
    own = getattr(scenario.controller, "time_constants", None)
    if own is not None:
        out.extend((float(T), f"controller.{key}") for key, T in own().items() if T > 0)
    return out


def _modes(scenario) -> list[tuple[int, complex, str]]:
    from shoal.vehicles.base import MODELS

    model = MODELS[scenario.model.name].from_config(scenario.model)
    if not hasattr(model, "rest_modes"):  # an optional model ability: a model without it has no known modes
        return []
    # Each distinct vehicle once (a fleet is mostly one config): the modes of the first vehicle
    # with that config stand for all of them.
    configs = list(scenario.vehicle_model_configs())
    first = {}
    for i, c in enumerate(configs):
        first.setdefault(c, i)
    unique = list(first)
    modes = model.rest_modes(model.stack_params(unique))
    return [(first[unique[k]], lam, what) for k, lam, what in modes]


def _largest_dt(limit: float) -> str:
    """``limit`` rounded down to two significant digits, as text."""
    scale = 10.0 ** (math.floor(math.log10(limit)) - 1)
    return f"{math.floor(limit / scale * (1 + 1e-12)) * scale:.2g}"


def check(scenario) -> None:
    """Raise :class:`ScenarioError` if ``simulation.dt`` puts a known linear mode outside the
    fixed-step solver's stability region (module docstring); nothing for the adaptive solvers."""
    from shoal.sim.solvers import SOLVERS

    sim = scenario.simulation
    coeffs = getattr(SOLVERS[sim.solver], "stability_polynomial", None)
    if coeffs is None or not all(hasattr(scenario, k) for k in ("actuators", "controller", "model")):
        return
    dt = sim.dt
    remedy = 'or an adaptive solver (solver = "tsit5")'
    limit = real_axis_limit(coeffs)
    for T, key in sorted(_lags(scenario)):
        if dt > limit * T:
            raise ScenarioError(
                f"simulation.dt = {dt:g} s is beyond {sim.solver}'s stability limit {limit:.3g} x {key} = {T:g} s "
                f"(a first-order lag, lambda = -1/T); use dt <= {_largest_dt(limit * T)} s, a larger {key}, "
                f"{remedy}"
            )
    names = getattr(scenario, "vehicle_names", None)
    for i, lam, what in sorted(_modes(scenario), key=lambda m: -abs(m[1])):
        if lam.imag < 0 or lam.real >= 0:
            continue  # its conjugate says the same; a growing mode is the plant's, not the solver's
        r = ray_limit(tuple(coeffs), cmath.phase(lam))
        if abs(lam) * dt > r:
            who = names[i] if names else f"vehicle {i}"
            shown = f"{lam.real:.3g} +- {abs(lam.imag):.3g}i" if lam.imag else f"{lam.real:.3g}"
            raise ScenarioError(
                f"simulation.dt = {dt:g} s is beyond {sim.solver}'s stability limit for {who}'s {what}: "
                f"eigenvalue {shown} 1/s at rest, |lambda| dt = {abs(lam) * dt:.3g} > {r:.3g}; "
                f"use dt <= {_largest_dt(r / abs(lam))} s {remedy}"
            )


__all__ = ["amplification", "check", "ray_limit", "real_axis_limit"]
