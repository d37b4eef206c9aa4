"""The clustered network: who is in which cluster, who leads, who hears whom, with what weight.

Agents are numbered ``0..N-1``; cluster ``a`` holds a contiguous block and its
leader is the block's first agent (MODEL.md, "Network").  The network is
built once per run, checked against the paper's Assumptions 1-3, and then
shared read-only by the engines.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import networkx as nx
import numpy as np
import scipy.sparse as sp

from agentsim.errors import AssumptionError, AssumptionWarning
from agentsim.topology import LeaderSchedule, follower_graph, leader_schedule
from agentsim.weights import weight_matrix, weight_problems

__all__ = ["Network", "build_network", "check_assumptions"]


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Network:
    """A clustered network with its consensus weights.

    Attributes
    ----------
    sizes : tuple of int
        Agents per cluster, leader included.
    follower_graphs : tuple of networkx.Graph
        ``G_a`` on local follower indices ``0..n_a-1`` (follower ``i`` of
        cluster ``a`` is agent ``leaders[a] + 1 + i``).
    follower_weights : tuple of numpy.ndarray
        ``W_a``, shape ``(n_a, n_a)``, indexed like ``follower_graphs``.
    schedule : LeaderSchedule
        ``G_C(k)`` for every iteration.
    leader_weights : numpy.ndarray, shape (P, r, r)
        ``V`` for each of the schedule's distinct graphs.
    """

    sizes: tuple[int, ...]
    follower_graphs: tuple[nx.Graph, ...]
    follower_weights: tuple[np.ndarray, ...]
    schedule: LeaderSchedule
    leader_weights: np.ndarray

    @property
    def n_agents(self) -> int:
        return sum(self.sizes)

    @property
    def n_clusters(self) -> int:
        return len(self.sizes)

    @cached_property
    def leaders(self) -> np.ndarray:
        """Agent id of each cluster's leader, shape ``(r,)`` (read-only)."""
        return _frozen(np.concatenate([[0], np.cumsum(self.sizes)[:-1]]).astype(int))

    @cached_property
    def cluster(self) -> np.ndarray:
        """Cluster index of every agent, shape ``(N,)`` (read-only)."""
        return _frozen(np.repeat(np.arange(self.n_clusters), self.sizes))

    def followers(self, a: int) -> np.ndarray:
        """Agent ids of the followers of cluster ``a``, in local index order."""
        start = int(self.leaders[a])
        return np.arange(start + 1, start + self.sizes[a])

    def follower_edges(self) -> list[tuple[int, int]]:
        """Every edge of every ``G_a``, as agent-id pairs."""
        out = []
        for a, g in enumerate(self.follower_graphs):
            ids = self.followers(a)
            out.extend((int(ids[i]), int(ids[j])) for i, j in g.edges())
        return out

    def weight_matrix(self) -> sp.csr_array:
        """The ``(N, N)`` follower weights: ``W_a`` blocks, leader rows and columns zero."""
        rows, cols, vals = [], [], []
        for a, m in enumerate(self.follower_weights):
            ids = self.followers(a)
            i, j = np.nonzero(m)
            rows.append(ids[i])
            cols.append(ids[j])
            vals.append(m[i, j])
        n = self.n_agents
        if not rows:
            return sp.csr_array((n, n))
        return sp.csr_array(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
        )


def build_network(
    sizes: Sequence[int],
    follower_kind: str,
    follower_params: dict,
    follower_rule: str,
    leader_kind: str,
    leader_params: dict,
    leader_rule: str,
    iterations: int,
    rng: np.random.Generator,
) -> Network:
    """Draw the graphs and compute the weights of a clustered network.

    Follower graphs are drawn cluster by cluster, then the leader graphs, all
    from ``rng``.  ``follower_params`` and ``leader_params`` are passed to
    :func:`~agentsim.topology.follower_graph` and
    :func:`~agentsim.topology.leader_schedule`; ``follower_params["edges"]``,
    if present, holds one edge list per cluster.
    """
    graphs, blocks = [], []
    for a, size in enumerate(sizes):
        params = dict(follower_params)
        if "edges" in params:
            params["edges"] = params["edges"][a]
        g = follower_graph(follower_kind, size - 1, rng, **params)
        graphs.append(g)
        blocks.append(weight_matrix(g, follower_rule))
    schedule = leader_schedule(leader_kind, len(sizes), iterations, rng, **leader_params)
    v = np.stack([weight_matrix(g, leader_rule) for g in schedule.graphs])
    return Network(tuple(sizes), tuple(graphs), tuple(blocks), schedule, v)


def assumption_problems(network: Network, follower_rule: str, leader_rule: str) -> list[str]:
    """Every violation of Assumptions 1-3, one message each (empty when none)."""
    problems = []
    for a, (g, m) in enumerate(zip(network.follower_graphs, network.follower_weights, strict=True)):
        where = f"cluster {a} (weights = {follower_rule!r})"
        if g.number_of_nodes() >= 2 and not nx.is_connected(g):
            problems.append(f"Assumption 1: {where}: follower graph is not connected")
        problems.extend(f"Assumption 1: {where}: W_a {p}" for p in weight_problems(m))
    sched = network.schedule
    for p, (g, m) in enumerate(zip(sched.graphs, network.leader_weights, strict=True)):
        its = sched.iterations_of(p)
        if its.size == 0:
            continue
        where = f"leader graph {sched.labels[p]}, first used at iteration {int(its[0])}"
        if not nx.is_connected(g):
            problems.append(f"Assumption 3: {where}: not connected")
        problems.extend(
            f"Assumption 2: {where} (weights = {leader_rule!r}): V {q}" for q in weight_problems(m)
        )
    return problems


def check_assumptions(
    network: Network,
    follower_rule: str,
    leader_rule: str,
    allow: bool = False,
    source: str = "<scenario>",
) -> list[str]:
    """Raise :class:`AssumptionError` on any violation, or warn when ``allow`` is set.

    Messages start with ``source``, the scenario the network came from.
    Returns the list of violations (empty when the network satisfies all three).
    """
    problems = [f"{source}: {p}" for p in assumption_problems(network, follower_rule, leader_rule)]
    if problems and not allow:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        hint = " (metropolis weights are valid on any graph)" if "weights =" in problems[0] else ""
        raise AssumptionError(
            f"{problems[0]}{more}{hint}; set allow_assumption_violations = true to simulate anyway"
        )
    for p in problems:
        warnings.warn(p, AssumptionWarning, stacklevel=2)
    return problems
