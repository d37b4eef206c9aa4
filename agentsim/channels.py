"""Messages, the channels that carry them with a latency, and the inboxes they land in.

A :class:`Message` is what an agent sends: who, at which iteration, which
state.  A :class:`Channel` is a medium with one latency in seconds (a
cluster's links, or the leaders' links); it carries each message from its
sender to that sender's fixed set of receivers.  Messages due at the same
iteration are delivered together, by one :class:`~agentsim.scheduler.Delivery`
event per channel and arrival iteration, not one event per message.

Delivery writes into :class:`Inboxes`: for every link ``sender -> receiver``,
the freshest state received so far (largest send iteration) and its send
iteration.  Before the first message arrives a link holds the sender's
initial value, as MODEL.md prescribes (``x(t) = p`` for ``t <= 0``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
import simpy

from agentsim.scheduler import Delivery

__all__ = ["Channel", "Inboxes", "Message"]

#: Send iteration recorded for a link that has received nothing yet.
NEVER = -1


class Message(NamedTuple):
    """A state sent by one agent at one iteration (immutable; a tuple, cheap to create).

    Attributes
    ----------
    sender : int
        Agent id of the sender.
    sent : int
        Iteration at which it was sent (simulated time ``sent * dt`` seconds).
    state : numpy.ndarray, shape (dim,)
        The sender's state ``x(sent)``; a copy the sender no longer touches.
    """

    sender: int
    sent: int
    state: np.ndarray


class Inboxes:
    """The receiving ends of every link, for all agents at once.

    Agent ``i`` owns the contiguous slots ``offsets[i]:offsets[i+1]``, one per
    sender it listens to, in the order given by ``senders[i]``.  Only
    :meth:`Channel._deliver` writes here; each agent reads its own slots
    through :meth:`state_of`.

    Parameters
    ----------
    senders : sequence of sequence of int
        ``senders[i]``: the agents ``i`` receives from, in slot order.
    initial : numpy.ndarray, shape (N, dim)
        Initial values, which stand in for messages not yet received.
    """

    def __init__(self, senders: Sequence[Sequence[int]], initial: np.ndarray):
        counts = np.array([len(s) for s in senders], dtype=int)
        self.offsets = np.concatenate([[0], np.cumsum(counts)])
        self.sender = np.fromiter((j for s in senders for j in s), dtype=int, count=counts.sum())
        self.state = np.array(initial[self.sender], dtype=float).reshape(-1, initial.shape[1])
        self.sent = np.full(self.sender.size, NEVER, dtype=np.int64)
        self._slot = {
            (i, j): int(self.offsets[i]) + n for i, s in enumerate(senders) for n, j in enumerate(s)
        }

    @property
    def n_agents(self) -> int:
        return self.offsets.size - 1

    def slot(self, receiver: int, sender: int) -> int:
        """Global slot index of the link ``sender -> receiver``."""
        try:
            return self._slot[receiver, sender]
        except KeyError:
            raise KeyError(f"agent {receiver} does not listen to agent {sender}") from None

    def state_of(self, receiver: int) -> np.ndarray:
        """View of ``receiver``'s slots, shape ``(len(senders[receiver]), dim)``."""
        return self.state[self.offsets[receiver] : self.offsets[receiver + 1]]

    def sent_of(self, receiver: int) -> np.ndarray:
        """View of the send iterations of ``receiver``'s slots."""
        return self.sent[self.offsets[receiver] : self.offsets[receiver + 1]]


class Channel:
    """A medium with a latency, carrying messages from senders to their receivers.

    Parameters
    ----------
    env : simpy.Environment
        Whose clock counts iterations (see :mod:`agentsim.scheduler`).
    name : str
        For messages and output, e.g. ``"cluster 2"`` or ``"leaders"``.
    latency : float
        Seconds from sending to arrival.
    delay : int
        Iterations after which a message is usable, ``delay_iterations(latency, dt)``.
    inboxes : Inboxes
        Where messages land.
    receivers : mapping of int to sequence of int
        ``receivers[s]``: the agents that hear sender ``s`` on this channel.

    Attributes
    ----------
    sent, delivered : int
        Point-to-point messages (one per receiver) sent and delivered so far;
        the difference is in flight.
    """

    def __init__(
        self,
        env: simpy.Environment,
        name: str,
        latency: float,
        delay: int,
        inboxes: Inboxes,
        receivers: Mapping[int, Sequence[int]],
    ):
        if delay < 0:
            raise ValueError(f"channel {name!r}: delay must be >= 0 iterations, got {delay!r}")
        self.env = env
        self.name = name
        self.latency = latency
        self.delay = delay
        self.inboxes = inboxes
        # Routes as CSR over agent ids: the slots of sender s are
        # slots[start[s] : start[s] + count[s]]; count is 0 for agents not on this channel.
        self._count = np.zeros(inboxes.n_agents, dtype=np.int64)
        self._start = np.zeros(inboxes.n_agents, dtype=np.int64)
        routes = []
        for s, rs in receivers.items():
            self._start[s] = sum(r.size for r in routes)
            self._count[s] = len(rs)
            routes.append(np.array([inboxes.slot(r, s) for r in rs], dtype=np.int64))
        self._slots = np.concatenate(routes) if routes else np.zeros(0, dtype=np.int64)
        self._fanout = {s: len(rs) for s, rs in receivers.items()}
        # The usual batch: every sender once, in this order; its fan-out is precomputed.
        self._order = list(receivers)
        self._owner = np.repeat(np.arange(len(routes)), [r.size for r in routes])
        self.sent = 0
        self.delivered = 0
        self._due: dict[int, list[Message]] = {}

    def route(self, sender: int) -> np.ndarray:
        """Inbox slots that a message from ``sender`` is delivered to, in receiver order."""
        start = self._start[sender]
        return self._slots[start : start + self._count[sender]]

    def fanout(self, sender: int) -> int:
        """How many receivers hear ``sender`` on this channel (0 if it is not a sender here)."""
        return self._fanout.get(sender, 0)

    def send(self, message: Message) -> None:
        """Put ``message`` on the channel, for delivery ``delay`` iterations after it was sent."""
        try:
            self.sent += self._fanout[message.sender]
        except KeyError:
            raise KeyError(
                f"channel {self.name!r} has no route from agent {message.sender}"
            ) from None
        arrival = message.sent + self.delay
        batch = self._due.get(arrival)
        if batch is None:
            batch = self._due[arrival] = []
            Delivery(self.env, arrival - self.env.now, self._deliver)
        batch.append(message)

    def in_flight(self) -> int:
        """Point-to-point messages sent but not yet delivered."""
        return self.sent - self.delivered

    def _deliver(self, event: Delivery) -> None:
        batch = self._due.pop(int(self.env.now))
        senders, sent, states = zip(*batch, strict=True)
        if list(senders) == self._order:
            slots, owner = self._slots, self._owner
        else:
            # Slot n of the batch's fan-out belongs to message m = owner[n], at
            # position n - first[m] of that sender's route.
            index = np.array(senders, dtype=np.int64)
            counts = self._count[index]
            owner = np.repeat(np.arange(len(batch)), counts)
            first = np.cumsum(counts) - counts
            route = self._start[index][owner] + np.arange(owner.size) - first[owner]
            slots = self._slots[route]
        total = slots.size
        sent = np.array(sent, dtype=np.int64)[owner]
        state = np.stack(states)[owner]
        inboxes = self.inboxes
        fresher = sent > inboxes.sent[slots]
        if not fresher.all():
            slots, sent, state = slots[fresher], sent[fresher], state[fresher]
        inboxes.sent[slots] = sent
        inboxes.state[slots] = state
        self.delivered += total
