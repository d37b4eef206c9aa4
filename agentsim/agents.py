"""Followers and leaders: SimPy processes that send their state and update it.

Each agent runs the loop of :mod:`agentsim.scheduler`: at iteration ``k`` it
sends ``x(k)`` on its channels, waits for the deliveries, and computes
``x(k+1)`` from its own history and its inbox (Algorithm 1, MODEL.md
"Updates").  An agent reads another agent's state only from its inbox, that
is, from a delivered :class:`~agentsim.channels.Message`.

An agent keeps its own states ``x(k - H + 1) .. x(k)`` in a ring of ``H``
rows, enough for its self term ``x(k - s)``; the ring is a view into an array
the engine owns, so that recording all states is one copy, but each agent
touches only its own column.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agentsim.channels import Channel, Inboxes, Message
from agentsim.scheduler import Scheduler

__all__ = ["Agent", "Follower", "Leader"]


class Agent:
    """What followers and leaders share: identity, history ring, sending.

    Parameters
    ----------
    ident : int
        Agent id.
    scheduler : Scheduler
        Provides the phase events.
    history : numpy.ndarray, shape (H, dim)
        Ring of the agent's own states, every row initialised to ``x(0)``;
        ``x(k)`` lives in row ``k % H``.
    self_delay : int
        ``s``: the self term uses ``x(k - s)`` (``s <= H - 1``), iterations.
    inboxes : Inboxes
        The agent reads its own slots of it.
    channels : sequence of Channel
        Where it sends its state each iteration.
    """

    def __init__(
        self,
        ident: int,
        scheduler: Scheduler,
        history: np.ndarray,
        self_delay: int,
        inboxes: Inboxes,
        channels: Sequence[Channel],
    ):
        if not 0 <= self_delay < history.shape[0]:
            raise ValueError(
                f"agent {ident}: self delay {self_delay} needs a history of more than "
                f"{self_delay} rows, got {history.shape[0]}"
            )
        self.ident = ident
        self.scheduler = scheduler
        self.history = history
        self.self_delay = self_delay
        self.received = inboxes.state_of(ident)
        self.channels = tuple(channels)
        self.process = scheduler.env.process(self._run())

    def state(self, k: int) -> np.ndarray:
        """Own state ``x(k)``; ``x(0)`` for ``k < 0`` (valid for ``k`` in the ring's window)."""
        return self.history[max(k, 0) % self.history.shape[0]]

    def send(self, k: int) -> None:
        """Send ``x(k)`` on every channel, as one message each."""
        message = Message(self.ident, k, self.state(k).copy())
        for channel in self.channels:
            channel.send(message)

    def update(self, k: int) -> np.ndarray:
        """Compute ``x(k+1)``; implemented by :class:`Follower` and :class:`Leader`."""
        raise NotImplementedError

    def _run(self):
        sched = self.scheduler
        ring = self.history.shape[0]
        while True:
            k = yield sched.sending
            self.send(k)
            yield sched.updating
            self.history[(k + 1) % ring] = self.update(k)


class Follower(Agent):
    """A follower of one cluster (Eq. (1)): fast consensus with step ``gamma``.

    ``x_i(k+1) = (1 - gamma) [w_ii x_i(k - s) + sum_j w_ij x_j(k - d)] + gamma x_l(k - d)``,
    where the ``x_j`` and ``x_l`` are the freshest received values.

    Parameters
    ----------
    weights : numpy.ndarray, shape (m,)
        ``w_ij`` for the agent's first ``m`` inbox slots (its ``G_a``
        neighbours); the last slot is its leader.
    self_weight : float
        ``w_ii``.
    gamma : float
        Step size towards the leader, in (0, 1].
    """

    def __init__(self, *args, weights: np.ndarray, self_weight: float, gamma: float, **kwargs):
        super().__init__(*args, **kwargs)
        self.weights = np.asarray(weights, dtype=float)
        self.self_weight = float(self_weight)
        self.gamma = float(gamma)
        if self.received.shape[0] != self.weights.size + 1:
            raise ValueError(
                f"follower {self.ident}: {self.weights.size} weights need "
                f"{self.weights.size + 1} inbox slots (neighbours and leader), "
                f"got {self.received.shape[0]}"
            )

    def update(self, k: int) -> np.ndarray:
        received = self.received
        mix = self.self_weight * self.state(k - self.self_delay) + self.weights @ received[:-1]
        return (1.0 - self.gamma) * mix + self.gamma * received[-1]


class Leader(Agent):
    """The leader of one cluster (Eq. (2)): slow consensus with other leaders, step ``beta``.

    ``x_l(k+1) = (1 - beta) x_l(k) + beta [v_aa x_l(k - s) + sum_b v_ab x_b(k - d)]``,
    with ``V = V(k)`` and the ``x_b`` the freshest values received from the
    other leaders.

    Parameters
    ----------
    weights : numpy.ndarray, shape (P, m)
        ``weights[p]``: ``v_ab`` of the ``p``-th distinct leader weight matrix
        for the agent's ``m`` inbox slots (every leader it is ever linked to;
        zero where not linked in that graph).
    self_weights : numpy.ndarray, shape (P,)
        ``v_aa`` of each distinct matrix.
    graph_at : numpy.ndarray of int, shape (iterations,)
        Which distinct matrix iteration ``k`` uses.
    beta : float
        Step size, in (0, 1].
    """

    def __init__(
        self,
        *args,
        weights: np.ndarray,
        self_weights: np.ndarray,
        graph_at: np.ndarray,
        beta: float,
        **kwargs,
    ):
        super().__init__(*args, **kwargs)
        self.weights = np.asarray(weights, dtype=float)
        self.self_weights = np.asarray(self_weights, dtype=float)
        self.graph_at = np.asarray(graph_at)
        self.beta = float(beta)
        if self.weights.shape[1] != self.received.shape[0]:
            raise ValueError(
                f"leader {self.ident}: {self.weights.shape[1]} weights per graph for "
                f"{self.received.shape[0]} inbox slots"
            )

    def update(self, k: int) -> np.ndarray:
        p = self.graph_at[k]
        mix = (
            self.self_weights[p] * self.state(k - self.self_delay) + self.weights[p] @ self.received
        )
        return (1.0 - self.beta) * self.state(k) + self.beta * mix
