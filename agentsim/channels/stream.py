"""The channel stream: what every link does to the message it carries at each iteration.

MODEL.md, "Channels beyond uniform latency".  Both engines draw here, so they
see the same latencies, losses and roundings and still agree to rounding
error.  A :class:`Stream` covers every directed link of an algorithm's update
(:class:`~agentsim.algorithms.terms.LinearUpdate`), in the order of the
receivers' inbox slots (:class:`~agentsim.engines.inbox.Inboxes`), and draws
from one generator seeded with the model's ``channel_seed``:

- once, at the start: the latency of every link whose latency is drawn
  ``per = "link"``;
- every iteration ``k``, in this order, whoever sends: a latency uniform for
  every link drawn ``per = "message"``, a chain-step uniform for every
  Gilbert-Elliott link, a loss uniform for every lossy link, and ``dim``
  dither uniforms for every dithered link.

Drawing for every link every iteration, whether or not its sender is up,
keeps each message's draws independent of faults and of the other links.

A message sent at iteration ``k`` over a latency of ``L`` seconds is usable
from ``k + ceil(L / dt)`` (the exact-multiple rule,
:func:`~agentsim.delays.delays_capped`, capped at the horizon as the engines'
constant delays are); on a ``fifo`` link not before the link's previous
delivered message.  Lost messages are :data:`~agentsim.result.LOST`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agentsim.channels.report import ChannelLog
from agentsim.channels.spec import AgentFault, Bernoulli, Fault, GilbertElliott, LinkFault, Medium
from agentsim.delays import delay_iterations, delays_capped
from agentsim.result import LOST

__all__ = ["NOT_SENT", "Sends", "Stream", "by_arrival", "fault_iterations"]

#: ``usable`` of a link whose sender is down at this iteration: no message.
NOT_SENT = -2


def fault_iterations(fault: Fault, dt: float, iterations: int) -> tuple[int, int]:
    """The iterations ``[first, stop)`` whose times ``k * dt`` lie in the fault's ``[start, end)``.

    >>> fault_iterations(AgentFault(3, 2.5, 10.0), 1.0, 100)
    (3, 10)
    >>> fault_iterations(AgentFault(3, 0.0), 1.0, 100)
    (0, 100)
    """
    first = min(delay_iterations(fault.start, dt), iterations)
    if fault.end == float("inf"):
        return first, iterations
    return first, min(delay_iterations(fault.end, dt), iterations)


def by_arrival(usable: np.ndarray, horizon: int) -> list[tuple[int, np.ndarray]]:
    """``(iteration, positions)``: the messages of ``usable`` grouped by when they become
    usable, in increasing order, positions in their original order; lost, unsent
    and in-flight ones (``usable >= horizon``) left out.

    >>> [(u, p.tolist()) for u, p in by_arrival(np.array([3, -1, 2, 3, 9]), 5)]
    [(2, [2]), (3, [0, 3])]
    """
    keep = np.flatnonzero((usable >= 0) & (usable < horizon))
    if not keep.size:
        return []
    u = usable[keep]
    first = int(u.min())
    if first == int(u.max()):
        return [(first, keep)]
    order = np.argsort(u, kind="stable")
    u, keep = u[order], keep[order]
    cut = np.flatnonzero(np.diff(u)) + 1
    starts = np.concatenate([[0], cut])
    return [(int(u[a]), part) for a, part in zip(starts, np.split(keep, cut), strict=True)]


@dataclass(frozen=True)
class Sends:
    """What the links do at one iteration ``k``: arrays over every link, in slot order.

    Attributes
    ----------
    sent : int
        The iteration ``k``.
    usable : numpy.ndarray of int64, shape (links,)
        The iteration from which the receiver may use the message, or
        :data:`~agentsim.result.LOST`, or :data:`NOT_SENT` (sender down).
    latency : numpy.ndarray of float, shape (links,)
        Seconds, as drawn (clipped at the medium's ``max``); also for lost messages.
    """

    sent: int
    usable: np.ndarray
    latency: np.ndarray


class Stream:
    """Every link's channel behaviour, iteration by iteration (see the module docstring).

    Parameters
    ----------
    sender, receiver : numpy.ndarray of int, shape (links,)
        Each directed link, in slot order.
    channel : numpy.ndarray of int, shape (links,)
        Index of each link's channel in ``names``.
    names : sequence of str
        The channels, as the algorithm's terms name them.
    media : sequence of Medium
        Each channel's medium.
    faults : sequence of AgentFault or LinkFault
    dt : float
        Seconds per iteration.
    iterations : int
        The horizon: messages are sent at ``0 .. iterations - 1``.
    dim : int
        Dimension of the values carried.
    seed : numpy.random.SeedSequence or None
        The channel stream's seed; None only when nothing is random.
    """

    def __init__(
        self,
        sender: np.ndarray,
        receiver: np.ndarray,
        channel: np.ndarray,
        names: Sequence[str],
        media: Sequence[Medium],
        faults: Sequence[Fault],
        dt: float,
        iterations: int,
        dim: int,
        seed: np.random.SeedSequence | None,
    ):
        self.sender = np.asarray(sender, dtype=np.int64)
        self.receiver = np.asarray(receiver, dtype=np.int64)
        self.channel = np.asarray(channel, dtype=np.int64)
        self.names = tuple(names)
        self.media = tuple(media)
        self.dt, self.iterations, self.dim = dt, iterations, dim
        self.rng = np.random.default_rng(seed if seed is not None else 0)
        self.log = ChannelLog(self.names, self.media, iterations)
        self.sends: Sends | None = None  # the last draw
        medium_of = [self.media[c] for c in range(len(self.media))]
        n = self.sender.size
        latency = np.zeros(n)
        self._per_message: list[tuple[np.ndarray, Medium]] = []
        per_link: list[tuple[np.ndarray, Medium]] = []
        self._lossy: list[tuple[np.ndarray, Bernoulli | GilbertElliott]] = []
        self._fifo = np.zeros(n, dtype=bool)
        self._step = np.zeros(n)  # quantization step per link, 0: exact
        self._dithered = np.zeros(n, dtype=bool)
        for c, medium in enumerate(medium_of):
            links = np.flatnonzero(self.channel == c)
            lat = medium.latency
            if lat.constant:
                latency[links] = lat.sample(np.zeros(links.size))
            elif lat.per == "link":
                per_link.append((links, medium))
            else:
                self._per_message.append((links, medium))
            if medium.loss is not None:
                self._lossy.append((links, medium.loss))
            self._fifo[links] = medium.order == "fifo"
            if medium.quantize is not None:
                self._step[links] = medium.quantize.step
                self._dithered[links] = medium.quantize.mode == "dither"
        for links, medium in per_link:  # one draw per link, before any iteration's
            latency[links] = medium.latency.sample(self.rng.random(links.size))
        self._latency = latency
        self._ge = [(links, m) for links, m in self._lossy if isinstance(m, GilbertElliott)]
        self._bad = np.zeros(n, dtype=bool)
        self._last = np.full(n, -1, dtype=np.int64)  # fifo: last delivered message's usable
        self._quantized = bool(self._step.any())
        self._dither: np.ndarray | None = None
        self._dither_row = np.full(n, -1, dtype=np.int64)
        dithered = np.flatnonzero(self._dithered)
        self._dither_row[dithered] = np.arange(dithered.size)
        self._n_dither = dithered.size
        self._agent_faults = [
            (f.agent, *fault_iterations(f, dt, iterations))
            for f in faults
            if isinstance(f, AgentFault)
        ]
        self._link_faults = []
        for f in faults:
            if isinstance(f, LinkFault):
                lo, hi = f.pair
                on = np.flatnonzero(
                    (np.minimum(self.sender, self.receiver) == lo)
                    & (np.maximum(self.sender, self.receiver) == hi)
                )
                self._link_faults.append((on, *fault_iterations(f, dt, iterations)))
        self._by_sender = {a: np.flatnonzero(self.sender == a) for a, _, _ in self._agent_faults}
        self.frozen_agents = np.array(sorted({a for a, _, _ in self._agent_faults}), dtype=np.int64)

    def outages(self, agent: int) -> list[tuple[int, int]]:
        """The iteration intervals ``[first, stop)`` in which ``agent`` is down."""
        return [(first, stop) for a, first, stop in self._agent_faults if a == agent]

    def down(self, k: int) -> np.ndarray:
        """The agents that neither send nor update at iteration ``k`` (their state is frozen)."""
        return np.array(
            sorted({a for a, first, stop in self._agent_faults if first <= k < stop}),
            dtype=np.int64,
        )

    def draw(self, k: int) -> Sends:
        """The draws of iteration ``k`` (call once per iteration, in order)."""
        rng = self.rng
        latency = self._latency.copy() if self._per_message else self._latency
        for links, medium in self._per_message:
            latency[links] = medium.latency.sample(rng.random(links.size))
        steps = [rng.random(links.size) for links, _ in self._ge]
        losses = [rng.random(links.size) for links, _ in self._lossy]
        self._dither = rng.random((self._n_dither, self.dim)) if self._n_dither else None

        sending = np.ones(latency.size, dtype=bool)
        for agent, first, stop in self._agent_faults:
            if first <= k < stop:
                sending[self._by_sender[agent]] = False
        lost = np.zeros(latency.size, dtype=bool)
        for on, first, stop in self._link_faults:
            if first <= k < stop:
                lost[on] = True
        for (links, ge), u in zip(self._ge, steps, strict=True):
            go = sending[links]
            bad = self._bad[links]
            moved = np.where(bad, u >= ge.bad_to_good, u < ge.good_to_bad)
            self._bad[links] = np.where(go, moved, bad)
        for (links, loss), u in zip(self._lossy, losses, strict=True):
            if isinstance(loss, GilbertElliott):
                lost[links] |= u < np.where(self._bad[links], loss.loss_bad, loss.loss_good)
            else:
                lost[links] |= u < loss.p
        usable = k + delays_capped(latency, self.dt, self.iterations)
        if self._fifo.any():
            fifo = self._fifo & sending & ~lost
            usable[fifo] = np.maximum(usable[fifo], self._last[fifo])
            self._last[fifo] = usable[fifo]
        usable[lost] = LOST
        usable[~sending] = NOT_SENT
        sends = self.sends = Sends(k, usable, latency)
        self.log.sent(k, usable, latency, self.channel)
        return sends

    def carry(self, slots: np.ndarray, values: np.ndarray) -> np.ndarray:
        """What the messages on ``slots`` carry, for the sent values ``(len(slots), dim)``.

        Quantized where the link's medium says so, with the dither draws of
        the last :meth:`draw`; ``values`` itself is never modified.
        """
        if not self._quantized:
            return values
        step = self._step[slots]
        on = np.flatnonzero(step > 0)
        if not on.size:
            return values
        out = np.array(values, dtype=float)
        s = step[on][:, None]
        scaled = out[on] / s
        rounded = np.rint(scaled)
        dither = np.flatnonzero(self._dithered[slots[on]])
        if dither.size:
            assert self._dither is not None, "draw() comes before carry()"
            low = np.floor(scaled[dither])
            u = self._dither[self._dither_row[slots[on[dither]]]]
            rounded[dither] = low + (u < scaled[dither] - low)
        out[on] = s * rounded
        return out
