"""Sinks: the interface an engine reports to, and :class:`Sinks`, several in order."""

from __future__ import annotations

import numpy as np
import pytest

import agentsim
from agentsim.result import Result
from agentsim.sinks import Sink, Sinks

TINY = {"name": "tiny", "time": {"iterations": 4}, "clusters": {"count": 2, "size": 3}}


class Log(Sink):
    def __init__(self, name: str, calls: list):
        self.name, self.calls = name, calls

    def start(self, model) -> None:
        self.calls.append((self.name, "start", model.iterations))

    def iteration(self, k, x, measures) -> None:
        self.calls.append((self.name, "iteration", k))

    def finish(self, result) -> None:
        self.calls.append((self.name, "finish", type(result)))


@pytest.mark.parametrize("engine", ["des", "matrix"])
def test_sinks_are_called_in_order_at_every_step(engine):
    calls: list = []
    model = agentsim.build_model(agentsim.parse_scenario(TINY))
    agentsim.simulate(model, engine, Sinks([Log("a", calls), Log("b", calls)]))
    steps = [(s, what) for s in ("start", *["iteration"] * 5, "finish") for what in ("a", "b")]
    assert [(call, name) for name, call, _ in calls] == steps
    assert [arg for name, call, arg in calls if name == "a" and call == "iteration"] == [
        0,
        1,
        2,
        3,
        4,
    ]
    assert calls[0][2] == 4 and calls[-1][2] is Result


def test_the_base_sink_accepts_every_call_and_does_nothing():
    sink = Sink()
    model = agentsim.build_model(agentsim.parse_scenario(TINY))
    assert sink.start(model) is None
    assert sink.iteration(0, np.zeros((6, 1)), {"intra": 0.0}) is None
    assert sink.finish(agentsim.simulate(model, "matrix")) is None


def test_no_sinks_is_a_sink_too():
    model = agentsim.build_model(agentsim.parse_scenario(TINY))
    result = agentsim.simulate(model, "matrix", Sinks([]))
    assert isinstance(result, agentsim.Result) and result.x.shape == (5, 6, 1)
