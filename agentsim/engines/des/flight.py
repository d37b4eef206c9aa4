"""Messages in flight on every link of an asynchronous run, in seconds (:class:`Flight`).

The links are grouped in lanes (one per channel), so a lane's depth follows
its own latencies.  In a lane each link holds up to ``depth`` messages, one
entry each of three arrays: ``arrival`` (seconds; ``inf`` marks a free row),
``sent`` (seconds) and ``value``.  Entries are in no order: a take looks at
all of a link's entries, so links whose messages overtake one another need
nothing special.  A lane's ``depth`` doubles when a link has no free entry.
A lane whose messages cannot overtake one another is a ring per link
(:class:`_Queue`), which needs no send times.  ``next[s]`` is the earliest
arrival on link ``s`` (``inf``: none), so a take touches only the links with
something arrived.  A batch of ticks reads and writes a few entries on each
of many links: every such access goes through one flat index per entry
(``take`` and flat assignment), which numpy serves several times faster than
a pair of indices or a boolean mask.

:meth:`Flight.take` is :func:`~agentsim.engines.inbox.receive` for messages
that arrive at different times: on each link, the messages arrived by the
link's read time (within ``eps``) are taken in arrival order; under
``"freshest"`` and ``"totals"`` one is delivered if it was sent after every
message the link held or took before it (the link then holds the latest
sent), the others are stale; ``"consume"`` adds them all.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agentsim.engines.inbox import put

__all__ = ["Flight", "ranges"]


def ranges(ptr: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The indices ``ptr[r]:ptr[r+1]`` of every ``r`` in ``rows``, concatenated, and which
    entry of ``rows`` each comes from.

    >>> ranges(np.array([0, 2, 2, 5]), np.array([2, 0]))
    (array([2, 3, 4, 0, 1]), array([0, 0, 0, 1, 1]))
    """
    start = ptr.take(rows)
    counts = ptr.take(rows + 1) - start
    first = np.cumsum(counts) - counts  # where each range goes in the output
    owner = np.repeat(np.arange(rows.size), counts)
    return np.arange(int(counts.sum())) + np.repeat(start - first, counts), owner


class _Lane:
    """The messages in flight on one channel's links (local indices ``0 .. links - 1``)
    whose messages may overtake one another (:class:`_Queue` holds those that cannot).

    Arrays are ``(depth, links)`` (``value``: ``(depth, links, columns)``), so that the
    work over a set of links is a few vectorised passes over ``depth`` rows; entry
    ``(j, r)`` is ``j * links + r`` of an array flattened.
    """

    def __init__(self, links: int, columns: int):
        self.depth = 2
        self.arrival = np.full((self.depth, links), np.inf)
        self.sent = np.full((self.depth, links), -np.inf)
        self.value = np.zeros((self.depth, links, columns))

    def post(self, rows: np.ndarray, arrival: np.ndarray, sent: np.ndarray, values) -> None:
        col = self._free(rows)
        while (col < 0).any():
            self._grow()
            col = self._free(rows)
        at = col * self.arrival.shape[1] + rows  # into the arrays flattened
        self.arrival.reshape(-1)[at] = arrival
        self.sent.reshape(-1)[at] = sent
        put(self.value.reshape(-1, self.value.shape[2]), at, values)

    def _free(self, rows: np.ndarray) -> np.ndarray:
        """Each of ``rows``' first free row (-1: none), looking further only where the
        rows so far are taken (most links hold a few messages, and a lane is as deep as
        its fullest link)."""
        col = np.full(rows.size, -1, dtype=np.int64)
        left = np.arange(rows.size)
        for j in range(self.depth):
            free = self.arrival[j].take(rows.take(left)) == np.inf
            col[left[free]] = j
            left = left[~free]
            if not left.size:
                break
        return col

    def _grow(self) -> None:
        depth, links = self.arrival.shape
        self.arrival = np.concatenate([self.arrival, np.full((depth, links), np.inf)])
        self.sent = np.concatenate([self.sent, np.full((depth, links), -np.inf)])
        self.value = np.concatenate([self.value, np.zeros_like(self.value)])
        self.depth = 2 * depth


class _Queue:
    """A lane whose messages arrive in the order they are sent (constant or per-link latency,
    or FIFO): a ring per link, ``count`` messages from ``head``, the oldest first.

    Link ``r``'s ring is the ``depth`` entries from ``r * depth`` of flat arrays, ``depth``
    a power of two: a batch reads and writes each of its links' entries through one flat
    index (a pair of indices into a ``(depth, links)`` array costs several times as
    much), and a ring wraps with a mask.  Posting is one write per link; a take counts
    the arrived prefix of each ring and holds its last message (the latest sent), every
    one of them delivered.  A ring keeps no send times: it needs none to find the latest.
    """

    def __init__(self, links: int, columns: int):
        self.depth = 2
        self.arrival = np.full(links * self.depth, np.inf)
        self.value = np.zeros((links * self.depth, columns))
        self.head = np.zeros(links, dtype=np.int64)
        self.count = np.zeros(links, dtype=np.int64)

    def post(self, rows: np.ndarray, arrival: np.ndarray, values: np.ndarray) -> None:
        count = self.count.take(rows)
        while count.max() >= self.depth:
            self._grow()
        at = rows * self.depth + ((self.head.take(rows) + count) & (self.depth - 1))
        self.arrival[at] = arrival
        put(self.value, at, values)
        self.count[rows] = count + 1

    def _grow(self) -> None:
        """Twice the depth, every ring unrolled to start at its first entry."""
        depth, links = self.depth, self.head.size
        ring = (self.head[:, None] + np.arange(depth)) & (depth - 1)
        order = np.arange(links)[:, None] * depth + ring  # (links, depth): oldest first

        def widen(a: np.ndarray, fill: float) -> np.ndarray:
            out = np.full((links, 2 * depth, *a.shape[1:]), fill)
            out[:, :depth] = a[order]
            return out.reshape(links * 2 * depth, *a.shape[1:])

        self.arrival, self.value = widen(self.arrival, np.inf), widen(self.value, 0.0)
        self.head[:] = 0
        self.depth = 2 * depth

    def take(self, rows: np.ndarray, by: np.ndarray, eps: float):
        """``(the entry of the message each of ``rows`` now holds, and per message taken:
        its arrival time, its link's position in ``rows``, its entry; then each link's
        next arrival)``, entries as flat indices; the rings advance.

        Every link of ``rows`` has its oldest message arrived (:meth:`Flight.due`), so
        only the links holding more are looked at again, one ring entry further each pass.
        """
        mask = self.depth - 1
        head, count = self.head.take(rows), self.count.take(rows)
        base = rows * self.depth
        limit = by + eps
        taken = np.ones(rows.size, dtype=np.int64)
        every = np.arange(rows.size)
        places = [base + head]
        whens, owners = [self.arrival.take(places[0])], [every]
        active = np.flatnonzero(count > 1)
        j = 1
        while active.size:
            at = base.take(active) + ((head.take(active) + j) & mask)
            a = self.arrival.take(at)
            ok = np.flatnonzero(a <= limit.take(active))
            if not ok.size:
                break
            now = active.take(ok)
            taken[now] += 1
            whens.append(a.take(ok))
            owners.append(now)
            places.append(at.take(ok))
            j += 1
            active = now.take(np.flatnonzero(count.take(now) > j))
        last = base + ((head + taken - 1) & mask)
        head = (head + taken) & mask
        count -= taken
        self.head[rows] = head
        self.count[rows] = count
        nxt = np.where(count > 0, self.arrival.take(base + head), np.inf)
        when, owner, place = (np.concatenate(x) for x in (whens, owners, places))
        return last, when, owner, place, nxt

    def pending(self) -> np.ndarray:
        return self.count.copy()


def _add_rows(a: np.ndarray, rows: np.ndarray, values: np.ndarray) -> None:
    """``np.add.at(a, rows, values)``, a column at a time (numpy's fast path is 1-D); each
    entry still adds its values in the order given."""
    for c in range(a.shape[1]):
        np.add.at(a[:, c], rows, values[:, c])


def _fresh(
    arrival: np.ndarray,
    arrived: np.ndarray,
    k: np.ndarray,
    r: np.ndarray,
    sent: np.ndarray,
    held_sent: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Which messages taken are delivered, and which each link now holds (``"freshest"``,
    ``"totals"``).

    ``arrival``, ``arrived``: ``(depth, m)``, the links' entries and which are taken;
    per message taken (entry ``k`` of link ``r``): its send time ``sent`` and what its
    link held, ``held_sent``.  In arrival order on its link, a message is delivered if
    sent after every one the link held or took before it.  Returns ``(delivered, the
    messages the links now hold)``: per message, and the indices of each link's latest
    sent where it is delivered.  A message alone on its link is delivered if sent after
    what the link held; only the links taking several are sorted.
    """
    count = np.bincount(r, minlength=arrived.shape[1])
    keep = sent > held_sent
    latest = count.take(r) == 1  # alone on its link: held if delivered
    several = np.flatnonzero(count > 1)
    if several.size:
        mine = np.flatnonzero(~latest)  # the messages of the links taking several
        where = np.empty(arrived.shape[1], dtype=np.int64)
        where[several] = np.arange(several.size)
        column, row = where.take(r.take(mine)), k.take(mine)
        block = np.full((arrived.shape[0], several.size), -np.inf)  # send times taken
        block[row, column] = sent.take(mine)
        start = np.empty(several.size)
        start[column] = held_sent.take(mine)
        order = np.argsort(
            np.where(arrived[:, several], arrival[:, several], np.inf), axis=0, kind="stable"
        )
        ordered = np.take_along_axis(block, order, 0)
        running = np.maximum.accumulate(np.concatenate([start[None, :], ordered[:-1]]), axis=0)
        fresh = np.zeros(block.shape, dtype=bool)
        np.put_along_axis(fresh, order, ordered > running, 0)
        keep[mine] = fresh[row, column]
        # the latest sent, held if delivered (if any is, the latest sent is)
        latest[mine] = row == _argmax(block).take(column)
    return keep, np.flatnonzero(latest & keep)


def _argmax(values: np.ndarray) -> np.ndarray:
    """Per column of ``values`` ``(depth, m)``, the row of its largest entry (the first)."""
    best = values[0].copy()
    out = np.zeros(values.shape[1], dtype=np.int64)
    for j in range(1, values.shape[0]):
        more = values[j] > best
        np.copyto(best, values[j], where=more)
        np.copyto(out, j, where=more)
    return out


class Flight:
    """What every link has in flight (module docstring).

    Parameters
    ----------
    lane : numpy.ndarray of int, shape (links,)
        Each link's lane (its channel).
    monotone : sequence of bool
        Per lane, whether its messages arrive in the order they are sent: then every
        message arrived is delivered, and the latest sent is held.
    columns : int
        Numbers a message carries.
    eps : float
        Seconds: a message arrived within ``eps`` after a read time counts as arrived.
    """

    def __init__(self, lane: np.ndarray, columns: int, eps: float, monotone=()):
        self.eps = eps
        self.lane = np.asarray(lane, dtype=np.int64)
        count = np.bincount(self.lane, minlength=1)
        self.local = np.empty(self.lane.size, dtype=np.int64)
        for c in range(count.size):
            self.local[self.lane == c] = np.arange(count[c])
        ordered = list(monotone) + [False] * (count.size - len(monotone))
        self.lanes: list[_Lane | _Queue] = [
            _Queue(int(n), columns) if ordered[c] else _Lane(int(n), columns)
            for c, n in enumerate(count)
        ]
        self.next = np.full(self.lane.size, np.inf)

    def post(
        self, c: int, slots: np.ndarray, arrival: np.ndarray, sent: np.ndarray, values
    ) -> None:
        """Messages on lane ``c``'s ``slots`` (distinct), arriving at ``arrival``, sent at
        ``sent`` (seconds)."""
        if slots.size:
            lane, rows = self.lanes[c], self.local.take(slots)
            if isinstance(lane, _Queue):
                lane.post(rows, arrival, values)
            else:
                lane.post(rows, arrival, sent, values)
            self.next[slots] = np.minimum(self.next.take(slots), arrival)

    def due(self, slots: np.ndarray, by: np.ndarray) -> np.ndarray:
        """Which of ``slots`` have a message arrived by ``by`` (per slot, seconds)."""
        return self.next.take(slots) <= by + self.eps

    def take(
        self,
        slots: np.ndarray,
        by: np.ndarray,
        policies: Sequence[str],
        held: np.ndarray,
        held_sent: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Deliver into ``held`` what arrived on ``slots`` by ``by``, and into ``held_sent``
        its send time where messages may overtake one another (a ring needs none).

        ``slots`` distinct; ``policies``: each lane's receive policy
        (:func:`~agentsim.engines.inbox.receive`).  Returns ``(delivered slots, their
        arrival times, stale slots, their arrival times)``, one entry per message, for the
        channels' counts.
        """
        parts = []
        lanes = self.lane.take(slots)
        present = np.flatnonzero(np.bincount(lanes, minlength=len(self.lanes))).tolist()
        if len(present) == 1:
            c = present[0]
            return self._take(c, slots, by, policies[c], held, held_sent)
        for c in present:
            on = np.flatnonzero(lanes == c)
            parts.append(self._take(c, slots.take(on), by.take(on), policies[c], held, held_sent))
        if len(parts) == 1:
            return parts[0]
        out = tuple(np.concatenate([p[n] for p in parts]) for n in range(4))
        return out[0], out[1], out[2], out[3]

    def _take(self, c, slots, by, policy, held, held_sent):
        lane = self.lanes[c]
        rows = self.local.take(slots)
        if isinstance(lane, _Queue):
            return self._take_queue(lane, slots, rows, by, policy, held)
        arrival = lane.arrival[:, rows]  # (depth, m)
        arrived = arrival <= by + self.eps
        flat = np.flatnonzero(arrived)  # np.nonzero, several x faster
        k, r = np.divmod(flat, slots.size)
        at = slots.take(r)
        when = arrival.reshape(-1).take(flat)
        entry = k * lane.arrival.shape[1] + rows.take(r)  # into the lane's arrays flattened
        values = lane.value.reshape(-1, lane.value.shape[2])
        if policy == "consume":
            _add_rows(held, at, values.take(entry, axis=0))
            delivered, stale = (at, when), (at[:0], when[:0])
        else:
            sent = lane.sent.reshape(-1).take(entry)
            keep, latest = _fresh(arrival, arrived, k, r, sent, held_sent.take(at))
            put(held, at.take(latest), values.take(entry.take(latest), axis=0))
            held_sent[at.take(latest)] = sent.take(latest)
            delivered, stale = (at[keep], when[keep]), (at[~keep], when[~keep])
        arrival.reshape(-1)[flat] = np.inf
        lane.arrival.reshape(-1)[entry] = np.inf
        lane.sent.reshape(-1)[entry] = -np.inf
        self.next[slots] = arrival.min(axis=0)
        return delivered[0], delivered[1], stale[0], stale[1]

    def _take_queue(self, lane, slots, rows, by, policy, held):
        """:meth:`_take` on a lane whose messages arrive in the order sent: all delivered."""
        last, when, owner, place, nxt = lane.take(rows, by, self.eps)
        if policy == "consume":
            _add_rows(held, slots.take(owner), lane.value.take(place, axis=0))
        else:
            put(held, slots, lane.value.take(last, axis=0))
        self.next[slots] = nxt
        at = slots.take(owner)
        return at, when, at[:0], when[:0]

    def pending(self) -> np.ndarray:
        """How many messages each link has in flight."""
        out = np.zeros(self.lane.size, dtype=np.int64)
        for c, lane in enumerate(self.lanes):
            if isinstance(lane, _Queue):
                out[self.lane == c] = lane.pending()
            else:
                out[self.lane == c] = np.count_nonzero(lane.arrival < np.inf, axis=0)
        return out
