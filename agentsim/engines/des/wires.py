"""The links of an asynchronous run: messages in flight in seconds, inboxes, one row of the rule.

:class:`Wires` is what :mod:`agentsim.engines.des.asynchronous` sends on and
updates from, a batch of ticks at a time (:meth:`Wires.tick`).  A link keeps
its messages in flight (:class:`~agentsim.engines.des.flight.Flight`); the
receiver takes, at its tick, those arrived by then (within ``1e-9 dt``), by
the receive rule of :func:`~agentsim.engines.inbox.receive`: ``"freshest"``
and ``"totals"`` keep the message of the latest send time (an older one
arriving later is stale), ``"consume"`` adds every one.  Each channel's medium
(:mod:`agentsim.channels.spec`) applies per message, in seconds: the latency
(drawn per message, or once per link), FIFO order (a message never arrives
before one sent earlier on its link), Bernoulli or Gilbert-Elliott loss,
link outages, quantization.  The draws come from the channel stream, message
by message in the order the agents send.

An agent's row of the rule is its fresh self coefficient times its state
plus, per in-link, the link's coefficient times what it holds
(``"freshest"``), or plus what its links yield with coefficient 1
(``"consume"``, ``"totals"``: the sender applied the share when it sent); for
a rule that is not linear, its row of ``combine`` over its in-links
(:class:`~agentsim.engines.inbox.Wiring`).
The coefficients are those of the algorithm's terms at the schedule entry of
the iteration ``floor(t / dt)`` the tick falls in.

A batch is a set of ticks in one ``dt``, at most one per agent: all sends
come first, then all reads at each tick's own time, then every agent's row
at once (:class:`~agentsim.engines.des.asynchronous.Batch` says why that is
the same as one tick at a time).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from agentsim.algorithms.general import GeneralUpdate
from agentsim.algorithms.terms import LinearUpdate
from agentsim.channels.report import ChannelReport
from agentsim.channels.spec import AgentFault, Bernoulli, GilbertElliott, LinkFault, Medium
from agentsim.engines.des.flight import Flight, ranges
from agentsim.engines.inbox import Inboxes, Wiring
from agentsim.model import Model
from agentsim.result import Trace

__all__ = ["Wires"]


class Wires:
    """Every link of an asynchronous run (see the module docstring).

    Parameters
    ----------
    model : Model
    update : LinearUpdate
        The algorithm's terms; only fresh self terms.
    inboxes : Inboxes
        Laid out for ``update.senders()``, holding the values for ``t < 0``.
    trace : bool
        Keep every message for :meth:`trace`.
    """

    def __init__(self, model: Model, update: LinearUpdate, inboxes: Inboxes, trace: bool):
        self.dt = model.dt
        self.eps = 1e-9 * model.dt
        self.iterations = model.iterations
        n = update.n_agents
        self.offsets = inboxes.offsets
        self.sender = inboxes.sender
        slots = self.sender.size
        self.receiver = np.repeat(np.arange(n), np.diff(self.offsets))
        self.held = inboxes.state
        self.held_sent = np.full(slots, -np.inf)
        self.names = list(update.channels())
        self.channel = np.zeros(slots, dtype=np.int64)
        media: dict[str, Medium] = {}
        for term in update.messages:
            links = sp.coo_array(term.pattern())
            self.channel[inboxes.slots(links.row, links.col)] = self.names.index(term.channel)
            media.setdefault(term.channel, term.medium or Medium.constant(term.latency))
        self.media = [media[name] for name in self.names]
        policies = update.policies(model.algorithm.receive)
        #: Each channel's receive policy; two kinds in one run only with push-sum leaders.
        self.policies = [policies[name] for name in self.names]
        weighted = {p for p in self.policies if p != "freshest"}
        #: The policy of the links whose senders apply the shares (None: every link freshest).
        self.policy = next(iter(weighted), None)
        #: What a freshest message carries: the state, or the estimate with push-sum leaders.
        self.shown = update.shown
        #: With both kinds, which slots carry mass (None otherwise).
        self.mass = None
        if self.policy is not None and len(set(self.policies)) > 1:
            self.mass = np.array([self.policies[c] != "freshest" for c in range(len(self.names))])[
                self.channel
            ]
        self.total = np.zeros_like(self.held) if self.policy == "totals" else None
        self.used = np.zeros_like(self.held) if self.policy == "totals" else None
        self.rng = np.random.default_rng(model.channel_seed)
        self.coef, self.own, self.entry = _coefficients(update, inboxes, model.iterations)
        #: A rule that is not linear: its ``combine`` over the batch's links.
        self.general = (
            Wiring(update, inboxes, np.arange(slots), self.receiver)
            if isinstance(update, GeneralUpdate)
            else None
        )
        # out-links by sender, then channel, then slot: the order messages are drawn in
        self.out = np.lexsort((np.arange(slots), self.channel, self.sender))
        self.out_ptr = np.concatenate([[0], np.cumsum(np.bincount(self.sender, minlength=n))])
        self._link_latency = self._per_link_latency()
        self._bad = np.zeros(slots, dtype=bool)  # Gilbert-Elliott state per link
        self._last = np.full(slots, -np.inf)  # FIFO: the latest arrival on each link
        self._agent_faults = [f for f in model.faults if isinstance(f, AgentFault)]
        self._link_faults = [f for f in model.faults if isinstance(f, LinkFault)]
        monotone = [
            m.latency.constant or m.latency.per == "link" or m.order == "fifo" for m in self.media
        ]
        self.flight = Flight(self.channel, self.held.shape[1], self.eps, monotone)
        c, k = len(self.names), model.iterations
        self.counts = {key: np.zeros((k, c), dtype=np.int64) for key in _SERIES}
        self.latency_sum = np.zeros((k, c))
        self.latency_min = np.full(c, np.inf)
        self.latency_max = np.full(c, -np.inf)
        #: Messages in flight at the end that an engine delivering itself (gossip) holds.
        self.flying = np.zeros(c, dtype=np.int64)
        self.sent_mass = np.zeros(self.held.shape[1])
        self.consumed = np.zeros(self.held.shape[1])
        self._rows: list[tuple] | None = [] if trace else None

    def _per_link_latency(self) -> np.ndarray:
        """Each link's latency where it is drawn once per link (NaN elsewhere)."""
        out = np.full(self.sender.size, np.nan)
        for c, medium in enumerate(self.media):
            lat = medium.latency
            on = np.flatnonzero(self.channel == c)
            if lat.constant:
                out[on] = lat.sample(np.zeros(on.size))
            elif lat.per == "link":
                out[on] = lat.sample(self.rng.random(on.size))
        return out

    def outages(self, agent: int) -> list[tuple[float, float]]:
        """The intervals ``[start, end)`` seconds in which ``agent`` neither sends nor updates,
        each bound ``1e-9 dt`` early: a tick within that of a bound is on it (the exact-multiple
        rule, as for arrivals: ``3 * 0.3`` s is on a fault from ``0.9`` s)."""
        eps = self.eps
        return [(f.start - eps, f.end - eps) for f in self._agent_faults if f.agent == agent]

    def tick(self, agents: np.ndarray, times: np.ndarray, k: int, state: np.ndarray) -> np.ndarray:
        """A batch: ``agents`` (distinct, in tick order) tick at ``times`` seconds, all in
        iteration ``k``; each sends its state, then updates.  Returns their new states."""
        x = state[agents]
        self._send(agents, times, k, x)
        ins, owner = ranges(self.offsets, agents)  # every in-link, grouped by agent
        by = times[owner]
        due = np.flatnonzero(self.flight.due(ins, by))
        if due.size:
            self._deliver(ins[due], by[due])
        if self.general is not None:
            return self.general.update(k, state, self.held, ins)[agents]
        q = self.entry[k]
        if self.policy is None:
            terms = self.coef[q][ins][:, None] * self.held[ins]
        elif self.mass is None:
            terms = self._take_mass(ins)
        else:
            terms = self.coef[q][ins][:, None] * self.held[ins]
            on = self.mass[ins]
            if on.any():
                terms[on] = self._take_mass(ins[on])
        new = self.own[q][agents][:, None] * x
        for c in range(x.shape[1]):
            new[:, c] += np.bincount(owner, weights=terms[:, c], minlength=agents.size)
        return new

    def _take_mass(self, ins: np.ndarray) -> np.ndarray:
        """What the mass-carrying slots ``ins`` yield now, taken once: under ``"consume"``
        what they hold (emptied), under ``"totals"`` their total less the one last used."""
        if self.used is None:
            terms = self.held[ins].copy()
            self.held[ins] = 0.0
        else:
            terms = self.held[ins] - self.used[ins]
            self.used[ins] = self.held[ins]
        self.consumed += terms.sum(axis=0)
        return terms

    def _send(self, agents: np.ndarray, times: np.ndarray, k: int, x: np.ndarray) -> None:
        """Every out-link of ``agents`` carries its sender's state (or share), by channel."""
        out, owner = ranges(self.out_ptr, agents)
        slots = self.out[out]
        if not slots.size:
            return
        values = x[owner]
        senders, sent = agents[owner], times[owner]
        channel = self.channel[slots]
        for c in np.flatnonzero(np.bincount(channel, minlength=len(self.media))).tolist():
            on = np.flatnonzero(channel == c) if len(self.media) > 1 else slice(None)
            mine = slots[on]
            carries = self._carried(c, mine, values[on], k)
            arrival, lost, carried = self.transmit(c, mine, senders[on], sent[on], k, carries)
            kept = np.flatnonzero(~lost)
            if self.policies[c] == "consume":
                self.sent_mass += carried[kept].sum(axis=0)
            self.flight.post(c, mine[kept], arrival[kept], sent[on][kept], carried[kept])

    def _carried(self, c: int, slots: np.ndarray, states: np.ndarray, k: int) -> np.ndarray:
        """What channel ``c``'s messages on ``slots`` carry for their senders' ``states``:
        the state (its estimate with push-sum leaders), the share ``a_ij x_j`` (``"consume"``)
        or the link's running total of its shares (``"totals"``)."""
        policy = self.policies[c]
        if policy == "freshest":
            return self.shown(states)
        values = self.coef[self.entry[k]][slots][:, None] * states
        if policy == "totals":
            assert self.total is not None
            self.total[slots] += values
            values = self.total[slots]
        return values

    def transmit(
        self,
        c: int,
        slots: np.ndarray,
        senders: np.ndarray,
        times: np.ndarray,
        k: int,
        values: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Messages on channel ``c``'s ``slots`` (distinct), sent by ``senders`` at ``times`` s
        in iteration ``k``, carrying ``values``: ``(arrival times, lost, what they carry)``,
        each drawn, counted and traced; nothing is posted to the links."""
        medium = self.media[c]
        m = slots.size
        lat = medium.latency
        if lat.constant or lat.per == "link":
            latency = self._link_latency[slots]
        else:
            latency = lat.sample(self.rng.random(m))
        lost = self._lost(medium, slots, senders, times)
        arrival = times + latency
        if medium.order == "fifo":
            arrival = np.maximum(arrival, self._last[slots])
            self._last[slots] = np.where(lost, self._last[slots], arrival)
        if medium.quantize is not None:
            values = _quantize(values, medium.quantize, self.rng)
        n_lost = int(lost.sum())
        self.counts["sent"][k, c] += m
        self.counts["lost"][k, c] += n_lost
        if n_lost < m:
            seconds = latency[~lost]  # as drawn: a FIFO hold shows in the arrival only
            self.latency_sum[k, c] += float(seconds.sum())
            self.latency_min[c] = min(self.latency_min[c], float(seconds.min()))
            self.latency_max[c] = max(self.latency_max[c], float(seconds.max()))
        if self._rows is not None:
            when = np.where(lost, np.nan, arrival)
            self._rows.append((slots, times, when, np.array(values, dtype=float)))
        return arrival, lost, values

    def count(self, slots: np.ndarray, arrival: np.ndarray, delivered: bool = True) -> None:
        """Messages on ``slots`` arriving at ``arrival`` s, taken by their receivers
        (``delivered``) or found stale."""
        if not slots.size:
            return
        bins = np.minimum(np.floor(arrival / self.dt + 1e-9).astype(np.int64), self.iterations - 1)
        at = bins * len(self.names) + self.channel[slots]  # flat into the (k, c) counts
        low = int(at.min())
        hits = np.bincount(at - low)  # over the entries hit only, not every iteration
        self.counts["delivered" if delivered else "stale"].flat[low : low + hits.size] += hits

    def _lost(
        self, medium: Medium, slots: np.ndarray, senders: np.ndarray, times: np.ndarray
    ) -> np.ndarray:
        """Which of the messages on ``slots`` are lost: to the medium, or to a link outage."""
        m = slots.size
        lost = np.zeros(m, dtype=bool)
        loss = medium.loss
        if isinstance(loss, GilbertElliott):
            step, u = self.rng.random(m), self.rng.random(m)
            bad = self._bad[slots]
            bad = np.where(bad, step >= loss.bad_to_good, step < loss.good_to_bad)
            self._bad[slots] = bad
            lost |= u < np.where(bad, loss.loss_bad, loss.loss_good)
        elif isinstance(loss, Bernoulli) and loss.p > 0:
            lost |= self.rng.random(m) < loss.p
        for f in self._link_faults:
            r = self.receiver[slots]
            pair = ((senders == f.a) & (r == f.b)) | ((senders == f.b) & (r == f.a))
            on = (times >= f.start - self.eps) & (times < f.end - self.eps)  # as in outages()
            lost |= pair & on
        return lost

    def _deliver(self, slots: np.ndarray, by: np.ndarray) -> None:
        """Take into the inboxes what arrived on ``slots`` by ``by`` (per slot), and count it."""
        taken, taken_at, stale, stale_at = self.flight.take(
            slots, by, self.policies, self.held, self.held_sent
        )
        self.count(taken, taken_at)
        if stale.size:
            self.count(stale, stale_at, delivered=False)

    def transit(self, t: float) -> np.ndarray:
        """What the messages sent by ``t`` and not yet taken carry in all (push-sum's mass)."""
        if self.total is not None:
            assert self.used is not None
            return self.total.sum(axis=0) - self.used.sum(axis=0)
        return self.sent_mass - self.consumed

    def reports(self, horizon: float) -> tuple[ChannelReport, ...]:
        """Every channel's account at the end (``horizon`` seconds), in channel order.

        A message is delivered when its receiver takes it, at a tick: one that
        arrived after its receiver's last tick is in flight at the end, as in the
        synchronous model, where a message usable after the last update is."""
        waiting = self.flight.pending()
        in_flight = self.flying + np.bincount(
            self.channel, weights=waiting, minlength=len(self.names)
        ).astype(np.int64)
        out = []
        for c, name in enumerate(self.names):
            sent, lost = self.counts["sent"][:, c], self.counts["lost"][:, c]
            travelled = sent - lost
            found = travelled.sum() > 0
            with np.errstate(invalid="ignore", divide="ignore"):
                mean_k = np.where(travelled > 0, self.latency_sum[:, c] / travelled, np.nan)
            out.append(
                ChannelReport(
                    name,
                    self.media[c].describe(),
                    int(sent.sum()),
                    int(self.counts["delivered"][:, c].sum()),
                    int(lost.sum()),
                    int(self.counts["stale"][:, c].sum()),
                    int(in_flight[c]),
                    float(self.latency_sum[:, c].sum() / travelled.sum()) if found else math.nan,
                    float(self.latency_min[c]) if found else math.nan,
                    float(self.latency_max[c]) if found else math.nan,
                    {
                        "delivered": self.counts["delivered"][:, c],
                        "lost": lost,
                        "stale": self.counts["stale"][:, c],
                        "latency": mean_k,
                    },
                )
            )
        return tuple(out)

    def trace(self) -> Trace:
        """Every message, by send time, sender, channel and receiver; times in seconds."""
        assert self._rows is not None, "built with trace=True"
        cols = self.held.shape[1]
        if not self._rows:
            empty = np.zeros(0, dtype=np.int64)
            none = np.zeros(0)
            return Trace(empty, empty.copy(), None, None, np.zeros((0, cols)), none, none.copy())
        slots = np.concatenate([r[0] for r in self._rows])
        sent = np.concatenate([r[1] for r in self._rows]).astype(float)
        arrival = np.concatenate([r[2] for r in self._rows])
        values = np.concatenate([r[3] for r in self._rows])
        sender, receiver = self.sender[slots], self.receiver[slots]
        order = np.lexsort((receiver, self.channel[slots], sender, sent))
        return Trace(
            sender[order].astype(np.int64),
            receiver[order].astype(np.int64),
            None,
            None,
            values[order],
            sent[order],
            arrival[order],
        )


_SERIES = ("sent", "lost", "delivered", "stale")


def _coefficients(
    update: LinearUpdate, inboxes: Inboxes, iterations: int
) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """``(per-slot coefficients, per-agent self coefficients, entry of each iteration)``.

    One pair of arrays per distinct combination of the terms' schedule entries;
    ``entry[k]`` is iteration ``k``'s.
    """
    n, slots = update.n_agents, inboxes.sender.size
    schedules, parts = [], []
    for term in update.messages:
        entries = []
        for m in term.matrices:
            c = sp.coo_array(m)
            entries.append((inboxes.slots(c.row, c.col), np.asarray(c.data, dtype=float)))
        parts.append(("message", entries))
        schedules.append(_schedule(term.at, len(entries), iterations))
    for own in update.selves:
        diagonals = [(np.arange(n), np.asarray(d, dtype=float)) for d in own.diagonals]
        parts.append(("self", diagonals))
        schedules.append(_schedule(own.at, len(own.diagonals), iterations))
    if not parts:
        return [np.zeros(slots)], [np.zeros(n)], np.zeros(iterations, dtype=np.int64)
    keys = np.stack(schedules, axis=1)
    combos, entry = np.unique(keys, axis=0, return_inverse=True)
    coef, own_coef = [], []
    for row in combos:
        w, d = np.zeros(slots), np.zeros(n)
        for (kind, entries), q in zip(parts, row.tolist(), strict=True):
            if kind == "message":
                at, data = entries[q]
                w[at] = data
            else:
                d += entries[q][1]
        coef.append(w)
        own_coef.append(d)
    return coef, own_coef, entry.ravel().astype(np.int64)


def _schedule(at: np.ndarray | None, count: int, iterations: int) -> np.ndarray:
    if at is None or count == 1:
        return np.zeros(iterations, dtype=np.int64)
    return np.asarray(at[:iterations], dtype=np.int64)


def _quantize(values: np.ndarray, q, rng: np.random.Generator) -> np.ndarray:
    """``values`` rounded to multiples of ``q.step`` (nearest, or dithered: unbiased)."""
    out = np.array(values, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        scaled = out / q.step
        if q.mode == "dither":
            low = np.floor(scaled)
            rounded = low + (rng.random(scaled.shape) < scaled - low)
        else:
            rounded = np.rint(scaled)
        return np.where(np.abs(scaled) <= 2.0**52, q.step * rounded, out)
