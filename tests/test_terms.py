"""Tests of agentsim.algorithms.terms: message and self terms, merging, sparse row products."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agentsim.algorithms import LinearUpdate, MessageTerm, Rows, SelfTerm
from agentsim.algorithms.terms import sparse


def test_a_link_on_two_channels_is_refused():
    m = sparse([0], [1], [0.5], 2)
    update = LinearUpdate(2, (MessageTerm("a", 0.0, 0, (m,)), MessageTerm("b", 1.0, 1, (m,))), ())
    with pytest.raises(ValueError, match="two channels"):
        update.senders()


def test_a_message_term_with_a_diagonal_is_refused():
    with pytest.raises(ValueError, match="nonzero diagonal"):
        MessageTerm("a", 0.0, 0, (sparse([0], [0], [1.0], 2),))


def test_merged_sums_terms_of_the_same_delay_and_schedule_only():
    at = np.array([0, 1, 0])
    m0, m1 = sparse([0], [1], [0.25], 2), sparse([0], [1], [0.5], 2)
    update = LinearUpdate(
        2,
        (MessageTerm("c", 1.0, 1, (m0, m1), at),),
        (
            SelfTerm(1, (np.array([0.75, 1.0]), np.array([0.5, 1.0])), at),
            SelfTerm(1, (np.array([0.0, 0.0]),)),  # static: not merged with the scheduled one
        ),
    )
    merged = list(update.merged())
    assert [(d, len(ms), a is not None) for d, ms, a in merged] == [(1, 2, True), (1, 1, False)]
    assert merged[0][1][1].toarray().tolist() == [[0.5, 0.5], [0.0, 1.0]]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(2, 12),
    dim=st.integers(1, 3),
    density=st.floats(0.0, 1.0),
    diagonal=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_rows_equals_the_full_product(n, dim, density, diagonal, seed):
    rng = np.random.default_rng(seed)
    used = rng.random(n) < density
    if diagonal:
        matrices = [np.where(used, rng.random(n), 0.0) for _ in range(2)]
        full = [np.diag(m) for m in matrices]
    else:
        dense = [np.where(used[:, None], rng.random((n, n)), 0.0) for _ in range(2)]
        matrices = [sparse(*np.nonzero(d), d[np.nonzero(d)], n) for d in dense]
        full = dense
    at = np.array([1, 0, 1])
    product = Rows(matrices, at)
    src = rng.random((n, dim))
    for k in range(3):
        out = np.ones((n, dim))
        product.add(k, src, out)
        np.testing.assert_allclose(out, 1.0 + full[at[k]] @ src, rtol=0, atol=1e-14)
    assert product.full == (used.sum() * 2 > n)
