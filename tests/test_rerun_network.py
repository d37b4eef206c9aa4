"""Tests of agentsim.io.rerun.network: the graph of agents, edges and leader graphs."""

from __future__ import annotations

import numpy as np
from rerun_helpers import read, record, scenario


def test_the_graph_has_every_agent_every_edge_and_each_leader_graph_when_it_switches(tmp_path):
    scn = scenario(tmp_path)
    result = record(tmp_path / "g.rrd", scn)
    net = result.model.network
    data = read(tmp_path / "g.rrd")
    nodes = data["/network/clusters"]["static"]
    assert nodes["GraphNodes:node_ids"] == [str(i) for i in range(net.n_agents)]
    positions = np.array(nodes["GraphNodes:positions"])
    assert len({tuple(p) for p in positions}) == net.n_agents  # stable and distinct
    edges = {frozenset((e["first"], e["second"])) for e in nodes["GraphEdges:edges"]}
    assert edges == {frozenset((str(i), str(j))) for i, j in net.follower_edges()}
    it, _, colours = data["/network/clusters"]["rows"]["GraphNodes:colors"]
    np.testing.assert_array_equal(it, np.arange(31))
    assert all(len(c) == net.n_agents for c in colours)
    assert colours[0] != colours[-1]  # the colours follow the states
    it, _, logged = data["/network/leaders"]["rows"]["GraphEdges:edges"]
    np.testing.assert_array_equal(it, [0, 7, 14, 21, 28])  # period 7: path, complete, ...
    leaders = net.leaders
    for k, row in zip(it, logged, strict=True):
        graph = net.schedule.graphs[net.schedule.at[k]]
        want = {frozenset((str(leaders[a]), str(leaders[b]))) for a, b in graph.edges()}
        assert {frozenset((e["first"], e["second"])) for e in row} == want
    assert data["/network/leaders"]["static"]["GraphNodes:node_ids"] == [str(i) for i in leaders]
