"""Agents and their update rules.

Every follower and leader is an :class:`Agent`: a SimPy process that, at each
iteration ``k``, sends its state ``x(k)`` as one :class:`~agentsim.engines.des.channels.Message`
on each of its channels.  An agent's state exists for the others only as the
messages delivered into their inboxes.

The algorithm's update (:mod:`agentsim.algorithms`) is applied to every agent
at once in the update phase (:class:`Rule`): each agent's new state is
computed from *its own* history and *its own* inbox slots only, but as one
sparse product over every inbox instead of ``N`` small Python computations,
which would cost more than all the messaging.

Agents keep their own states ``x(k - H + 1) .. x(k)`` in a ring of ``H`` rows:
row ``k % H`` of an array ``(H, N, dim)`` the engine owns, column ``i`` for
agent ``i``.  Every row starts as ``x(0)``, which is also the model's value of
``x(t)`` for ``t <= 0``.  ``H`` is the longest delay, capped at the run's
``iterations``, plus one, so a message can carry a read-only view of its ring
row instead of a copy: no stored message is in flight longer than ``H - 1``
iterations (a channel never stores one arriving after the last update), and
delivery (phase 2) copies it into the inbox before the update of that
iteration (phase 3) overwrites the row.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from agentsim.algorithms.terms import LinearUpdate, Rows, same_schedule, sparse
from agentsim.engines.des.channels import Channel, Inboxes, Message
from agentsim.engines.des.scheduler import Scheduler

__all__ = ["Agent", "Rule"]


class Agent:
    """One follower or leader: a process sending ``x(k)`` at every iteration.

    Parameters
    ----------
    ident : int
        Agent id.
    role : str
        ``"follower"`` or ``"leader"``.
    scheduler : Scheduler
        Its :attr:`~agentsim.engines.des.scheduler.Scheduler.sending` event wakes the agent.
    history : numpy.ndarray, shape (H, N, dim)
        The ring of states; the agent reads its own column only.
    channels : sequence of Channel
        Where it sends; one message per channel per iteration.
    """

    __slots__ = ("channels", "history", "ident", "process", "role", "scheduler")

    def __init__(
        self,
        ident: int,
        role: str,
        scheduler: Scheduler,
        history: np.ndarray,
        channels: Sequence[Channel],
    ):
        self.ident = ident
        self.role = role
        self.scheduler = scheduler
        self.history = history
        self.channels = tuple(channels)
        self.process = scheduler.env.process(self._run())

    def __repr__(self) -> str:
        return f"<{self.role} {self.ident}>"

    def _run(self):
        scheduler, ident, channels = self.scheduler, self.ident, self.channels
        history = self.history
        ring = history.shape[0]
        new = tuple.__new__  # Message(...) without its keyword-argument wrapper: 2x faster
        while True:
            k = yield scheduler.sending
            message = new(Message, (ident, k, history[k % ring, ident]))
            for channel in channels:
                channel.send(message)


class Rule:
    """The algorithm's update for every agent at once, from its inbox and its own history.

    Each message term of ``update`` becomes a matrix over the inbox slots
    (coefficient ``M[i, j]`` on the slot of the link ``j -> i``), each self term
    a diagonal over the history ring; terms with the same schedule (and, for
    self terms, the same delay) are summed into one product.

    Parameters
    ----------
    update : LinearUpdate
        The algorithm's terms (:mod:`agentsim.algorithms.terms`).
    inboxes : Inboxes
        Laid out for ``update.senders()``; the channels deliver into it.
    """

    def __init__(self, update: LinearUpdate, inboxes: Inboxes):
        self.inboxes = inboxes
        n, slots = update.n_agents, inboxes.sender.size
        heard: list[tuple[np.ndarray | None, list]] = []
        for message in update.messages:
            matrices = []
            for m in message.matrices:
                c = sp.coo_array(m)
                at_slot = inboxes.slots(c.row, c.col)
                matrices.append(sparse(c.row, at_slot, c.data, n, slots))
            _join(heard, message.at, matrices)
        own: dict[int, list[tuple[np.ndarray | None, list]]] = {}
        for term in update.selves:
            _join(own.setdefault(term.delay, []), term.at, list(term.diagonals))
        self.heard = [Rows(m, at) for at, m in heard]
        self.own = [(d, Rows(m, at)) for d, group in own.items() for at, m in group]

    def update(self, k: int, history: np.ndarray) -> np.ndarray:
        """``x(k+1)`` of every agent, shape ``(N, dim)``; reads, never writes, ``history``."""
        ring = history.shape[0]
        state = self.inboxes.state
        new = None
        for product in self.heard:
            if product.full and new is None:
                new = product.value(k, state)
            else:
                new = np.zeros(history.shape[1:]) if new is None else new
                product.add(k, state, new)
        for d, product in self.own:
            if new is None:
                new = np.zeros(history.shape[1:])
            product.add(k, history[(k - d) % ring], new)
        return np.zeros(history.shape[1:]) if new is None else new


def _join(groups: list, at: np.ndarray | None, matrices: list) -> None:
    """Add ``matrices`` to the group of ``groups`` with the same schedule ``at``, or start one."""
    for n, (other, parts) in enumerate(groups):
        if same_schedule(other, at):
            groups[n] = (other, [a + b for a, b in zip(parts, matrices, strict=True)])
            return
    groups.append((at, list(matrices)))
