"""Tests of agentsim.config.scenario: loading, validation, overrides and round trips."""

from __future__ import annotations

import copy
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agentsim.config import scenario as scenario_module
from agentsim.config.scenario import (
    CLUSTER_GRAPHS,
    LEADER_GRAPHS,
    AlgorithmSpec,
    ClustersSpec,
    ExpectSpec,
    InitialSpec,
    LeadersSpec,
    MetricsSpec,
    Scenario,
    SweepSpec,
    TimeSpec,
    apply_overrides,
    check_vary,
    load_scenario,
    parse_scenario,
)
from agentsim.config.vary import parse_vary
from agentsim.errors import ScenarioError, toml_value
from agentsim.network.topology import MAX_TRIES, max_ring_neighbors

SRC = "case.toml"
BASE = {"name": "t", "clusters": {"count": 3, "size": 4}}

FULL_TOML = """
name = "full"
description = "every key"
seed = 7
allow_assumption_violations = true

[time]
dt = 0.5
iterations = 30

[algorithm]
gamma = 0.25
beta = 1
self_term = "fresh"

[initial]
low = -1
high = 2.5
dim = 3

[clusters]
count = 2
sizes = [5, 3]
graph = "edges"
edges = [[[0, 1], [1, 2], [2, 3]], [[0, 1]]]
weights = "paper"
latency = [0, 2.5]

[leaders]
graph = "switching"
graphs = ["path", "star"]
period = 4
weights = "paper"
latency = 10

[metrics]
tolerance = 1e-4
"""


def with_(updates: dict, base: dict | None = None) -> dict:
    """A copy of ``base`` (default BASE) with ``{"section.key": value}`` set or deleted."""
    data = copy.deepcopy(BASE if base is None else base)
    for key, value in updates.items():
        section, _, sub = key.partition(".")
        target, name = (data.setdefault(section, {}), sub) if sub else (data, section)
        if value is DELETE:
            del target[name]
        else:
            target[name] = value
    return data


DELETE = object()


def fails(data: dict, *fragments: str, source: str = SRC, overrides=()) -> ScenarioError:
    """Assert parsing raises a ScenarioError whose message holds every fragment."""
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, source=source, overrides=overrides)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return info.value


# --- loading -----------------------------------------------------------------------------


def test_full_file_round_trip(tmp_path):
    path = tmp_path / "full.toml"
    path.write_text(FULL_TOML)
    s = load_scenario(path)
    assert s.source == str(path)
    assert (s.name, s.description, s.seed, s.allow_assumption_violations) == (
        "full",
        "every key",
        7,
        True,
    )
    assert s.time == TimeSpec(dt=0.5, iterations=30)
    assert s.algorithm == AlgorithmSpec(gamma=0.25, beta=1.0, self_term="fresh")
    assert s.initial == InitialSpec(low=-1.0, high=2.5, dim=3, values=None)
    assert s.clusters == ClustersSpec(
        count=2,
        sizes=(5, 3),
        graph="edges",
        edges=(((0, 1), (1, 2), (2, 3)), ((0, 1),)),
        weights="paper",
        latency=(0.0, 2.5),
    )
    assert s.leaders == LeadersSpec(
        graph="switching", graphs=("path", "star"), period=4, weights="paper", latency=10.0
    )
    assert isinstance(s.leaders.latency, float) and isinstance(s.algorithm.beta, float)
    assert s.metrics == MetricsSpec(tolerance=1e-4)
    assert s.n_agents == 8
    d = s.to_dict()
    assert "source" not in d
    json.dumps(d, allow_nan=False)
    again = parse_scenario(d, source=str(path))
    assert again == s and again.to_dict() == d
    assert d["clusters"]["edges"] == [[[0, 1], [1, 2], [2, 3]], [[0, 1]]]
    assert d["leaders"] == {
        "graph": "switching",
        "graphs": ["path", "star"],
        "period": 4,
        "weights": "paper",
        "latency": 10.0,
    }


def test_load_with_overrides(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\n[clusters]\ncount = 2\nsize = 3\n')
    s = load_scenario(path, overrides=["leaders.latency=5", "time.iterations=9"])
    assert s.leaders.latency == 5.0 and s.time.iterations == 9


def test_load_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.source == str(path)
    assert str(path) in str(info.value) and "no such" in str(info.value)


def test_load_directory(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path)
    assert info.value.source == str(tmp_path) and "cannot read" in str(info.value)


def test_load_not_toml_gives_line_and_column(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\ntime = = 3\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(path))
    message = str(info.value)
    assert info.value.source == str(path)
    assert str(path) in message and "not valid TOML" in message
    assert "line 2" in message and "column" in message


def test_load_not_utf8(tmp_path):
    path = tmp_path / "bin.toml"
    path.write_bytes(b'name = "\xff"\n')
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(path)


def test_parse_rejects_non_mapping():
    with pytest.raises(ScenarioError, match="table"):
        parse_scenario([1, 2], source=SRC)


# --- defaults ----------------------------------------------------------------------------


def test_defaults():
    s = parse_scenario(BASE)
    assert s.source == "<scenario>"
    assert (s.description, s.seed, s.allow_assumption_violations) == ("", 0, False)
    assert (s.time.dt, s.time.iterations) == (1.0, 200)
    assert (s.algorithm.gamma, s.algorithm.beta, s.algorithm.self_term) == (0.5, 0.1, "delayed")
    assert (s.initial.low, s.initial.high, s.initial.dim, s.initial.values) == (-4.0, 4.0, 1, None)
    c = s.clusters
    assert (c.count, c.sizes, c.graph, c.neighbors, c.weights) == (
        3,
        (4, 4, 4),
        "ring",
        2,
        "metropolis",
    )
    assert c.latency == (0.0, 0.0, 0.0) and c.edges is None and c.p is None
    ld = s.leaders
    assert (ld.graph, ld.weights, ld.latency, ld.edges, ld.graphs) == (
        "complete",
        "metropolis",
        0.0,
        None,
        None,
    )
    assert s.metrics.tolerance == 1e-3
    assert s.n_agents == 12
    assert s == Scenario(name="t", clusters=ClustersSpec(count=3, sizes=(4, 4, 4)))


def test_to_dict_defaults_are_filled_in_and_only_applicable_params():
    d = parse_scenario(BASE).to_dict()
    assert d["time"] == {"dt": 1.0, "iterations": 200, "record_every": 1}
    assert d["algorithm"] == {
        "name": "two_time_scale",
        "gamma": 0.5,
        "beta": 0.1,
        "self_term": "delayed",
    }
    assert d["initial"] == {"dim": 1, "low": -4.0, "high": 4.0}
    assert d["clusters"] == {
        "count": 3,
        "sizes": [4, 4, 4],
        "graph": "ring",
        "neighbors": 2,
        "weights": "metropolis",
        "latency": [0.0, 0.0, 0.0],
    }
    assert d["leaders"] == {"graph": "complete", "weights": "metropolis", "latency": 0.0}
    assert d["metrics"] == {"tolerance": 0.001}
    geo = parse_scenario(with_({"clusters.graph": "geometric"})).to_dict()["clusters"]
    assert geo["radius"] == 0.3 and geo["max_tries"] == 100 and "neighbors" not in geo
    rnd = parse_scenario(with_({"leaders.graph": "random"})).to_dict()["leaders"]
    assert (rnd["p"], rnd["period"], rnd["max_tries"]) == (0.5, 1, 100) and "graphs" not in rnd


def test_equality_ignores_source():
    assert parse_scenario(BASE, source="a.toml") == parse_scenario(BASE, source="b.toml")
    assert parse_scenario(BASE) != parse_scenario(with_({"seed": 1}))


def test_clusters_spec_broadcasts_scalar_latency():
    assert ClustersSpec(count=2, sizes=(3, 3), latency=4).latency == (4.0, 4.0)
    assert ClustersSpec(count=2, sizes=(3, 3), latency=[1, 2]).latency == (1.0, 2.0)


# --- value validation --------------------------------------------------------------------

NAN, INF = float("nan"), float("inf")
GEO = {"clusters.graph": "geometric"}
ER = {"clusters.graph": "erdos_renyi", "clusters.p": 0.5}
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


def test_required_keys():
    fails(with_({"name": DELETE}), f"{SRC}: name: ", "required")
    fails({"name": "x"}, f"{SRC}: clusters: ", "[clusters] table is required")
    fails(
        with_({"clusters.count": DELETE}), "clusters.count: ", "required", "integer in 1..1000000"
    )
    fails(with_({"clusters.graph": "erdos_renyi"}), "clusters.p: ", "required", "in (0, 1]")
    fails(with_({"clusters.graph": "edges"}), "clusters.edges: ", "required")
    fails(with_({"leaders.graph": "edges"}), "leaders.edges: ", "required")
    fails(with_({"leaders.graph": "switching"}), "leaders.graphs: ", "required")


# --- structure: unknown keys, tables -----------------------------------------------------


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


@pytest.mark.parametrize("section", ["time", "algorithm", "initial", "clusters", "leaders"])
def test_section_must_be_a_table(section):
    fails(with_({section: 3}), f"{SRC}: {section} = 3", "must be a table", f"[{section}]")


# --- clusters: size and sizes ------------------------------------------------------------


def test_sizes_alone_and_with_matching_count():
    data = with_({"clusters": {"sizes": [2, 5, 3]}})
    s = parse_scenario(data)
    assert (s.clusters.count, s.clusters.sizes, s.n_agents) == (3, (2, 5, 3), 10)
    data["clusters"]["count"] = 3
    assert parse_scenario(data) == s


def test_sizes_count_mismatch():
    data = with_({"clusters": {"count": 2, "sizes": [2, 5, 3]}})
    fails(data, f"{SRC}: clusters.sizes = [2, 5, 3]", "clusters.count = 2")


def test_size_and_sizes_together_or_neither():
    fails(with_({"clusters.sizes": [4, 4, 4]}), "clusters.sizes", "exactly one of")
    fails(with_({"clusters": {"count": 3}}), f"{SRC}: clusters.size: ", "clusters.sizes")


def test_size_one_clusters_allowed():
    s = parse_scenario(with_({"clusters.size": 1}))
    assert s.clusters.sizes == (1, 1, 1)


# --- initial values ----------------------------------------------------------------------


def test_values_flat_list_gives_dim_1():
    values = list(range(12))
    s = parse_scenario(with_({"initial": {"values": values}}))
    assert s.initial.dim == 1
    assert s.initial.values == tuple((float(v),) for v in values)
    assert all(type(v[0]) is float for v in s.initial.values)


def test_values_rows_infer_dim():
    rows = [[i, -i] for i in range(12)]
    s = parse_scenario(with_({"initial": {"values": rows}}))
    assert s.initial.dim == 2 and s.initial.values[3] == (3.0, -3.0)
    s2 = parse_scenario(with_({"initial": {"values": rows, "dim": 2}}))
    assert s2 == s
    fails(with_({"initial": {"values": rows, "dim": 3}}), f"{SRC}: initial.dim = 3", "2")
    fails(with_({"initial": {"values": list(range(12)), "dim": 2}}), "initial.dim = 2")


def test_values_count_must_equal_agents():
    error = fails(with_({"initial": {"values": [1, 2, 3]}}), f"{SRC}: initial.values", "(12)")
    assert "3 entries" in str(error)
    fails(with_({"initial": {"values": 5}}), "initial.values = 5", "one entry per agent (12)")


def test_values_bad_rows_and_elements():
    ragged = [[0, 0]] * 11 + [[1]]
    fails(with_({"initial": {"values": ragged}}), "initial.values[11] = [1]", "(2)")
    mixed = [[0, 0]] * 11 + [1]
    fails(with_({"initial": {"values": mixed}}), "initial.values[11] = 1", "list of numbers")
    empty = [[]] * 12
    fails(with_({"initial": {"values": empty}}), "initial.values[0] = []", "non-empty")
    flat_bad = [0.0] * 11 + [NAN]
    fails(with_({"initial": {"values": flat_bad}}), "initial.values[11] = nan", "finite")
    rows_bad = [[0, 0]] * 11 + [[0, True]]
    fails(with_({"initial": {"values": rows_bad}}), "initial.values[11][1] = true", "boolean")
    other = [0] * 11 + [[1]]
    fails(with_({"initial": {"values": other}}), "initial.values[11] = [1]", "finite number")


@pytest.mark.parametrize("key", ["low", "high"])
def test_values_exclude_low_high(key):
    data = with_({"initial": {"values": [0] * 12, key: 1}})
    fails(data, f"{SRC}: initial.{key} = 1", "cannot be given together with initial.values")


# --- latency -----------------------------------------------------------------------------


def test_cluster_latency_broadcast_and_per_cluster():
    assert parse_scenario(with_({"clusters.latency": 2.5})).clusters.latency == (2.5,) * 3
    per = parse_scenario(with_({"clusters.latency": [0, 2, 15]})).clusters.latency
    assert per == (0.0, 2.0, 15.0) and all(type(x) is float for x in per)


# --- edges -------------------------------------------------------------------------------

EDGES = {"clusters.graph": "edges"}


def test_cluster_edges_broadcast():
    s = parse_scenario(with_({**EDGES, "clusters.edges": [[0, 1], [1, 2]]}))
    assert s.clusters.edges == (((0, 1), (1, 2)),) * 3


def test_cluster_edges_per_cluster():
    edges = [[[0, 1]], [[1, 2], [0, 2]], []]
    s = parse_scenario(with_({**EDGES, "clusters.edges": edges}))
    assert s.clusters.edges == (((0, 1),), ((1, 2), (0, 2)), ())
    assert s.to_dict()["clusters"]["edges"] == edges


def test_cluster_edges_empty_broadcast():
    s = parse_scenario(with_({**EDGES, "clusters.size": 2, "clusters.edges": []}))
    assert s.clusters.edges == ((), (), ())


def test_cluster_edges_errors():
    def bad(edges, *fragments, **updates):
        fails(with_({**EDGES, "clusters.edges": edges, **updates}), SRC, *fragments)

    bad([[0, 0]], "clusters.edges[0] = [0, 0]", "self-loop")
    bad([[0, 3]], "clusters.edges[0] = [0, 3]", "in 0..2", "3 followers")
    bad([[-1, 0]], "clusters.edges[0] = [-1, 0]", "in 0..2")
    bad([[0, 1, 2]], "clusters.edges[0] = [0, 1, 2]", "pair [i, j] of integers")
    bad([[0, 1.0]], "clusters.edges[0] = [0, 1.0]", "pair [i, j] of integers")
    bad([[0, True]], "clusters.edges[0] = [0, true]", "pair [i, j] of integers")
    bad("0-1", 'clusters.edges = "0-1"', "list of [i, j] pairs")
    bad([[[0, 1]], [[0, 1]]], "clusters.edges = [[[0, 1]], [[0, 1]]]", "per cluster (3)")
    bad([[[0, 1]], [[0, 9]], []], "clusters.edges[1][0] = [0, 9]", "in 0..2", "cluster 1")
    # broadcast over clusters of different sizes: checked against each cluster
    sizes = {"clusters.size": DELETE, "clusters.sizes": [4, 4, 2]}
    bad([[0, 1]], "clusters.edges[0] = [0, 1]", "in 0..0", "in cluster 2", **sizes)


def test_leader_edges():
    data = with_({"leaders.graph": "edges", "leaders.edges": [[0, 1], [1, 2]]})
    assert parse_scenario(data).leaders.edges == ((0, 1), (1, 2))
    data["leaders"]["edges"] = [[0, 3]]
    fails(data, f"{SRC}: leaders.edges[0] = [0, 3]", "in 0..2", "cluster")
    data["leaders"]["edges"] = [[2, 2]]
    fails(data, "leaders.edges[0] = [2, 2]", "self-loop")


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


# --- graph parameter exclusivity ---------------------------------------------------------

EXCLUSIVE = [
    ({"clusters.radius": 0.5}, "clusters.radius", 'applies only to graph = "geometric"'),
    ({"clusters.p": 0.5}, "clusters.p", 'applies only to graph = "erdos_renyi"'),
    ({"clusters.edges": []}, "clusters.edges", 'applies only to graph = "edges"'),
    (
        {"clusters.max_tries": 5},
        "clusters.max_tries",
        'applies only to graph = "geometric" or graph = "erdos_renyi"',
    ),
    ({**GEO, "clusters.neighbors": 4}, "clusters.neighbors", 'applies only to graph = "ring"'),
    ({"leaders.edges": [[0, 1]]}, "leaders.edges", 'applies only to graph = "edges"'),
    ({"leaders.graphs": ["ring"]}, "leaders.graphs", 'applies only to graph = "switching"'),
    ({"leaders.p": 0.5}, "leaders.p", 'applies only to graph = "random"'),
    ({"leaders.period": 2}, "leaders.period", '"switching" or graph = "random"'),
    ({"leaders.graph": "ring", "leaders.max_tries": 2}, "leaders.max_tries", '"random"'),
]


@pytest.mark.parametrize(("updates", "key", "fragment"), EXCLUSIVE)
def test_graph_params_only_with_their_graph(updates, key, fragment):
    fails(with_(updates), f"{SRC}: {key} = ", fragment)


# --- overrides ---------------------------------------------------------------------------


def test_override_value_types():
    out = apply_overrides(
        BASE,
        [
            "algorithm.self_term=fresh",
            "leaders.latency=5",
            "algorithm.gamma=0.25",
            "clusters.latency=[0,2,15]",
            "allow_assumption_violations=true",
            "description=a = b",
            "name = spaced ",
        ],
    )
    assert out["algorithm"]["self_term"] == "fresh"
    assert out["leaders"]["latency"] == 5 and type(out["leaders"]["latency"]) is int
    assert out["algorithm"]["gamma"] == 0.25
    assert out["clusters"]["latency"] == [0, 2, 15]
    assert out["allow_assumption_violations"] is True
    assert out["description"] == "a = b"
    assert out["name"] == "spaced"


def test_apply_overrides_returns_new_dict():
    data = with_({"clusters.latency": [0, 1, 2]})
    before = copy.deepcopy(data)
    out = apply_overrides(data, ["clusters.count=4", "time.dt=2"])
    assert data == before
    assert out["clusters"]["count"] == 4 and out["time"] == {"dt": 2}
    out["clusters"]["latency"].append(9)
    assert data == before


def test_later_override_wins():
    s = parse_scenario(BASE, overrides=["seed=1", "seed=2"])
    assert s.seed == 2


def test_override_parsed_scenario():
    s = parse_scenario(BASE, overrides=["clusters.latency=[0,2,15]", "algorithm.self_term=fresh"])
    assert s.clusters.latency == (0.0, 2.0, 15.0) and s.algorithm.self_term == "fresh"


@pytest.mark.parametrize(
    ("override", "fragments"),
    [
        ("leaders.latncy=5", ["--set: leaders.latncy = 5", 'did you mean "latency"?']),
        ("leader.latency=5", ["--set: leader.latency = 5", "unknown table leader", '"leaders"?']),
        ("a.b=1", ["--set: a.b = 1", "unknown table a; tables are", '"time"']),
        ("name.x=1", ["--set: name.x = 1", "name is not a table"]),
        ("sed=3", ["--set: sed = 3", 'did you mean "seed"?']),
        ("time=3", ["--set: time = 3", "is a table", "time.dt"]),
        ("time.dt.x=3", ["--set: time.dt.x = 3", ": time.dt is not a table"]),
        ("time.dtt.x=3", ["--set: time.dtt = 3", "unknown key in [time]", '"dt"?']),
        ("leaders.latency", ["--set: leaders.latency: ", "KEY=VALUE"]),
        ("=5", ["--set: =5", "KEY=VALUE"]),
    ],
)
def test_override_errors(override, fragments):
    with pytest.raises(ScenarioError) as info:
        apply_overrides(BASE, [override])
    assert info.value.source == "--set"
    for fragment in fragments:
        assert fragment in str(info.value)
    fails(BASE, *fragments, overrides=[override])


def test_override_source_parameter():
    with pytest.raises(ScenarioError, match=r"^cli: time\.dtt"):
        apply_overrides(BASE, ["time.dtt=1"], source="cli")


def test_override_into_non_table_is_an_error():
    with pytest.raises(ScenarioError, match="not a table"):
        apply_overrides(with_({"time": 3}), ["time.dt=2"])


def test_invalid_overridden_value_names_set_as_source():
    error = fails(BASE, "--set: algorithm.gamma = 2", "in (0, 1]", overrides=["algorithm.gamma=2"])
    assert error.source == "--set"
    error = fails(BASE, "--set: time.dt = nan", "finite", overrides=["time.dt=nan"])
    fails(BASE, "--set: clusters.latency[1] = -1", overrides=["clusters.latency=[0,-1,0]"])
    # a bad value from the file still names the file
    fails(with_({"time.dt": 0}), f"{SRC}: time.dt = 0", overrides=["algorithm.gamma=0.3"])


def test_override_graph_change_drops_file_params():
    data = with_({"clusters.neighbors": 4, "clusters.latency": 1})
    s = parse_scenario(data, source=SRC, overrides=["clusters.graph=complete"])
    assert s.clusters.graph == "complete" and s.clusters.latency == (1.0,) * 3
    out = apply_overrides(data, ["clusters.graph=complete"])
    assert "neighbors" not in out["clusters"] and out["clusters"]["latency"] == 1
    # params that apply to the new graph stay
    geo = with_({"clusters.graph": "geometric", "clusters.radius": 0.4, "clusters.max_tries": 7})
    s = parse_scenario(geo, overrides=["clusters.graph=erdos_renyi", "clusters.p=0.3"])
    assert (s.clusters.p, s.clusters.max_tries) == (0.3, 7)
    leaders = with_({"leaders.graph": "switching", "leaders.graphs": ["ring"], "leaders.period": 3})
    s = parse_scenario(leaders, overrides=["leaders.graph=random"])
    assert (s.leaders.graph, s.leaders.period, s.leaders.graphs) == ("random", 3, None)


def test_override_graph_change_keeps_other_overrides():
    data = with_({"clusters.neighbors": 4})
    out = apply_overrides(data, ["clusters.radius=0.5", "clusters.graph=complete"])
    assert "neighbors" not in out["clusters"] and out["clusters"]["radius"] == 0.5
    fails(
        data,
        "--set: clusters.radius = 0.5",
        'applies only to graph = "geometric"',
        overrides=["clusters.radius=0.5", "clusters.graph=complete"],
    )


def test_override_param_without_graph_change_is_checked():
    fails(BASE, "--set: clusters.radius = 0.5", '"geometric"', overrides=["clusters.radius=0.5"])


def test_override_graph_without_change_of_kind_keeps_params():
    data = with_({"clusters.neighbors": 4, "clusters.size": 6})
    assert parse_scenario(data, overrides=["clusters.graph=ring"]).clusters.neighbors == 4


def test_override_to_invalid_graph_reports_graph():
    fails(
        with_({"clusters.neighbors": 4}),
        '--set: clusters.graph = "rnig"',
        'did you mean "ring"?',
        overrides=["clusters.graph=rnig"],
    )


# --- round trip --------------------------------------------------------------------------


def finite(lo: float, hi: float, **kw) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, **kw)


UNIT = finite(0, 1, exclude_min=True)


def pair_lists(n: int) -> st.SearchStrategy[list[list[int]]]:
    if n < 2:
        return st.just([])
    pair = st.lists(st.integers(0, n - 1), min_size=2, max_size=2, unique=True)
    return st.lists(pair, max_size=5)


@st.composite
def scenario_data(draw) -> dict:
    count = draw(st.integers(1, 4))
    sizes = draw(st.lists(st.integers(1, 6), min_size=count, max_size=count))
    clusters: dict = {"sizes": sizes, "graph": draw(st.sampled_from(sorted(CLUSTER_GRAPHS)))}
    if draw(st.booleans()) and len(set(sizes)) == 1:
        clusters = {"count": count, "size": sizes[0], "graph": clusters["graph"]}
    graph = clusters["graph"]
    if graph == "ring" and draw(st.booleans()):
        clusters["neighbors"] = 2 * draw(st.integers(1, max_ring_neighbors(min(sizes) - 1) // 2))
    if graph == "geometric":
        clusters["radius"] = draw(finite(1e-6, 2))
    if graph == "erdos_renyi":
        clusters["p"] = draw(UNIT)
    if graph in ("geometric", "erdos_renyi") and draw(st.booleans()):
        clusters["max_tries"] = draw(st.integers(1, 1000))
    if graph == "edges":
        clusters["edges"] = [draw(pair_lists(s - 1)) for s in sizes]
    latency = finite(0, 100)
    clusters["latency"] = draw(latency | st.lists(latency, min_size=count, max_size=count))
    clusters["weights"] = draw(st.sampled_from(["metropolis", "paper"]))
    leaders: dict = {"graph": draw(st.sampled_from(sorted(LEADER_GRAPHS)))}
    if leaders["graph"] == "edges":
        leaders["edges"] = draw(pair_lists(count))
    if leaders["graph"] == "switching":
        leaders["graphs"] = draw(
            st.lists(st.sampled_from(["path", "ring", "complete", "star"]), min_size=1)
        )
    if leaders["graph"] == "random":
        leaders.update(p=draw(UNIT), max_tries=draw(st.integers(1, 50)))
    if leaders["graph"] in ("switching", "random"):
        leaders["period"] = draw(st.integers(1, 20))
    leaders["latency"] = draw(latency | st.integers(0, 30))
    n = sum(sizes)
    if draw(st.booleans()):
        low = draw(finite(-1e6, 1e6))
        initial = {
            "low": low,
            "high": low + draw(finite(1e-3, 1e6)),
            "dim": draw(st.integers(1, 3)),
        }
    elif draw(st.booleans()):
        initial = {"values": draw(st.lists(finite(-1e9, 1e9), min_size=n, max_size=n))}
    else:
        dim = draw(st.integers(1, 3))
        row = st.lists(finite(-1e9, 1e9), min_size=dim, max_size=dim)
        initial = {"values": draw(st.lists(row, min_size=n, max_size=n))}
    return {
        "name": draw(st.text(min_size=1).filter(str.strip)),
        "description": draw(st.text()),
        "seed": draw(st.integers(0, 2**63 - 1)),
        "allow_assumption_violations": draw(st.booleans()),
        "time": {"dt": draw(finite(1e-6, 1e3)), "iterations": draw(st.integers(1, 10**6))},
        "algorithm": {
            "gamma": draw(UNIT),
            "beta": draw(UNIT | st.just(1)),
            "self_term": draw(st.sampled_from(["delayed", "fresh"])),
        },
        "initial": initial,
        "clusters": clusters,
        "leaders": leaders,
        "metrics": {"tolerance": draw(finite(1e-12, 10, exclude_min=True))},
    }


@settings(max_examples=200, deadline=None)
@given(scenario_data())
def test_to_dict_round_trip(data):
    s = parse_scenario(data, source=SRC)
    d = s.to_dict()
    text = json.dumps(d, allow_nan=False)
    again = parse_scenario(json.loads(text))
    assert again == s
    assert again.to_dict() == d
    assert set(d["clusters"]) - {"count", "sizes", "graph", "weights", "latency"} == set(
        CLUSTER_GRAPHS[s.clusters.graph]
    )
    assert set(d["leaders"]) - {"graph", "weights", "latency"} == set(
        LEADER_GRAPHS[s.leaders.graph]
    )
    assert len(s.clusters.latency) == s.clusters.count == len(s.clusters.sizes)
    if s.initial.values is not None:
        assert len(s.initial.values) == s.n_agents
        assert all(len(v) == s.initial.dim for v in s.initial.values)
    assert math.isfinite(s.time.dt)


# --- [expect] and [sweep] ----------------------------------------------------------------

SWEEP = {"sweep": {"vary": ["leaders.latency=0:20:2"]}}


def test_expect_table_parsed_in_file_order_and_round_trips():
    expect = {
        "consensus": True,
        "oscillates": False,
        "verdict": "consensus",
        "oscillation": "damped",
        "intra_time_max": 15,
        "global_time_min": 30,
        "leaders_final_max": 1e-6,
    }
    s = parse_scenario({**BASE, "expect": expect})
    assert s.expect == ExpectSpec(tuple(expect.items()))
    assert list(s.expect.as_dict()) == list(expect)
    assert type(s.expect.as_dict()["intra_time_max"]) is float
    d = s.to_dict()
    assert d["expect"] == expect and "sweep" not in d
    assert parse_scenario(d) == s


def test_no_expect_or_sweep_by_default_and_not_in_to_dict():
    s = parse_scenario(BASE)
    assert s.expect == ExpectSpec() and s.sweep is None
    assert "expect" not in s.to_dict() and "sweep" not in s.to_dict()


def test_sweep_table_defaults_and_round_trip():
    s = parse_scenario({**BASE, **SWEEP})
    assert s.sweep == SweepSpec(vary=("leaders.latency=0:20:2",), replicates=1, measure="intra")
    full = {"vary": ["clusters.latency=0,2,15", "algorithm.beta=0.1"], "replicates": 3}
    s2 = parse_scenario({**BASE, "sweep": {**full, "measure": "global"}})
    assert s2.sweep.replicates == 3 and s2.sweep.measure == "global"
    assert s2.to_dict()["sweep"] == {**full, "measure": "global"}
    assert parse_scenario(s2.to_dict()) == s2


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


EXPECT_CASES = [
    ({"expect.consensus": 1}, "expect.consensus", 1, "true or false"),
    ({"expect.oscillates": "no"}, "expect.oscillates", "no", "true or false"),
    (
        {"expect.verdict": "agreed"},
        "expect.verdict",
        "agreed",
        '"consensus", "converging", "no consensus"',
    ),
    ({"expect.oscillation": "damp"}, "expect.oscillation", "damp", 'did you mean "damped"?'),
    ({"expect.intra_time_max": -1}, "expect.intra_time_max", -1, ">= 0 (seconds)"),
    ({"expect.global_time_min": "30"}, "expect.global_time_min", "30", "finite number"),
    ({"expect.leaders_final_max": NAN}, "expect.leaders_final_max", NAN, "finite"),
    (
        {"expect.intra_time_min": 9, "expect.intra_time_max": 8},
        "expect.intra_time_min",
        9.0,
        "must not exceed expect.intra_time_max = 8",
    ),
    ({"expect.sweep_consensus": True}, "expect.sweep_consensus", True, "needs a [sweep] table"),
    ({"expect.slope_min": 1.0}, "expect.slope_min", 1.0, "needs a [sweep] table"),
    ({"sweep.vary": []}, "sweep.vary", [], "non-empty list"),
    ({"sweep.vary": "leaders.latency=1,2"}, "sweep.vary", "leaders.latency=1,2", "non-empty list"),
    ({"sweep.vary": ["leaders.latency"]}, "sweep.vary[0]", "leaders.latency", "KEY=SPEC"),
    (
        {"sweep.vary": ["leaders.latncy=1,2"]},
        "sweep.vary[0]",
        "leaders.latncy=1,2",
        'did you mean "latency"?',
    ),
    (
        {"sweep.vary": ["leaders.latency=0:5:0"]},
        "sweep.vary[0]",
        "leaders.latency=0:5:0",
        "non-zero",
    ),
    ({"sweep.vary": ["a=1"], "sweep.replicates": 0}, "sweep.vary[0]", "a=1", "unknown key"),
    (
        {**{"sweep.vary": ["seed=1,2"]}, "sweep.replicates": 0},
        "sweep.replicates",
        0,
        "integer >= 1",
    ),
    (
        {**{"sweep.vary": ["seed=1,2"]}, "sweep.measure": "all"},
        "sweep.measure",
        "all",
        '"intra", "leaders", "global"',
    ),
]


@pytest.mark.parametrize(("updates", "key", "value", "allowed"), EXPECT_CASES)
def test_invalid_expect_and_sweep(updates, key, value, allowed):
    error = fails(with_(updates), allowed)
    assert (error.source, error.key) == (SRC, key)
    assert error.value == value or (value != value and error.value != error.value)


def test_sweep_expectations_with_a_sweep_table():
    s = parse_scenario(
        with_(
            {
                "expect.slope_min": 0,
                "expect.r2_min": 0.9,
                **{f"sweep.{k}": v for k, v in SWEEP["sweep"].items()},
            }
        )
    )
    assert s.expect.as_dict() == {"slope_min": 0.0, "r2_min": 0.9}
    fails(
        with_({"expect.r2_min": 1.5, "sweep.vary": ["seed=1"]}), "expect.r2_min = 1.5", "in [0, 1]"
    )


def test_expect_keys_can_be_overridden():
    s = parse_scenario(BASE, overrides=["expect.consensus=false"])
    assert s.expect.as_dict() == {"consensus": False}
    with pytest.raises(ScenarioError, match='did you mean "consensus"'):
        parse_scenario(BASE, overrides=["expect.consensu=false"])


# --- issue 9: raw data, exclusive keys, messages, extremes -------------------------------


def test_scenario_keeps_its_raw_data_and_overrides_outside_equality():
    data = with_({"clusters.neighbors": 2})
    s = parse_scenario(data, SRC, ["clusters.size=5"])
    assert s.raw == data and s.raw is not data
    assert s.overrides == ("clusters.size=5",)
    assert s == parse_scenario(with_({"clusters.size": 5}), SRC)
    assert "raw" not in repr(s) and "overrides" not in repr(s)
    data["clusters"]["count"] = 9  # the caller's data changing later does not change raw
    assert s.raw["clusters"]["count"] == 3


@pytest.mark.parametrize(
    ("base", "override", "gone", "expected"),
    [
        ({"clusters": {"count": 3, "sizes": [2, 5, 3]}}, "clusters.size=4", "sizes", (4, 4, 4)),
        ({"clusters": {"count": 3, "size": 4}}, "clusters.sizes=[2,3]", "size", (2, 3)),
    ],
)
def test_size_and_sizes_override_each_other(base, override, gone, expected):
    data = {"name": "t", **base}
    out = apply_overrides(data, [override])
    assert gone not in out["clusters"]
    s = parse_scenario(data, SRC, [override])
    assert s.clusters.sizes == expected and s.clusters.count == len(expected)
    # sizes say how many clusters: an overridden sizes drops the file's count too,
    # but not one that is overridden with it
    fails(
        {"name": "t", "clusters": {"count": 3, "size": 4}},
        "--set: clusters.sizes = [2, 3]",
        "clusters.count = 3",
        overrides=["clusters.count=3", "clusters.sizes=[2, 3]"],
    )
    # without a count the file's sizes gave, size needs one
    fails(
        {"name": "t", "clusters": {"sizes": [2, 5]}},
        "clusters.count",
        overrides=["clusters.size=4"],
    )


def test_initial_values_and_low_high_override_each_other():
    data = with_({"initial.low": -1, "initial.high": 1, "clusters.count": 1, "clusters.size": 2})
    s = parse_scenario(data, SRC, ["initial.values=[3, 4]"])
    assert s.initial.values == ((3.0,), (4.0,))
    given_values = with_({"initial.values": [3, 4], "clusters.count": 1, "clusters.size": 2})
    s = parse_scenario(given_values, SRC, ["initial.low=-2"])
    assert (s.initial.values, s.initial.low, s.initial.high) == (None, -2.0, 4.0)
    # Both from overrides: they conflict, and the overrides are blamed.
    fails(
        data,
        "--set: initial.low = -1",
        "cannot be given together with initial.values",
        overrides=["initial.values=[3, 4]", "initial.low=-1"],
    )
    # Both from the file: still an error naming the file.
    fails(with_({"initial.values": [0] * 12, "initial.low": 0}), f"{SRC}: initial.low = 0")


def test_excludes_is_one_mechanism_for_every_exclusive_key():
    assert set(scenario_module.EXCLUDES) == {
        *("clusters.graph", "leaders.graph", "clusters.size", "clusters.sizes"),
        *("initial.values", "initial.low", "initial.high", "algorithm.name"),
    }
    assert set(scenario_module.EXCLUDES["algorithm.name"]("flat")) == {
        "gamma",
        "beta",
        "self_term",
    }
    assert set(scenario_module.EXCLUDES["algorithm.name"]("two_time_scale")) == {"alpha"}
    assert set(scenario_module.EXCLUDES["clusters.graph"]("ring")) == {
        "radius",
        "p",
        "max_tries",
        "edges",
    }


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("initial.values=[1, 2", "[1, 2 is not valid TOML"),
        ('name="abc', '"abc is not valid TOML'),
        ("time.dt=1.2.3", "1.2.3 is not valid TOML"),
        ("time.dt={a=}", "{a=} is not valid TOML"),
        ("time.dt=-x", "-x is not valid TOML"),
        ("time.dt=.5", ".5 is not valid TOML"),
        ("time.dt=+", "+ is not valid TOML"),
        ("time.dt=1\nx = 2", "is not one TOML value"),
    ],
)
def test_invalid_toml_in_set_is_an_error_naming_the_key(text, fragment):
    with pytest.raises(ScenarioError) as info:
        apply_overrides(BASE, [text])
    assert info.value.source == "--set" and info.value.key == text.partition("=")[0]
    assert fragment in str(info.value)


def test_bare_words_in_set_stay_strings():
    assert parse_scenario(BASE, overrides=["algorithm.self_term=fresh"]).algorithm.self_term == (
        "fresh"
    )
    assert apply_overrides(BASE, ["description=two words"])["description"] == "two words"
    assert apply_overrides(BASE, ["description="])["description"] == ""


def test_a_bom_at_the_start_of_a_file_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + b'name = "bom"\n[clusters]\ncount = 2\nsize = 3\n')
    s = load_scenario(path)
    assert (s.name, s.clusters.sizes) == ("bom", (3, 3))


def test_ring_neighbors_beyond_the_smallest_cluster_name_the_largest_valid():
    data = with_({"clusters.sizes": [9, 6, 12], "clusters.count": DELETE, "clusters.size": DELETE})
    error = fails(
        {**data, "clusters": {**data["clusters"], "neighbors": 6}},
        f"{SRC}: clusters.neighbors = 6: ",
        "cluster 1 with 5 followers",
        "at most 4",
    )
    assert error.key == "clusters.neighbors"
    assert parse_scenario({**data, "clusters": {**data["clusters"], "neighbors": 4}}).clusters
    fails(BASE, "--set: clusters.neighbors = 4", "at most 2", overrides=["clusters.neighbors=4"])


@pytest.mark.parametrize("size", [1, 2, 3])
def test_tiny_clusters_keep_the_default_ring(size):
    s = parse_scenario(with_({"clusters.size": size}))
    assert s.clusters.neighbors == 2
    s = parse_scenario(with_({"clusters.size": size, "clusters.neighbors": 2}))
    assert s.clusters.neighbors == 2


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


def test_clusters_count_is_bounded_before_sizes_are_built():
    fails(with_({"clusters.count": 2**63 - 1}), "clusters.count = 9223372036854775807", "in 1..")


def test_an_initial_range_that_overflows_is_refused_naming_high():
    error = fails(
        with_({"initial.low": -1.7e308, "initial.high": 1.7e308}),
        f"{SRC}: initial.high = 1.7e+308",
        "must be finite",
    )
    assert error.key == "initial.high"
    s = parse_scenario(with_({"initial.low": -8e307, "initial.high": 8e307}))
    assert s.initial.high - s.initial.low == 1.6e308


def test_extreme_graph_parameters_parse():
    geo = parse_scenario(with_({**GEO, "clusters.radius": 1.7e308}))
    assert geo.clusters.radius == 1.7e308
    tiny_p = parse_scenario(with_({**ER, "clusters.p": 5e-324}))
    assert tiny_p.clusters.p == 5e-324
    period = parse_scenario(with_({"leaders.graph": "random", "leaders.period": 2**63 - 1}))
    assert period.leaders.period == 2**63 - 1


@pytest.mark.parametrize(
    ("spec", "gives"),
    [
        ("clusters.count=2:4:0.5", "gives 2.5"),
        ("time.iterations=10:20:2.5", "gives 12.5"),
        ("clusters.size=2.0:4.0", "gives floats (2.0, ...)"),
        ("seed=0:1:0.5", "gives 0.5"),
    ],
)
def test_a_float_range_on_an_integer_key_is_refused(spec, gives):
    with pytest.raises(ScenarioError) as info:
        check_vary(parse_vary(spec))
    key = spec.partition("=")[0]
    assert info.value.key == key and "takes integers" in str(info.value)
    assert gives in str(info.value) and "\n" not in str(info.value)


def test_float_ranges_on_float_keys_and_integer_ranges_pass():
    check_vary(parse_vary("leaders.latency=0:1:0.5"))
    check_vary(parse_vary("clusters.count=2:4"))
    check_vary(parse_vary("clusters.count=2.0,3"))  # a list: validation says 2.0 is a float
    fails(BASE, "--set: clusters.count = 2.0", "not a float", overrides=["clusters.count=2.0"])


def test_a_sweep_table_with_a_float_range_on_an_integer_key_is_refused():
    fails(
        with_({"sweep.vary": ["clusters.count=1:3:0.5"]}),
        f"{SRC}: sweep.vary[0]",
        "clusters.count: takes integers",
    )
