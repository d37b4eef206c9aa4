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
iteration ``k``, before the update, each link's ``x_j(k)``.

When the channels are not the paper's (:attr:`~agentsim.model.Model.ideal_channels`
is false: drawn latencies, loss, quantization, faults), which message a link
holds is no longer a fixed delay: :func:`run_links` then keeps every link's
freshest delivered message (:class:`~agentsim.engines.inbox.Inboxes`), fed
from the channel stream both engines draw (:mod:`agentsim.channels.stream`),
and evaluates the update over the inboxes, still one sparse product per
term and iteration.
"""

from __future__ import annotations

import numpy as np

from agentsim.algorithms import LinearUpdate, Rows
from agentsim.channels.report import COUNTS, constant_reports
from agentsim.channels.stream import NOT_SENT, by_arrival
from agentsim.engines.base import (
    Recorder,
    before_start,
    history_ring,
    link_stream,
    usable_delays,
)
from agentsim.engines.inbox import Inboxes, Rule
from agentsim.engines.trace import Chunks, Pattern
from agentsim.model import Model
from agentsim.result import Result
from agentsim.sinks import Sink

__all__ = ["run", "run_links", "totals"]


def products(model: Model, update: LinearUpdate | None = None) -> list[tuple[int, Rows]]:
    """``(delay, product)`` per distinct delay and schedule, the full-row ones first.

    ``update``: the model's terms with the capped delays, if already made.
    """
    if update is None:
        update = model.algorithm.update(model, usable_delays(model))
    out = [(d, Rows(matrices, at)) for d, matrices, at in update.merged()]
    return sorted(out, key=lambda pair: not pair[1].full)


def run(model: Model, sink: Sink | None = None, trace: bool = False) -> Result:
    """Simulate ``model`` as a matrix recursion; report to ``sink``.

    ``trace``: also derive every point-to-point message (:attr:`Result.trace`).
    """
    if not model.ideal_channels:
        return run_links(model, sink, trace)
    recorder = Recorder(model, "matrix", sink)
    recorder.record(0, model.initial)
    delays = usable_delays(model)
    ring = delays.ring
    buf = list(history_ring(model, ring))  # slot k % ring is x(k); before_start until written
    update = model.algorithm.update(model, delays)
    terms = products(model, update)
    pattern = Pattern(update, model.iterations, model.dim) if trace else None
    full = [(d, p) for d, p in terms if p.full]
    first, rest = (full[0], terms[1:]) if full else (None, terms)
    for k in range(model.iterations):
        if pattern is not None:
            pattern.record(k, buf[k % ring])
        if first is None:
            new = np.zeros_like(buf[0])
        else:
            new = first[1].value(k, buf[(k - first[0]) % ring])
        for d, product in rest:
            product.add(k, buf[(k - d) % ring], new)
        buf[(k + 1) % ring] = new  # after every read: this slot held x(k - max delay)
        recorder.record(k + 1, new)
    reports = constant_reports(update, model.iterations)
    return recorder.result(trace=None if pattern is None else pattern.trace(), channels=reports)


def run_links(model: Model, sink: Sink | None = None, trace: bool = False) -> Result:
    """Simulate ``model`` over drawn channels, vectorised: every link's inbox, no events.

    Each iteration ``k``: draw the links' sends (:meth:`~agentsim.channels.stream.Stream.draw`),
    file each message under the iteration it becomes usable, deliver those due
    at ``k`` in send order, update every agent from its inbox and history, and
    keep the state of the agents that are down.
    """
    recorder = Recorder(model, "matrix", sink)
    recorder.record(0, model.initial)
    delays = usable_delays(model)
    update = model.algorithm.update(model, delays)
    inboxes = Inboxes(update.senders(), before_start(model))
    stream = link_stream(model, update, inboxes)
    rule = Rule(update, inboxes)
    ring = delays.ring
    history = history_ring(model, ring)
    chunks = Chunks(stream.channel, stream.sender, stream.receiver, model.dim) if trace else None
    horizon = model.iterations
    links = np.arange(stream.sender.size)
    pending: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {}
    for k in range(horizon):
        x = history[k % ring]
        sends = stream.draw(k)
        slots = links if not stream.frozen_agents.size else np.flatnonzero(sends.usable != NOT_SENT)
        values = stream.carry(slots, x[stream.sender[slots]])
        usable = sends.usable[slots]
        if chunks is not None:
            chunks.add(slots, k, usable, values)
        for u, part in by_arrival(usable, horizon):
            pending.setdefault(u, []).append((k, slots[part], values[part]))
        for sent, due, carried in pending.pop(k, ()):
            fresher = inboxes.deliver(due, sent, carried)
            stream.log.delivered(k, stream.channel[due], fresher)
        new = rule.update(k, history)
        down = stream.down(k)
        if down.size:
            new[down] = x[down]
        history[(k + 1) % ring] = new
        recorder.record(k + 1, new)
    reports = stream.log.reports()
    return recorder.result(
        totals(reports), None if chunks is None else chunks.trace(), channels=reports
    )


def totals(reports) -> dict[str, int]:
    """The message counts of a run over all its channels (``sent``, ``delivered``, ...)."""
    return {key: sum(getattr(r, key) for r in reports) for key in COUNTS}
