"""What both engines share: the delays they use and recording a run as it goes.

The finished run, :class:`~agentsim.result.Result`, lives in :mod:`agentsim.result`
(re-exported here for older imports).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from agentsim.metrics import Measures
from agentsim.model import Model
from agentsim.result import Result
from agentsim.sinks import Sink

__all__ = ["Delays", "Recorder", "Result", "usable_delays"]


@dataclass(frozen=True)
class Delays:
    """The delays an engine simulates, in iterations, each capped at the run's ``iterations``.

    With updates ``k = 0 .. iterations - 1``, a term ``x(k - d)`` with
    ``d >= iterations`` always reads ``t <= -1``, the initial value, and so
    does ``x(k - iterations)``: capping changes no state, and no buffer needs
    more than ``iterations + 1`` slots however long the latency.  The model
    keeps the true delays (:attr:`~agentsim.model.Model.leader_delay`, ...).

    Attributes
    ----------
    cluster, cluster_self : tuple of int
        ``min(d_a, iterations)`` and ``min(s_a, iterations)`` of each cluster.
    leader, leader_self : int
        ``min(d_C, iterations)`` and ``min(s_C, iterations)``.
    ring : int
        States a history ring keeps: the longest capped delay + 1.
    """

    cluster: tuple[int, ...]
    cluster_self: tuple[int, ...]
    leader: int
    leader_self: int

    @property
    def ring(self) -> int:
        return max((*self.cluster, self.leader)) + 1


def usable_delays(model: Model) -> Delays:
    """``model``'s delays capped at its horizon (see :class:`Delays`)."""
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

    def result(self, messages: dict[str, int] | None = None) -> Result:
        """The finished run; reports it to the sink."""
        self.x.setflags(write=False)
        result = Result(
            self.model,
            self.engine,
            self.x,
            self.recorded,
            self.measures,
            time.perf_counter() - self._started,
            dict(messages or {}),
        )
        self.sink.finish(result)
        return result
