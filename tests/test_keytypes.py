"""Tests of agentsim.config.keytypes: the scalar key types and their messages."""

from __future__ import annotations

import math

import pytest
from conftest import CTX, problem

from agentsim.config.keytypes import Bool, Choice, Integer, Number, Pairs, Text

DT = Number(lo=0, lo_open=True, unit="seconds per iteration")


def test_number_good_values_are_floats():
    assert DT.parse(CTX, "time.dt", 2) == 2.0 and type(DT.parse(CTX, "time.dt", 2)) is float
    assert Number(lo=0).parse(CTX, "k", 0) == 0.0  # closed bound
    assert Number(lo=0, hi=1).parse(CTX, "k", 1) == 1.0


@pytest.mark.parametrize(
    ("type_", "value", "message"),
    [
        (DT, 0, "must be > 0 (seconds per iteration)"),
        (DT, True, "must be a finite number > 0 (seconds per iteration), not a boolean"),
        (DT, "1", "must be a finite number > 0 (seconds per iteration), not a string"),
        (DT, math.nan, "must be a finite number > 0 (seconds per iteration)"),
        (DT, 10**400, "must be a finite number > 0 (seconds per iteration)"),
        (Number(lo=0, hi=1, lo_open=True), 0, "must be in (0, 1]"),
        (Number(lo=0, hi=1, hi_open=True), 1, "must be in [0, 1)"),
        (Number(hi=2.5), 3, "must be <= 2.5"),
        (Number(), "x", "must be a finite number, not a string"),
    ],
)
def test_number_bad_values(type_, value, message):
    error = problem(type_, value, "time.dt")
    assert (error.key, error.problem) == ("time.dt", message)


@pytest.mark.parametrize(
    ("type_", "value", "message"),
    [
        (Integer(lo=1), 0, "must be an integer >= 1"),
        (Integer(lo=1), 2.0, "must be an integer >= 1, not a float"),
        (Integer(lo=1), math.inf, "must be an integer >= 1, not a non-finite float"),
        (Integer(lo=1), True, "must be an integer >= 1, not a boolean"),
        (Integer(lo=0), 2**63, "must be an integer >= 0; TOML integers are 64-bit"),
        (Integer(lo=1, hi=100), 101, "must be an integer in 1..100"),
        (Integer(lo=2, even=True), 3, "must be an integer >= 2 and even"),
        (Integer(lo=1, unit="iterations"), 0, "must be an integer >= 1 (iterations)"),
        (Integer(), "3", "must be an integer, not a string"),
    ],
)
def test_integer_bad_values(type_, value, message):
    assert problem(type_, value).problem == message


def test_integer_good_values():
    assert Integer(lo=2, even=True).parse(CTX, "k", 4) == 4
    assert Integer(lo=1, hi=100).parse(CTX, "k", 100) == 100


def test_bool_text_choice():
    assert Bool().parse(CTX, "k", False) is False
    assert problem(Bool(), 1).problem == "must be true or false"
    assert Text().parse(CTX, "k", "") == ""
    assert problem(Text(), 3).problem == "must be a string, not an integer"
    assert problem(Text(nonempty=True), "  ").problem == "is required: a non-empty string"
    choice = Choice(("delayed", "fresh"))
    assert choice.parse(CTX, "k", "fresh") == "fresh"
    assert problem(choice, "fresch").problem == (
        'must be one of "delayed", "fresh" (did you mean "fresh"?)'
    )
    assert problem(choice, 1).problem == 'must be one of "delayed", "fresh"'


def test_pairs():
    assert Pairs("cluster").parse(CTX, "e", [[0, 1], [2, 1]]) == ((0, 1), (2, 1))
    assert problem(Pairs("cluster"), "0-1", "e").problem == (
        "must be a list of [i, j] pairs of cluster indices"
    )
    error = problem(Pairs("cluster"), [[0, 1], [1, 1]], "e")
    assert (error.key, error.problem) == ("e[1]", "is a self-loop; i and j must differ")
    assert problem(Pairs("cluster"), [[0, 1.0]], "e").problem == "must be a pair [i, j] of integers"
