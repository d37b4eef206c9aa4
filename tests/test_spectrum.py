"""agentsim.analysis.spectrum: the second singular value, by hand and dense against sparse."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from agentsim.analysis import spectrum as S
from agentsim.network.weights import edge_weights, metropolis_weights, paper_weights

GOLDEN = (1 + math.sqrt(5)) / 6  # sigma_2 of the Metropolis ring of 5: 1/3 + 2/3 cos(72 deg)


@pytest.mark.parametrize(
    ("matrix", "expected"),
    [
        (metropolis_weights(nx.path_graph(3)), 2 / 3),  # eigenvalues 1, 2/3, 0
        (metropolis_weights(nx.complete_graph(4)), 0.0),  # J / 4
        (metropolis_weights(nx.cycle_graph(6)), 2 / 3),  # 1/3 + 2/3 cos(2 pi k / 6)
        (metropolis_weights(nx.cycle_graph(5)), GOLDEN),
        (metropolis_weights(nx.cycle_graph(4)), 1 / 3),  # 1, 1/3, 1/3, -1/3
        (paper_weights(nx.cycle_graph(4)), 1 / 3),  # regular: the same matrix
        (metropolis_weights(nx.star_graph(3)), 3 / 4),  # leaves' differences: 3/4
        (metropolis_weights(nx.path_graph(2)), 0.0),
        (np.ones((1, 1)), 0.0),
        (np.zeros((0, 0)), 0.0),
    ],
)
def test_second_singular_value_by_hand(matrix, expected):
    assert S.second_singular_value(matrix) == pytest.approx(expected, abs=1e-12)


def test_second_singular_value_takes_the_largest_magnitude_not_the_second_eigenvalue():
    # Eigenvalues 1 and -0.8: the proof needs |-0.8|, the norm of V on the complement of 1,
    # not "the second largest eigenvalue" (-0.8) the paper's text names.
    assert S.second_singular_value(np.array([[0.1, 0.9], [0.9, 0.1]])) == pytest.approx(0.8)


# ---- at scale: the sparse path of second_singular_value and analyse ----------------------

#: Agreement of the sparse path with the dense SVD (both are exact to ~1e-15 here).
AGREE = 1e-9


def _graph(kind: str, n: int, seed: int) -> nx.Graph:
    if kind == "ring":
        return nx.cycle_graph(n)
    if kind == "path":
        return nx.path_graph(n)
    if kind == "star":
        return nx.star_graph(n - 1)
    if kind == "geometric":
        return nx.random_geometric_graph(n, 0.3, seed=seed)
    return nx.gnp_random_graph(n, 0.3, seed=seed)  # disconnected for some seeds: fine


@settings(max_examples=60, deadline=None)
@given(
    kind=st.sampled_from(["ring", "path", "star", "geometric", "gnp"]),
    n=st.integers(2, 40),
    seed=st.integers(0, 2**16),
    rule=st.sampled_from([metropolis_weights, paper_weights]),  # paper: not symmetric
    band=st.sampled_from([-1, 8]),  # -1: never the banded solver, always ARPACK
)
def test_sparse_second_singular_value_agrees_with_the_dense_svd(kind, n, seed, rule, band):
    w = rule(_graph(kind, n, seed))
    dense = S.second_singular_value(w)
    old, S.BAND_LIMIT = S.BAND_LIMIT, band
    try:
        sparse = S.second_singular_value(w, dense_limit=0)
    finally:
        S.BAND_LIMIT = old
    assert sparse == pytest.approx(dense, abs=AGREE)


@pytest.mark.parametrize("band", [-1, 8])
@pytest.mark.parametrize(
    ("matrix", "expected"),
    [
        (metropolis_weights(nx.cycle_graph(40)), 1 / 3 + 2 / 3 * math.cos(2 * math.pi / 40)),
        (metropolis_weights(nx.complete_bipartite_graph(3, 3)), 0.5),  # |-1/2| beats 1/4
        (metropolis_weights(nx.complete_graph(30)), 0.0),  # J / 30: below the tolerance
        (np.array([[0.1, 0.9], [0.9, 0.1]]), 0.8),  # 2 x 2: too small for ARPACK
        (np.diag([1.0, -0.9, 0.5, 0.2, 0.1]), 0.9),  # the second largest is negative
        (np.diag([-1.0, 0.3, -0.7, 0.2]), 0.7),
    ],
)
def test_sparse_second_singular_value_by_hand(monkeypatch, band, matrix, expected):
    monkeypatch.setattr(S, "BAND_LIMIT", band)
    assert S.second_singular_value(sp.csr_array(matrix), dense_limit=0) == pytest.approx(
        expected, abs=1e-12
    )


def test_sparse_path_is_taken_above_the_limit_and_exact_on_a_large_ring():
    n = S.DENSE_LIMIT + 500
    v = edge_weights(n, np.array([(i, (i + 1) % n) for i in range(n)]), "metropolis")
    # eigenvalues 1/3 + 2/3 cos(2 pi k / n): the gap to 1 is ~1e-5, hard for Lanczos
    assert S.second_singular_value(v) == pytest.approx(
        1 / 3 + 2 / 3 * math.cos(2 * math.pi / n), abs=1e-12
    )


def test_sparse_path_repeats_exactly_run_to_run(monkeypatch):
    monkeypatch.setattr(S, "BAND_LIMIT", -1)  # ARPACK, whose start vector decides the last bits
    g = nx.random_geometric_graph(300, 0.15, seed=1)
    for w in (metropolis_weights(g), paper_weights(g)):
        first = S.second_singular_value(w, dense_limit=0)
        assert all(S.second_singular_value(w, dense_limit=0) == first for _ in range(3))


def test_arpack_failing_falls_back_to_the_dense_svd(monkeypatch):
    def no_convergence(*args, **kwargs):
        raise S.spla.ArpackNoConvergence("no", np.zeros(0), np.zeros((0, 0)))

    monkeypatch.setattr(S, "BAND_LIMIT", -1)
    monkeypatch.setattr(S.spla, "eigsh", no_convergence)
    w = metropolis_weights(nx.cycle_graph(9))
    assert S.second_singular_value(w, dense_limit=0) == S.second_singular_value(w)
