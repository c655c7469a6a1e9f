"""Pre-flight: refuse a valid scenario the engine cannot run, before anything compiles.

The schema checks each value alone; :func:`preflight` checks what they add up to: the number
of steps, the size of the log in memory and tolerances float64 can deliver. Each refusal is one
:class:`~shoal.errors.ScenarioError` line with the numbers and the key to change.

The log estimate asks the assembled closed loop (:func:`shoal.scenario.build.assemble`) how
large one logged sample is, with :func:`jax.eval_shape` (shapes and dtypes only: nothing is
compiled or computed, and the initial state is not made where every component's ``init_state``
can be traced; where one cannot, the state is made once and kept for the build), so whatever a
model, controller, sensor or link adds to the state or to the logged signals is counted as the
engine will hold it (:class:`SampleSizes`, bytes per logged instant for the whole fleet):

* one state of the fleet, every leaf of the initial state as the engine logs it (float64):
  pose, velocity, effort, the controller's, formation's and actuators' states, and the sampled
  sensors' and links' discrete state (held measurements, a filter's estimate and covariance,
  messages in flight);
* one sample of :meth:`~shoal.sim.system.ClosedLoop.outputs`, the signals derived from it
  (forces, references, sliding variable, Lyapunov function, what the sensors and links log);
* one sample of the Result's variables (:meth:`~shoal.sim.system.ClosedLoop.logged`), the copy
  made on the way to the file.

The log then holds ``samples x vehicles x floats`` float64 values (:func:`estimate`).
:func:`preflight` assembles the loop only after every check that needs none has passed (so a
refusal it can make from the scenario alone costs no build, and a build's own one-line
:class:`~shoal.errors.ParameterError`, such as a period that is not a whole number of steps,
comes from here when it is reached), and keeps it for :func:`shoal.scenario.build.build` of the
same scenario object (:func:`take_assembled`), so a checked run assembles it once.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import os
import threading

from shoal.errors import ScenarioError

#: Most steps (duration / dt) a run may take, for either solver (the log grid uses dt too).
MAX_STEPS = 10**9
#: Most steps the adaptive solver may be allowed (simulation.max_steps).
MAX_ADAPTIVE_STEPS = 10**8
#: Tightest rtol / atol accepted: float64 has about 16 digits, and an adaptive solver asked for
#: more than about 13 of them shrinks its steps without end.
MIN_TOLERANCE = 1e-13
#: Memory budget for the log when the machine's memory cannot be read (bytes).
FALLBACK_BUDGET_BYTES = 8 << 30
#: Most vehicle pairs ``formation.pairs = "all"`` may name.
MAX_METRIC_PAIRS = 10**6
#: Shortest time (s) in which the closed loop's rates at t = 0 may carry a vehicle's position or
#: velocity to ``simulation.divergence_bound`` under an adaptive solver (:func:`check_start`).
#: Measured on the paper's run (tsit5, rtol = atol = 1e-8): AUV1 started 100 m off reaches the
#: bound at its initial acceleration (4e7 m/s^2) in 0.025 s and runs (13 002 steps over 5 s);
#: 1000 m off, in 2.5e-4 s (4e9 m/s^2), and the solver spends its whole max_steps (2e6, about 25 s)
#: before t = 0.1 s, as it does 1e6 m off (4e15 m/s^2) or under 1e6 m of position noise.
MIN_TIME_TO_BOUND = 1e-3


def memory_budget_bytes() -> int:
    """Half of this machine's physical memory, or :data:`FALLBACK_BUDGET_BYTES` if it cannot be read."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return FALLBACK_BUDGET_BYTES
    return total // 2 if total > 0 else FALLBACK_BUDGET_BYTES


def _size(n_bytes: float) -> str:
    for unit, scale in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes / 1024:.3g} KiB"


#: Most broadcasts per sender a link may hold in flight (``floor(delay / period) + 1``).
MAX_MESSAGES_IN_FLIGHT = 1000


def messages_in_flight(scenario) -> int:
    """Broadcasts per sender the link's ring buffer holds (0 for a perfect link)."""
    link = getattr(scenario, "communication", None)
    if link is None or link.message_period is None:
        return 0
    return math.floor(getattr(link, "delay", 0.0) / link.message_period + 1e-9) + 1


@dataclasses.dataclass(frozen=True)
class SampleSizes:
    """Bytes of one logged sample of a scenario's whole fleet (module docstring), from
    :func:`jax.eval_shape` of its assembled closed loop."""

    state_bytes: int  # one state pytree, every leaf as float64 (the engine's log of the trajectory)
    output_bytes: int  # one sample of ClosedLoop.outputs (the signals derived from that state)
    result_bytes: int  # one sample of the Result's variables, ClosedLoop.logged (their copy for the file)

    @property
    def sample_bytes(self) -> int:
        """Bytes the log holds per logged instant: the three together."""
        return self.state_bytes + self.output_bytes + self.result_bytes


def _tree_bytes(tree) -> int:
    """Bytes of every leaf of ``tree`` (arrays or :class:`jax.ShapeDtypeStruct`)."""
    import jax

    return sum(math.prod(leaf.shape) * leaf.dtype.itemsize for leaf in jax.tree_util.tree_leaves(tree))


def sizes_of(system, x0) -> SampleSizes:
    """:class:`SampleSizes` of closed loop ``system`` started from ``x0`` (a state pytree, or
    :class:`jax.ShapeDtypeStruct` leaves of one), by :func:`jax.eval_shape`: no compile, no FLOPs.

    Remembered by structure (:func:`shoal.pytree.structure` of the loop and of the state: what
    decides the compiled program, hence every logged shape), so a sweep traces each group once.
    """
    import jax
    import jax.numpy as jnp

    from shoal import pytree

    # the engine logs every state leaf in float64 (shoal.sim.engine), whatever its dtype here
    state = jax.eval_shape(lambda x: jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype=jnp.float64), x), x0)
    key = (pytree.structure(system), pytree.structure(state))
    with _LOCK:
        known = _BY_STRUCTURE.get(key)
    if known is not None:
        return known
    t = jax.ShapeDtypeStruct((), jnp.float64)
    outputs = jax.eval_shape(lambda s, t, x: s.outputs(t, x), system, t, state)
    sizes = SampleSizes(
        state_bytes=_tree_bytes(state),
        output_bytes=_tree_bytes(outputs),
        result_bytes=_tree_bytes(system.logged(state, outputs)),
    )
    with _LOCK:
        _BY_STRUCTURE[key] = sizes
        while len(_BY_STRUCTURE) > _SIZES_KEPT:
            _BY_STRUCTURE.popitem(last=False)
    return sizes


#: Sizes of the scenarios sized lately, and the loops assembled for them until built, by the
#: scenario object's id (each entry holds its scenario, so that the id is not reused); sizes by
#: the loop's and the state's structure (:func:`sizes_of`).
_SIZES: collections.OrderedDict = collections.OrderedDict()
_BY_STRUCTURE: collections.OrderedDict = collections.OrderedDict()
_ASSEMBLED: collections.OrderedDict = collections.OrderedDict()
_SIZES_KEPT, _ASSEMBLED_KEPT = 256, 4
_LOCK = threading.Lock()


def _remember(cache, limit, scenario, value) -> None:
    with _LOCK:
        cache[id(scenario)] = (scenario, value)
        cache.move_to_end(id(scenario))
        while len(cache) > limit:
            cache.popitem(last=False)


def _recall(cache, scenario, *, take: bool = False):
    with _LOCK:
        entry = cache.get(id(scenario))
        if entry is None or entry[0] is not scenario:
            return None
        if take:
            del cache[id(scenario)]
        else:
            cache.move_to_end(id(scenario))
        return entry[1]


def take_assembled(scenario):
    """The loop :func:`preflight` assembled for ``scenario`` (this very object), handed over
    once, or a new one (:func:`shoal.scenario.build.assemble`)."""
    assembled = _recall(_ASSEMBLED, scenario, take=True)
    if assembled is None:
        from shoal.scenario.build import assemble

        assembled = assemble(scenario)
    return assembled


def _initial_shapes(assembled):
    """The shapes of ``assembled``'s initial state, without making it (a sampled link's buffers
    may be the largest part of it), or, where a component's ``init_state`` reads its arguments'
    values (it cannot be traced), the state itself, kept for the build (``assembled.x0``)."""
    import jax

    try:
        return jax.eval_shape(assembled.initial_state)
    except jax.errors.JAXTypeError:
        return assembled.x0


def sample_sizes(scenario, built=None) -> SampleSizes:
    """:class:`SampleSizes` of ``scenario``: of ``built`` (a :class:`~shoal.scenario.build.Built`
    or :class:`~shoal.scenario.build.Assembled` of it) where given, else of the loop assembled
    for it, kept for its :func:`~shoal.scenario.build.build`; remembered per scenario object."""
    from shoal.scenario.build import Assembled, assemble

    if built is None:
        sizes = _recall(_SIZES, scenario)
        if sizes is not None:
            return sizes
        built = assemble(scenario)
        _remember(_ASSEMBLED, _ASSEMBLED_KEPT, scenario, built)
    x0 = built.x0 if not isinstance(built, Assembled) else _initial_shapes(built)
    sizes = sizes_of(built.system, x0)
    _remember(_SIZES, _SIZES_KEPT, scenario, sizes)
    return sizes


def _counts(scenario) -> tuple[float, float]:
    """(steps, logged samples) of ``scenario``, as floats so that nothing overflows."""
    sim = scenario.simulation
    steps = sim.duration / sim.dt  # inf for a subnormal dt: refused, never converted to int
    samples = steps / sim.log_every + 2 if math.isfinite(steps) else math.inf
    return steps, samples


def estimate(scenario, built=None) -> dict:
    """Steps, logged samples and log size of ``scenario`` (floats, so nothing overflows).

    ``steps``: duration / dt; ``samples``: steps / log_every + 2 (t = 0 and the last, partial,
    interval); ``floats``: float64 values per vehicle and sample, :meth:`SampleSizes.sample_bytes`
    / (8 x vehicles) rounded up; ``log_bytes``: samples x vehicles x floats x 8 bytes. Assembles
    the loop (or takes ``built``, :func:`sample_sizes`), so call it only for a scenario whose step
    count is finite and bounded (:func:`preflight` checks that first).
    """
    steps, samples = _counts(scenario)
    n = scenario.n_vehicles
    floats = math.ceil(sample_sizes(scenario, built).sample_bytes / (8 * n))
    log_bytes = samples * n * floats * 8
    return {"steps": steps, "samples": samples, "log_bytes": log_bytes, "floats": floats}


def preflight(scenario, *, memory_budget: int | None = None, built=None) -> None:
    """Raise :class:`ScenarioError` if ``scenario`` asks for more than the engine can do.

    Checks, in this order, ``scenario.simulation.{duration, dt, log_every, solver, rtol, atol,
    max_steps}``, ``scenario.n_vehicles``, the messages a sampled link keeps in flight and, where
    present, ``formation.pairs`` and the vehicle names; for a fixed-step solver, the actuators',
    controller's and model's known linear modes against its stability region
    (:func:`shoal.sim.stability.check`); last, the log's size in memory (:func:`estimate`),
    the only check that needs the closed loop: that of ``built`` (a
    :class:`~shoal.scenario.build.Built` or :class:`~shoal.scenario.build.Assembled` of
    ``scenario``) where given, else one assembled here and kept for the scenario's build.
    ``memory_budget`` (bytes) defaults to :func:`memory_budget_bytes`.
    """
    sim = scenario.simulation
    steps, _ = _counts(scenario)
    if not math.isfinite(steps) or steps > MAX_STEPS:
        count = "more steps than float64 can count" if not math.isfinite(steps) else f"{steps:.3g} steps"
        raise ScenarioError(
            f"simulation: duration / dt = {sim.duration:g} s / {sim.dt:g} s is {count}, more than the "
            f"{MAX_STEPS:.0e} Shoal runs; raise simulation.dt or shorten simulation.duration"
        )
    in_flight = messages_in_flight(scenario)
    if in_flight > MAX_MESSAGES_IN_FLIGHT:
        link = scenario.communication
        raise ScenarioError(
            f"communication.delay = {link.delay:g} s is {in_flight - 1} periods of {link.message_period:g} s: more "
            f"than the {MAX_MESSAGES_IN_FLIGHT} messages per sender Shoal keeps in flight; shorten "
            "communication.delay or lengthen communication.period"
        )
    if sim.solver != "rk4":
        for key in ("rtol", "atol"):
            value = getattr(sim, key)
            if value < MIN_TOLERANCE:
                raise ScenarioError(
                    f"simulation.{key} = {value:g} is below {MIN_TOLERANCE:g}, tighter than float64 can deliver "
                    f"(the {sim.solver} solver would shrink its steps without end); use {key} >= "
                    f"{MIN_TOLERANCE:g} (the default is 1e-8)"
                )
        if sim.max_steps > MAX_ADAPTIVE_STEPS:
            raise ScenarioError(
                f"simulation.max_steps = {sim.max_steps} is more than the {MAX_ADAPTIVE_STEPS:.0e} steps Shoal "
                f"lets the {sim.solver} solver take; lower simulation.max_steps or shorten simulation.duration"
            )
    n = scenario.n_vehicles
    formation = getattr(scenario, "formation", None)
    if getattr(formation, "pairs", None) == "all" and n * (n - 1) // 2 > MAX_METRIC_PAIRS:
        raise ScenarioError(
            f'formation.pairs = "all" names {n * (n - 1) // 2:.3g} pairs of {n} vehicles, more than the '
            f'{MAX_METRIC_PAIRS:.0e} the metrics report; use pairs = "edges" or a list of [i, j]'
        )
    for k, name in enumerate(getattr(scenario, "vehicle_names", ())):
        if not name.isprintable():
            raise ScenarioError(
                f"vehicle {k + 1}'s name contains a control character; give names (or fleet.name_prefix) "
                "of letters, digits, spaces and punctuation"
            )
    from shoal.sim.stability import check as check_stability

    check_stability(scenario)
    est = estimate(scenario, built)
    budget = memory_budget_bytes() if memory_budget is None else memory_budget
    if est["log_bytes"] > budget:
        _recall(_ASSEMBLED, scenario, take=True)  # refused: the loop assembled for it is not kept
        raise ScenarioError(
            f"simulation: the log would hold {est['samples']:.3g} samples x {scenario.n_vehicles} vehicles x "
            f"{est['floats']} floats = {_size(est['log_bytes'])}, more than the {_size(budget)} "
            f"memory budget; raise simulation.log_every (now {sim.log_every}) or shorten simulation.duration "
            f"(now {sim.duration:g} s)"
        )
    if sim.method.adaptive:
        check_start(scenario, built)


_QUANTITIES = {"eta": ("position", "m", "m/s"), "nu": ("velocity", "m/s", "m/s^2")}


def _start_rates(system, x0):
    """Per vehicle of closed loop ``system`` at t = 0: the time (s) until its rates carry a
    position or velocity to the divergence bound (``(1 - |x| w) / (|dx/dt| w)`` over the entries
    :meth:`~shoal.sim.loop_health.Health.monitor_scale` weighs), which quantity (an index into
    ``_QUANTITIES``), its rate, its distance from the reference and its measured distance."""
    import jax.numpy as jnp

    from shoal.sim.solvers import apply_initial_update

    x = apply_initial_update(system, x0, 0.0)  # the sensors' samples at t = 0, as the engine starts
    f = system.vector_field(0.0, x, None)
    w = system.monitor_scale(x)
    times, rates = [], []
    for key in _QUANTITIES:
        n = x[key].shape[0]
        level = jnp.reshape(jnp.abs(x[key]) * w[key], (n, -1))
        speed = jnp.reshape(jnp.abs(f[key]) * w[key], (n, -1))
        t = jnp.where(speed > 0, jnp.maximum(1.0 - level, 0.0) / jnp.where(speed > 0, speed, 1.0), jnp.inf)
        j = jnp.argmin(t, axis=1)
        times.append(jnp.take_along_axis(t, j[:, None], 1)[:, 0])
        rates.append(jnp.take_along_axis(jnp.reshape(jnp.abs(f[key]), (n, -1)), j[:, None], 1)[:, 0])
    times, rates = jnp.stack(times), jnp.stack(rates)
    which = jnp.argmin(times, axis=0)
    out = system.outputs(0.0, x)
    seen = out.get("eta_meas", x["eta"])
    ref = out["eta_ref"]
    off = jnp.linalg.norm(x["eta"][:, :3] - ref[:, :3], axis=-1)
    seen_off = jnp.linalg.norm(seen[:, :3] - ref[:, :3], axis=-1)
    pick = lambda a: jnp.take_along_axis(a, which[None], 0)[0]
    return pick(times), which, pick(rates), off, seen_off


_START_RATES = None


def check_start(scenario, built=None) -> None:
    """Refuse a start the adaptive solver cannot follow: a vehicle whose position or velocity the
    closed loop's rates at t = 0 carry to ``simulation.divergence_bound`` in less than
    :data:`MIN_TIME_TO_BOUND` (a vehicle far from its reference, or a measurement far from the
    vehicle, under these gains). The solver would shrink its steps to follow it and spend all of
    ``max_steps`` in the first instants, then blame the tolerances. One compiled evaluation of the
    vector field (its numbers are arguments: a sweep compiles it once per structure)."""
    import jax
    import numpy as np

    global _START_RATES
    if built is None:
        built = _recall(_ASSEMBLED, scenario)
        if built is None:  # sized earlier, its loop handed over: assemble it again, for the build
            from shoal.scenario.build import assemble

            built = assemble(scenario)
            _remember(_ASSEMBLED, _ASSEMBLED_KEPT, scenario, built)
    if _START_RATES is None:
        _START_RATES = jax.jit(_start_rates)
    sim = scenario.simulation
    times, which, rates, off, seen_off = (np.asarray(a) for a in _START_RATES(built.system, built.x0))
    k = int(np.argmin(np.where(np.isnan(times), -np.inf, times)))
    if not times[k] < MIN_TIME_TO_BOUND:
        return
    _recall(_ASSEMBLED, scenario, take=True)  # refused: the loop assembled for it is not kept
    name, unit, rate_unit = list(_QUANTITIES.values())[int(which[k])]
    names = getattr(scenario, "vehicle_names", ())
    who = names[k] if k < len(names) else f"vehicle {k + 1}"
    vehicles = getattr(scenario, "vehicles", None) or []
    key = f"vehicles.{k}.eta0" if k < len(vehicles) else "the fleet's start ([fleet])"
    sensing = getattr(scenario, "sensing", None)
    noisy = seen_off[k] > 10 * off[k] and getattr(sensing, "position_std", None) is not None
    if noisy:
        cause = (
            f"its measured position is {seen_off[k]:.3g} m from its reference (it is {off[k]:.3g} m), "
            f"with sensing.position_std = {sensing.position_std:g} m"
        )
        remedy = "lower sensing.position_std (and the other sensing noise levels)"
    else:
        cause = f"it starts {off[k]:.3g} m from its reference"
        remedy = f"start {who} nearer its reference ({key})"
    raise ScenarioError(
        f"{who}: {cause}, and at t = 0 the closed loop changes its {name} at {rates[k]:.3g} {rate_unit}, "
        f"which reaches simulation.divergence_bound = {sim.divergence_bound:g} {unit} in {times[k]:.3g} s, "
        f"sooner than the {MIN_TIME_TO_BOUND:g} s the {sim.solver} solver can follow within max_steps; "
        f"{remedy}, or use gentler gains, or actuator limits ([actuators])"
    )
