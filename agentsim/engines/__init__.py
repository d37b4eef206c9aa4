"""Engines: two ways to simulate the same model, which must agree to rounding error.

- ``des`` (default): every agent a SimPy process, every state a delivered message.
- ``matrix``: the vectorised recursion, the reference the event engine is checked against.
"""

from __future__ import annotations

from agentsim.engines import des, matrix
from agentsim.engines.base import Result
from agentsim.model import Model
from agentsim.sinks import Sink

__all__ = ["ENGINES", "Result", "simulate"]

ENGINES = {"des": des.run, "matrix": matrix.run}


def simulate(model: Model, engine: str = "des", sink: Sink | None = None) -> Result:
    """Run ``model`` on ``engine`` (``"des"`` or ``"matrix"``), reporting to ``sink``."""
    try:
        run = ENGINES[engine]
    except KeyError:
        raise ValueError(f"unknown engine {engine!r}; valid: {', '.join(ENGINES)}") from None
    return run(model, sink)
