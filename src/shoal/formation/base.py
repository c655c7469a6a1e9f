"""Interfaces of the formation: geometries and strategies, each registered by name.

* A **geometry** (:class:`Geometry`, registry :data:`GEOMETRIES`) is a config whose fields
  are its parameters and whose `layout(n)` gives every vehicle's slot in the
  path frame (along, cross-track to starboard, down; m).
* A **strategy** (:class:`Strategy`, registry :data:`STRATEGIES`) turns the path, the
  offsets and the simulated state into every vehicle's reference
  ``(eta_r, eta_r_dot, eta_r_ddot)`` (each (N, 6), {I}), split into a time-only
  ``plan(t)`` and ``references(ctx)``, ``ctx`` a :class:`StrategyContext` holding all the
  engine knows at that instant (time, the seen state, the acceleration predictor, the plan, the
  pose rates, what the links delivered). Its own keys live in a
  :class:`FormationConfig` subclass (``leaders``, ``graph``, ...).

The ``[formation]`` table of a scenario holds the common keys (``strategy``, ``geometry``,
``heading``, ``heading_value``, ``pairs``), the strategy's keys and the geometry's keys side
by side; the schema validates it against the one model for its strategy and geometry.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Annotated, Any, ClassVar, Literal, NamedTuple

import numpy as np
from pydantic import Field

from shoal.config import Config, Finite
from shoal.registry import Registry


class Geometry(Config):
    """Base of a formation geometry: its parameters as fields, its slots from :meth:`offsets`."""

    name: ClassVar[str]
    #: The field that fixes the vehicle count (``radii``, ``offsets``), or ``None`` when
    #: the geometry fits any count.
    count_key: ClassVar[str | None] = None

    @abstractmethod
    def layout(self, n: int) -> np.ndarray:
        """Slots ``(N, 3)`` (m, path frame) for ``n`` vehicles."""

    def slots(self) -> int | None:
        """The number of vehicles the geometry has room for, or ``None`` for any."""
        return None if self.count_key is None else len(getattr(self, self.count_key))


Pair = Annotated[list[int], Field(min_length=2, max_length=2)]


class FormationConfig(Config):
    """The keys every ``[formation]`` table has; a strategy's config adds its own."""

    heading: Literal["fixed", "tangent"] = Field(
        "tangent", description='vehicles\' reference heading: "fixed" (heading_value) or "tangent" (path course)'
    )
    heading_value: Finite = Field(0.0, description="fixed reference heading, rad")
    pairs: Literal["edges", "all"] | list[Pair] = Field(
        "edges",
        description='pairs whose distance metrics report: "edges" (consecutive vehicles for virtual_structure, '
        'leader links, graph edges), "all", or a list of [i, j]',
    )

    def check(self, n: int) -> None:
        """Checks that need the vehicle count (leader indices, graph edges); raise ``ValueError``."""
        del n

    def geometry_config(self) -> Geometry:
        """The geometry this table names (``geometry``), with its keys from the same table."""
        cls = GEOMETRIES[self.geometry]
        return cls.model_validate({k: getattr(self, k) for k in cls.model_fields})


class StrategyContext(NamedTuple):
    """Everything the engine hands a strategy at one instant (:meth:`Strategy.references`).

    One object instead of a growing argument list: a strategy reads the fields it needs, and a
    field added later (another input of the engine) does not change any strategy's signature.
    """

    #: Time (s).
    t: Any
    #: The state the vehicles see (their estimates; the true state with perfect sensors): a dict
    #: with ``eta`` (N, 6) and ``nu`` (N, 6), and ``formation`` where the strategy has a state.
    x: Any
    #: ``accel(ref) -> eta_ddot`` (N, 6): the fleet's acceleration under references ``ref``, as the
    #: vehicles' own estimates predict it (for strategies that follow another vehicle's motion).
    #: ``None`` where the caller has none (the contract check, a strategy evaluated alone).
    accel: Callable | None = None
    #: :meth:`Strategy.plan` at ``t`` where the caller has it (the RK4 engine evaluates it for
    #: all stage times at once), else ``None``.
    plan: Any = None
    #: The fleet's ``J(eta) nu`` (N, 6) of ``x`` where the caller has it, else ``None``.
    eta_dot: Any = None
    #: What each vehicle last heard from those it listens to
    #: (:class:`shoal.communication.base.Neighbours`) when the links are not perfect; ``None``
    #: with perfect links (use ``x``).
    neighbours: Any = None


class Strategy(ABC):
    """A formation strategy at run time (see the module docstring).

    Class attributes: ``name`` (scenario name) and ``Config`` (a :class:`FormationConfig`).
    """

    name: ClassVar[str]
    Config: ClassVar[type[FormationConfig]]
    #: Whether every slot's reference is fixed to the path frame whatever the vehicles do (the
    #: virtual structure): a turn tighter than a slot's offset to its inside then stops that
    #: slot's reference and runs it backwards, which the scenario's checks refuse.
    rigid_slots: ClassVar[bool] = False

    @classmethod
    @abstractmethod
    def from_config(cls, config: FormationConfig, frame, offsets) -> Strategy:
        """The strategy for a validated ``[formation]`` table, its path frame and slots."""

    def init_state(self, eta0):
        """The strategy's own simulated state at t = 0, or ``None``."""
        del eta0

    @abstractmethod
    def plan(self, t):
        """The time-only part of the references at ``t`` (s)."""

    @abstractmethod
    def references(self, ctx: StrategyContext):
        """``((eta_r, eta_r_dot, eta_r_ddot), state_dot)`` at ``ctx.t`` (see the module docstring).

        ``state_dot``: the derivative of the strategy's own state (:meth:`init_state`), or
        ``None``. A strategy with :meth:`message_senders` uses ``ctx.neighbours`` instead of
        ``ctx.x`` for the vehicles it listens to, when the links are not perfect.
        """

    def message_senders(self) -> np.ndarray | None:
        """``(N, K)``: the vehicles each vehicle listens to (indices, -1 for an unused slot), or
        ``None`` for a strategy that needs no messages (a virtual structure)."""
        return None

    @abstractmethod
    def neighbour_pairs(self) -> tuple:
        """The formation's edges ``(i, j)``: the pairs the metrics report by default."""


#: Formation geometries by scenario name (``[formation] geometry``); group ``shoal.geometries``.
GEOMETRIES = Registry("formation geometry", "shoal.geometries", base=Geometry, default="line_abreast")
#: Formation strategies by scenario name (``[formation] strategy``); group ``shoal.strategies``.
STRATEGIES = Registry("formation strategy", "shoal.strategies", base=Strategy, default="virtual_structure")

__all__ = ["GEOMETRIES", "STRATEGIES", "FormationConfig", "Geometry", "Pair", "Strategy", "StrategyContext"]
