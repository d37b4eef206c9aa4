"""Tests of agentsim.config.validate: the per-key checks (type, finiteness, range, choice,
64-bit integers) and unknown keys with a did-you-mean, through a whole scenario."""

from __future__ import annotations

import pytest
from conftest import DELETE, ER, GEO, INF, NAN, SRC, SWEEP, fails, with_

from agentsim.config.scenario import load_scenario, parse_scenario
from agentsim.errors import ScenarioError, toml_value
from agentsim.network.topology import MAX_TRIES

CASES = [
    # (updates, dotted key, bad value, what is allowed)
    ({"time.dt": 0}, "time.dt", 0, "> 0"),
    ({"time.dt": -1.5}, "time.dt", -1.5, "> 0"),
    ({"time.dt": True}, "time.dt", True, "finite number > 0"),
    ({"time.dt": "1"}, "time.dt", "1", "finite number > 0"),
    ({"time.iterations": 0}, "time.iterations", 0, "integer >= 1"),
    ({"time.iterations": 2.5}, "time.iterations", 2.5, "integer >= 1"),
    ({"time.iterations": 200.0}, "time.iterations", 200.0, "integer >= 1"),
    ({"time.iterations": True}, "time.iterations", True, "integer >= 1"),
    ({"algorithm.gamma": 0}, "algorithm.gamma", 0, "in (0, 1]"),
    ({"algorithm.gamma": 1.5}, "algorithm.gamma", 1.5, "in (0, 1]"),
    ({"algorithm.gamma": True}, "algorithm.gamma", True, "in (0, 1]"),
    ({"algorithm.beta": 0.0}, "algorithm.beta", 0.0, "in (0, 1]"),
    ({"algorithm.beta": 1.0001}, "algorithm.beta", 1.0001, "in (0, 1]"),
    ({"algorithm.self_term": "stale"}, "algorithm.self_term", "stale", '"delayed", "fresh"'),
    ({"algorithm.self_term": 1}, "algorithm.self_term", 1, '"delayed", "fresh"'),
    ({"initial.low": 5}, "initial.high", 4.0, "greater than initial.low = 5"),
    ({"initial.low": 1, "initial.high": 1}, "initial.high", 1, "greater than initial.low"),
    ({"initial.low": "a"}, "initial.low", "a", "finite number"),
    ({"initial.dim": 0}, "initial.dim", 0, "integer >= 1"),
    ({"clusters.count": 0}, "clusters.count", 0, "integer in 1..1000000"),
    ({"clusters.count": 2.0}, "clusters.count", 2.0, "integer in 1..1000000"),
    ({"clusters.size": 0}, "clusters.size", 0, "integer >= 1"),
    ({"clusters.size": DELETE, "clusters.sizes": []}, "clusters.sizes", [], "non-empty list"),
    ({"clusters.size": DELETE, "clusters.sizes": 3}, "clusters.sizes", 3, "non-empty list"),
    ({"clusters.size": DELETE, "clusters.sizes": [3, 0, 2]}, "clusters.sizes[1]", 0, ">= 1"),
    ({"clusters.size": DELETE, "clusters.sizes": [3, 2.0, 2]}, "clusters.sizes[1]", 2.0, ">= 1"),
    ({"clusters.graph": "star"}, "clusters.graph", "star", '"ring", "geometric", "complete"'),
    ({"clusters.neighbors": 3}, "clusters.neighbors", 3, ">= 2 and even"),
    ({"clusters.neighbors": 0}, "clusters.neighbors", 0, ">= 2 and even"),
    ({**GEO, "clusters.radius": 0}, "clusters.radius", 0, "> 0"),
    ({**GEO, "clusters.max_tries": 0}, "clusters.max_tries", 0, "in 1..10000"),
    ({**ER, "clusters.p": 0}, "clusters.p", 0, "in (0, 1]"),
    ({**ER, "clusters.p": 1.5}, "clusters.p", 1.5, "in (0, 1]"),
    ({**ER, "clusters.max_tries": -3}, "clusters.max_tries", -3, "in 1..10000"),
    ({"clusters.weights": "uniform"}, "clusters.weights", "uniform", '"metropolis", "paper"'),
    ({"clusters.latency": -1}, "clusters.latency", -1, ">= 0"),
    ({"clusters.latency": True}, "clusters.latency", True, ">= 0"),
    ({"clusters.latency": [0, 1]}, "clusters.latency", [0, 1], "one entry per cluster (3)"),
    ({"clusters.latency": [0, -2, 1]}, "clusters.latency[1]", -2, ">= 0"),
    ({"leaders.graph": "tree"}, "leaders.graph", "tree", '"switching", "random"'),
    ({"leaders.weights": "x"}, "leaders.weights", "x", '"metropolis", "paper"'),
    ({"leaders.latency": -0.5}, "leaders.latency", -0.5, ">= 0"),
    ({"leaders.latency": [1, 2, 3]}, "leaders.latency", [1, 2, 3], "finite number >= 0"),
    ({"leaders.graph": "random", "leaders.p": 0}, "leaders.p", 0, "in (0, 1]"),
    ({"leaders.graph": "random", "leaders.period": 0}, "leaders.period", 0, ">= 1"),
    ({"leaders.graph": "random", "leaders.max_tries": 0}, "leaders.max_tries", 0, "in 1..10000"),
    ({"metrics.tolerance": 0}, "metrics.tolerance", 0, "> 0"),
    ({"metrics.tolerance": -1e-3}, "metrics.tolerance", -1e-3, "> 0"),
    ({"seed": -1}, "seed", -1, "integer >= 0"),
    ({"seed": 1.0}, "seed", 1.0, "integer >= 0"),
    ({"seed": True}, "seed", True, "integer >= 0"),
    ({"name": ""}, "name", "", "non-empty string"),
    ({"name": 3}, "name", 3, "non-empty string"),
    ({"description": 3}, "description", 3, "must be a string"),
    ({"allow_assumption_violations": 1}, "allow_assumption_violations", 1, "true or false"),
]


@pytest.mark.parametrize(("updates", "key", "value", "allowed"), CASES)
def test_invalid_values(updates, key, value, allowed):
    error = fails(with_(updates), f"{SRC}: {key} = {toml_value(value)}: ", allowed)
    assert (error.source, error.key, error.value) == (SRC, key, value)


FINITE_CASES = [
    ("time.dt", {}),
    ("algorithm.gamma", {}),
    ("algorithm.beta", {}),
    ("initial.low", {}),
    ("initial.high", {}),
    ("clusters.latency", {}),
    ("leaders.latency", {}),
    ("metrics.tolerance", {}),
    ("clusters.radius", GEO),
    ("clusters.p", ER),
    ("leaders.p", {"leaders.graph": "random"}),
]


@pytest.mark.parametrize(("key", "extra"), FINITE_CASES)
@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_nan_and_inf_rejected(key, extra, bad):
    fails(with_({**extra, key: bad}), SRC, f"{key} = {bad!r}", "finite")


def test_nan_and_inf_from_toml(tmp_path):
    for text, key in [("gamma = nan", "algorithm.gamma"), ("beta = inf", "algorithm.beta")]:
        path = tmp_path / "n.toml"
        path.write_text(f'name = "x"\n[clusters]\ncount=1\nsize=2\n[algorithm]\n{text}\n')
        with pytest.raises(ScenarioError, match="finite") as info:
            load_scenario(path)
        assert str(path) in str(info.value) and key in str(info.value)


@pytest.mark.parametrize("bad", [NAN, INF])
def test_non_finite_float_for_integer(bad):
    fails(with_({"time.iterations": bad}), "time.iterations", "integer >= 1", "finite")


def test_bool_for_number_from_toml(tmp_path):
    path = tmp_path / "b.toml"
    path.write_text('name = "x"\n[clusters]\ncount=1\nsize=2\n[algorithm]\ngamma = true\n')
    with pytest.raises(ScenarioError, match=r"algorithm\.gamma = true.*boolean"):
        load_scenario(path)


def test_ints_accepted_for_floats_and_stored_as_float():
    s = parse_scenario(with_({"time.dt": 2, "algorithm.gamma": 1, "leaders.latency": 3}))
    assert s.time.dt == 2.0 and type(s.time.dt) is float
    assert type(s.algorithm.gamma) is float and type(s.leaders.latency) is float


def test_unknown_key_in_section_did_you_mean():
    error = fails(
        with_({"leaders.latncy": 5}),
        f"{SRC}: leaders.latncy = 5",
        "unknown key in [leaders]",
        'did you mean "latency"?',
        '"graph"',
        '"max_tries"',
    )
    assert error.key == "leaders.latncy"


def test_unknown_top_level_key_and_section():
    fails(with_({"nmae": "x"}), f"{SRC}: nmae", "at the top level", 'did you mean "name"?')
    fails(with_({"leader": {}}), f"{SRC}: leader", 'did you mean "leaders"?', '"clusters"')
    fails(with_({"algorithm.gama": 0.3}), "algorithm.gama", 'did you mean "gamma"?')


def test_unknown_key_without_close_match_has_no_hint():
    error = fails(with_({"time.zzzzzz": 1}), "time.zzzzzz", '"dt", "iterations"')
    assert "did you mean" not in str(error)


def test_expect_unknown_key_did_you_mean():
    fails(
        with_({"expect.intra_time_mx": 3}),
        f"{SRC}: expect.intra_time_mx = 3",
        "unknown key in [expect]",
        'did you mean "intra_time_max"?',
    )
    fails(with_({"expect.consensos": True}), 'did you mean "consensus"?')
    fails(
        with_({"sweep.replicate": 3, **{f"sweep.{k}": v for k, v in SWEEP["sweep"].items()}}),
        "unknown key in [sweep]",
        'did you mean "replicates"?',
    )
    fails(with_({"expct": {}}), f"{SRC}: expct", 'did you mean "expect"?')


def test_leader_switching_graphs():
    data = with_({"leaders.graph": "switching", "leaders.graphs": ["ring", "star"]})
    s = parse_scenario(data)
    assert (s.leaders.graphs, s.leaders.period) == (("ring", "star"), 1)
    data["leaders"]["graphs"] = ["ring", "random"]
    fails(data, f'{SRC}: leaders.graphs[1] = "random"', '"path", "ring", "complete", "star"')
    data["leaders"]["graphs"] = []
    fails(data, "leaders.graphs = []", "non-empty list", '"star"')
    data["leaders"]["graphs"] = "ring"
    fails(data, 'leaders.graphs = "ring"', "non-empty list")


@pytest.mark.parametrize(
    ("updates", "key"),
    [
        ({"clusters.graph": "geometric"}, "clusters.max_tries"),
        ({"clusters.graph": "erdos_renyi", "clusters.p": 0.5}, "clusters.max_tries"),
        ({"leaders.graph": "random"}, "leaders.max_tries"),
    ],
)
def test_max_tries_is_bounded_so_a_run_always_ends(updates, key):
    ok = parse_scenario(with_({**updates, key: MAX_TRIES}))
    assert getattr(ok, key.split(".")[0]).max_tries == MAX_TRIES
    for huge in (MAX_TRIES + 1, 2**63 - 1):
        fails(with_({**updates, key: huge}), f"{key} = {huge}", f"in 1..{MAX_TRIES}")


def test_integers_beyond_toml_64_bits_are_refused():
    fails(with_({"seed": 2**63}), f"seed = {2**63}", "64-bit")
    assert parse_scenario(with_({"seed": 2**63 - 1})).seed == 2**63 - 1


def test_extreme_graph_parameters_parse():
    geo = parse_scenario(with_({**GEO, "clusters.radius": 1.7e308}))
    assert geo.clusters.radius == 1.7e308
    tiny_p = parse_scenario(with_({**ER, "clusters.p": 5e-324}))
    assert tiny_p.clusters.p == 5e-324
    period = parse_scenario(with_({"leaders.graph": "random", "leaders.period": 2**63 - 1}))
    assert period.leaders.period == 2**63 - 1
