"""Tests of agentsim.engines.des.channels: inbox layout, delivery timing, counters and freshness."""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from agentsim.engines.des.channels import NEVER, Channel, Inboxes, Message
from agentsim.engines.des.scheduler import Delivery

INITIAL = np.array([[0.0, 0.5], [10.0, 11.0], [20.0, 21.0], [30.0, 31.0]])
SENDERS = [[1, 2], [0], [], [0, 1, 2]]


@pytest.fixture
def inboxes() -> Inboxes:
    return Inboxes(SENDERS, INITIAL)


def msg(sender: int, sent: int, *state: float) -> Message:
    return Message(sender, sent, np.array(state, dtype=float))


def count_deliveries(env: simpy.Environment) -> list[tuple[float, int]]:
    """Record (now, delay) of every Delivery scheduled on ``env`` from now on."""
    scheduled: list[tuple[float, int]] = []
    schedule = env.schedule

    def counting(event, priority=1, delay=0):
        if isinstance(event, Delivery):
            scheduled.append((env.now, delay))
        schedule(event, priority, delay)

    env.schedule = counting
    return scheduled


# Inboxes


def test_inbox_layout(inboxes):
    assert inboxes.offsets.tolist() == [0, 2, 3, 3, 6]
    assert inboxes.sender.tolist() == [1, 2, 0, 0, 1, 2]
    assert inboxes.state.shape == (6, 2)
    assert inboxes.sent.tolist() == [NEVER] * 6
    assert NEVER == -1


def test_slots(inboxes):
    assert inboxes.slot(0, 1) == 0
    assert inboxes.slot(0, 2) == 1
    assert inboxes.slot(1, 0) == 2
    assert inboxes.slot(3, 0) == 3
    assert inboxes.slot(3, 1) == 4
    assert inboxes.slot(3, 2) == 5


def test_slot_of_a_link_that_does_not_exist_raises(inboxes):
    with pytest.raises(KeyError, match="agent 2 does not listen to agent 0"):
        inboxes.slot(2, 0)
    with pytest.raises(KeyError, match="agent 0 does not listen to agent 3"):
        inboxes.slot(0, 3)


def test_initial_values_stand_in_before_any_delivery(inboxes):
    np.testing.assert_array_equal(inboxes.state_of(0), [[10.0, 11.0], [20.0, 21.0]])
    np.testing.assert_array_equal(inboxes.state_of(1), [[0.0, 0.5]])
    assert inboxes.state_of(2).shape == (0, 2)
    np.testing.assert_array_equal(inboxes.state_of(3), INITIAL[:3])
    assert inboxes.sent_of(3).tolist() == [NEVER] * 3


def test_inboxes_copy_the_initial_values():
    initial = INITIAL.copy()
    inb = Inboxes(SENDERS, initial)
    initial[:] = -1.0
    np.testing.assert_array_equal(inb.state_of(1), [[0.0, 0.5]])


def test_state_of_and_sent_of_are_views_that_reflect_writes(inboxes):
    view = inboxes.state_of(3)
    sent = inboxes.sent_of(3)
    inboxes.state[inboxes.slot(3, 1)] = [7.0, 8.0]
    inboxes.sent[inboxes.slot(3, 1)] = 4
    np.testing.assert_array_equal(view[1], [7.0, 8.0])
    assert sent.tolist() == [NEVER, 4, NEVER]
    np.testing.assert_array_equal(inboxes.state_of(0), [[10.0, 11.0], [20.0, 21.0]])


def test_one_dimensional_states():
    inb = Inboxes([[1], [0]], np.array([[1.0], [2.0]]))
    assert inb.state.shape == (2, 1)
    np.testing.assert_array_equal(inb.state_of(0), [[2.0]])


# Channel


def channel(env, inboxes, delay, receivers=None, name="cluster 0"):
    receivers = receivers if receivers is not None else {0: [1, 3], 1: [0, 3], 2: [0, 3]}
    return Channel(env, name, float(delay), delay, inboxes, receivers)


@pytest.mark.parametrize("d", [1, 3, 10])
def test_message_is_in_the_inbox_exactly_from_time_delay(inboxes, d):
    env = simpy.Environment()
    ch = channel(env, inboxes, d)
    seen = {}

    def sender():
        ch.send(msg(0, 0, 5.0, 6.0))
        yield env.timeout(0)

    def inspector():
        yield env.timeout(d - 1)
        seen[env.now] = (inboxes.state_of(1).copy(), inboxes.sent_of(1).copy())
        yield env.timeout(1)
        seen[env.now] = (inboxes.state_of(1).copy(), inboxes.sent_of(1).copy())

    env.process(sender())
    env.process(inspector())
    env.run()
    before, before_sent = seen[d - 1]
    np.testing.assert_array_equal(before, [[0.0, 0.5]])
    assert before_sent.tolist() == [NEVER]
    after, after_sent = seen[d]
    np.testing.assert_array_equal(after, [[5.0, 6.0]])
    assert after_sent.tolist() == [0]


def test_zero_delay_message_is_delivered_before_normal_events_of_the_same_time(inboxes):
    env = simpy.Environment()
    ch = channel(env, inboxes, 0)
    seen = []

    def agent():
        ch.send(msg(0, 0, 5.0, 6.0))
        yield env.timeout(0)
        seen.append(inboxes.state_of(1)[0].tolist())

    env.process(agent())
    env.run()
    assert seen == [[5.0, 6.0]]


def test_one_send_reaches_every_receiver_and_only_them(inboxes):
    env = simpy.Environment()
    ch = channel(env, inboxes, 2)
    ch.send(msg(0, 0, 5.0, 6.0))
    env.run()
    np.testing.assert_array_equal(inboxes.state_of(1), [[5.0, 6.0]])
    np.testing.assert_array_equal(inboxes.state_of(3), [[5.0, 6.0], [10.0, 11.0], [20.0, 21.0]])
    assert inboxes.sent_of(3).tolist() == [0, NEVER, NEVER]
    np.testing.assert_array_equal(inboxes.state_of(0), [[10.0, 11.0], [20.0, 21.0]])
    assert inboxes.sent_of(0).tolist() == [NEVER, NEVER]


def test_messages_of_several_senders_land_in_their_own_slots(inboxes):
    env = simpy.Environment()
    ch = channel(env, inboxes, 1)
    ch.send(msg(0, 0, 1.0, 1.5))
    ch.send(msg(1, 0, 2.0, 2.5))
    ch.send(msg(2, 0, 3.0, 3.5))
    env.run()
    np.testing.assert_array_equal(inboxes.state_of(0), [[2.0, 2.5], [3.0, 3.5]])
    np.testing.assert_array_equal(inboxes.state_of(1), [[1.0, 1.5]])
    np.testing.assert_array_equal(inboxes.state_of(3), [[1.0, 1.5], [2.0, 2.5], [3.0, 3.5]])
    assert inboxes.sent.tolist() == [0] * 6


def test_counters(inboxes):
    env = simpy.Environment()
    ch = channel(env, inboxes, 2)
    assert (ch.sent, ch.delivered, ch.in_flight()) == (0, 0, 0)
    ch.send(msg(0, 0, 1.0, 1.0))
    ch.send(msg(1, 0, 1.0, 1.0))
    assert (ch.sent, ch.delivered, ch.in_flight()) == (4, 0, 4)
    env.run(until=1)
    assert (ch.sent, ch.delivered, ch.in_flight()) == (4, 0, 4)
    ch.send(msg(2, 1, 1.0, 1.0))
    assert (ch.sent, ch.delivered, ch.in_flight()) == (6, 0, 6)
    env.run(until=2.5)
    assert (ch.sent, ch.delivered, ch.in_flight()) == (6, 4, 2)
    env.run()
    assert (ch.sent, ch.delivered, ch.in_flight()) == (6, 6, 0)
    assert env.now == 3


def test_one_delivery_event_per_arrival_iteration(inboxes):
    env = simpy.Environment()
    scheduled = count_deliveries(env)
    ch = channel(env, inboxes, 2)

    def agents():
        for k in range(3):
            for s in (0, 1, 2):
                ch.send(msg(s, k, float(k), float(s)))
            yield env.timeout(1)

    env.process(agents())
    env.run()
    assert scheduled == [(0, 2), (1, 2), (2, 2)]
    np.testing.assert_array_equal(inboxes.state_of(3), [[2.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    assert inboxes.sent.tolist() == [2] * 6


def test_channels_schedule_their_own_deliveries(inboxes):
    env = simpy.Environment()
    scheduled = count_deliveries(env)
    a = channel(env, inboxes, 1, {0: [1]}, name="a")
    b = channel(env, inboxes, 1, {1: [0]}, name="b")
    a.send(msg(0, 0, 1.0, 1.0))
    b.send(msg(1, 0, 1.0, 1.0))
    assert scheduled == [(0, 1), (0, 1)]


def test_stale_message_does_not_overwrite_a_fresher_one(inboxes):
    env = simpy.Environment()
    slow = channel(env, inboxes, 5, {0: [1]}, name="slow")
    fast = channel(env, inboxes, 1, {0: [1]}, name="fast")
    seen = {}

    def sender():
        yield env.timeout(3)
        slow.send(msg(0, 3, 3.0, 3.0))  # arrives at 8
        yield env.timeout(2)
        fast.send(msg(0, 5, 5.0, 5.0))  # arrives at 6

    def inspector():
        for t in (6, 8, 9):
            yield env.timeout(t - env.now)
            seen[t] = (inboxes.state_of(1)[0].tolist(), int(inboxes.sent_of(1)[0]))

    env.process(sender())
    env.process(inspector())
    env.run()
    assert seen[6] == ([5.0, 5.0], 5)
    assert seen[8] == ([5.0, 5.0], 5)  # the message sent at 3 arrived, and was dropped
    assert seen[9] == ([5.0, 5.0], 5)
    assert (slow.sent, slow.delivered, slow.in_flight()) == (1, 1, 0)


def test_fresher_message_arriving_later_overwrites(inboxes):
    env = simpy.Environment()
    slow = channel(env, inboxes, 5, {0: [1, 3]}, name="slow")
    fast = channel(env, inboxes, 1, {0: [1]}, name="fast")
    fast.send(msg(0, 0, 1.0, 1.0))  # arrives at 1
    slow.send(msg(0, 2, 2.0, 2.0))  # arrives at 7
    env.run()
    assert inboxes.state_of(1)[0].tolist() == [2.0, 2.0]
    assert inboxes.sent_of(1).tolist() == [2]
    assert inboxes.state_of(3)[0].tolist() == [2.0, 2.0]


def test_stale_message_is_dropped_only_where_a_fresher_one_is(inboxes):
    env = simpy.Environment()
    slow = channel(env, inboxes, 4, {0: [1, 3]}, name="slow")
    fast = channel(env, inboxes, 1, {0: [1]}, name="fast")
    slow.send(msg(0, 0, 1.0, 1.0))  # arrives at 4, to agents 1 and 3
    fast.send(msg(0, 1, 2.0, 2.0))  # arrives at 2, to agent 1 only
    env.run()
    assert inboxes.state_of(1)[0].tolist() == [2.0, 2.0]
    assert inboxes.sent_of(1).tolist() == [1]
    assert inboxes.state_of(3)[0].tolist() == [1.0, 1.0]
    assert inboxes.sent_of(3).tolist() == [0, NEVER, NEVER]


def test_delivered_state_is_a_copy_of_the_message(inboxes):
    env = simpy.Environment()
    ch = channel(env, inboxes, 1, {0: [1]})
    m = msg(0, 0, 1.0, 2.0)
    ch.send(m)
    env.run()
    m.state[:] = 99.0
    assert inboxes.state_of(1)[0].tolist() == [1.0, 2.0]


def test_unknown_sender_raises(inboxes):
    env = simpy.Environment()
    ch = channel(env, inboxes, 1, {0: [1]}, name="cluster 4")
    with pytest.raises(KeyError, match="channel 'cluster 4' has no route from agent 2"):
        ch.send(msg(2, 0, 1.0, 1.0))
    assert ch.sent == 0


def test_route_to_an_agent_that_does_not_listen_raises(inboxes):
    env = simpy.Environment()
    with pytest.raises(KeyError, match="agent 2 does not listen to agent 0"):
        channel(env, inboxes, 1, {0: [1, 2]})


def test_negative_delay_raises(inboxes):
    env = simpy.Environment()
    with pytest.raises(
        ValueError, match=r"channel 'leaders': delay must be >= 0 iterations, got -1"
    ):
        Channel(env, "leaders", 1.0, -1, inboxes, {0: [1]})


def test_channel_keeps_its_parameters(inboxes):
    env = simpy.Environment()
    ch = Channel(env, "leaders", 2.5, 3, inboxes, {0: [1, 3]})
    assert (ch.name, ch.latency, ch.delay) == ("leaders", 2.5, 3)
    assert ch.route(0).tolist() == [inboxes.slot(1, 0), inboxes.slot(3, 0)]


# The horizon: messages no update will use are counted, never stored


def test_a_message_arriving_at_or_after_the_horizon_is_counted_but_never_scheduled(inboxes):
    env = simpy.Environment()
    scheduled = count_deliveries(env)
    channel = Channel(env, "leaders", 3.0, 3, inboxes, {0: [1, 3]}, horizon=5)
    channel.send(msg(0, 1, 7.0, 7.5))  # arrives at 4 < 5: scheduled
    channel.send(msg(0, 2, 8.0, 8.5))  # arrives at 5: no update uses it
    channel.send(msg(0, 4, 9.0, 9.5))  # arrives at 7
    assert scheduled == [(0, 4)]
    assert channel.in_flight() == 3 * 2 and channel.sent == 6
    env.run()
    assert channel.delivered == 2 and channel.in_flight() == 4 and channel.sent == 6
    assert inboxes.state[inboxes.slot(1, 0)].tolist() == [7.0, 7.5]


def test_without_a_horizon_every_message_is_scheduled(inboxes):
    env = simpy.Environment()
    scheduled = count_deliveries(env)
    channel = Channel(env, "leaders", 3.0, 3, inboxes, {0: [1, 3]})
    channel.send(msg(0, 10**6, 1.0, 2.0))
    assert scheduled == [(0, 10**6 + 3)] and channel.in_flight() == 2
