"""Tests of agentsim.config.graphs: the registry of follower and leader graph kinds."""

from __future__ import annotations

import inspect

import pytest

from agentsim.config import graphs, scenario_keys
from agentsim.config.keytypes import Integer
from agentsim.config.schema import (
    Key,
)
from agentsim.network import topology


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
