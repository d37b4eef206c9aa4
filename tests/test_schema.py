"""Tests of agentsim.config.schema: composite types, tables, rules and rendering."""

from __future__ import annotations

import json
import tomllib

import pytest
from conftest import CTX, problem

from agentsim.config.keytypes import Bool, Choice, Integer, Number, Pairs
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
from agentsim.errors import MISSING

DT = Number(lo=0, lo_open=True, unit="seconds per iteration")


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


def test_converted_parses_into_an_object_and_renders_back():
    from agentsim.config.schema import Converted, inner_table

    pair = Converted(ListOf(Integer()), lambda t: complex(*t), lambda z: [int(z.real), int(z.imag)])
    assert pair.parse(CTX, "k", [1, 2]) == 1 + 2j and pair.render(3 + 4j) == [3, 4]
    assert (
        pair.what() == "a non-empty list of integers" and pair.describe() == pair.inner.describe()
    )
    per = PerCluster(Converted(Number(lo=0), lambda x: -x, lambda x: -x))
    assert per.default_of(CTX, "k", 2.0, {"count": 2}) == (-2.0, -2.0)  # defaults are made too
    assert inner_table(PerCluster(LATENCY)) is LATENCY.types[1]
    assert inner_table(ArrayOf(FAULT)) is FAULT and inner_table(Number()) is None
