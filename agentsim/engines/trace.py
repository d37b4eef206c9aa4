"""Collecting a run's message trace (:class:`~agentsim.result.Trace`) on either engine.

- :class:`Tap`: the event engine's channels report every message they carry
  (:class:`~agentsim.engines.des.channels.TracedChannel`), one call per
  message sent on a channel; the tap expands each into one row per receiver.
- :class:`Pattern`: the matrix engine passes no messages, but the algorithm's
  terms (:class:`~agentsim.algorithms.terms.LinearUpdate`) say which ones the
  event engine sends: with constant latencies, every iteration the same links,
  each carrying ``x_j(k)``.  It gives the same rows in the same order.
- :class:`Chunks`: over drawn channels both engines add what each iteration
  sends, with the latency the channel stream drew for each message.

Only a run asked for a trace makes one; without one the engines' paths are
unchanged.  Each gives iterations (``sent``, ``usable``) and the times in
seconds: ``sent_time = sent * dt`` and ``arrival_time = sent_time +
latency``, the message's latency before it is rounded to iterations (so a
message in flight at the end has the arrival time it would have), NaN for a
lost one; on a FIFO link held until the link's previous message not lost has
arrived (:meth:`Chunks._hold`), as the asynchronous engine holds it.  Both
engines compute them with the same operations on the same numbers, so their
times are equal to the bit.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from agentsim.algorithms.terms import LinearUpdate
from agentsim.engines.outbox import Outbox
from agentsim.result import LOST, Trace

__all__ = ["Chunks", "Pattern", "Tap"]

_INITIAL = 1024  # sends a Tap holds before it first grows


def _expand(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(owner, within)``: for each of ``counts.sum()`` rows, its group and its place in it."""
    owner = np.repeat(np.arange(counts.size), counts)
    first = np.cumsum(counts) - counts
    return owner, np.arange(owner.size) - first[owner]


class Tap:
    """Every message as the event engine's channels send it, kept in send order.

    A channel registers each sender's receivers once (:meth:`route`), then
    reports each message it is given (:meth:`send`); :meth:`trace` expands
    every send into one row per receiver of its route.

    Parameters
    ----------
    dim : int
        Dimension of the states messages carry.
    dt : float
        Seconds per iteration: a message sent at iteration ``k`` leaves at ``k * dt``.
    """

    @staticmethod
    def peak_nbytes(messages: int, sends: int, dim: int) -> int:
        """Bytes a tap of ``sends`` sends (``messages`` rows) holds at its peak, in :meth:`trace`.

        Its send table, grown by doubling to at most ``2 * sends`` rows of four
        int64 and ``dim`` floats, beside the trace (:meth:`Trace.nbytes`, its
        two float64 time columns included) and the three int64 columns the
        expansion makes (owner, place, receiver index).

        >>> Tap.peak_nbytes(6_000_000, 2_000_000, 1) / 1e6
        640.0
        """
        return 2 * sends * (4 + dim) * 8 + Trace.nbytes(messages, dim) + 3 * messages * 8

    def __init__(self, dim: int, dt: float):
        self.dt = dt
        self._routes: list[np.ndarray] = []
        self._latency: list[float] = []  # each route's, seconds
        self._ints = np.empty((_INITIAL, 4), dtype=np.int64)  # route, sender, sent, usable
        self._values = np.empty((_INITIAL, dim))
        self._n = 0

    def route(self, receivers: Sequence[int], latency: float) -> int:
        """Register the receivers (in delivery order) of one sender on one channel; its id.

        ``latency``: the channel's, seconds, from sending to arrival.
        """
        self._routes.append(np.asarray(receivers, dtype=np.int64))
        self._latency.append(float(latency))
        return len(self._routes) - 1

    def send(self, route: int, sender: int, sent: int, usable: int, value: np.ndarray) -> None:
        """Record a message sent at iteration ``sent`` to every receiver of ``route``.

        ``usable``: the iteration from which they may use it; ``value``, shape
        ``(dim,)``: what it carries, copied here (the sender's row may change).
        """
        n = self._n
        if n == self._ints.shape[0]:
            self._ints = np.concatenate([self._ints, np.empty_like(self._ints)])
            self._values = np.concatenate([self._values, np.empty_like(self._values)])
        self._ints[n] = (route, sender, sent, usable)
        self._values[n] = value
        self._n = n + 1

    def trace(self) -> Trace:
        """The messages recorded so far, one row per receiver."""
        ints, values = self._ints[: self._n], self._values[: self._n]
        sizes = np.array([r.size for r in self._routes], dtype=np.int64)
        receivers = np.concatenate([*self._routes, np.empty(0, dtype=np.int64)])
        route = ints[:, 0]
        owner, within = _expand(sizes[route])
        start = (np.cumsum(sizes) - sizes)[route]
        sent = ints[owner, 2]
        sent_time = sent * self.dt
        arrival = np.array(self._latency, dtype=np.float64)[route][owner]
        np.add(sent_time, arrival, out=arrival)
        return Trace(
            sender=ints[owner, 1],
            receiver=receivers[start[owner] + within],
            sent=sent,
            usable=ints[owner, 3],
            value=values[owner],
            sent_time=sent_time,
            arrival_time=arrival,
        )


class Pattern:
    """The messages a constant-latency run sends, from the algorithm's terms.

    Every iteration ``k``, each sender ``j``, on each of its channels (term
    order), sends ``x_j(k)`` to each of its receivers there (id order), usable
    from ``k + d`` with ``d`` the channel's delay, arriving ``L`` seconds after
    ``k * dt`` with ``L`` the channel's latency: the order, the values and
    the times of the event engine's sends.

    Parameters
    ----------
    update : LinearUpdate
        The algorithm's terms, with the engine's (capped) delays.
    iterations : int
        Iterations sent from: ``0 .. iterations - 1``.
    dim : int
        Numbers per state.
    policy : str
        The algorithm's receive policy: under ``"consume"`` and ``"totals"`` a
        message carries what the sender puts on the link
        (:class:`~agentsim.engines.outbox.Outbox`), not its state.
    dt : float
        Seconds per iteration.

    Attributes
    ----------
    sender, receiver, delay : numpy.ndarray of int64, shape (per iteration,)
        One iteration's messages, in send order; ``delay`` in iterations.
    latency : numpy.ndarray of float64, shape (per iteration,)
        Their channels' latencies, seconds.
    """

    @staticmethod
    def peak_nbytes(messages: int, dim: int) -> int:
        """Bytes a pattern of ``messages`` rows holds at its peak, in :meth:`trace`.

        The values it records, the trace's four int64 and two float64
        columns, and the tiled delays ``usable`` is summed from (the arrival
        times are summed in place): ``messages * (dim + 7) * 8``.

        >>> Pattern.peak_nbytes(6_000_000, 1) / 1e6
        384.0
        """
        return Trace.nbytes(messages, dim) + messages * 8

    def __init__(
        self,
        update: LinearUpdate,
        iterations: int,
        dim: int,
        policy: str = "freshest",
        *,
        dt: float,
    ):
        rows: list[tuple[int, int, int, int]] = []
        latencies = []
        for c, (name, (latency, delay)) in enumerate(update.channels().items()):
            latencies.append(latency)
            for j, receivers in update.receivers(name).items():
                rows += [(j, c, i, delay) for i in receivers]
        table = np.array(rows, dtype=np.int64).reshape(-1, 4)
        table = table[np.lexsort((table[:, 2], table[:, 1], table[:, 0]))]
        self.sender, self.receiver, self.delay = table[:, 0], table[:, 2], table[:, 3]
        self.latency = np.array(latencies, dtype=np.float64)[table[:, 1]]
        self.iterations, self.dt = iterations, dt
        self._values = np.empty((iterations * self.sender.size, dim))
        self._outbox = (
            None
            if policy == "freshest" and not update.mixed(policy)
            else Outbox(update, policy, self.sender, self.receiver, dim)
        )

    def record(self, k: int, x: np.ndarray) -> None:
        """The messages sent at iteration ``k``, carrying ``x(k)``, shape ``(N, dim)``."""
        per = self.sender.size
        values = x[self.sender]
        if self._outbox is not None:
            values = self._outbox.carry(k, None, values)
        self._values[k * per : (k + 1) * per] = values

    def trace(self) -> Trace:
        """Every message of iterations ``0 .. iterations - 1`` (each :meth:`record` ed first)."""
        per, k = self.sender.size, self.iterations
        sent = np.repeat(np.arange(k, dtype=np.int64), per)
        sent_time = sent * self.dt
        arrival = np.tile(self.latency, k)
        np.add(sent_time, arrival, out=arrival)
        return Trace(
            sender=np.tile(self.sender, k),
            receiver=np.tile(self.receiver, k),
            sent=sent,
            usable=sent + np.tile(self.delay, k),
            value=self._values,
            sent_time=sent_time,
            arrival_time=arrival,
        )


class Chunks:
    """Messages as a run over drawn channels sends them, in any order of chunks.

    Both engines add what each iteration sends (the event engine channel by
    channel, the matrix engine all at once), with the latency the channel
    stream drew for each message (:attr:`~agentsim.channels.stream.Sends.latency`);
    :meth:`trace` sorts the rows into the order of a constant-latency trace,
    by sent iteration, sender, channel and receiver, so both give the same trace.

    Parameters
    ----------
    channel : numpy.ndarray of int, shape (links,)
        Each link's channel index (the order within a sender).
    sender, receiver : numpy.ndarray of int, shape (links,)
    dim : int
        Numbers each message carries.
    dt : float
        Seconds per iteration.
    fifo : sequence of bool, optional
        Per channel, whether its links deliver in order (``order = "fifo"``): a
        message's arrival time is then held until the link's previous message
        not lost has arrived, as the asynchronous engine's links hold it.
    """

    @staticmethod
    def peak_nbytes(messages: int, dim: int) -> int:
        """Bytes chunks of ``messages`` rows in all hold at their peak, in :meth:`trace`.

        The chunks (slots, usable, latency, values) and their concatenation
        (with the sent iterations) are held throughout.  While it sorts, the
        three sort keys, the order and the sort's own index: ``2 * dim + 12``
        columns of eight bytes per message.  Then each concatenated column
        gives way to its sorted copy, the values first (``3 * dim + 8``
        columns while they are copied), and the times are added (at most
        ``2 * dim + 11`` columns from then on).

        >>> Chunks.peak_nbytes(6_000_000, 1) / 1e6
        672.0
        >>> Chunks.peak_nbytes(6_000_000, 8) / 1e6  # the values' copy dominates
        1536.0
        """
        return messages * max(2 * dim + 12, 3 * dim + 8) * 8

    def __init__(
        self,
        channel: np.ndarray,
        sender: np.ndarray,
        receiver: np.ndarray,
        dim: int,
        dt: float,
        fifo: Sequence[bool] = (),
    ):
        self.channel, self.sender, self.receiver, self.dim = channel, sender, receiver, dim
        self.dt = dt
        self.fifo = np.array(fifo, dtype=bool)
        self._parts: list[tuple[np.ndarray, int, np.ndarray, np.ndarray, np.ndarray]] = []

    def add(
        self,
        slots: np.ndarray,
        sent: int,
        usable: np.ndarray,
        latency: np.ndarray,
        values: np.ndarray,
    ) -> None:
        """Messages on ``slots`` sent at iteration ``sent``.

        ``usable``: the iteration each may be used from, or
        :data:`~agentsim.result.LOST`; ``latency``: each one's as drawn,
        seconds (also for a lost one); ``values``: what each carries.  All are
        copied here (the stream's arrays are buffers).
        """
        self._parts.append(
            (
                slots,
                sent,
                np.array(usable),
                np.array(latency, dtype=np.float64),
                np.array(values, dtype=float),
            )
        )

    def trace(self) -> Trace:
        """Every message added, one row each, sorted (see the class docstring).

        Each concatenated column is dropped once sorted, so that the peak is
        the one :meth:`peak_nbytes` counts.
        """
        parts = self._parts
        if parts:
            slots = np.concatenate([p[0] for p in parts], dtype=np.int64)
            sent = np.concatenate([np.full(p[0].size, p[1], dtype=np.int64) for p in parts])
            usable = np.concatenate([p[2] for p in parts], dtype=np.int64)
            latency = np.concatenate([p[3] for p in parts])
            values = np.concatenate([p[4] for p in parts]).reshape(-1, self.dim)
        else:
            slots = sent = usable = np.empty(0, dtype=np.int64)
            latency, values = np.empty(0), np.empty((0, self.dim))
        order = np.lexsort((self.receiver[slots], self.channel[slots], self.sender[slots], sent))
        value = values[order]
        del values
        slots = slots[order]
        sender = self.sender[slots].astype(np.int64, copy=False)
        receiver = self.receiver[slots].astype(np.int64, copy=False)
        sent, usable = sent[order], usable[order]
        sent_time = sent * self.dt
        arrival = latency[order]
        del latency, order
        np.add(sent_time, arrival, out=arrival)
        arrival[usable == LOST] = np.nan
        if self.fifo.any():
            self._hold(slots, sent, arrival)
        del slots
        return Trace(
            sender=sender,
            receiver=receiver,
            sent=sent,
            usable=usable,
            value=value,
            sent_time=sent_time,
            arrival_time=arrival,
        )

    def _hold(self, slots: np.ndarray, sent: np.ndarray, arrival: np.ndarray) -> None:
        """On FIFO links, each arrival time (seconds) no sooner than the link's previous
        one not lost, in place; rows in send order (one message a link an iteration).

        The channel stream holds a message's usable iteration the same way, so a
        held arrival stays on the usable iteration's side of the grid.
        """
        fifo = self.fifo[self.channel[slots]] & ~np.isnan(arrival)
        last = np.full(self.channel.size, -np.inf)
        bounds = np.searchsorted(sent, np.arange(int(sent[-1]) + 2)) if sent.size else [0]
        for a, b in itertools.pairwise(bounds):
            rows = a + np.flatnonzero(fifo[a:b])
            if rows.size:
                links = slots[rows]
                held = np.maximum(arrival[rows], last[links])
                arrival[rows] = held
                last[links] = held
