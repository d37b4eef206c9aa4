"""Tests of agentsim.delays: a latency in seconds to a delay in iterations."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agentsim import delays as delays_module
from agentsim.delays import delay_iterations


@pytest.mark.parametrize(
    ("latency", "dt", "expected"),
    [
        (10.0, 1.0, 10),
        (0.3, 0.1, 3),
        (0.1 * 3, 0.1, 3),  # 3.0000000000000004 iterations in floating point
        (0.7, 0.1, 7),  # 6.999999999999999 iterations in floating point
        (20.0, 1.0, 20),
        (15.0, 0.5, 30),
        (1.0, 1.0, 1),
        (2.0, 0.2, 10),
    ],
)
def test_exact_multiples_map_exactly(latency, dt, expected):
    assert delay_iterations(latency, dt) == expected


@pytest.mark.parametrize(
    ("latency", "dt", "expected"),
    [(2.5, 1.0, 3), (0.01, 1.0, 1), (1.2, 0.5, 3), (10.001, 1.0, 11), (9.999, 1.0, 10)],
)
def test_non_multiples_round_up(latency, dt, expected):
    assert delay_iterations(latency, dt) == expected


@pytest.mark.parametrize("dt", [1.0, 0.1, 7.0])
def test_zero_latency_is_zero_delay(dt):
    assert delay_iterations(0.0, dt) == 0
    assert delay_iterations(0, dt) == 0


def test_result_is_an_int():
    assert type(delay_iterations(10.0, 1.0)) is int
    assert type(delay_iterations(2.5, 1.0)) is int


@pytest.mark.parametrize("latency", [-1.0, -1e-300, math.nan, math.inf, -math.inf])
def test_invalid_latency_raises(latency):
    with pytest.raises(ValueError, match="latency must be finite and >= 0"):
        delay_iterations(latency, 1.0)


@pytest.mark.parametrize("dt", [0.0, -1.0, math.nan, math.inf])
def test_invalid_dt_raises(dt):
    with pytest.raises(ValueError, match="dt must be finite and > 0"):
        delay_iterations(1.0, dt)


@settings(max_examples=50, deadline=None)
@given(m=st.integers(0, 100_000), dt=st.floats(1e-3, 1e3))
def test_whole_multiples_and_half_steps(m, dt):
    assert delay_iterations(m * dt, dt) == m
    assert delay_iterations(m * dt + dt / 2, dt) == m + 1


@settings(max_examples=50, deadline=None)
@given(m=st.integers(1, 1000), dt=st.sampled_from([0.1, 0.2, 0.3, 0.7, 0.01, 1 / 3]))
def test_sums_of_steps_map_exactly(m, dt):
    latency = 0.0
    for _ in range(m):
        latency += dt
    assert delay_iterations(latency, dt) == m


@pytest.mark.parametrize(
    ("latency", "dt"), [(1e308, 1e-3), (10.0, 5e-324), (1.7976931348623157e308, 5e-324)]
)
def test_a_ratio_beyond_the_float_range_is_the_exact_ceiling(latency, dt):
    from fractions import Fraction

    d = delay_iterations(latency, dt)
    exact = Fraction(latency) / Fraction(dt)
    # The ceiling, or a whole number within the relative EXACT of the ratio (as below the range).
    assert type(d) is int
    assert d == math.ceil(exact) or abs(exact - d) <= Fraction(delays_module.EXACT) * d
    assert d > 2**1024  # past any float


def test_an_exact_multiple_beyond_the_float_range_maps_exactly():
    dt = 2.0**-1074  # 5e-324, the smallest positive float
    assert delay_iterations(2.0**100, dt) == 2**1174
    assert delay_iterations(2.0**100 * (1 + 2**-52), dt) == 2**1174 + 2**1122


def test_iterations_text_is_exact_up_to_15_digits_then_short():
    assert delays_module.iterations_text(10**15 - 1) == "999999999999999"
    assert delays_module.iterations_text(10**15) == "~1.00e+15"
    assert delays_module.iterations_text(987 * 10**600) == "~9.87e+602"
