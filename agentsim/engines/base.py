"""What both engines share: recording a run as it goes, and its result."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from agentsim.metrics import Measures
from agentsim.model import Model
from agentsim.sinks import Sink

__all__ = ["Recorder", "Result"]


@dataclass(frozen=True)
class Result:
    """A finished run.

    Attributes
    ----------
    model : Model
    engine : str
        ``"des"`` or ``"matrix"``.
    x : numpy.ndarray, shape (iterations + 1, N, dim)
        ``x[k]`` is the state of every agent at iteration ``k``.
    measures : Measures
        The three measures at every iteration.
    wall_seconds : float
        Wall-clock time of the simulation (not of building the network).
    messages : dict of str to int
        Point-to-point messages ``sent``, ``delivered`` and ``in_flight`` at the
        end; empty for the matrix engine, which passes no messages.
    """

    model: Model
    engine: str
    x: np.ndarray
    measures: Measures
    wall_seconds: float
    messages: dict[str, int] = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        """Simulated time of every recorded iteration, seconds."""
        return np.arange(self.x.shape[0]) * self.model.dt

    def times(self) -> dict[str, int | None]:
        """Each measure's time to the model's tolerance, in iterations (None: not reached)."""
        return self.measures.times(self.model.tolerance)


class Recorder:
    """Keeps the trajectory and the measures, and forwards each iteration to the sink."""

    def __init__(self, model: Model, engine: str, sink: Sink | None):
        net = model.network
        self.model = model
        self.engine = engine
        self.sink = sink or Sink()
        self.x = np.empty((model.iterations + 1, net.n_agents, model.dim))
        self.measures = Measures(net.cluster, net.leaders, model.iterations)
        self._started = time.perf_counter()
        self.sink.start(model)

    def record(self, k: int, x: np.ndarray) -> None:
        """Store ``x(k)`` and its measures, and report them."""
        self.x[k] = x
        stored = self.x[k]
        self.sink.iteration(k, stored, self.measures.record(k, stored))

    def result(self, messages: dict[str, int] | None = None) -> Result:
        """The finished run; reports it to the sink."""
        self.x.setflags(write=False)
        result = Result(
            self.model,
            self.engine,
            self.x,
            self.measures,
            time.perf_counter() - self._started,
            dict(messages or {}),
        )
        self.sink.finish(result)
        return result
