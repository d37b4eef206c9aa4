"""Agents and their update rules.

Every follower and leader is an :class:`Agent`: a SimPy process that, at each
iteration ``k``, sends its state ``x(k)`` as one :class:`~agentsim.channels.Message`
on each of its channels.  An agent's state exists for the others only as the
messages delivered into their inboxes.

The update rules of Algorithm 1 (Eq. (1) and (2), MODEL.md "Updates") are
applied to all followers (:class:`FollowerRule`) and all leaders
(:class:`LeaderRule`) at once in the update phase: each agent's new state is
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

from agentsim.channels import Channel, Inboxes, Message
from agentsim.scheduler import Scheduler

__all__ = ["Agent", "FollowerRule", "LeaderRule"]


class Agent:
    """One follower or leader: a process sending ``x(k)`` at every iteration.

    Parameters
    ----------
    ident : int
        Agent id.
    role : str
        ``"follower"`` or ``"leader"``.
    scheduler : Scheduler
        Its :attr:`~agentsim.scheduler.Scheduler.sending` event wakes the agent.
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


class FollowerRule:
    """Eq. (1) for every follower, from its inbox:

    ``x_i(k+1) = (1 - gamma) [w_ii x_i(k - s) + sum_j w_ij x_j(k - d)] + gamma x_l(k - d)``,

    where ``x_j`` and ``x_l`` are the freshest states delivered to ``i`` and
    ``s`` is its cluster's self delay (iterations).

    Parameters
    ----------
    ids : numpy.ndarray of int, shape (F,)
        The followers' agent ids.
    weights : sequence of dict
        ``weights[f]`` maps each ``G_a`` neighbour ``j`` of follower ``ids[f]`` to ``w_ij``.
    self_weights, self_delays : numpy.ndarray, shape (F,)
        ``w_ii`` and ``s`` of each follower.
    leaders : numpy.ndarray of int, shape (F,)
        Each follower's leader.
    """

    def __init__(
        self,
        ids: np.ndarray,
        weights: Sequence[dict[int, float]],
        self_weights: np.ndarray,
        self_delays: np.ndarray,
        leaders: np.ndarray,
        gamma: float,
        inboxes: Inboxes,
    ):
        self.ids = np.asarray(ids, dtype=int)
        gamma = float(gamma)
        self.self_weights = (1.0 - gamma) * np.asarray(self_weights, dtype=float)[:, None]
        self.self_delays = np.asarray(self_delays, dtype=int)
        self.inboxes = inboxes
        # One matrix over the inbox slots: (1 - gamma) w_ij on neighbours, gamma on the leader.
        counts = [len(row) for row in weights]
        f = self.ids.size
        rows = np.concatenate([np.repeat(np.arange(f), counts), np.arange(f)])
        senders = [*(j for row in weights for j in row), *np.asarray(leaders).tolist()]
        slots = inboxes.slots(self.ids[rows], senders)
        values = [*((1.0 - gamma) * w for row in weights for w in row.values()), *[gamma] * f]
        self.mix = sp.csr_array((values, (rows, slots)), shape=(f, inboxes.sender.size))

    def update(self, k: int, history: np.ndarray) -> np.ndarray:
        """``x(k+1)`` of every follower, shape ``(F, dim)``."""
        ring = history.shape[0]
        own = history[(k - self.self_delays) % ring, self.ids]
        return self.self_weights * own + self.mix @ self.inboxes.state


class LeaderRule:
    """Eq. (2) for every leader, from its inbox, with ``V = V(k)``:

    ``x_l(k+1) = (1 - beta) x_l(k) + beta [v_aa x_l(k - s) + sum_b v_ab x_b(k - d)]``.

    Parameters
    ----------
    ids : numpy.ndarray of int, shape (r,)
        The leaders' agent ids, in cluster order.
    leader_weights : sequence of scipy.sparse arrays, each (r, r)
        The distinct ``V`` matrices.
    graph_at : numpy.ndarray of int, shape (iterations,)
        Which ``V`` iteration ``k`` uses.
    self_delay : int
        ``s`` in iterations.
    """

    def __init__(
        self,
        ids: np.ndarray,
        leader_weights: Sequence[sp.sparray],
        graph_at: np.ndarray,
        self_delay: int,
        beta: float,
        inboxes: Inboxes,
    ):
        self.ids = np.asarray(ids, dtype=int)
        self.graph_at = np.asarray(graph_at, dtype=int)
        self.self_delay = int(self_delay)
        self.beta = float(beta)
        self.inboxes = inboxes
        r = self.ids.size
        self.self_weights = [v.diagonal()[:, None] for v in leader_weights]
        self.mix = []
        for v in leader_weights:
            off = sp.coo_array(v - sp.diags_array(v.diagonal()))
            a, b = off.row[off.data != 0], off.col[off.data != 0]
            slots = inboxes.slots(self.ids[a], self.ids[b])
            values = off.data[off.data != 0]
            self.mix.append(sp.csr_array((values, (a, slots)), shape=(r, inboxes.sender.size)))

    def update(self, k: int, history: np.ndarray) -> np.ndarray:
        """``x(k+1)`` of every leader, shape ``(r, dim)``."""
        ring = history.shape[0]
        p = self.graph_at[k]
        now = history[k % ring, self.ids]
        own = history[(k - self.self_delay) % ring, self.ids]
        mix = self.self_weights[p] * own + self.mix[p] @ self.inboxes.state
        return (1.0 - self.beta) * now + self.beta * mix
