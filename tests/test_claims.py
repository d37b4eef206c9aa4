"""Tests of agentsim.reproduce.claims: a claim's checks evaluated per seed and pooled."""

from __future__ import annotations

from reproduce_helpers import row

from agentsim.reproduce.claims import (
    Check,
    evaluate,
)


def test_evaluate_words_per_seed_and_pooled():
    always = Check("always", lambda g: True)
    first_seed = Check("seed 0 only", lambda g: g[0].replicate == 0)
    pooled = Check("pooled", lambda g: len(g) == 3, pooled=True)
    rows = [row({}, s, intra=1, leaders=1, network=1) for s in range(3)]
    assert evaluate([always, pooled], rows) == (["yes (3/3 seeds)", "yes"], "reproduces")
    assert evaluate([first_seed], rows) == (["partly (1/3 seeds)"], "partly reproduces")
    never = Check("never", lambda g: False)
    assert evaluate([never], rows) == (["no (0/3 seeds)"], "does not reproduce")
    assert evaluate([always, never], rows)[1] == "partly reproduces"
