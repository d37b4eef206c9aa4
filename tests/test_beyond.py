"""The "Beyond the paper" section: its sweeps' overrides, medians and words."""

from __future__ import annotations

from pathlib import Path

import pytest

from agentsim import load_scenario
from agentsim.reproduce import beyond
from agentsim.reproduce.claims import READINGS, REPLICATES

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def test_each_sweep_changes_only_the_leaders_links_and_starts_at_the_papers_channel():
    small = load_scenario(SCENARIOS / beyond.NETWORK)
    for sweep in beyond.SWEEPS:
        assert sweep.values[0] == 0
        paper = load_scenario(SCENARIOS / beyond.NETWORK, sweep.sets(0))
        assert paper.leaders == small.leaders, sweep.name
        widest = load_scenario(SCENARIOS / beyond.NETWORK, sweep.sets(sweep.values[-1]))
        assert widest.leaders != small.leaders, sweep.name
        assert widest.clusters == small.clusters


def test_jitter_is_centred_on_the_papers_tau():
    (text,) = beyond._jitter(8)
    assert text == 'leaders.latency={dist="uniform",low=6.0,high=14.0}'


def test_median_is_none_when_a_seed_never_agrees():
    assert beyond._median([3.0, 1.0, 2.0]) == 2.0
    assert beyond._median([4.0, 1.0, 2.0, 3.0]) == 2.5
    assert beyond._median([1.0, None]) is None


def test_a_measured_sweep_renders_every_value_and_reading_and_what_it_shows():
    sweep = beyond.Sweep("loss", "loss `p`", "", (0, 0.5), beyond.SWEEPS[1].sets)
    (measured,) = beyond.measure(SCENARIOS, jobs=1, sweeps=[sweep])
    for value in sweep.values:
        for reading in READINGS:
            rows = measured.rows[value][reading]
            assert len(rows) == REPLICATES
            assert {row.values["algorithm.self_term"] for row in rows} == {reading}
    lines = beyond.render([measured])
    table = [line for line in lines if line.startswith("| 0.5 |")]
    assert len(table) == 1
    (shows,) = [line for line in lines if line.startswith("- loss:")]
    first = beyond._median(beyond._times(measured.rows[0]["delayed"]))
    assert f"median {first:g} s at 0" in shows


@pytest.mark.parametrize("sweep", beyond.SWEEPS, ids=lambda s: s.name)
def test_every_value_loads(sweep):
    for value in sweep.values:
        load_scenario(SCENARIOS / beyond.NETWORK, sweep.sets(value))
