"""Sinks: where a run reports as it goes.

The simulation core does no I/O.  An engine reports to a :class:`Sink` at the
start, after every iteration, and at the end; the command line chooses the
sinks (progress on the terminal, a Rerun recording, ...).  A sink must not
modify the arrays it is given, and must copy what it keeps.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from agentsim.model import Model
from agentsim.result import Result

__all__ = ["Sink", "Sinks"]


class Sink:
    """Does nothing; subclass it and override what you need."""

    def start(self, model: Model) -> None:
        """Called once before iteration 0."""

    def iteration(self, k: int, x: np.ndarray, measures: dict[str, float]) -> None:
        """Called with ``x(k)``, shape ``(N, dim)``, and its measures, for ``k = 0..iterations``."""

    def finish(self, result: Result) -> None:
        """Called once after the last iteration, with the whole run."""


class Sinks(Sink):
    """Several sinks, called in order."""

    def __init__(self, sinks: Iterable[Sink]):
        self.sinks = tuple(sinks)

    def start(self, model: Model) -> None:
        for s in self.sinks:
            s.start(model)

    def iteration(self, k: int, x: np.ndarray, measures: dict[str, float]) -> None:
        for s in self.sinks:
            s.iteration(k, x, measures)

    def finish(self, result: Result) -> None:
        for s in self.sinks:
            s.finish(result)
