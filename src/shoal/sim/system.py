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
``references(ctx) -> ((eta_r, eta_r_dot, eta_r_ddot), formation_dot)``, ``ctx`` a
:class:`~shoal.formation.base.StrategyContext` built here: its ``eta_dot`` (with this loop's
kinematics) is the fleet's ``J(eta) nu``; its ``accel(ref)`` is the fleet's ``eta_ddot`` under a
candidate set of references, which leader-follower uses to give followers their leader's actual
acceleration.

The controller's output is a *demand*; the actuator set turns it into the generalised force
``tau`` the vehicle model receives (ideal actuators, the paper's case, pass it through).

The loop is what the engine (:mod:`shoal.sim.engine`) integrates, through a small protocol:
``vector_field(t, x, args, inputs=None)``, ``inputs(t)`` (the time-only part, which the RK4
solver evaluates once per step for its three stage times), ``monitor(x)`` and
``status(x)`` / ``failure_message(code)`` (divergence), and ``error_norm`` (step-size
control). The engine names no AUV quantity.

The class is split by responsibility: this module holds the loop as data (its fields, ``bind``)
and the dynamics (references, command, actuators, the vector field, the initial state);
:mod:`shoal.sim.loop_events` the sampled sensors and links (``update``, ``seen``,
``neighbours``); :mod:`shoal.sim.loop_health` what the engine watches (``monitor``, ``status``,
``error_norm``); :mod:`shoal.sim.loop_log` what the Result logs (``outputs``, ``variables``,
``constants``, ``logged``).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from shoal import kinematics, pytree
from shoal.actuators.ideal import Ideal
from shoal.columns import concat_columns
from shoal.formation.base import StrategyContext
from shoal.sim.loop_events import DISCRETE, MAX_EVENT_STEPS, DiscreteEvents, whole_steps
from shoal.sim.loop_health import NONFINITE, OK, OUT_OF_BOUND, PITCH_SINGULAR, Health
from shoal.sim.loop_log import (
    CURRENT_VARIABLE,
    ETA_UNITS,
    NU_UNITS,
    TAU_UNITS,
    Logging,
    demand_variables,
    plant_variables,
)

def stays_level(model, eta0, nu0) -> bool:
    """Whether roll and pitch stay exactly zero for the whole run.

    True when ``model`` moves neither roll nor pitch (3 and 4 are not in its
    ``active_dofs``, so p and q never change) and every vehicle starts with
    phi = theta = p = q = 0: then phi_dot = theta_dot = 0 exactly (eq 7 at zero attitude).
    """
    active = model.active_dofs  # VehicleModel declares it: all six unless the model says
    if 3 in active or 4 in active:
        return False
    return bool(np.all(np.asarray(eta0)[:, 3:5] == 0) and np.all(np.asarray(nu0)[:, 3:5] == 0))


@dataclasses.dataclass(frozen=True)
class ClosedLoop(DiscreteEvents, Health, Logging):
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

    def __post_init__(self):
        object.__setattr__(self, "_steps", self._event_steps())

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
        return bool(self.controller.constrains_state)

    def constrain(self, x):
        """``x`` with the controller's state put back into its admissible set (the adaptive law's
        projection bounds); fixed-step solvers apply it after every step."""
        if not self.constrains or "controller" not in x:
            return x
        return {**x, "controller": self.controller.constrain_state(x["controller"])}

    def _command(self, t, x, ref, params):
        """The controller's output, its demand (``.tau``) with the external forces added.

        A controller that declares ``uses_plant_params`` (computed torque with the exact model)
        also gets the plant's parameter pytree.
        """
        extra = {"params": params} if self.controller.uses_plant_params else {}
        out = self.controller.control(x["eta"], x["nu"], x.get("controller"), ref, self.kin, **extra)
        tau = out.tau
        for force in self.forces:
            tau = tau + force.force(t, x["eta"], x["nu"], self.kin)
        return out._replace(tau=tau)

    @property
    def has_current(self) -> bool:
        """Whether the environment moves the water (the Result then logs ``current``)."""
        return self.environment is not None and bool(self.environment.has_current)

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
            and not any(f.couples_vehicles for f in self.forces)
        )



pytree.register(ClosedLoop)

__all__ = [
    "CURRENT_VARIABLE",
    "DISCRETE",
    "ETA_UNITS",
    "MAX_EVENT_STEPS",
    "NONFINITE",
    "NU_UNITS",
    "OK",
    "OUT_OF_BOUND",
    "PITCH_SINGULAR",
    "TAU_UNITS",
    "ClosedLoop",
    "demand_variables",
    "plant_variables",
    "stays_level",
    "whole_steps",
]
