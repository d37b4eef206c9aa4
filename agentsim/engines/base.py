"""What both engines share: the delays they use (:func:`usable_delays`) and recording a run.

The finished run, :class:`~agentsim.result.Result`, lives in :mod:`agentsim.result`
(re-exported here for older imports).
"""

from __future__ import annotations

import time

import numpy as np

from agentsim.analysis.metrics import Measures
from agentsim.delays import Delays
from agentsim.model import Model
from agentsim.result import Result, Trace
from agentsim.sinks import Sink

__all__ = ["Recorder", "Result", "usable_delays"]


def usable_delays(model: Model) -> Delays:
    """``model``'s delays capped at its horizon (see :class:`~agentsim.delays.Delays`)."""
    cap = model.iterations
    return Delays(
        cluster=tuple(min(d, cap) for d in model.cluster_delay),
        cluster_self=tuple(min(s, cap) for s in model.cluster_self_delay),
        leader=min(model.leader_delay, cap),
        leader_self=min(model.leader_self_delay, cap),
    )


class Recorder:
    """Keeps the trajectory and the measures, and forwards each iteration to the sink."""

    def __init__(self, model: Model, engine: str, sink: Sink | None):
        net = model.network
        self.model = model
        self.engine = engine
        self.sink = sink or Sink()
        self.recorded = model.recorded
        self.x = np.empty((self.recorded.size, net.n_agents, model.dim))
        self._row = {int(k): n for n, k in enumerate(self.recorded)}
        self.measures = Measures(net.cluster, net.leaders, model.iterations)
        self._started = time.perf_counter()
        self.sink.start(model)

    def record(self, k: int, x: np.ndarray) -> None:
        """Compute the measures of ``x(k)``, keep ``x(k)`` if ``k`` is recorded, report both."""
        row = self._row.get(k)
        if row is not None:
            self.x[row] = x
        self.sink.iteration(k, x, self.measures.record(k, x))

    def result(self, messages: dict[str, int] | None = None, trace: Trace | None = None) -> Result:
        """The finished run, with its message counts and trace if any; reports it to the sink."""
        self.x.setflags(write=False)
        result = Result(
            self.model,
            self.engine,
            self.x,
            self.recorded,
            self.measures,
            time.perf_counter() - self._started,
            dict(messages or {}),
            trace,
        )
        self.sink.finish(result)
        return result
