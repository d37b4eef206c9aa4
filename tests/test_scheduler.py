"""Tests of agentsim.engines.des.scheduler: latency to delay, and the send/deliver/update phases."""

from __future__ import annotations

import math

import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from agentsim import delays as delays_module
from agentsim.delays import delay_iterations
from agentsim.engines.des.scheduler import Delivery, Scheduler

# delay_iterations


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


def test_scheduler_delay_and_seconds_use_dt():
    env = simpy.Environment()
    s = Scheduler(env, 0.5, 3)
    assert s.delay(1.0) == 2
    assert s.delay(1.2) == 3
    assert s.seconds(4) == 2.0
    assert s.dt == 0.5
    assert s.iterations == 3


# phases


def run_phases(iterations: int, agents: int = 2, late_delay: int | None = None):
    """Run a scheduler with toy agents that log every phase as (env.now, what, k)."""
    env = simpy.Environment()
    log: list[tuple[float, str, int]] = []
    sched = Scheduler(
        env,
        1.0,
        iterations,
        update=lambda k: log.append((env.now, "update", k)),
        observe=lambda k: log.append((env.now, "observe", k)),
    )

    def agent(name: int):
        while True:
            k = yield sched.sending
            log.append((env.now, f"send {name}", k))
            Delivery(
                env, 0, lambda _event, k=k, name=name: log.append((env.now, f"deliver {name}", k))
            )
            if late_delay is not None:
                Delivery(env, late_delay, lambda _event, k=k: log.append((env.now, "late", k)))

    for a in range(agents):
        env.process(agent(a))
    env.run()
    return log


def test_phases_in_order_within_each_iteration():
    log = run_phases(3)
    expected = []
    for k in range(3):
        expected += [
            (k, "send 0", k),
            (k, "send 1", k),
            (k, "deliver 0", k),
            (k, "deliver 1", k),
            (k, "update", k),
            (k, "observe", k + 1),
        ]
    assert log == expected


def test_clock_counts_iterations():
    log = run_phases(5, agents=1)
    assert all(type(now) is int for now, _, _ in log)
    assert [now for now, what, _ in log if what == "send 0"] == [0, 1, 2, 3, 4]
    assert [k for _, what, k in log if what == "send 0"] == [0, 1, 2, 3, 4]


def test_observe_is_called_for_one_to_iterations_after_the_updates():
    log = run_phases(4)
    observed = [(now, k) for now, what, k in log if what == "observe"]
    assert observed == [(0, 1), (1, 2), (2, 3), (3, 4)]
    for i, (_, what, k) in enumerate(log):
        if what == "observe":
            assert log[i - 1][1:] == ("update", k - 1)


def test_later_delivery_is_processed_before_the_sends_of_its_iteration():
    log = run_phases(3, agents=1, late_delay=1)
    # the late delivery of iteration k's message happens at k + 1 before anything else there
    assert log[:9] == [
        (0, "send 0", 0),
        (0, "deliver 0", 0),
        (0, "update", 0),
        (0, "observe", 1),
        (1, "late", 0),
        (1, "send 0", 1),
        (1, "deliver 0", 1),
        (1, "update", 1),
        (1, "observe", 2),
    ]


def test_agents_started_before_first_phase_are_all_served():
    env = simpy.Environment()
    sched = Scheduler(env, 1.0, 2)
    seen: list[tuple[int, int]] = []

    def agent(name):
        while True:
            k = yield sched.sending
            seen.append((name, k))

    for a in range(5):
        env.process(agent(a))
    env.run()
    assert sorted(seen) == [(a, k) for a in range(5) for k in range(2)]


def test_zero_iterations_run_nothing():
    log = run_phases(0)
    assert log == []


def test_scheduler_without_observer_runs():
    env = simpy.Environment()
    sched = Scheduler(env, 1.0, 3)
    env.run()
    assert sched.process.processed
    assert env.now == 2  # the last iteration, 2, happens at t = 2


def test_delivery_is_triggered_on_creation_and_processed_later():
    env = simpy.Environment()
    calls = []
    event = Delivery(env, 3, lambda e: calls.append((env.now, e)))
    assert event.triggered
    assert event.ok
    assert event.value is None
    assert not event.processed
    env.run()
    assert calls == [(3, event)]
    assert event.processed


def test_delivery_is_urgent_against_a_normal_event_scheduled_earlier():
    env = simpy.Environment()
    order = []
    env.timeout(2).callbacks.append(lambda _e: order.append("timeout"))
    Delivery(env, 2, lambda _e: order.append("delivery"))
    env.run()
    assert order == ["delivery", "timeout"]


# Delays whose ratio overflows the float range (issue 9)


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
