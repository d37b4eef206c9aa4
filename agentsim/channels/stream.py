"""The channel stream: what every link does to the message it carries at each iteration.

docs/model.md, "Channels beyond uniform latency".  Both engines draw here, so they
see the same latencies, losses and roundings and still agree to rounding
error.  A :class:`Stream` covers every directed link of an algorithm's update
(:class:`~agentsim.algorithms.terms.LinearUpdate`).  Its **links** are the
inbox slots (:class:`~agentsim.engines.inbox.Inboxes`) sorted by channel, so
each channel's links are one contiguous range (``ranges``); ``slot`` and
``link_of_slot`` translate.  It draws from one generator seeded with the
model's ``channel_seed``:

- once, at the start, channel by channel: the latency of every link of a
  channel drawn ``per = "link"`` (one uniform each);
- every iteration ``k``, channel by channel, whoever sends: one latency
  uniform per link if drawn ``per = "message"``; for Gilbert-Elliott loss one
  chain-step and one loss uniform per link; for a loss probability ``p``, the
  lost links as the gaps of geometric draws (the same Bernoulli(``p``) losses
  as one uniform per link, for about ``p`` as many draws) when ``p <= 1/4``,
  else one uniform per link; for dithered quantization ``dim`` uniforms per link.

Drawing for every link every iteration, whether or not its sender is up,
keeps each message's draws independent of faults.

A message sent at iteration ``k`` over a latency of ``L`` seconds is usable
from ``k + ceil(L / dt)`` (the exact-multiple rule,
:func:`~agentsim.delays.delays_capped`, capped at the horizon as the engines'
constant delays are); on a ``fifo`` link not before the link's previous
delivered message.  Lost messages are :data:`~agentsim.result.LOST`.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agentsim.channels.report import LOST, ChannelLog
from agentsim.channels.spec import AgentFault, Bernoulli, Fault, GilbertElliott, LinkFault, Medium
from agentsim.delays import delay_iterations, delays_capped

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
    first, last = int(u.min()), int(u.max())
    if first == last:
        return [(first, keep)]
    if last - first < 8:  # a few masks beat a sort
        parts = ((v, keep[u == v]) for v in range(first, last + 1))
        return [(v, part) for v, part in parts if part.size]
    small = np.int16 if last - first < 2**15 else np.int64  # a radix sort for int16
    order = np.argsort((u - first).astype(small), kind="stable")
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
        Per link (stream order): the iteration from which the receiver may use
        the message, or :data:`~agentsim.result.LOST`, or :data:`NOT_SENT`
        (sender down).  A buffer the next draw overwrites.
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
        Each directed link, in inbox-slot order.
    channel : numpy.ndarray of int, shape (links,)
        Index of each slot's channel in ``names``.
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

    Attributes
    ----------
    sender, receiver, channel : numpy.ndarray of int64, shape (links,)
        In stream (channel-major) order.
    slot, link_of_slot : numpy.ndarray of int64
        Link to inbox slot, and back.
    ranges : list of (int, int)
        Each channel's links, ``[start, stop)``.
    bound : list of int
        Each channel's largest possible delay, iterations (capped at the horizon).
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
        channel = np.asarray(channel, dtype=np.int64)
        self.slot = np.argsort(channel, kind="stable")
        self.link_of_slot = np.empty_like(self.slot)
        self.link_of_slot[self.slot] = np.arange(self.slot.size)
        self.sender = np.asarray(sender, dtype=np.int64)[self.slot]
        self.receiver = np.asarray(receiver, dtype=np.int64)[self.slot]
        self.channel = channel[self.slot]
        self.names, self.media = tuple(names), tuple(media)
        self.dt, self.iterations, self.dim = dt, iterations, dim
        cuts = np.searchsorted(self.channel, np.arange(len(self.names) + 1))
        self.ranges = [(int(a), int(b)) for a, b in itertools.pairwise(cuts)]
        self.rng = np.random.default_rng(seed if seed is not None else 0)
        n = self.sender.size
        self._latency = np.zeros(n)
        self._delay = np.zeros(n, dtype=np.int64)  # of the links not drawn per message
        self.bound: list[int] = []
        for (a, b), medium in zip(self.ranges, self.media, strict=True):
            lat = medium.latency
            if lat.constant:
                self._latency[a:b] = lat.sample(np.zeros(b - a))
            elif lat.per == "link":
                self._latency[a:b] = lat.sample(self.rng.random(b - a))
            top = lat.sample(np.array([1.0 - 2.0**-53]))[0] if not lat.constant else 0.0
            top = max(top, float(self._latency[a:b].max(initial=0.0)))
            self.bound.append(int(delays_capped(np.array([top]), dt, iterations)[0]))
        self._delay[:] = delays_capped(self._latency, dt, iterations)
        self._usable = np.empty(n, dtype=np.int64)
        self._scratch = (*(np.empty(n) for _ in range(4)), np.empty(n, dtype=bool))
        self._bad = np.zeros(n, dtype=bool)  # Gilbert-Elliott state per link
        self._last = np.full(n, -1, dtype=np.int64)  # fifo: the last message's usable
        self._step = np.zeros(n)
        self._dithered = np.zeros(n, dtype=bool)
        for (a, b), medium in zip(self.ranges, self.media, strict=True):
            if medium.quantize is not None:
                self._step[a:b] = medium.quantize.step
                self._dithered[a:b] = medium.quantize.mode == "dither"
        self._quantized = bool(self._step.any())
        self._dither = np.zeros((n, dim)) if self._dithered.any() else None
        self._agent_faults = [
            (f.agent, *fault_iterations(f, dt, iterations))
            for f in faults
            if isinstance(f, AgentFault)
        ]
        self._link_faults = []
        low, high = np.minimum(self.sender, self.receiver), np.maximum(self.sender, self.receiver)
        for f in faults:
            if isinstance(f, LinkFault):
                on = np.flatnonzero((low == f.pair[0]) & (high == f.pair[1]))
                self._link_faults.append((on, *fault_iterations(f, dt, iterations)))
        self._by_sender = {a: np.flatnonzero(self.sender == a) for a, _, _ in self._agent_faults}
        self.frozen_agents = np.array(sorted({a for a, _, _ in self._agent_faults}), dtype=np.int64)
        self.log = ChannelLog(self.names, self.media, iterations)
        self.sends: Sends | None = None  # the last draw
        # latency (sum, min, max) and delay histogram of a channel not drawn per message
        self._stats: dict[int, tuple[tuple[float, float, float], np.ndarray]] = {}

    @staticmethod
    def nbytes(links: int, dim: int) -> int:
        """Bytes a stream over ``links`` links holds: its per-link arrays.

        Ten of eight bytes (the order, sender, receiver, channel, latency,
        delay, usable, last usable, quantization step and a drawn delay), four
        float scratch arrays, three boolean ones, and the dither (``dim`` floats).

        >>> Stream.nbytes(1_000, 1)
        123000
        """
        return links * ((10 + 4 + dim) * 8 + 3)

    @property
    def fifo(self) -> tuple[bool, ...]:
        """Per channel, whether its links deliver in the order sent (``order = "fifo"``)."""
        return tuple(m.order == "fifo" for m in self.media)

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
        rng, usable = self.rng, self._usable
        unsent = [self._by_sender[a] for a, f, s in self._agent_faults if f <= k < s]
        faulted = [on for on, f, s in self._link_faults if f <= k < s]
        for c, ((a, b), medium) in enumerate(zip(self.ranges, self.media, strict=True)):
            if a == b:  # a channel without links (a lone leader's, a follower-less cluster's)
                continue
            lat = medium.latency
            drawn = not lat.constant and lat.per == "message"
            if drawn:
                u = rng.random(out=self._latency[a:b])
                out = lat.sample(u)
                if out is not u:
                    u[...] = out
                self._delays(a, b)
            silent = [links[(links >= a) & (links < b)] - a for links in unsent]
            silent = [x for x in silent if x.size]
            lost = [on[(on >= a) & (on < b)] - a for on in faulted]
            loss = medium.loss
            if isinstance(loss, GilbertElliott):
                step, u = rng.random(b - a), rng.random(b - a)
                bad = self._bad[a:b]
                moved = np.where(bad, step >= loss.bad_to_good, step < loss.good_to_bad)
                for mine in silent:  # a chain steps once per message sent
                    moved[mine] = bad[mine]
                bad[:] = moved
                lost.append(np.flatnonzero(u < np.where(bad, loss.loss_bad, loss.loss_good)))
            elif isinstance(loss, Bernoulli) and loss.p > 0:
                lost.append(bernoulli_positions(rng, b - a, loss.p))
            if self._dither is not None and self._dithered[a]:
                self._dither[a:b] = rng.random((b - a, self.dim))
            self._settle(k, c, a, b, drawn, [x for x in lost if x.size], silent)
        sends = self.sends = Sends(k, usable, self._latency)
        return sends

    def _settle(
        self,
        k: int,
        c: int,
        a: int,
        b: int,
        drawn: bool,
        lost: list[np.ndarray],
        silent: list[np.ndarray],
    ) -> None:
        """Channel ``c``'s usable iterations at ``k``, fifo hold, losses; then count them."""
        seg = self._usable[a:b]
        np.add(self._delay[a:b], k, out=seg)
        ok: np.ndarray | bool = True
        n_lost = n_silent = 0
        if lost or silent:
            ok = np.ones(b - a, dtype=bool)
            for x in silent:
                ok[x] = False
            n_silent = (b - a) - int(np.count_nonzero(ok))
            for x in lost:
                ok[x] = False
            n_lost = (b - a) - n_silent - int(np.count_nonzero(ok))
        fifo = self.media[c].order == "fifo"
        if fifo:
            last = self._last[a:b]
            np.maximum(seg, last, out=seg, where=ok)
            np.copyto(last, seg, where=ok)
        seconds = self._latency[a:b]
        if ok is True:
            if drawn or fifo or c not in self._stats:
                hist = np.bincount(seg - k if fifo else self._delay[a:b])
                stats = (float(seconds.sum()), float(seconds.min()), float(seconds.max()))
                if not (drawn or fifo):
                    self._stats[c] = (stats, hist)
            else:
                stats, hist = self._stats[c]
        else:
            for x in lost:
                seg[x] = LOST
            for x in silent:
                seg[x] = NOT_SENT
            if fifo:
                hist = np.bincount(seg[ok] - k, minlength=1)
            else:
                hist = np.bincount(self._delay[a:b])
                hist -= np.bincount(self._delay[a:b][~ok], minlength=hist.size)
            stats = (
                float(seconds.sum(where=ok)),
                float(seconds.min(where=ok, initial=np.inf)),
                float(seconds.max(where=ok, initial=-np.inf)),
            )
        self.log.record(k, c, (b - a) - n_silent, n_lost, stats, hist)

    def _delays(self, a: int, b: int) -> None:
        """``_delay[a:b]`` from ``_latency[a:b]``, in place."""
        scratch = tuple(x[a:b] for x in self._scratch)
        delays_capped(self._latency[a:b], self.dt, self.iterations, self._delay[a:b], scratch)

    def carry(self, links: np.ndarray, values: np.ndarray) -> np.ndarray:
        """What the messages on ``links`` (stream order) carry, for the sent ``values``.

        Quantized where the link's medium says so, with the dither draws of
        the last :meth:`draw`; ``values``, shape ``(len(links), dim)``, is never modified.
        A value already a multiple of its step to float precision (``|x / step| > 2**52``,
        as with any ``x`` and a step of 5e-324) is carried unchanged.
        """
        if not self._quantized:
            return values
        step = self._step[links]
        on = np.flatnonzero(step > 0)
        if not on.size:
            return values
        out = np.array(values, dtype=float)
        s = step[on][:, None]
        with np.errstate(over="ignore", invalid="ignore"):  # a step too fine: see below
            scaled = out[on] / s
            rounded = np.rint(scaled)
            dither = np.flatnonzero(self._dithered[links[on]])
            if dither.size:
                assert self._dither is not None, "draw() comes before carry()"
                low = np.floor(scaled[dither])
                u = self._dither[links[on[dither]]]
                rounded[dither] = low + (u < scaled[dither] - low)
            # Beyond |x / step| = 2**52, x is a multiple of step to float precision (and
            # x / step may overflow, making step * rint(x / step) NaN): x is carried as it is.
            out[on] = np.where(np.abs(scaled) <= 2.0**52, s * rounded, out[on])
        return out


def bernoulli_positions(rng: np.random.Generator, n: int, p: float) -> np.ndarray:
    """Which of ``n`` independent Bernoulli(``p``) trials succeed, sorted.

    For ``p <= 1/4`` from the geometric gaps between successes (about ``n p``
    draws), else from ``n`` uniforms; both exact, for every ``p`` in ``[0, 1]``.

    A gap beyond ``n`` ends the trials whatever its length, so gaps are
    clipped at ``n + 1`` before they are summed: for tiny ``p`` numpy's draw
    is the largest int64, whose sum would wrap around (and never end the loop).

    >>> bernoulli_positions(np.random.default_rng(0), 10**6, 5e-324).tolist()
    []
    """
    if p >= 1.0:
        return np.arange(n)
    if p <= 0.0:
        return np.arange(0)
    if p > 0.25:
        return np.flatnonzero(rng.random(n) < p)
    parts, at = [], -1
    chunk = int(n * p + 4.0 * np.sqrt(n * p) + 16)
    while True:
        gaps = np.minimum(rng.geometric(p, size=chunk), n + 1)
        hits = at + np.cumsum(gaps)
        parts.append(hits[hits < n])
        if hits[-1] >= n:
            return np.concatenate(parts)
        at = int(hits[-1])
