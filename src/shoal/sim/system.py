"""The closed loop: plant + controller + formation + external forces + environment, one vector field.

The simulated state is one pytree, a dict of arrays with a leading vehicle axis:

* ``eta``        (N, 6): pose in {I} (m, rad)
* ``nu``         (N, 6): body velocity in {B} (m/s, rad/s)
* ``controller``  the controller's own state, where it has one (the adaptive law's
  ``{"alpha_hat": (N, P)}``, eq 11)
* ``formation``  (N, k): the formation strategy's own state, where it has one
  (consensus: the reference positions r_i)
* ``actuators``  (N, k): the actuator set's own state, where it has one (lagged forces,
  thrusts, fin angles; :mod:`shoal.actuators.base`)
* ``effort``     (N,): running control effort, the integral of ||tau||^2 dt (N^2 s) of
  the delivered force
* ``sensing``    the sampled sensors' discrete state (the held measurement, a navigation
  filter's estimate; :mod:`shoal.sensing.base`), where they are sampled
* ``links``      the communication links' discrete state (messages in flight, the last ones
  received; :mod:`shoal.communication.base`), where links are sampled

so every component's state and the effort integral are integrated by the same integrator
as the plant (the effort then resolves the fast transient as accurately as the state).
The ``sensing`` and ``links`` entries are *discrete*: their derivative is zero, and
:meth:`ClosedLoop.update` changes them at their sample instants, which the engine calls at
step boundaries (every :attr:`ClosedLoop.update_every` steps of ``dt``). The controller and
the formation see the sensors' state (:meth:`ClosedLoop.seen`), the plant and the actuators
the true one.

A formation strategy provides ``plan(t)``, the time-only part of its references, and
``references(t, x, accel, plan, eta_dot) -> ((eta_r, eta_r_dot, eta_r_ddot), formation_dot)``.
``eta_dot`` (given here, with this loop's kinematics) is the fleet's ``J(eta) nu``;
``accel(ref)`` (given here) is the fleet's ``eta_ddot`` under a candidate set of references,
which leader-follower uses to give followers their leader's actual acceleration.

The controller's output is a *demand*; the actuator set turns it into the generalised force
``tau`` the vehicle model receives (ideal actuators, the paper's case, pass it through).

The loop is what the engine (:mod:`shoal.sim.engine`) integrates, through a small protocol:
``vector_field(t, x, args, inputs=None)``, ``inputs(t)`` (the time-only part, which the RK4
solver evaluates once per step for its three stage times), ``monitor(x)`` and
``status(x)`` / ``failure_message(code)`` (divergence), and ``error_norm`` (step-size
control). The engine names no AUV quantity.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from shoal import kinematics, pytree
from shoal.actuators.ideal import Ideal
from shoal.columns import concat_columns
from shoal.errors import ParameterError
from shoal.formation.base import StrategyContext
from shoal.kinematics import PITCH_SINGULARITY_COS
from shoal.variables import Variable

ETA_UNITS = "m (x, y, z); rad (phi, theta, psi)"
NU_UNITS = "m/s (u, v, w); rad/s (p, q, r)"
TAU_UNITS = "N (X, Y, Z); N m (K, M, N)"

#: Per-vehicle status codes of :meth:`ClosedLoop.status`.
OK, NONFINITE, OUT_OF_BOUND, PITCH_SINGULAR = 0, 1, 2, 3


def stays_level(model, eta0, nu0) -> bool:
    """Whether roll and pitch stay exactly zero for the whole run.

    True when ``model`` moves neither roll nor pitch (3 and 4 are not in its
    ``active_dofs``, so p and q never change) and every vehicle starts with
    phi = theta = p = q = 0: then phi_dot = theta_dot = 0 exactly (eq 7 at zero attitude).
    """
    active = getattr(model, "active_dofs", range(6))  # a model that does not say moves all six
    if 3 in active or 4 in active:
        return False
    return bool(np.all(np.asarray(eta0)[:, 3:5] == 0) and np.all(np.asarray(nu0)[:, 3:5] == 0))


def plant_variables() -> dict:
    """What every Result logs, whatever the controller: pose, velocity, force, references, effort."""
    return {
        "eta": Variable(ETA_UNITS, "pose in {I}", ("eta_dof",)),
        "nu": Variable(NU_UNITS, "body velocity", ("nu_dof",)),
        "tau": Variable(TAU_UNITS, "body forces and moments delivered by the actuators", ("nu_dof",)),
        "eta_ref": Variable(ETA_UNITS, "reference pose", ("eta_dof",)),
        "nu_ref": Variable(NU_UNITS, "reference body velocity", ("nu_dof",)),
        "control_effort": Variable("N^2 s", "running integral of ||tau||^2 dt"),
    }


#: The water velocity each vehicle saw, logged when the environment has a current.
CURRENT_VARIABLE = Variable(
    "m/s", "water velocity at the vehicle, {I} (NED)", ("ned",), {"ned": (("north", "east", "down"), None)}
)


def demand_variables() -> dict:
    """What a Result logs when the controller demands a generalised force (``tau_cmd``)."""
    return {"tau_cmd": Variable(TAU_UNITS, "body forces and moments the controller demands", ("nu_dof",))}


#: Longest sample period, message period or delay, in steps of dt (a step index is an int64 in
#: the compiled loop; preflight's MAX_STEPS bounds the run itself).
MAX_EVENT_STEPS = 10**9


def whole_steps(key: str, value: float, dt: float) -> int:
    """``value / dt`` as a whole number of steps, or a one-line ParameterError naming ``key``."""
    if value / dt > MAX_EVENT_STEPS:
        raise ParameterError(
            f"{key} = {value:g} s is more than {MAX_EVENT_STEPS:.0e} steps of simulation.dt = {dt:g} s; "
            "give at most the run's duration"
        )
    steps = round(value / dt)
    if steps < 1 or abs(steps * dt - value) > 1e-9 * max(value, dt):
        raise ParameterError(
            f"{key} = {value:g} s is not a whole number of simulation.dt = {dt:g} s steps; "
            f"make it a multiple of dt (e.g. {max(1, steps) * dt:g} s)"
        )
    return steps


@dataclasses.dataclass(frozen=True)
class ClosedLoop:
    """A pytree (:mod:`shoal.pytree`): its numbers are leaves. Plant ``model`` with per-vehicle ``params``, driven by ``controller`` along ``formation``.

    ``forces``: external forces added to a force demand (collision avoidance);
    ``environment``: where the water's velocity comes from (``None``: still water);
    ``actuators``: the bound actuator set (:meth:`shoal.actuators.base.Actuator.bind`;
    ``None``: ideal);
    ``kin``: the :class:`~shoal.kinematics.Kinematics` chosen at build time (level when roll
    and pitch stay zero, see :func:`stays_level`); ``divergence_bound``: the largest
    |position| (m) or |velocity| (m/s, rad/s) the run accepts.
    """

    model: object
    params: object  # the model's parameter pytree, leaves of shape (N, ...)
    controller: object
    formation: object
    forces: tuple = ()
    environment: object = None
    actuators: object = None
    kin: kinematics.Kinematics = dataclasses.field(default_factory=kinematics.Kinematics)
    divergence_bound: float = 1e6
    sensing: object = None
    links: object = None
    dt: float | None = None

    #: State entries changed only by :meth:`update` (zero derivative, no error control).
    DISCRETE = ("sensing", "links")

    def __post_init__(self):
        periods = {}
        if self._sensing_sampled:
            periods["sensing.sample_period"] = self.sensing.period
        if self._links_sampled:
            periods["communication.period"] = self.links.message_period
            if self.links.delay > 0:
                periods["communication.delay"] = self.links.delay
        if periods and self.dt is None:
            raise ParameterError("a sampled sensor or link needs the step dt of the run (ClosedLoop(dt=...))")
        steps = {key: whole_steps(key, value, self.dt) for key, value in periods.items()}
        object.__setattr__(self, "_steps", steps)

    @property
    def _sensing_sampled(self) -> bool:
        return self.sensing is not None and self.sensing.period is not None

    @property
    def _links_sampled(self) -> bool:
        return self.links is not None and self.links.message_period is not None

    @property
    def update_every(self) -> int | None:
        """Steps of ``dt`` between the instants at which :meth:`update` may change the state (the
        greatest common divisor of the sensors' and links' periods and delay), or ``None`` when
        nothing is sampled."""
        if not self._steps:
            return None
        return math.gcd(*self._steps.values())

    # -- the loop as data ------------------------------------------------------------------

    @property
    def args(self):
        """The engine's ``args`` for this loop: the loop itself, a pytree whose leaves are every
        number it holds (:mod:`shoal.pytree`), so that the compiled program takes them as
        arguments: runs that differ only in numbers share it, and ``jax.vmap`` batches them."""
        return self

    def bind(self, args):
        """The loop the engine integrates for ``args``: ``args`` itself when it is a loop (the same
        structure with other numbers, or tracers), this loop for ``None``, else this loop with
        ``args`` as the plant's parameter pytree."""
        if args is None:
            return self
        if isinstance(args, ClosedLoop):
            return args
        return self.replace_params(args)

    def replace_params(self, params):
        """This loop with another plant parameter pytree (nothing rebuilt, nothing checked)."""
        out = object.__new__(type(self))
        for name, value in vars(self).items():
            object.__setattr__(out, name, value)
        object.__setattr__(out, "params", params)
        return out

    # -- the dynamics ------------------------------------------------------------------

    @property
    def _actuators(self):
        return Ideal() if self.actuators is None else self.actuators

    @property
    def constrains(self) -> bool:
        """Whether :meth:`constrain` changes anything (a controller that keeps its state in a set)."""
        return bool(getattr(self.controller, "constrains_state", False))

    def constrain(self, x):
        """``x`` with the controller's state put back into its admissible set (the adaptive law's
        projection bounds); fixed-step solvers apply it after every step."""
        if not self.constrains or "controller" not in x:
            return x
        return {**x, "controller": self.controller.constrain_state(x["controller"])}

    # -- what the controller and the formation see --------------------------------------

    def seen(self, x):
        """``x`` as the controller and the formation see it: pose and velocity from the sensors."""
        if not self._sensing_sampled:
            return x
        eta, nu = self.sensing.seen(x.get("sensing"), x["eta"], x["nu"], self.kin)
        return {**x, "eta": eta, "nu": nu}

    def neighbours(self, t, x):
        """What each vehicle knows of those it listens to
        (:class:`~shoal.communication.base.Neighbours`), or ``None`` with perfect links."""
        if not self._links_sampled:
            return None
        return self.links.neighbours(t, x["links"])

    def update(self, i, t, x):
        """The state after the discrete events at step ``i`` (time ``t``, s): a sensor sample,
        a broadcast, an arrival, whichever fall on this step (integer step arithmetic, so they
        land on the same steps whatever the solver). The engine calls it at t = 0 and after
        every ``update_every`` steps."""
        x = dict(x)
        i = jnp.asarray(i)
        if self._sensing_sampled:
            every = self._steps["sensing.sample_period"]
            x["sensing"] = jax.lax.cond(
                i % every == 0,
                lambda s: self.sensing.sample(i // every, t, s, x["eta"], x["nu"], self.kin),
                lambda s: s,
                x["sensing"],
            )
        if self._links_sampled:
            period = self._steps["communication.period"]
            delay = self._steps.get("communication.delay", 0)
            seen = self.seen(x)
            eta_dot = self.kin.eta_dot(seen["eta"], seen["nu"])
            p_true = x["eta"][:, :3]
            links = jax.lax.cond(
                i % period == 0,
                lambda s: self.links.send(i // period, t, s, seen["eta"], eta_dot, p_true),
                lambda s: s,
                x["links"],
            )
            x["links"] = jax.lax.cond(
                (i >= delay) & ((i - delay) % period == 0),
                lambda s: self.links.deliver(jnp.maximum(i - delay, 0) // period, s, p_true),
                lambda s: s,
                links,
            )
        return x

    def _command(self, t, x, ref, params):
        """The controller's output, its demand (``.tau``) with the external forces added.

        A controller that declares ``uses_plant_params`` (computed torque with the exact model)
        also gets the plant's parameter pytree.
        """
        extra = {"params": params} if getattr(self.controller, "uses_plant_params", False) else {}
        out = self.controller.control(x["eta"], x["nu"], x.get("controller"), ref, self.kin, **extra)
        tau = out.tau
        for force in self.forces:
            tau = tau + force.force(t, x["eta"], x["nu"], self.kin)
        return out._replace(tau=tau)

    @property
    def has_current(self) -> bool:
        """Whether the environment moves the water (the Result then logs ``current``)."""
        return self.environment is not None and bool(getattr(self.environment, "has_current", True))

    def _current(self, t, eta):
        """The water's velocity ``(N, 3)`` in {I} (m/s) at each vehicle's position, or ``None``."""
        v = self.environment.current(t, eta) if self.has_current else None
        return None if v is None else jnp.asarray(v)

    def _deliver(self, t, x, demand, nu_current):
        """``(tau, actuator state_dot, signals)``: the force the actuators put on the vehicle."""
        return self._actuators.deliver(t, x.get("actuators"), demand, x["eta"], x["nu"], nu_current)

    def _nu_current(self, t, eta):
        v = self._current(t, eta)
        if v is None:
            return None
        v_body = self.kin.to_body(eta, v)
        return concat_columns([v_body, jnp.zeros_like(v_body)])

    def inputs(self, t):
        """The time-only part of the vector field at ``t`` (s): the formation's plan.

        :meth:`vector_field` computes it when not given; the RK4 solver evaluates it for the
        three stage times of a step at once and passes it in (the same numbers, fewer
        kernels in the compiled loop).
        """
        return self.formation.plan(t)

    def _references(self, t, x, params, plan=None):
        """``((ref, formation_dot), seen eta_dot, nu_current)`` for the true state ``x``; the
        formation sees :meth:`seen` and, with sampled links, :meth:`neighbours`."""
        nu_current = self._nu_current(t, x["eta"])
        xs = self.seen(x)
        eta_dot = self.kin.eta_dot(xs["eta"], xs["nu"])

        def accel(ref):
            # The fleet's acceleration under references ref, as the vehicles' own state
            # estimates predict it (the true one with perfect sensors).
            tau = self._deliver(t, xs, self._command(t, xs, ref, params).tau, nu_current)[0]
            nu_dot = self.model.nu_dot(xs["eta"], xs["nu"], tau, params, nu_current)
            return jax.jvp(self.kin.eta_dot, (xs["eta"], xs["nu"]), (eta_dot, nu_dot))[1]

        ctx = StrategyContext(t, xs, accel, plan, eta_dot, self.neighbours(t, x))
        return self.formation.references(ctx), eta_dot, nu_current

    def vector_field(self, t, x, params=None, inputs=None):
        """``dx/dt`` for the state pytree ``x`` at time ``t`` (s).

        ``params``: another loop of the same structure to take the numbers from (the engine's
        ``args``), or the plant's parameter pytree alone; ``None``: this loop's own. ``inputs``: :meth:`inputs`
        at ``t`` if the caller has it (computed here otherwise).
        """
        if params is not None and not isinstance(params, ClosedLoop):
            return self.replace_params(params).vector_field(t, x, None, inputs)
        if params is not None:
            return params.vector_field(t, x, None, inputs)
        params = self.params
        (ref, formation_dot), eta_dot, nu_current = self._references(t, x, params, inputs)
        out = self._command(t, self.seen(x), ref, params)
        tau, actuators_dot, _ = self._deliver(t, x, out.tau, nu_current)
        dx = {
            "eta": eta_dot if not self._sensing_sampled else self.kin.eta_dot(x["eta"], x["nu"]),
            "nu": self.model.nu_dot(x["eta"], x["nu"], tau, params, nu_current),
            "effort": jnp.sum(tau**2, axis=-1),
        }
        if "controller" in x:
            dx["controller"] = out.state_dot
        if "actuators" in x:
            dx["actuators"] = actuators_dot
        if formation_dot is not None:
            dx["formation"] = formation_dot
        for key in self.DISCRETE:
            if key in x:
                dx[key] = jax.tree_util.tree_map(jnp.zeros_like, x[key])
        return dx

    def initial_state(self, eta0, nu0, controller_state=None, seeds=None):
        """The state pytree at t = 0. ``seeds``: ``{"sensing": int, "links": int}``, the seeds of
        sampled sensors and links (carried in the state, so that a batch may differ in them)."""
        eta0 = jnp.asarray(eta0, dtype=jnp.float64)
        x = {"eta": eta0, "nu": jnp.asarray(nu0, dtype=jnp.float64), "effort": jnp.zeros(eta0.shape[0])}
        if controller_state is not None:
            x["controller"] = jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype=jnp.float64), controller_state)
        extra = self.formation.init_state(eta0)
        if extra is not None:
            x["formation"] = extra
        actuators = self._actuators.init_state(eta0.shape[0])
        if actuators is not None:
            x["actuators"] = jnp.asarray(actuators, dtype=jnp.float64)
        seeds = seeds or {}
        if self._sensing_sampled:
            x["sensing"] = self.sensing.init_state(x["eta"], x["nu"], seeds.get("sensing", 0))
        if self._links_sampled:
            seen = self.seen(x)
            eta_dot = self.kin.eta_dot(seen["eta"], seen["nu"])
            x["links"] = self.links.init_state(seen["eta"], eta_dot, x["eta"][:, :3], seeds.get("links", 0))
        return x

    # -- what the engine asks of a system ---------------------------------------------

    @property
    def vehicles_independent(self) -> bool:
        """Whether each vehicle's equations read no other vehicle's state: the formation exchanges
        no messages (a virtual structure), there are no sampled links, and no external force
        couples the vehicles. The engine then splits a large fleet over the devices
        (:func:`shoal.sim.engine.fleet_shardings`); a coupled fleet stays on one device, where
        it runs faster than with the exchanges a split would need every stage."""
        return (
            self.formation.message_senders() is None
            and self.links is None
            and not any(getattr(f, "couples_vehicles", True) for f in self.forces)
        )

    def monitor_scale(self, x):
        """Per-entry weights of the state's magnitudes in :meth:`monitor` (same pytree as ``x``).

        ``1 / divergence_bound`` on positions and velocities, 0 elsewhere: every other entry
        then enters as ``0 * entry``, so a NaN or inf anywhere still shows.
        """
        inv = 1.0 / self.divergence_bound
        scale = jax.tree_util.tree_map(jnp.zeros_like, x)
        scale["eta"] = jnp.zeros_like(x["eta"]).at[:, :3].set(inv)
        scale["nu"] = jnp.full_like(x["nu"], inv)
        return scale

    def monitor_extra(self, x):
        """The nonlinear part of :meth:`monitor`: ``PITCH_SINGULARITY_COS / |cos theta|`` per vehicle
        (above 1 at the Euler-angle singularity of eq 7), or ``None`` when the loop is level."""
        if self.kin.level:
            return None
        return PITCH_SINGULARITY_COS / jnp.maximum(jnp.abs(jnp.cos(x["eta"][:, 4])), 1e-300)

    def monitor(self, x):
        """Scaled magnitudes whose largest must stay <= 1 (and finite) for the run to go on:
        ``|x| * monitor_scale`` and :meth:`monitor_extra`, flattened."""
        scaled = jax.tree_util.tree_map(lambda v, w: jnp.ravel(jnp.abs(v) * w), x, self.monitor_scale(x))
        extra = self.monitor_extra(x)
        return jnp.concatenate(jax.tree_util.tree_leaves(scaled) + ([] if extra is None else [extra]))

    def status(self, x):
        """Per-vehicle status ``(N,)``: OK, NONFINITE, OUT_OF_BOUND or PITCH_SINGULAR."""
        n = x["eta"].shape[0]
        finite = jnp.ones(n, dtype=bool)
        for leaf in jax.tree_util.tree_leaves(x):
            finite &= jnp.all(jnp.isfinite(jnp.reshape(leaf, (n, -1))), -1)
        b = self.divergence_bound
        big = (jnp.max(jnp.abs(x["eta"][:, :3]), -1) > b) | (jnp.max(jnp.abs(x["nu"]), -1) > b)
        pitch = jnp.abs(jnp.cos(x["eta"][:, 4])) < PITCH_SINGULARITY_COS
        code = jnp.where(~finite, NONFINITE, jnp.where(big, OUT_OF_BOUND, jnp.where(pitch, PITCH_SINGULAR, OK)))
        return code.astype(jnp.int32)

    def failure_message(self, code: int) -> str:
        """What a status code means, in words."""
        return {
            NONFINITE: "the state became NaN/inf",
            OUT_OF_BOUND: f"a position or velocity exceeded divergence_bound = {self.divergence_bound:g}",
            PITCH_SINGULAR: "pitch reached +-90 deg, where the Euler-angle kinematics (eq 7) are singular",
        }.get(int(code), "the state left its valid range")

    #: Remedies the engine appends to a divergence message.
    remedy = "gentler gains, or actuator limits ([actuators])"

    @staticmethod
    def error_norm(scaled_error) -> jax.Array:
        """RMS of a scaled error over the dynamic state (step-size control).

        The running ``effort`` integral is a pure quadrature (nothing depends on it): it is
        integrated at the steps the dynamics need, at the same order, and left out of
        step-size control, so it does not force smaller steps on the fast transient. The
        discrete entries (``sensing``, ``links``) do not change within a step and are left
        out too (their zero errors would only dilute the mean).
        """
        skip = ("effort", *ClosedLoop.DISCRETE)
        leaves = jax.tree_util.tree_leaves({k: v for k, v in scaled_error.items() if k not in skip})
        flat = jnp.concatenate([jnp.ravel(leaf) for leaf in leaves])
        return jnp.sqrt(jnp.mean(flat * flat))

    # -- what the Result logs ----------------------------------------------------------

    def outputs(self, t, x, params=None):
        """Logged signals at one instant: references, tau and the controller's signals."""
        if params is not None:
            return self.bind(params).outputs(t, x)
        params = self.params
        (ref, _), _, nu_current = self._references(t, x, params)
        eta_r, eta_r_dot, _ = ref
        out = self._command(t, self.seen(x), ref, params)
        tau, _, actuator_signals = self._deliver(t, x, out.tau, nu_current)
        state = x.get("controller")
        diag = self.controller.diagnostics(x["eta"], x["nu"], state, ref, self.kin, params, out.signals)
        nu_ref = kinematics.body_velocity(eta_r, eta_r_dot)
        demand = {"tau_cmd": out.tau} if self._actuators.demand == "force" else {}
        logged = {"eta_ref": eta_r, "nu_ref": nu_ref, "tau": tau, **demand, **actuator_signals, **out.signals, **diag}
        current = self._current(t, x["eta"])
        if current is not None:
            logged["current"] = current
        if self._sensing_sampled:
            logged.update(self.sensing.logged(x["sensing"]))
        if self._links_sampled:
            logged.update(self.links.logged(t, x["links"]))
        return logged

    def outputs_over_time(self, ts, xs, params=None):
        """:meth:`outputs` mapped over a logged trajectory (leading time axis)."""
        return jax.vmap(lambda t, x: self.outputs(t, x, params))(ts, xs)

    def constants(self) -> dict:
        """``{name: Constant}`` the Result records: the controller's, then the actuators'."""
        out = {**self.controller.constants(self.params), **self._actuators.constants()}
        for part in (self.sensing, self.links):
            if part is not None and hasattr(part, "constants"):
                out.update(part.constants())
        return out

    def variables(self) -> dict:
        """Declarations of every logged variable: the plant's, the current (with one), the actuators',
        the controller's."""
        demand = demand_variables() if self._actuators.demand == "force" else {}
        current = {"current": CURRENT_VARIABLE} if self.has_current else {}
        discrete = {}
        for part in (self.sensing, self.links):
            if part is not None and hasattr(part, "variables"):
                discrete.update(part.variables())
        return {
            **plant_variables(),
            **current,
            **demand,
            **self._actuators.variables(),
            **discrete,
            **self.controller.variables(),
        }

    def logged(self, xs, outputs) -> dict:
        """``{name: array}`` of every declared variable from logged states and outputs."""
        values = {"eta": xs["eta"], "nu": xs["nu"], "control_effort": xs["effort"], **outputs}
        state = xs.get("controller")
        if isinstance(state, dict):
            values.update(state)
        elif state is not None:
            values[self.controller.name] = state
        return {k: values[k] for k in self.variables() if k in values}


pytree.register(ClosedLoop)
