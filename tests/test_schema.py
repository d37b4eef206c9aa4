"""Tests of the declarative schema: key types, tables, the graph registry, the README table."""

from __future__ import annotations

import glob
import inspect
import json
import math
import tomllib
from pathlib import Path

import pytest

from agentsim.config import graphs, keytable, scenario_keys
from agentsim.config.keytypes import Bool, Choice, Integer, Number, Pairs, Text
from agentsim.config.scenario import load_scenario, parse_scenario
from agentsim.config.schema import (
    ABSENT,
    REQUIRED,
    ArrayOf,
    Key,
    ListOf,
    OneOf,
    PerCluster,
    Table,
    exactly_one,
)
from agentsim.config.validate import Context
from agentsim.errors import MISSING, ScenarioError
from agentsim.network import topology

ROOT = Path(__file__).resolve().parent.parent
CTX = Context("case.toml", frozenset())


def problem(type_, value, key="k", env=None) -> ScenarioError:
    """The error ``type_`` raises on ``value``."""
    with pytest.raises(ScenarioError) as info:
        type_.parse(CTX, key, value, env)
    assert "\n" not in str(info.value)
    return info.value


# --- scalar types ------------------------------------------------------------------------

DT = Number(lo=0, lo_open=True, unit="seconds per iteration")


def test_number_good_values_are_floats():
    assert DT.parse(CTX, "time.dt", 2) == 2.0 and type(DT.parse(CTX, "time.dt", 2)) is float
    assert Number(lo=0).parse(CTX, "k", 0) == 0.0  # closed bound
    assert Number(lo=0, hi=1).parse(CTX, "k", 1) == 1.0


@pytest.mark.parametrize(
    ("type_", "value", "message"),
    [
        (DT, 0, "must be > 0 (seconds per iteration)"),
        (DT, True, "must be a finite number > 0 (seconds per iteration), not a boolean"),
        (DT, "1", "must be a finite number > 0 (seconds per iteration), not a string"),
        (DT, math.nan, "must be a finite number > 0 (seconds per iteration)"),
        (DT, 10**400, "must be a finite number > 0 (seconds per iteration)"),
        (Number(lo=0, hi=1, lo_open=True), 0, "must be in (0, 1]"),
        (Number(lo=0, hi=1, hi_open=True), 1, "must be in [0, 1)"),
        (Number(hi=2.5), 3, "must be <= 2.5"),
        (Number(), "x", "must be a finite number, not a string"),
    ],
)
def test_number_bad_values(type_, value, message):
    error = problem(type_, value, "time.dt")
    assert (error.key, error.problem) == ("time.dt", message)


@pytest.mark.parametrize(
    ("type_", "value", "message"),
    [
        (Integer(lo=1), 0, "must be an integer >= 1"),
        (Integer(lo=1), 2.0, "must be an integer >= 1, not a float"),
        (Integer(lo=1), math.inf, "must be an integer >= 1, not a non-finite float"),
        (Integer(lo=1), True, "must be an integer >= 1, not a boolean"),
        (Integer(lo=0), 2**63, "must be an integer >= 0; TOML integers are 64-bit"),
        (Integer(lo=1, hi=100), 101, "must be an integer in 1..100"),
        (Integer(lo=2, even=True), 3, "must be an integer >= 2 and even"),
        (Integer(lo=1, unit="iterations"), 0, "must be an integer >= 1 (iterations)"),
        (Integer(), "3", "must be an integer, not a string"),
    ],
)
def test_integer_bad_values(type_, value, message):
    assert problem(type_, value).problem == message


def test_integer_good_values():
    assert Integer(lo=2, even=True).parse(CTX, "k", 4) == 4
    assert Integer(lo=1, hi=100).parse(CTX, "k", 100) == 100


def test_bool_text_choice():
    assert Bool().parse(CTX, "k", False) is False
    assert problem(Bool(), 1).problem == "must be true or false"
    assert Text().parse(CTX, "k", "") == ""
    assert problem(Text(), 3).problem == "must be a string, not an integer"
    assert problem(Text(nonempty=True), "  ").problem == "is required: a non-empty string"
    choice = Choice(("delayed", "fresh"))
    assert choice.parse(CTX, "k", "fresh") == "fresh"
    assert problem(choice, "fresch").problem == (
        'must be one of "delayed", "fresh" (did you mean "fresh"?)'
    )
    assert problem(choice, 1).problem == 'must be one of "delayed", "fresh"'


def test_pairs():
    assert Pairs("cluster").parse(CTX, "e", [[0, 1], [2, 1]]) == ((0, 1), (2, 1))
    assert problem(Pairs("cluster"), "0-1", "e").problem == (
        "must be a list of [i, j] pairs of cluster indices"
    )
    error = problem(Pairs("cluster"), [[0, 1], [1, 1]], "e")
    assert (error.key, error.problem) == ("e[1]", "is a self-loop; i and j must differ")
    assert problem(Pairs("cluster"), [[0, 1.0]], "e").problem == "must be a pair [i, j] of integers"


# --- composite types ---------------------------------------------------------------------


def test_list_of():
    sizes = ListOf(Integer(lo=1))
    assert sizes.parse(CTX, "clusters.sizes", [3, 4]) == (3, 4)
    assert problem(sizes, [], "clusters.sizes").problem == (
        "must be a non-empty list of integers >= 1"
    )
    assert problem(sizes, 3, "clusters.sizes").problem == (
        "must be a non-empty list of integers >= 1"
    )
    error = problem(sizes, [3, 0], "clusters.sizes")
    assert (error.key, error.value, error.problem) == (
        "clusters.sizes[1]",
        0,
        "must be an integer >= 1",
    )
    assert ListOf(Integer(), min_len=0).parse(CTX, "k", []) == ()


LATENCY = OneOf(
    Number(lo=0, unit="seconds"),
    Table(
        (
            Key("dist", Choice(("uniform", "exponential"))),
            Key("low", Number(lo=0), REQUIRED, when=("dist", ("uniform",))),
            Key("high", Number(lo=0), REQUIRED, when=("dist", ("uniform",))),
            Key("shift", Number(lo=0), 0.0, when=("dist", ("exponential",))),
            Key("mean", Number(lo=0, lo_open=True), REQUIRED, when=("dist", ("exponential",))),
            Key("max", Number(lo=0), ABSENT, when=("dist", ("exponential",))),
            Key("per", Choice(("message", "link")), "message"),
        )
    ),
)
LOSS = OneOf(
    Number(lo=0, hi=1),
    Table(
        (
            Key("model", Choice(("gilbert_elliott",))),
            Key("good_to_bad", Number(lo=0, hi=1)),
            Key("bad_to_good", Number(lo=0, hi=1)),
            Key("loss_good", Number(lo=0, hi=1), 0.0),
            Key("loss_bad", Number(lo=0, hi=1), 1.0),
        )
    ),
)
FAULT = Table(
    (
        Key("agent", Integer(lo=0), ABSENT),
        Key("link", ListOf(Integer(lo=0), min_len=2), ABSENT),
        Key("start", Number(lo=0, unit="seconds")),
        Key("end", Number(lo=0, unit="seconds"), ABSENT),
    ),
    rules=(exactly_one("agent", "link"),),
)
#: A channel-like toy schema: nothing in it has a parser of its own.
CHANNELS = Table(
    (
        Key("count", Integer(lo=1), 2),
        Key("latency", PerCluster(LATENCY), 0.0),
        Key("loss", LOSS, 0.0),
        Key("quantize", OneOf(Number(lo=0, lo_open=True), Table((Key("step", Number()),))), ABSENT),
        Key("faults", ArrayOf(FAULT), ()),
    )
)


def test_one_of_a_number_or_a_table():
    assert LATENCY.parse(CTX, "leaders.latency", 5) == 5.0
    assert LATENCY.parse(CTX, "leaders.latency", {"dist": "uniform", "low": 5.0, "high": 15.0}) == {
        "dist": "uniform",
        "low": 5.0,
        "high": 15.0,
        "per": "message",
    }
    assert LATENCY.parse(CTX, "l", {"dist": "exponential", "mean": 2}) == {
        "dist": "exponential",
        "shift": 0.0,
        "mean": 2.0,
        "per": "message",
    }
    assert LOSS.parse(CTX, "loss", 0.1) == 0.1
    ge = {"model": "gilbert_elliott", "good_to_bad": 0.1, "bad_to_good": 0.5}
    assert LOSS.parse(CTX, "loss", ge) == {**ge, "loss_good": 0.0, "loss_bad": 1.0}


def test_one_of_errors():
    error = problem(LATENCY, "5 s", "leaders.latency")
    assert error.problem.startswith("must be a finite number >= 0 (seconds) or a table with keys")
    assert error.problem.endswith("not a string")
    assert problem(LATENCY, -1, "leaders.latency").problem == "must be >= 0 (seconds)"
    error = problem(LATENCY, {"dist": "uniform", "low": 5, "hihg": 15}, "leaders.latency")
    assert error.key == "leaders.latency.hihg"
    assert "unknown key in [leaders.latency]" in error.problem
    assert 'did you mean "high"?' in error.problem
    error = problem(LATENCY, {"dist": "uniform", "low": 5}, "leaders.latency")
    assert (error.key, error.value) == ("leaders.latency.high", MISSING)
    assert error.problem == "is required (a finite number >= 0)"
    error = problem(LATENCY, {"dist": "uniform", "low": 1, "high": 2, "mean": 1}, "lat")
    assert error.key == "lat.mean"
    assert error.problem == 'applies only to dist = "exponential" (lat.dist is "uniform")'
    error = problem(LOSS, {"model": "gilbert", "good_to_bad": 0.1, "bad_to_good": 0.5}, "loss")
    assert error.key == "loss.model" and 'did you mean "gilbert_elliott"?' in error.problem


def test_per_cluster():
    lat = PerCluster(Number(lo=0, unit="seconds"))
    assert lat.parse(CTX, "clusters.latency", 2, {"count": 3}) == (2.0, 2.0, 2.0)
    assert lat.parse(CTX, "clusters.latency", [0, 2, 15], {"count": 3}) == (0.0, 2.0, 15.0)
    error = problem(lat, [0, 1], "clusters.latency", {"count": 3})
    assert error.problem == "must have one entry per cluster (3)"
    error = problem(lat, [0, -2, 1], "clusters.latency", {"count": 3})
    assert (error.key, error.problem) == ("clusters.latency[1]", "must be >= 0 (seconds)")
    assert problem(lat, True, "c", {"count": 3}).problem.endswith("not a boolean")
    edges = PerCluster(Pairs("follower"), noun="edge list")
    assert edges.parse(CTX, "e", [[0, 1]], {"count": 2}) == (((0, 1),), ((0, 1),))
    assert edges.parse(CTX, "e", [[[0, 1]], []], {"count": 2}) == (((0, 1),), ())
    assert problem(edges, [[[0, 1]]], "e", {"count": 2}).problem == (
        "must have one edge list per cluster (2)"
    )


FAULTS_TOML = """
count = 2
latency = [5.0, { dist = "uniform", low = 5.0, high = 15.0 }]
loss = { model = "gilbert_elliott", good_to_bad = 0.1, bad_to_good = 0.5 }
quantize = 0.5

[[faults]]
agent = 3
start = 10.0
end = 20.0

[[faults]]
link = [0, 1]
start = 4
"""


def test_channel_like_toy_schema_parses_without_a_parser_per_key():
    parsed = CHANNELS.parse(CTX, "", tomllib.loads(FAULTS_TOML))
    assert parsed["latency"] == (
        5.0,
        {"dist": "uniform", "low": 5.0, "high": 15.0, "per": "message"},
    )
    assert parsed["loss"]["loss_bad"] == 1.0 and parsed["quantize"] == 0.5
    assert parsed["faults"] == (
        {"agent": 3, "start": 10.0, "end": 20.0},
        {"link": (0, 1), "start": 4.0},
    )
    assert "end" not in parsed["faults"][1]
    assert CHANNELS.parse(CTX, "", {}) == {
        "count": 2,
        "latency": (0.0, 0.0),
        "loss": 0.0,
        "faults": (),
    }


def test_array_of_tables_errors():
    data = tomllib.loads(FAULTS_TOML)
    data["faults"][1]["strat"] = 1
    error = problem(CHANNELS, data, "")
    assert error.key == "faults[1].strat" and 'did you mean "start"?' in error.problem
    error = problem(CHANNELS, {"faults": [{"agent": 1, "link": [0, 1], "start": 0}]}, "")
    assert error.key == "faults[0].link"
    assert error.problem == "give exactly one of faults[0].agent and faults[0].link"
    error = problem(CHANNELS, {"faults": [{"start": 0}]}, "")
    assert (error.key, error.value) == ("faults[0].agent", MISSING)
    error = problem(CHANNELS, {"faults": {"agent": 1}}, "")
    assert error.key == "faults" and error.problem.startswith("must be an array of tables")
    error = problem(CHANNELS, {"faults": [3]}, "")
    assert error.key == "faults[0]" and "([[faults]])" in error.problem


def test_round_trip_parse_render_parse():
    parsed = CHANNELS.parse(CTX, "", tomllib.loads(FAULTS_TOML))
    rendered = CHANNELS.render(parsed)
    json.dumps(rendered, allow_nan=False)
    assert rendered["faults"][1] == {"link": [0, 1], "start": 4.0}
    assert rendered["latency"][1] == {"dist": "uniform", "low": 5.0, "high": 15.0, "per": "message"}
    assert CHANNELS.parse(CTX, "", rendered) == parsed
    assert CHANNELS.render(CHANNELS.parse(CTX, "", rendered)) == rendered


def test_table_render_leaves_out_what_does_not_apply():
    table = Table(
        (Key("kind", Choice(("a", "b")), "a"), Key("x", Integer(), 1, when=("kind", ("b",))))
    )
    assert table.parse(CTX, "t", {}) == {"kind": "a"}
    assert table.parse(CTX, "t", {"kind": "b"}) == {"kind": "b", "x": 1}
    assert table.render({"kind": "a", "x": 1}) == {"kind": "a"}
    assert table.render({"kind": "b", "x": 1}) == {"kind": "b", "x": 1}


def test_table_not_a_table_and_duplicate_keys():
    error = problem(Table((Key("dt", DT, 1.0),)), 3, "time")
    assert error.problem == 'must be a table ([time]) with keys "dt"'
    with pytest.raises(ValueError, match="duplicate"):
        Table((Key("a", Bool()), Key("a", Bool())))


def test_sections_unknown_keys_are_refused_before_any_value():
    data = {"name": "x", "time": {"dt": 0}, "clusters": {"count": 1, "size": 2, "zzz": 1}}
    error = problem(scenario_keys.SCENARIO, data, "")
    assert error.key == "clusters.zzz" and "unknown key in [clusters]" in error.problem


# --- the graph registry ------------------------------------------------------------------


def test_registry_gives_the_graph_kinds_and_parameters():
    assert graphs.param_names(graphs.FOLLOWER_GRAPHS) == {
        "ring": ("neighbors",),
        "geometric": ("radius", "max_tries"),
        "complete": (),
        "path": (),
        "erdos_renyi": ("p", "max_tries"),
        "edges": ("edges",),
    }
    assert graphs.param_names(graphs.LEADER_GRAPHS)["random"] == ("p", "period", "max_tries")
    assert graphs.defaults(graphs.LEADER_GRAPHS, "random") == {
        "p": 0.5,
        "period": 1,
        "max_tries": 100,
    }
    assert graphs.defaults(graphs.FOLLOWER_GRAPHS, "erdos_renyi") == {"max_tries": 100}
    static = tuple(name for name, kind in graphs.LEADER_GRAPHS.items() if not kind.params)
    assert static == topology.STATIC_LEADER_GRAPHS == ("path", "ring", "complete", "star")
    assert scenario_keys.CLUSTERS["max_tries"].type.hi == topology.MAX_TRIES


def _signature_defaults(function) -> dict:
    return {
        name: p.default
        for name, p in inspect.signature(function).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def test_topology_defaults_are_the_registry_defaults():
    follower = _signature_defaults(topology.follower_graph)
    for kind in graphs.FOLLOWER_GRAPHS:
        for name, default in graphs.defaults(graphs.FOLLOWER_GRAPHS, kind).items():
            assert follower[name] == default, (kind, name)
    leader = _signature_defaults(topology.leader_schedule)
    for kind in graphs.LEADER_GRAPHS:
        for name, default in graphs.defaults(graphs.LEADER_GRAPHS, kind).items():
            assert leader[name] == default, (kind, name)


def test_shared_parameters_must_agree():
    bad = {
        "a": graphs.GraphKind("a", (Key("n", Integer(), 1),)),
        "b": graphs.GraphKind("b", (Key("n", Integer(), 2),)),
    }
    with pytest.raises(ValueError, match="declared twice"):
        graphs.param_keys(bad)


# --- the scenario schema -----------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(glob.glob(str(ROOT / "scenarios" / "*.toml"))))
def test_schema_renders_the_resolved_scenario(path):
    with open(path, "rb") as f:
        data = tomllib.load(f)
    parsed = scenario_keys.SCENARIO.parse(Context(path, frozenset()), "", data)
    rendered = scenario_keys.SCENARIO.render(parsed)
    expected = load_scenario(path).to_dict()
    for section in ("time", "clusters", "leaders", "metrics", "sweep", "expect"):
        assert rendered.get(section, {}) == expected.get(section, {}), section
    assert scenario_keys.SCENARIO.parse(Context(path, frozenset()), "", rendered) == parsed


BASE = {"name": "t", "clusters": {"count": 3, "size": 4}}
#: Today's messages, word for word: the schema must give exactly these.
MESSAGES = [
    (
        {"time": {"dt": 0}},
        "case.toml: time.dt = 0: must be > 0 (seconds per iteration)",
    ),
    (
        {"time": {"iterations": 2.5}},
        "case.toml: time.iterations = 2.5: must be an integer >= 1, not a float",
    ),
    (
        {"seed": -1},
        "case.toml: seed = -1: must be an integer >= 0",
    ),
    (
        {"name": ""},
        'case.toml: name = "": is required: a non-empty string',
    ),
    (
        {"nmae": "x"},
        'case.toml: nmae = "x": unknown key at the top level; allowed: "name", '
        '"description", "seed", "allow_assumption_violations", "time", "algorithm", '
        '"initial", "clusters", "leaders", "metrics", "sweep", "expect" (did you mean '
        '"name"?)',
    ),
    (
        {"clusters": {"count": 3}},
        "case.toml: clusters.size: is required: give clusters.count and clusters.size "
        "(agents per cluster, including the leader), or clusters.sizes (one per cluster)",
    ),
    (
        {"clusters": {"count": 3, "size": 4, "sizes": [4, 4, 4]}},
        "case.toml: clusters.sizes = [4, 4, 4]: give exactly one of clusters.size and "
        "clusters.sizes",
    ),
    (
        {"clusters": {"count": 2, "sizes": [2, 5, 3]}},
        "case.toml: clusters.sizes = [2, 5, 3]: must have clusters.count = 2 entries",
    ),
    (
        {"clusters": {"count": 3, "size": 4, "radius": 0.5}},
        'case.toml: clusters.radius = 0.5: applies only to graph = "geometric" '
        '(clusters.graph is "ring")',
    ),
    (
        {"clusters": {"count": 3, "size": 4, "graph": "erdos_renyi"}},
        "case.toml: clusters.p: is required (a finite number in (0, 1])",
    ),
    (
        {"clusters": {"count": 3, "size": 4, "neighbors": 4}},
        "case.toml: clusters.neighbors = 4: is too many for the smallest cluster, cluster"
        " 0 with 3 followers: its ring allows at most 2 (the largest even value below the"
        " followers)",
    ),
    (
        {"clusters": {"count": 3, "size": 4, "latency": [0, 1]}},
        "case.toml: clusters.latency = [0, 1]: must have one entry per cluster (3)",
    ),
    (
        {"clusters": {"count": 3, "size": 4, "graph": "edges", "edges": [[0, 3]]}},
        "case.toml: clusters.edges[0] = [0, 3]: follower indices must be in 0..2 (3 "
        "followers in cluster 0)",
    ),
    (
        {"clusters": {"count": 3, "size": 4, "graph": "edges", "edges": [[[0, 1]], [[0, 9]], []]}},
        "case.toml: clusters.edges[1][0] = [0, 9]: follower indices must be in 0..2 (3 "
        "followers in cluster 1)",
    ),
    (
        {"leaders": {"graph": "edges", "edges": [[0, 3]]}},
        "case.toml: leaders.edges[0] = [0, 3]: cluster indices must be in 0..2 (3 clusters)",
    ),
    (
        {"leaders": {"graph": "switching", "graphs": ["ring", "random"]}},
        'case.toml: leaders.graphs[1] = "random": must be one of "path", "ring", '
        '"complete", "star"',
    ),
    (
        {"leaders": {"period": 2}},
        'case.toml: leaders.period = 2: applies only to graph = "switching" or graph = '
        '"random" (leaders.graph is "complete")',
    ),
    (
        {"initial": {"low": 5}},
        "case.toml: initial.high = 4.0: must be greater than initial.low = 5.0",
    ),
    (
        {"initial": {"values": [1, 2, 3]}},
        "case.toml: initial.values = [1, 2, 3]: must have one entry per agent (12), not 3 entries",
    ),
    (
        {"initial": {"values": [0] * 12, "low": 0}},
        "case.toml: initial.low = 0: cannot be given together with initial.values",
    ),
    (
        {"initial": {"values": [[1, 2]] * 12, "dim": 3}},
        "case.toml: initial.dim = 3: must match initial.values, whose entries have 2",
    ),
    (
        {"expect": {"intra_time_min": 9, "intra_time_max": 8}},
        "case.toml: expect.intra_time_min = 9.0: must not exceed expect.intra_time_max = 8.0",
    ),
    (
        {"expect": {"slope_min": 1.0}},
        "case.toml: expect.slope_min = 1.0: checks a sweep: it needs a [sweep] table",
    ),
    (
        {"expect": {"consensos": True}},
        "case.toml: expect.consensos = true: unknown key in [expect]; allowed: "
        '"consensus", "verdict", "oscillates", "oscillation", "intra_time_min", '
        '"intra_time_max", "intra_final_max", "leaders_time_min", "leaders_time_max", '
        '"leaders_final_max", "global_time_min", "global_time_max", "global_final_max", '
        '"sweep_consensus", "slope_min", "slope_max", "r2_min" (did you mean '
        '"consensus"?)',
    ),
    (
        {"sweep": {"vary": ["leaders.latncy=1,2"]}},
        'case.toml: sweep.vary[0] = "leaders.latncy=1,2": leaders.latncy: unknown key in '
        '[leaders]; allowed: "graph", "edges", "graphs", "period", "p", "max_tries", '
        '"weights", "latency" (did you mean "latency"?)',
    ),
    (
        {"sweep": {"vary": ["a=1"], "replicates": 0}},
        'case.toml: sweep.vary[0] = "a=1": a: unknown key at the top level; allowed: '
        '"name", "description", "seed", "allow_assumption_violations", "time", '
        '"algorithm", "initial", "clusters", "leaders", "metrics", "sweep", "expect"',
    ),
    (
        {"sweep": {"vary": []}},
        'case.toml: sweep.vary = []: must be a non-empty list of "KEY=SPEC" strings',
    ),
]


@pytest.mark.parametrize(("updates", "message"), MESSAGES)
def test_schema_gives_the_scenario_messages(updates, message):
    data = {**BASE, **updates}
    assert str(problem(scenario_keys.SCENARIO, data, "")) == message
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "case.toml")
    assert str(info.value) == message


# --- the README's key table --------------------------------------------------------------


def test_readme_key_table_is_current():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start, end = text.find(keytable.START), text.find(keytable.END)
    assert 0 <= start < end, f"README.md lacks the {keytable.START} ... {keytable.END} markers"
    block = text[start : end + len(keytable.END)]
    assert block == keytable.readme_block(), f"README key table is stale: run {keytable.COMMAND}"


def test_key_table_lists_every_key_with_its_default():
    table = keytable.key_table()
    for section, keys in scenario_keys.SECTIONS.items():
        for key in keys:
            assert f"| `{section}.{key}` |" in table
    assert "| `time.dt` | number > 0 | `1.0` | seconds per iteration |" in table
    assert "| `clusters.radius` | number > 0 | `0.3` |" in table
    assert '(only with `graph = "geometric"` or `"erdos_renyi"`)' in table
    assert "| `[clusters]` | table | required |" in table


def test_keytable_check_and_write(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{keytable.START}\n| old |\n{keytable.END}\nrest\n")
    assert keytable.main(["--check", "--readme", str(readme)]) == 1
    assert "README key table is stale: run" in capsys.readouterr().err
    assert keytable.main(["--write", "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith("\nrest\n") and "| old |" not in text
    assert keytable.main(["--check", "--readme", str(readme)]) == 0
    with pytest.raises(ValueError, match="no <!-- keys:start -->"):
        keytable.replace_block("no markers")


def test_excludes_derive_from_when():
    excludes = scenario_keys.EXCLUDES
    assert set(excludes["clusters.graph"]("ring")) == {"radius", "max_tries", "p", "edges"}
    assert set(excludes["clusters.graph"]("geometric")) == {"neighbors", "p", "edges"}
    assert set(excludes["leaders.graph"]("random")) == {"edges", "graphs"}
    assert excludes["algorithm.name"]("flat") == ("gamma", "beta", "self_term")
    assert excludes["algorithm.name"]("two_time_scale") == ("alpha",)
    assert excludes["clusters.graph"]("nope") == () and excludes["clusters.graph"](3) == ()
    assert set(excludes["clusters.sizes"]([2])) == {"size", "count"}
