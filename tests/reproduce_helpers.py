"""Helpers of the agentsim.reproduce tests: hand-made outcomes and rows, without simulating."""

from __future__ import annotations

from agentsim import parse_scenario
from agentsim.analysis.verdict import MeasureOutcome, Outcome
from agentsim.batch.sweep import Row, SweepResult, make_row, plan
from agentsim.reproduce.claims import (
    SELF,
    Measured,
)

SMALL = {
    "name": "hand",
    "seed": 4,
    "time": {"iterations": 100},
    "clusters": {"count": 2, "size": 3},
    "leaders": {"latency": 5.0},
}


def outcome(intra, leaders, network, verdict="consensus", oscillation="none", peaks=0):
    """An outcome with these times (seconds = iterations, None: never)."""

    def m(t, v="consensus", osc="none", p=0):
        return MeasureOutcome(t, None if t is None else float(t), 1e-4, v, osc, p)

    measures = {
        "intra": m(intra),
        "leaders": m(leaders, p=peaks),
        "global": m(network, verdict, oscillation),
    }
    return Outcome(1.0, 100, 1e-3, measures)


def row(values: dict, replicate: int = 0, **times) -> Row:
    return Row(0, values, replicate, replicate, outcome(**times))


def hand_made(times: dict[tuple[str, int], tuple], source="scenarios/hand.toml") -> Measured:
    """A sweep over both readings and 2 seeds whose rows hold ``times[(reading, seed)]``."""
    scenario = parse_scenario(SMALL, source)
    spec = plan(scenario, [f"{SELF}=delayed,fresh"], 2, "matrix")  # plans; runs nothing
    rows = tuple(
        make_row(run, spec.keys, outcome(*times[(run.values[0], run.replicate)]))
        for run in spec.runs
    )
    return Measured({"main": scenario}, {"main": SweepResult(spec, rows)})
