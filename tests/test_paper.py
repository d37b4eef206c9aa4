"""Tests of agentsim.reproduce.paper: the rules of the paper's claims on synthetic outcomes."""

from __future__ import annotations

import pytest
from reproduce_helpers import row

from agentsim.batch.sweep import Row
from agentsim.reproduce.claims import (
    INDISTINCT,
    Check,
    Claim,
)
from agentsim.reproduce.paper import CLAIM_1A, CLAIM_1B, CLAIM_1C, CLAIM_2, CLAIMS


def _check(claim: Claim, starts: str) -> Check:
    (check,) = [c for c in claim.checks if c.text.startswith(starts)]
    return check


def test_every_claim_has_an_id_a_title_and_checks():
    assert [c.id for c in CLAIMS] == ["1a", "1b", "1c", "2"]
    assert all(c.checks and c.sweeps and c.tables for c in CLAIMS)


@pytest.mark.parametrize(
    ("intra", "leaders", "holds"),
    [(10, 40, True), (20, 40, True), (21, 40, False), (39, 40, False), (None, 40, False)],
)
def test_1b_much_sooner_is_at_most_half_the_leaders_time(intra, leaders, holds):
    check = _check(CLAIM_1B, "clusters much sooner")
    assert check.holds([row({}, intra=intra, leaders=leaders, network=50)]) is holds


@pytest.mark.parametrize(
    ("intra", "holds"), [(3.5, True), (7, True), (14, True), (3, False), (15, False)]
)
def test_1b_around_7_s_is_within_a_factor_of_2(intra, holds):
    check = _check(CLAIM_1B, "clusters around 7 s")
    assert check.text == "clusters around 7 s: intra in [3.5, 14] s"
    assert check.holds([row({}, intra=intra, leaders=50, network=50)]) is holds


def test_1a_needs_no_consensus_and_a_sustained_oscillation():
    no, sustained = CLAIM_1A.checks
    stuck = row({}, intra=None, leaders=None, network=None, verdict="no consensus",
                oscillation="sustained")  # fmt: skip
    agreed = row({}, intra=5, leaders=5, network=5, oscillation="damped")
    assert no.holds([stuck]) and sustained.holds([stuck])
    assert not no.holds([agreed]) and not sustained.holds([agreed])


def _sweep_rows(times_by_tau_a: dict[int, tuple]) -> list[Row]:
    return [
        row({"clusters.latency": a}, intra=i, leaders=ld, network=n)
        for a, (i, ld, n) in times_by_tau_a.items()
    ]


def test_2_rules_pass_on_the_papers_picture_and_fail_on_the_opposite():
    paper = _sweep_rows({0: (100, 400, 401), 2: (150, 400, 402), 15: (380, 400, 410)})
    opposite = _sweep_rows({0: (390, 400, 420), 2: (380, 400, 410), 15: (100, 400, 401)})
    held = [bool(c.holds(paper)) for c in CLAIM_2.checks]
    failed = [bool(c.holds(opposite)) for c in CLAIM_2.checks]
    assert held == [True] * 5 and failed == [False] * 5
    told_apart = _sweep_rows({0: (100, 400, 401), 2: (150, 400, 402), 15: (355, 400, 410)})
    assert INDISTINCT > 355 / 400 and not _check(CLAIM_2, "tau_a = 15").holds(told_apart)


def _tau_rows(iterations: list[int | None]) -> list[Row]:
    return [
        row({"leaders.latency": 2 * k}, intra=t, leaders=t, network=t)
        for k, t in enumerate(iterations)
    ]


def test_1c_linear_and_monotone_rules():
    rises, linear, monotone = CLAIM_1C.checks
    line = _tau_rows([50, 60, 70, 80, 90])
    flat = _tau_rows([54] * 5)
    bumpy = _tau_rows([50, 90, 40, 100, 60])
    assert rises.pooled and linear.pooled and not monotone.pooled
    assert rises.holds(line) and linear.holds(line) and monotone.holds(line)
    assert not rises.holds(flat) and not linear.holds(flat) and not monotone.holds(flat)
    assert not linear.holds(bumpy) and not monotone.holds(bumpy)
    assert not monotone.holds(_tau_rows([50, 60, None, 80, 90]))
