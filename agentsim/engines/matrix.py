"""The matrix engine: the model's algorithm as a vectorised recursion over a history ring.

The algorithm's terms (:class:`~agentsim.algorithms.terms.LinearUpdate`) are
merged by delay and schedule (a self term joins the message matrix of the same
delay as its diagonal), so each iteration is one sparse product per distinct
delay and schedule, never a loop over agents.  A term that changes only some
agents (the leaders') is evaluated on those rows only.

States live in a ring of ``min(max delay, iterations) + 1`` arrays of shape ``(N, dim)``
(the delays capped at the horizon, :func:`~agentsim.engines.base.usable_delays`);
slot ``k % H`` holds ``x(k)`` and, before it is first written, ``x(0)``, which is
the model's value of ``x(t)`` for ``t <= 0``.  Each iteration's new state is a
fresh array put in its slot, never written in place, so no slot is shared.

With ``trace=True`` it also derives the messages the event engine would send
from the same terms (:class:`~agentsim.engines.trace.Pattern`): every
iteration ``k``, before the update, each link's ``x_j(k)``.
"""

from __future__ import annotations

import numpy as np

from agentsim.algorithms import LinearUpdate, Rows
from agentsim.engines.base import Recorder, usable_delays
from agentsim.engines.trace import Pattern
from agentsim.model import Model
from agentsim.result import Result
from agentsim.sinks import Sink

__all__ = ["run"]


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
    recorder = Recorder(model, "matrix", sink)
    recorder.record(0, model.initial)
    delays = usable_delays(model)
    ring = delays.ring
    buf = [model.initial.astype(float)] * ring  # row k % ring is x(k); x(0) until written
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
    return recorder.result(trace=None if pattern is None else pattern.trace())
