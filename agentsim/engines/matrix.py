"""The matrix engine: the model's algorithm as a vectorised recursion over a history ring.

The algorithm's terms (:class:`~agentsim.algorithms.terms.LinearUpdate`) are
merged by delay and schedule (a self term joins the message matrix of the same
delay as its diagonal), so each iteration is one sparse product per distinct
delay and schedule, never a loop over agents.  A term that changes only some
agents (the leaders') is evaluated on those rows only.

States live in a ring of ``min(max delay, iterations) + 1`` arrays of shape ``(N, dim)``
(the delays capped at the horizon, :func:`~agentsim.engines.base.usable_delays`);
slot ``k % H`` holds ``x(k)`` and, before it is first written, the model's
value of ``x(t)`` for ``t < 0`` (:func:`~agentsim.engines.base.before_start`).
Each iteration's new state is a fresh array put in its slot, never written in
place, so no slot is shared.

With ``trace=True`` it also derives the messages the event engine would send
from the same terms (:class:`~agentsim.engines.trace.Pattern`): every
iteration ``k``, before the update, each link's ``x_j(k)``, sent at ``k * dt``
seconds and arriving its channel's latency later.

When the channels are not the paper's (:attr:`~agentsim.model.Model.ideal_channels`
is false: drawn latencies, loss, quantization, faults), which message a link
holds is no longer a fixed delay: :func:`run_links` then keeps every link's
freshest delivered message (:class:`~agentsim.engines.inbox.Inboxes`), fed
from the channel stream both engines draw (:mod:`agentsim.channels.stream`),
and evaluates the update over the inboxes, still one sparse product per
term and iteration.  An update that is not linear
(:class:`~agentsim.algorithms.general.GeneralUpdate`) always runs there: its
``combine`` reads what the links hold.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from agentsim.algorithms import LinearUpdate, Rows
from agentsim.algorithms.general import GeneralUpdate
from agentsim.channels.report import constant_reports, totals
from agentsim.channels.stream import NOT_SENT, by_arrival
from agentsim.engines.base import (
    Recorder,
    history_ring,
    inboxes_for,
    link_stream,
    usable_delays,
)
from agentsim.engines.inbox import NEVER, Rule, put, receive
from agentsim.engines.outbox import InFlight, Outbox
from agentsim.engines.trace import Chunks, Pattern
from agentsim.errors import ModelError
from agentsim.model import Model
from agentsim.result import Result
from agentsim.sinks import Sink

__all__ = ["Arrivals", "nbytes", "run", "run_links"]

# Measured with tracemalloc as the event engine's (agentsim.engines.des.engine).
#: Per agent (index arrays, sparse rows): measured ~190.
AGENT_BYTES = 200
#: Per follower-graph edge (the algorithm's terms and their merged sparse products):
#: measured ~136.
EDGE_BYTES = 150


def nbytes(agents: int, edges: int) -> int:
    """Bytes of the sparse products and index arrays the engine makes; not its history ring."""
    return agents * AGENT_BYTES + edges * EDGE_BYTES


def refuse_clocks(model: Model) -> None:
    """Raise :class:`~agentsim.errors.ModelError` when ``model`` has asynchronous clocks."""
    if model.asynchronous:
        raise ModelError(
            "Model",
            "clocks",
            "asynchronous",
            "the matrix engine has one iteration counter for every agent: "
            "run agents on their own clocks with --engine des",
        )


def products(model: Model, update: LinearUpdate | None = None) -> list[tuple[int, Rows]]:
    """``(delay, product)`` per distinct delay and schedule, the full-row ones first.

    ``update``: the model's terms with the capped delays, if already made.
    """
    if update is None:
        update = model.algorithm.update(model, usable_delays(model))
    out = [(d, Rows(_diagonals(matrices), at)) for d, matrices, at in update.merged()]
    return sorted(out, key=lambda pair: not pair[1].full)


def _diagonals(matrices: tuple) -> tuple:
    """``matrices`` as 1-D diagonals when every one is diagonal (an elementwise product
    then, not a sparse one), else as they are."""
    for m in matrices:
        if m.nnz > min(m.shape):  # more entries than a diagonal holds
            return matrices
        c = sp.coo_array(m)
        if (c.row != c.col).any():
            return matrices
    return tuple(np.asarray(m.diagonal()) for m in matrices)


def run(model: Model, sink: Sink | None = None, trace: bool = False) -> Result:
    """Simulate ``model`` as a matrix recursion; report to ``sink``.

    ``trace``: also derive every point-to-point message (:attr:`Result.trace`).

    Raises
    ------
    ModelError
        With asynchronous clocks: agents on their own clocks need the event engine.
    """
    refuse_clocks(model)
    if not model.ideal_channels:
        return run_links(model, sink, trace)
    delays = usable_delays(model)
    update = model.algorithm.update(model, delays)
    if isinstance(update, GeneralUpdate):  # not a sum of products: read the links
        return run_links(model, sink, trace)
    recorder = Recorder(model, "matrix", sink)
    recorder.record(0, model.initial_state)
    ring = delays.ring
    buf = list(history_ring(model, ring))  # slot k % ring is x(k); before_start until written
    policy = model.algorithm.receive
    if update.mixed(policy):
        return _run_mixed(model, recorder, update, buf, trace)
    weighted = policy != "freshest"  # the senders apply the coefficients
    terms = products(model, update.at_send_time() if weighted else update)
    pattern = (
        Pattern(update, model.iterations, model.columns, policy, dt=model.dt) if trace else None
    )
    flight = InFlight(update, model.columns) if recorder.own else None
    full = [(d, p) for d, p in terms if p.full]
    first, rest = (full[0], terms[1:]) if full else (None, terms)
    for k in range(model.iterations):
        if pattern is not None:
            pattern.record(k, buf[k % ring])
        if flight is not None:
            flight.step(k, buf[k % ring])
        if first is None:
            new = np.zeros_like(buf[0])
        else:
            new = first[1].value(k, buf[(k - first[0]) % ring])
        for d, product in rest:
            product.add(k, buf[(k - d) % ring], new)
        buf[(k + 1) % ring] = new  # after every read: this slot held x(k - max delay)
        recorder.record(k + 1, new, None if flight is None else flight.transit)
    reports = constant_reports(update.constant_channels(), model.iterations)
    return recorder.result(trace=None if pattern is None else pattern.trace(), channels=reports)


def _run_mixed(
    model: Model, recorder: Recorder, update: LinearUpdate, buf: list, trace: bool
) -> Result:
    """:func:`run` when the channels' receive policies differ (push-sum leaders).

    Three groups of products: the ``"freshest"`` message terms read what the
    senders' messages carry (:meth:`~agentsim.algorithms.terms.LinearUpdate.shown`,
    their estimates), the others the states with the shares taken at send time
    and nothing before ``t = 0`` (no message exists then), the self terms the states.
    """
    ring = len(buf)
    fresh, mass, own = update.split(model.algorithm.receive)
    seen = products(model, fresh)
    sent = products(model, mass.at_send_time())
    selves = products(model, own)
    shown = [update.shown(b) for b in buf]  # slot k % ring: what x(k) is sent as
    pattern = Pattern(update, model.iterations, model.columns, model.algorithm.receive, dt=model.dt)
    for k in range(model.iterations):
        if trace:
            pattern.record(k, buf[k % ring])
        new = np.zeros_like(buf[0])
        for d, product in seen:
            product.add(k, shown[(k - d) % ring], new)
        for d, product in sent:
            if k >= d:
                product.add(k, buf[(k - d) % ring], new)
        for d, product in selves:
            product.add(k, buf[(k - d) % ring], new)
        buf[(k + 1) % ring] = new
        shown[(k + 1) % ring] = update.shown(new)
        recorder.record(k + 1, new)
    reports = constant_reports(update.constant_channels(), model.iterations)
    return recorder.result(trace=pattern.trace() if trace else None, channels=reports)


def run_links(model: Model, sink: Sink | None = None, trace: bool = False) -> Result:
    """Simulate ``model`` over drawn channels, vectorised: every link's held message, no events.

    Each iteration ``k``: draw the links' sends (:meth:`~agentsim.channels.stream.Stream.draw`),
    file each message under the iteration it becomes usable (:class:`Arrivals`),
    deliver those usable at ``k`` (each link keeps the freshest), update every
    agent from what its links hold and its own history, and keep the state of
    the agents that are down.
    """
    refuse_clocks(model)
    recorder = Recorder(model, "matrix", sink)
    recorder.record(0, model.initial_state)
    delays = usable_delays(model)
    update = model.algorithm.update(model, delays)
    policy = model.algorithm.receive
    policies = list(update.policies(policy).values())  # in the stream's channel order
    inboxes = inboxes_for(model, update)
    stream = link_stream(model, update, inboxes)
    held = inboxes.state[stream.slot]  # what each link holds, in stream order
    held_sent = np.full(held.shape[0], NEVER, dtype=np.int64)
    rule = Rule(update, inboxes, column=stream.link_of_slot, state=held)
    outbox = Outbox(update, policy, stream.sender, stream.receiver, model.columns)
    ring = delays.ring
    history = history_ring(model, ring)
    columns = model.columns
    chunks = (
        Chunks(stream.channel, stream.sender, stream.receiver, columns, model.dt, stream.fifo)
        if trace
        else None
    )
    horizon = model.iterations
    arrivals = [
        Arrivals(a, b, bound, columns, horizon, p)
        for (a, b), bound, p in zip(stream.ranges, stream.bound, policies, strict=True)
    ]
    everyone = np.arange(held.shape[0])
    faulty = bool(stream.frozen_agents.size)
    for k in range(horizon):
        x = history[k % ring]
        sends = stream.draw(k)
        sending = (sends.usable != NOT_SENT) if faulty else None
        values = stream.carry(everyone, outbox.carry(k, None, x[stream.sender], sending))
        values = outbox.settle(values)
        outbox.launched(values, sends.usable)
        if chunks is not None:
            sent = np.flatnonzero(sends.usable != NOT_SENT)
            chunks.add(sent, k, sends.usable[sent], sends.latency[sent], values[sent])
        for c, arrival in enumerate(arrivals):
            arrival.post(k, sends.usable, values)
            stream.log.delivered(k, c, arrival.take(k, held, held_sent))
        down = stream.down(k)
        new = rule.update(k, history, down)
        if down.size:
            new[down] = x[down]
        history[(k + 1) % ring] = new
        recorder.record(k + 1, new, outbox.sent - rule.consumed if recorder.own else None)
    reports = stream.log.reports()
    return recorder.result(
        totals(reports), None if chunks is None else chunks.trace(), channels=reports
    )


#: Arrival iterations an :class:`Arrivals` ring covers at most (a power of two);
#: longer delays wait in a dict.
DEPTH = 64


class Arrivals:
    """The messages in flight on one channel's links ``[a, b)`` (stream order).

    Row ``u % depth`` of ``newest`` holds, per link, the newest send iteration
    that becomes usable at ``u`` (-1: none), the same row of ``values`` what
    that message carries, and of ``count`` how many messages become usable
    then: sends come in order, so a later one arriving at the same ``u``
    overwrites an earlier one, and both are delivered (in send order each is
    fresher than what the link held).  A message that arrives before one sent
    earlier makes that one stale: :meth:`post` drops it at once (``far`` is
    each link's latest pending arrival, so only links where this happens are
    looked at).  ``depth`` is a power of two above the channel's longest
    delay (at most :data:`DEPTH`); a message with a longer delay waits in
    :attr:`late` with its value and is delivered only if fresher than what
    its link holds then.

    Parameters
    ----------
    a, b : int
        The channel's links.
    bound : int
        Its longest possible delay, iterations.
    dim : int
    horizon : int
        Messages usable at or after it are never filed.
    policy : str
        The receive policy (:func:`~agentsim.engines.inbox.receive`).  Under
        ``"consume"`` every message counts: those usable at the same ``u`` on
        a link are added up in its row of ``values``, none is overtaken, and
        :meth:`take` adds them all.
    """

    @staticmethod
    def nbytes(links: int, bound: int, dim: int) -> int:
        """Bytes the ring of a channel of ``links`` links and longest delay ``bound`` holds.

        ``depth + 1`` rows (:attr:`depth`) of a newest send, a count and ``dim``
        floats per link, and three int64 per link besides (the late list not counted).

        >>> Arrivals.nbytes(1_000, 20, 1)  # depth 32
        816000
        """
        depth = min(1 << int(bound).bit_length(), DEPTH)
        return ((depth + 1) * (2 + dim) + 3) * links * 8

    def __init__(
        self, a: int, b: int, bound: int, dim: int, horizon: int, policy: str = "freshest"
    ):
        self.a, self.b, self.horizon = a, b, horizon
        self.policy = policy
        self.adds = policy == "consume"
        depth = min(1 << int(bound).bit_length(), DEPTH)
        self.depth, self.mask = depth, depth - 1
        n = b - a
        # one more row: where lost and unsent messages are filed, never read
        self.newest = np.full((depth + 1, n), -1, dtype=np.int64)
        self.count = np.zeros((depth + 1, n), dtype=np.int64)
        self.values = np.zeros((depth + 1, n, dim))
        self.far = np.full(n, -1, dtype=np.int64)
        self.late: dict[int, list[tuple[np.ndarray, int, np.ndarray]]] = {}
        self._columns = np.arange(n, dtype=np.int64)
        self._flat = np.empty(n, dtype=np.int64)

    def post(self, k: int, usable: np.ndarray, values: np.ndarray) -> None:
        """File the messages sent at ``k`` (``usable``, ``values``: every link's)."""
        a, b, depth = self.a, self.b, self.depth
        u, v = usable[a:b], values[a:b]
        newest, carried = self.newest.reshape(-1), self.values.reshape(-1, v.shape[1])
        count = self.count.reshape(-1)
        adds = self.adds
        if u.size and int(u.max()) < min(self.horizon, k + depth):
            live = u >= 0
            if not adds:
                self._overtake(k, np.flatnonzero(live & (u < self.far)), u)
                np.maximum(self.far, u, out=self.far, where=live)
            flat = np.bitwise_and(u, self.mask, out=self._flat)
            np.copyto(flat, depth, where=~live)
            flat *= u.size
            flat += self._columns
            newest[flat] = k
            put(carried, flat, v, add=adds)
            if adds:
                self.values[depth] = 0.0
            count[flat] += 1
            self.newest[depth], self.count[depth] = -1, 0
            return
        on = np.flatnonzero((u >= 0) & (u < self.horizon))
        if not adds:
            self._overtake(k, on[u[on] < self.far[on]], u)
            self.far[on] = np.maximum(self.far[on], u[on])
        near = on[u[on] < k + depth]
        flat = (u[near] & self.mask) * u.size + near
        newest[flat] = k
        put(carried, flat, v[near], add=adds)
        count[flat] += 1
        far = on[u[on] >= k + depth]
        for when, part in by_arrival(u[far], self.horizon):
            self.late.setdefault(when, []).append((far[part], k, v[far[part]]))

    def _overtake(self, k: int, links: np.ndarray, u: np.ndarray) -> None:
        """The messages sent at ``k`` on ``links`` arrive (at ``u[links]``) before earlier
        ones still pending there: drop those, which will arrive older than what is held."""
        if not links.size:
            return
        arrive = u[links]
        for r in range(1, self.depth):
            later = links[arrive < k + r]
            if later.size:
                row = (k + r) & self.mask
                self.newest[row, later] = -1
                self.count[row, later] = 0
        self.far[links] = arrive

    def take(self, k: int, held: np.ndarray, held_sent: np.ndarray) -> int:
        """Deliver the messages usable at ``k`` into ``held``, ``held_sent`` (every link's)
        by the receive rule (:func:`~agentsim.engines.inbox.receive`).  Returns how
        many were delivered."""
        a, b, policy = self.a, self.b, self.policy
        r = k & self.mask
        row, carried, count = self.newest[r], self.values[r], self.count[r]
        mine, mine_sent = held[a:b], held_sent[a:b]
        delivered = 0
        for links, sent, values in self.late.pop(k, ()):  # older than every ring entry
            delivered += receive(policy, mine, mine_sent, sent, values, links)
        receive(policy, mine, mine_sent, row, carried)
        delivered += int(count.sum())
        row.fill(-1)
        count.fill(0)
        if self.adds:
            carried.fill(0.0)
        return delivered
