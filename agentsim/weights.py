"""Consensus weight rules and the checks of the paper's Assumptions 1 and 2.

A weight matrix here is dense, square and indexed by the graph's nodes in
sorted order: ``W_a`` for one cluster's followers, ``V`` for the leaders.
Matrices are small (one cluster, or the leaders), so dense is simplest.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from agentsim.errors import NetworkError

__all__ = ["RULES", "metropolis_weights", "paper_weights", "weight_matrix", "weight_problems"]

RULES = ("metropolis", "paper")

#: Sums and symmetry are compared to this absolute tolerance.
TOLERANCE = 1e-12


def metropolis_weights(g: nx.Graph) -> np.ndarray:
    """Metropolis weights: ``w_ij = 1 / (1 + max(deg i, deg j))`` on edges.

    The diagonal takes the rest, ``w_ii = 1 - sum_j w_ij``.  Symmetric and
    doubly stochastic with a positive diagonal on every undirected graph.

    >>> metropolis_weights(nx.path_graph(3)).round(3).tolist()
    [[0.667, 0.333, 0.0], [0.333, 0.333, 0.333], [0.0, 0.333, 0.667]]
    """
    nodes = sorted(g.nodes())
    index = {v: i for i, v in enumerate(nodes)}
    deg = dict(g.degree())
    m = np.zeros((len(nodes), len(nodes)))
    for u, v in g.edges():
        w = 1.0 / (1 + max(deg[u], deg[v]))
        m[index[u], index[v]] = m[index[v], index[u]] = w
    m[np.diag_indices_from(m)] = 1.0 - m.sum(axis=1)
    return m


def paper_weights(g: nx.Graph) -> np.ndarray:
    """The rule of the paper's Section IV-A: ``w_ij = 1 / (|N_i| + 1)`` for ``j`` in ``N_i + {i}``.

    Row stochastic always, but doubly stochastic only on regular graphs: on
    any other graph it violates Assumption 1.

    >>> paper_weights(nx.path_graph(3)).round(3).tolist()
    [[0.5, 0.5, 0.0], [0.333, 0.333, 0.333], [0.0, 0.5, 0.5]]
    """
    nodes = sorted(g.nodes())
    index = {v: i for i, v in enumerate(nodes)}
    m = np.zeros((len(nodes), len(nodes)))
    for v in nodes:
        w = 1.0 / (g.degree(v) + 1)
        m[index[v], index[v]] = w
        for u in g.neighbors(v):
            m[index[v], index[u]] = w
    return m


def weight_matrix(g: nx.Graph, rule: str) -> np.ndarray:
    """The weight matrix of ``g`` under ``rule`` (``"metropolis"`` or ``"paper"``)."""
    if rule == "metropolis":
        return metropolis_weights(g)
    if rule == "paper":
        return paper_weights(g)
    raise NetworkError(f"unknown weight rule {rule!r}; valid: {', '.join(RULES)}")


def weight_problems(m: np.ndarray) -> list[str]:
    """What keeps ``m`` from being symmetric, doubly stochastic with a positive diagonal.

    Returns an empty list for a valid matrix, otherwise one short phrase per
    problem, with the worst offending value.

    >>> for problem in weight_problems(paper_weights(nx.path_graph(3))):
    ...     print(problem)
    is not symmetric (|w_ij - w_ji| up to 0.1667)
    has column sums that differ from 1 by up to 0.333
    """
    problems = []
    if m.size == 0:
        return problems
    if (m < -TOLERANCE).any():
        problems.append(f"has a negative weight {m.min():.4g}")
    asym = np.abs(m - m.T).max()
    if asym > TOLERANCE:
        problems.append(f"is not symmetric (|w_ij - w_ji| up to {asym:.4g})")
    for axis, what in ((1, "row"), (0, "column")):
        off = np.abs(m.sum(axis=axis) - 1.0).max()
        if off > TOLERANCE:
            problems.append(f"has {what} sums that differ from 1 by up to {off:.3g}")
    diag = np.diag(m)
    if (diag <= 0).any():
        problems.append(f"has a diagonal entry {diag.min():.4g}, not positive")
    return problems
