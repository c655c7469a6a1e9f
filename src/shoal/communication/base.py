"""How vehicles learn each other's state: the communication role. One file per link model.

A formation strategy that uses other vehicles' states (leader-follower: the leader's pose;
consensus: the neighbours' positions) names, for every vehicle, the vehicles it listens to
(:meth:`shoal.formation.base.Strategy.message_senders`, an ``(N, K)`` index array padded
with -1). A link model (the ``[communication]`` table, chosen by ``type``) decides what each
vehicle knows of them:

* ``perfect`` (the default): every vehicle knows the others' states as its own sensors give
  them, instantly and always (the paper's assumption);
* a sampled link (``acoustic``): messages sent every :attr:`Link.message_period` seconds, late, lost and out of
  range; each vehicle keeps the last message it received from each sender.

A sampled link keeps a *discrete* state (the messages in flight and the last ones received),
updated at its message instants ``t_c = c * message_period`` by::

    state = link.exchange(c, t_c, state, eta_sent, eta_dot_sent, position_true)

and held between them. What a strategy then uses is::

    Neighbours(eta, eta_dot, age, valid) = link.neighbours(t, state)

each ``(N, K, ...)``, in the sender slots the strategy gave: the sender's pose and pose rate
(NED, m and rad; m/s and rad/s) as it measured them when it sent the message, and the
message's age (s). Delay is part of the simulated state (a ring buffer in the compiled loop),
not a host-side queue.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

from shoal.config import Config
from shoal.registry import Registry


class Neighbours(NamedTuple):
    """What each vehicle knows of the vehicles it listens to, per sender slot ``(N, K, ...)``.

    ``eta`` (m, rad) and ``eta_dot`` (m/s, rad/s): the sender's pose and its rate when it sent
    the last message received; ``age`` (s): how old that message is now; ``valid``: 1 for a
    real sender slot, 0 for padding.
    """

    eta: object
    eta_dot: object
    age: object
    valid: object


class Link(Config):
    """Base of a link model's ``[communication]`` table.

    Class attribute ``name``: its name in scenario files (``[communication] type``).
    """

    name: ClassVar[str]

    @property
    def message_period(self) -> float | None:
        """Time between messages (s), or ``None`` for perfect, continuous knowledge."""
        return None

    def bind(self, senders, n: int):
        """The object the closed loop runs; ``senders``: ``(N, K)`` sender indices (-1: none)."""
        del senders, n
        return self


#: Link models by scenario name (``[communication] type``); entry-point group ``shoal.links``.
LINKS = Registry("link model", "shoal.links", base=Link, default="perfect")

__all__ = ["LINKS", "Link", "Neighbours"]
