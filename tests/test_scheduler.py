"""Tests of agentsim.engines.des.scheduler: delays in dt, and the phases of an iteration."""

from __future__ import annotations

import simpy

from agentsim.engines.des.scheduler import Delivery, Scheduler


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
