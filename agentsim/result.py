"""A finished run, as every engine returns it and every sink receives it.

A leaf of the core: it imports the model and the measures it describes, and
neither :mod:`agentsim.engines` nor :mod:`agentsim.sinks`, which both import it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agentsim.analysis.metrics import Measures
from agentsim.model import Model

__all__ = ["Result"]


@dataclass(frozen=True)
class Result:
    """A finished run.

    Attributes
    ----------
    model : Model
    engine : str
        ``"des"`` or ``"matrix"``.
    x : numpy.ndarray, shape (len(recorded), N, dim)
        ``x[n]`` is the state of every agent at iteration ``recorded[n]``.
    recorded : numpy.ndarray of int
        The iterations kept in ``x``: all of ``0..iterations`` unless the
        scenario sets ``[time] record_every``.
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
    recorded: np.ndarray
    measures: Measures
    wall_seconds: float
    messages: dict[str, int] = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        """Simulated time of every recorded iteration, seconds."""
        return self.recorded * self.model.dt

    def times(self) -> dict[str, int | None]:
        """Each measure's time to the model's tolerance, in iterations (None: not reached)."""
        return self.measures.times(self.model.tolerance)
