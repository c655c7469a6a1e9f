"""Formation strategies: how each vehicle's reference is produced.

Every strategy produces the same thing, a per-vehicle reference
``(eta_r, eta_r_dot, eta_r_ddot)`` (each ``(N, 6)``, earth-fixed NED {I}) that any
controller consumes. The formation's geometry is a set of offsets ``o_i`` in the path
frame (along-track, cross-track to starboard, down; m; see :mod:`shoal.formation.geometry`),
and its centre follows a path ``c(t)`` (:mod:`shoal.paths`).

* :class:`VirtualStructure`: vehicle i tracks ``c(t) + R(chi(t)) o_i``, with ``chi`` the
  path's tangent heading: the formation is one rigid body moving along the path (the
  paper's approach, with the radial geometry on a circle).
* :class:`LeaderFollower`: a follower tracks its leader's *actual* (simulated) pose plus
  the offset difference, rotated by the leader's actual heading:
  ``p_f,r = p_L + R(psi_L)(o_f - o_L)``, ``psi_f,r = psi_L``. Roots (no leader) track the
  virtual structure. Chains and trees are allowed; references are exact, including the
  leader's acceleration, computed level by level through the closed loop.
* :class:`Consensus`: formation keeping over a communication graph with a virtual
  leader known to a subset of vehicles. Each vehicle carries a reference position
  ``r_i`` (part of the simulated state) driven by the Laplacian consensus law on the
  vehicles' actual positions:

      zeta_i = p_i - R(chi) o_i
      u_i = -gain * [ sum_j a_ij (zeta_i - zeta_j) + b_i (zeta_i - c) ]
      r_i_dot = c_dot + d/dt(R(chi) o_i) + sat(u_i),   sat(u) = u v_max / sqrt(v_max^2 + |u|^2)

  (``a_ij``: the graph's adjacency, ``b_i = 1`` for vehicles that know the virtual
  leader's position ``c``; all know its velocity ``c_dot``; ``v_max = max_speed`` bounds
  the correction's speed smoothly, so a scattered start does not ask for huge speeds).
  With perfect tracking and small errors ``zeta_dot = c_dot - gain (L + B)(zeta - 1 c)``,
  which converges to ``zeta_i = c`` when the graph is connected and at least one vehicle
  is informed. ``r_i_ddot`` is the exact derivative (forward-mode AD through ``sat``).

Heading: ``"fixed"`` (a constant psi, as in the paper) or ``"tangent"`` (the path's
tangent heading chi).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, ClassVar, Literal

import jax
import jax.numpy as jnp
import numpy as np
from pydantic import Field

from shoal import kinematics
from shoal.columns import concat_columns, stack_columns
from shoal.config import Positive
from shoal.differentiation import time_jets
from shoal.errors import ParameterError, ScenarioError, unknown_message
from shoal.formation import graphs
from shoal.formation.base import STRATEGIES, FormationConfig, Pair, Strategy
from shoal.formation.geometry import to_inertial

HEADING_MODES = ("fixed", "tangent")


@dataclasses.dataclass(frozen=True)
class PathFrame:
    """The centre path, the frame the offsets turn with, and the vehicles' heading rule.

    Attributes:
        path: a path of :mod:`shoal.paths` (the formation's centre, {I}).
        heading: ``"fixed"`` (every vehicle's reference heading is ``heading_value``) or
            ``"tangent"`` (the path's course).
        heading_value: rad, for ``"fixed"``.
    """

    path: object
    heading: str = "fixed"
    heading_value: float = 0.0

    def __post_init__(self):
        if self.heading not in HEADING_MODES:
            raise ParameterError(unknown_message("heading mode", self.heading, HEADING_MODES))
        if not math.isfinite(self.heading_value):
            raise ParameterError(f"heading_value must be finite, got {self.heading_value}")

    def chi(self, t):
        """The path's course at ``t`` (rad): the frame the offsets turn with.

        :meth:`shoal.paths.base.Path.course`: closed form where the path has one (circle,
        helix, line), else atan2 of the horizontal velocity, 0 where the path is at rest.
        """
        return self.path.course(t)

    def psi(self, t):
        return self.chi(t) if self.heading == "tangent" else jnp.asarray(self.heading_value, dtype=jnp.float64) + 0 * t


def _check_offsets(offsets):
    if isinstance(offsets, jax.core.Tracer):  # a loop rebuilt from its numbers: checked when it was built
        return offsets
    arr = np.asarray(offsets, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
        raise ParameterError(
            f"formation offsets: expected N x 3 finite values (along, cross, down; m), got {arr.shape}"
        )
    return arr


class VirtualStructureConfig(FormationConfig):
    """[formation] of ``virtual_structure``: no keys of its own."""

    strategy: Literal["virtual_structure"] = Field("virtual_structure", description="formation strategy")


class LeaderFollowerConfig(FormationConfig):
    """[formation] of ``leader_follower``: who follows whom."""

    strategy: Literal["leader_follower"] = Field("leader_follower", description="formation strategy")
    leaders: list[int] = Field(
        ..., description="leader of each vehicle (a vehicle index; -1 = follows the path, a root)"
    )

    def check(self, n):
        if len(self.leaders) != n:
            raise ValueError(f"formation.leaders: {len(self.leaders)} entries for {n} vehicles; give one per vehicle")
        try:
            graphs.validate_leaders([None if lead == -1 else lead for lead in self.leaders])
        except ParameterError as exc:
            # Scenario files write "follows the path" as -1 (TOML has no None).
            raise ValueError(f"formation.{exc}".replace("None", "-1")) from None


class ConsensusConfig(FormationConfig):
    """[formation] of ``consensus``: the communication graph and the consensus law's gains."""

    strategy: Literal["consensus"] = Field("consensus", description="formation strategy")
    graph: str | list[Pair] = Field(
        ..., description="communication graph: line | ring | star | complete, or a list of [i, j] edges (vehicle indices)"
    )
    informed: Annotated[list[int], Field(min_length=1)] = Field(
        [0], description="vehicle indices of those who know the virtual leader's position"
    )
    gain: Positive = Field(0.2, description="consensus gain, 1/s")
    max_speed: Positive = Field(1.0, description="bound on the consensus correction's speed, m/s")

    def edges(self, n) -> list:
        return graphs.edges_from(self.graph if isinstance(self.graph, str) else [list(e) for e in self.graph], n)

    #: Largest number of communication edges a scenario may give (the Laplacian is dense).
    MAX_EDGES: ClassVar[int] = 1_000_000

    def check(self, n):
        if self.graph == "complete" and n * (n - 1) // 2 > self.MAX_EDGES:
            raise ValueError(
                f"formation.graph: 'complete' over {n} vehicles has {n * (n - 1) // 2:,} edges, more than "
                f"{self.MAX_EDGES:,}; use 'ring', 'line', 'star' or a list of edges"
            )
        try:
            graphs.require_connected(self.edges(n), n)
        except (ParameterError, ScenarioError) as exc:
            msg = str(exc)
            keyed = "formation.graph" + msg[len("graph.edges") :] if msg.startswith("graph.edges") else msg
            raise ValueError(keyed if keyed != msg else f"formation.graph: {msg}") from None
        bad = [i for i in self.informed if not 0 <= i < n]
        if bad or len(set(self.informed)) != len(self.informed):
            raise ValueError(
                f"formation.informed: expected distinct vehicle indices in 0..{n - 1}, got {list(self.informed)}"
            )


class _Rigid(Strategy):
    """Shared by the strategies whose desired geometry is the rigid offset set."""

    offsets: np.ndarray

    @property
    def n_vehicles(self) -> int:
        return int(np.shape(self.offsets)[0])

    def init_state(self, eta0):
        """Strategy state carried in the simulation (none for rigid references)."""
        del eta0


@STRATEGIES.register
@dataclasses.dataclass(frozen=True)
class VirtualStructure(_Rigid):
    """Each vehicle tracks the centre path plus its offset (rigid formation)."""

    frame: PathFrame
    offsets: np.ndarray
    rigid_slots: ClassVar[bool] = True
    name: ClassVar[str] = "virtual_structure"
    Config: ClassVar[type] = VirtualStructureConfig

    @classmethod
    def from_config(cls, config, frame, offsets):
        return cls(frame=frame, offsets=offsets)

    def __post_init__(self):
        object.__setattr__(self, "offsets", _check_offsets(self.offsets))

    def pose(self, t):
        """Reference pose of every vehicle, ``(N, 6)``; a pure function of ``t`` (s)."""
        c = self.frame.path.position(t)
        p = c[None, :] + to_inertial(jnp.asarray(self.offsets), self.frame.chi(t))
        zeros = jnp.zeros((self.n_vehicles,))
        psi = self.frame.psi(t) + zeros
        return concat_columns([p, stack_columns([zeros, zeros, psi])])

    def plan(self, t):
        """The time-only part of the references: ``(eta_r, eta_r_dot, eta_r_ddot)`` at ``t``."""
        return time_jets(self.pose, t)

    def references(self, ctx):
        """``((eta_r, eta_r_dot, eta_r_ddot), None)``: the pose of :meth:`pose`, differentiated exactly.

        Reads ``ctx.plan`` (:meth:`plan` at ``t``) where the caller has it already (the RK4
        engine evaluates it for all stage times at once); nothing of the state.
        """
        return (self.plan(ctx.t) if ctx.plan is None else ctx.plan), None

    def neighbour_pairs(self):
        """Consecutive vehicles (i, i+1): the pairs the paper's formation constraint (eq 2) names."""
        return tuple((i, i + 1) for i in range(self.n_vehicles - 1))


@STRATEGIES.register
@dataclasses.dataclass(frozen=True)
class LeaderFollower(_Rigid):
    """Followers track their leader's actual pose plus the offset difference.

    ``leaders[i]`` is vehicle i's leader, or ``None`` for a root (which tracks the path
    like a virtual structure).
    """

    frame: PathFrame
    offsets: np.ndarray
    leaders: tuple
    name: ClassVar[str] = "leader_follower"
    Config: ClassVar[type] = LeaderFollowerConfig

    @classmethod
    def from_config(cls, config, frame, offsets):
        leaders = tuple(None if lead < 0 else int(lead) for lead in config.leaders)
        return cls(frame=frame, offsets=offsets, leaders=leaders)

    def __post_init__(self):
        object.__setattr__(self, "offsets", _check_offsets(self.offsets))
        if len(self.leaders) != self.n_vehicles:
            raise ParameterError(f"leaders: {len(self.leaders)} entries for {self.n_vehicles} vehicles")
        depth, _ = graphs.validate_leaders(list(self.leaders))
        object.__setattr__(self, "_depth", tuple(int(d) for d in depth))

    @property
    def depth(self) -> int:
        return max(self._depth)

    def _root_pose(self, t):
        return VirtualStructure.pose(self, t)  # the roots' references: the same slots on the same frame

    def plan(self, t):
        """The time-only part of the references: the virtual structure's jets at ``t``."""
        return time_jets(self._root_pose, t)

    def message_senders(self):
        """Each follower listens to its leader (one slot); a root to no one."""
        return np.array([[-1 if lead is None else lead] for lead in self.leaders], dtype=int)

    def references(self, ctx):
        """References level by level: roots from the plan, then each follower from its
        leader's actual pose, velocity and acceleration (``ctx.accel(ref)`` gives the fleet's
        ``eta_ddot`` under a set of references). ``ctx.plan``: :meth:`plan` at ``t``, and
        ``ctx.eta_dot``: the fleet's ``J(eta) nu``, where the caller has them.

        With ``ctx.neighbours`` (imperfect links, :mod:`shoal.communication`) a follower uses
        instead what it last heard from its leader: the pose and pose rate of the message (as
        the link gives them, extrapolated over the message's age or held) and no acceleration;
        all followers then use their messages at once, with no level-by-level pass."""
        t, x, accel, plan, eta_dot, neighbours = ctx
        plan = self.plan(t) if plan is None else plan
        is_root = jnp.array([lead is None for lead in self.leaders])
        lead = jnp.array([i if lead is None else lead for i, lead in enumerate(self.leaders)])
        delta = jnp.asarray(self.offsets) - jnp.asarray(self.offsets)[lead]
        eta = x["eta"]
        eta_dot = kinematics.eta_dot(eta, x["nu"]) if eta_dot is None else eta_dot

        def follow(eta_l):
            p = eta_l[:, :3] + to_inertial(delta, eta_l[:, 5])
            zeros = jnp.zeros_like(eta_l[:, 0])
            return concat_columns([p, stack_columns([zeros, zeros, eta_l[:, 5]])])

        if neighbours is not None:
            el, eld = neighbours.eta[:, 0], neighbours.eta_dot[:, 0]
            pose_f, vel_f = jax.jvp(follow, (el,), (eld,))
            _, acc_f = jax.jvp(lambda e, ed: jax.jvp(follow, (e,), (ed,))[1], (el, eld), (eld, jnp.zeros_like(eld)))
            heard = (pose_f, vel_f, acc_f)
            return tuple(jnp.where(is_root[:, None], r_plan, r_f) for r_plan, r_f in zip(plan, heard)), None

        ref = plan
        for _ in range(self.depth):
            eta_ddot = accel(ref)
            el, eld, eldd = eta[lead], eta_dot[lead], eta_ddot[lead]
            pose_f, vel_f = jax.jvp(follow, (el,), (eld,))
            _, acc_f = jax.jvp(lambda e, ed: jax.jvp(follow, (e,), (ed,))[1], (el, eld), (eld, eldd))
            ref = tuple(jnp.where(is_root[:, None], r_plan, r_f) for r_plan, r_f in zip(plan, (pose_f, vel_f, acc_f)))
        return ref, None

    def neighbour_pairs(self):
        return tuple(sorted((min(i, lead), max(i, lead)) for i, lead in enumerate(self.leaders) if lead is not None))


@STRATEGIES.register
@dataclasses.dataclass(frozen=True)
class Consensus(_Rigid):
    """Laplacian consensus on the vehicles' implied formation centres (module docstring)."""

    frame: PathFrame
    offsets: np.ndarray
    edges: tuple
    informed: tuple
    gain: float = 0.2
    max_speed: float = 1.0
    name: ClassVar[str] = "consensus"
    Config: ClassVar[type] = ConsensusConfig

    @classmethod
    def from_config(cls, config, frame, offsets):
        n = len(offsets)
        return cls(
            frame=frame,
            offsets=offsets,
            edges=tuple(map(tuple, config.edges(n))),
            informed=tuple(config.informed),
            gain=config.gain,
            max_speed=config.max_speed,
        )

    def __post_init__(self):
        object.__setattr__(self, "offsets", _check_offsets(self.offsets))
        n = self.n_vehicles
        edges = graphs.edges_from([list(e) for e in self.edges], n)
        graphs.require_connected(edges, n)
        object.__setattr__(self, "edges", tuple(tuple(e) for e in edges))
        informed = tuple(int(i) for i in self.informed)
        if not informed or any(i < 0 or i >= n for i in informed) or len(set(informed)) != len(informed):
            raise ParameterError(
                f"informed: expected distinct vehicle indices in 0..{n - 1} (at least one), got {list(self.informed)}"
            )
        object.__setattr__(self, "informed", informed)
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise ParameterError(f"formation.gain: the consensus gain must be > 0 (1/s), got {self.gain}")
        if not (math.isfinite(self.max_speed) and self.max_speed > 0):
            raise ParameterError(f"formation.max_speed must be > 0 (m/s), got {self.max_speed}")

    def init_state(self, eta0):
        """The reference positions r_i start at the vehicles' initial positions."""
        return jnp.asarray(eta0, dtype=jnp.float64)[:, :3]  # traceable: the pre-flight check sizes it by eval_shape

    def _offsets_world(self, t):
        return to_inertial(jnp.asarray(self.offsets), self.frame.chi(t))

    def plan(self, t):
        """The time-only part: jets of the centre ``c``, the turned offsets and psi at ``t``."""
        return time_jets(self.frame.path.position, t), time_jets(self._offsets_world, t), time_jets(self.frame.psi, t)

    def message_senders(self):
        """Each vehicle listens to its graph neighbours (slots padded with -1 to the largest degree)."""
        n = self.n_vehicles
        nbrs = [[] for _ in range(n)]
        for i, j in self.edges:
            nbrs[i].append(j)
            nbrs[j].append(i)
        k = max(len(v) for v in nbrs)
        return np.array([sorted(v) + [-1] * (k - len(v)) for v in nbrs], dtype=int)

    def references(self, ctx):
        """References from the consensus state (module docstring).

        ``ctx.plan``: :meth:`plan` at ``t``, and ``ctx.eta_dot``: the fleet's ``J(eta) nu``, where
        the caller has them. With ``ctx.neighbours`` (imperfect links, :mod:`shoal.communication`)
        the neighbours' terms use what each vehicle last heard from them:
        ``sum_j a_ij (zeta_i - zeta_j)`` becomes ``sum_j a_ij (zeta_i - zeta_hat_j)``,
        ``zeta_hat_j = p_hat_j - R(chi) o_j`` from the message's position; the vehicle's own
        ``zeta_i`` and the virtual leader stay as they are.
        """
        t, x, _, plan, eta_dot, neighbours = ctx
        n = self.n_vehicles
        lap = jnp.asarray(graphs.laplacian([list(e) for e in self.edges], n), dtype=jnp.float64)
        b = jnp.zeros(n).at[jnp.array(self.informed)].set(1.0)
        centre, offsets, heading = self.plan(t) if plan is None else plan
        c, c_dot, c_ddot = centre
        o, o_dot, o_ddot = offsets
        psi, psi_dot, psi_ddot = heading
        p = x["eta"][:, :3]
        p_dot = (kinematics.eta_dot(x["eta"], x["nu"]) if eta_dot is None else eta_dot)[:, :3]

        def bounded(u):
            # Smoothly bounded: |correction| < max_speed however far apart the vehicles start.
            norm2 = jnp.sum(u * u, axis=-1, keepdims=True)
            return u * self.max_speed / jnp.sqrt(self.max_speed**2 + norm2)

        if neighbours is None:

            def correction(zeta, centre):
                return bounded(-self.gain * (lap @ zeta + b[:, None] * (zeta - centre[None])))

            corr, corr_dot = jax.jvp(correction, (p - o, c), (p_dot - o_dot, c_dot))
        else:
            senders = jnp.asarray(np.maximum(self.message_senders(), 0))
            valid = neighbours.valid[..., None]
            degree = jnp.sum(neighbours.valid, axis=-1)[:, None]

            def correction(zeta, centre, zeta_heard):
                coupling = degree * zeta - jnp.sum(valid * zeta_heard, axis=1)
                return bounded(-self.gain * (coupling + b[:, None] * (zeta - centre[None])))

            heard = neighbours.eta[..., :3] - o[senders]
            heard_dot = neighbours.eta_dot[..., :3] - o_dot[senders]
            corr, corr_dot = jax.jvp(correction, (p - o, c, heard), (p_dot - o_dot, c_dot, heard_dot))
        r = x["formation"]
        r_dot = c_dot[None] + o_dot + corr
        r_ddot = c_ddot[None] + o_ddot + corr_dot
        zeros = jnp.zeros((n, 2))
        ones = jnp.ones((n, 1))
        eta_r = concat_columns([r, zeros, psi * ones])
        eta_r_dot = concat_columns([r_dot, zeros, psi_dot * ones])
        eta_r_ddot = concat_columns([r_ddot, zeros, psi_ddot * ones])
        return (eta_r, eta_r_dot, eta_r_ddot), r_dot

    def neighbour_pairs(self):
        return self.edges
