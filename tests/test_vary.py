"""The --vary KEY=SPEC syntax: lists, ranges, and their product."""

from __future__ import annotations

import pytest

from agentsim.config.vary import MAX_VALUES, parse_spec, parse_vary, product
from agentsim.errors import ScenarioError


def values(spec: str) -> list:
    return [v for v, _ in parse_spec(spec)]


def test_lists_of_toml_values_and_words():
    assert values("0,2,15") == [0, 2, 15]
    assert values(" 0.5 , 1e-3 ") == [0.5, 1e-3]
    assert values("delayed,fresh") == ["delayed", "fresh"]
    assert values('"a,b",c') == ["a,b", "c"]
    assert values("true,false") == [True, False]
    assert values("[0, 2, 15],[15, 2, 0]") == [[0, 2, 15], [15, 2, 0]]
    assert values("7") == [7]


def test_texts_are_the_override_values():
    assert [t for _, t in parse_spec("delayed, [0,2]")] == ["delayed", "[0,2]"]


def test_integer_ranges_include_stop():
    assert values("0:20:2") == list(range(0, 21, 2))
    assert values("0:3") == [0, 1, 2, 3]
    assert values("0:7:3") == [0, 3, 6]
    assert values("10:0:-5") == [10, 5, 0]
    assert values("-4:4:4") == [-4, 0, 4]
    assert all(type(v) is int for v in values("0:20:2"))


def test_float_ranges_are_rounded_and_include_stop():
    assert values("0:1:0.1") == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert values("0:0.3:0.1") == [0.0, 0.1, 0.2, 0.3]
    assert values("1.5:2.5") == [1.5, 2.5]
    assert [t for _, t in parse_spec("0:0.2:0.1")] == ["0.0", "0.1", "0.2"]


@pytest.mark.parametrize(
    ("spec", "fragment"),
    [
        ("", "needs values"),
        ("0:x", "START:STOP"),
        ("0:1:2:3", "START:STOP"),
        ("0:10:0", "non-zero"),
        ("0:10:-1", "lead from 0 to 10"),
        ("0:inf", "finite"),
        ("true:3", "START:STOP"),
        ("1,,2", "empty item"),
        (f"0:{MAX_VALUES}", f"more than {MAX_VALUES}"),
    ],
)
def test_bad_specs(spec, fragment):
    with pytest.raises(ScenarioError, match=fragment) as info:
        parse_spec(spec, "--vary", "leaders.latency")
    assert info.value.source == "--vary" and info.value.key == "leaders.latency"


def test_parse_vary():
    v = parse_vary("clusters.latency = 0,2,15")
    assert (v.key, v.values, v.texts, v.numeric) == (
        "clusters.latency",
        (0, 2, 15),
        ("0", "2", "15"),
        True,
    )
    assert not parse_vary("algorithm.self_term=delayed,fresh").numeric
    assert not parse_vary("allow_assumption_violations=true,false").numeric
    for bad in ("leaders.latency", "=1,2"):
        with pytest.raises(ScenarioError, match="KEY=SPEC"):
            parse_vary(bad)


def test_product_order_and_overrides():
    combos = product([parse_vary("a.x=1,2"), parse_vary("b.y=p,q,r")])
    assert [v for v, _ in combos] == [
        (1, "p"),
        (1, "q"),
        (1, "r"),
        (2, "p"),
        (2, "q"),
        (2, "r"),
    ]
    assert combos[4][1] == ("a.x=2", "b.y=q")
    assert product([]) == [((), ())]


def test_product_rejects_a_key_varied_twice():
    with pytest.raises(ScenarioError, match="varied twice"):
        product([parse_vary("a.x=1"), parse_vary("a.x=2")])


@pytest.mark.parametrize("spec", ["[1, 2", '"abc', "1.2.3", "{a=}", "1,2.3.4", "0:1.2.3"])
def test_an_item_meant_as_toml_must_be_valid_toml(spec):
    with pytest.raises(ScenarioError, match="is not valid TOML") as info:
        parse_vary(f"time.dt={spec}")
    assert info.value.key == "time.dt" and info.value.source == "--vary"


def test_bare_words_stay_strings():
    assert parse_vary("algorithm.self_term=delayed,fresh").values == ("delayed", "fresh")


def test_float_ranges_are_exact_decimals_of_the_numbers_as_written():
    assert values("0.1234567890123:0.2:0.05") == [0.1234567890123, 0.1734567890123]
    assert values("0:0.3:0.1")[-1] == 0.3
    assert values("1:0:-0.25") == [1.0, 0.75, 0.5, 0.25, 0.0]


def test_a_range_remembers_its_spec_and_a_list_does_not():
    assert parse_vary("clusters.count=2:4:0.5").range == "2:4:0.5"
    assert parse_vary("clusters.count=2,3").range == ""
    assert parse_vary("clusters.count=2.0:4.0").values == (2.0, 3.0, 4.0)


@pytest.mark.parametrize("spec", ["-1.7e308:1.7e308:1e300", "0:1.7e308:5e-324", "0:1e300"])
def test_huge_ranges_are_refused_without_overflow(spec):
    with pytest.raises(ScenarioError, match=f"more than {MAX_VALUES}") as info:
        parse_spec(spec)
    assert len(str(info.value)) < 200


def test_channel_keys_vary():
    from agentsim.config.scenario import parse_scenario

    base = {"name": "v", "clusters": {"count": 2, "size": 3}}
    loss = parse_vary("leaders.loss=0,0.1,0.3")
    assert loss.values == (0, 0.1, 0.3)
    losses = [parse_scenario(base, overrides=o).leaders.medium.loss for _, o in product([loss])]
    assert [x if x is None else x.p for x in losses] == [None, 0.1, 0.3]
    tables = parse_vary(
        'leaders.latency={dist="uniform",low=5,high=15},{dist="uniform",low=0,high=20}'
    )
    assert [v["high"] for v in tables.values] == [15, 20]
    nominal = [parse_scenario(base, overrides=o).leaders.latency for _, o in product([tables])]
    assert nominal == [10.0, 10.0]
    history = parse_vary("initial.history=initial,zero")
    assert [parse_scenario(base, overrides=o).initial.history for _, o in product([history])] == [
        "initial",
        "zero",
    ]
    base["leaders"] = {"latency": {"dist": "uniform", "low": 0.0, "high": 2.0}}
    high = product([parse_vary("leaders.latency.high=2:6:2")])
    assert [parse_scenario(base, overrides=o).leaders.latency for _, o in high] == [1.0, 2.0, 3.0]


def test_a_sweep_table_may_vary_a_key_inside_a_table():
    from agentsim.config.scenario import parse_scenario

    data = {
        "name": "v",
        "clusters": {"count": 2, "size": 3},
        "leaders": {"latency": {"dist": "uniform", "low": 0.0, "high": 2.0}},
        "sweep": {"vary": ["leaders.latency.high=2:6:2", "leaders.quantize=0,0.1"]},
    }
    assert parse_scenario(data).sweep.vary == (
        "leaders.latency.high=2:6:2",
        "leaders.quantize=0,0.1",
    )
    data["sweep"]["vary"] = ["leaders.graph.high=2"]
    with pytest.raises(ScenarioError, match=r"leaders\.graph is not a table"):
        parse_scenario(data)
