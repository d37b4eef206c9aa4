"""Tests of agentsim.engines.des.engine: what the event-driven engine alone shows (messages)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import horizon_model, small

from agentsim import build_model, parse_scenario, simulate
from agentsim.engines.des import channels


def test_uniform_delay_uses_exactly_the_value_d_iterations_old():
    """A leader of a 2-cluster network with beta = 1, fresh term, sees x_b(k - d) exactly."""
    data = small(
        clusters={"count": 2, "size": 1},
        leaders={"graph": "path", "latency": 4.0},
        algorithm={"beta": 1.0, "self_term": "fresh"},
        initial={"values": [0.0, 1.0]},
        time={"iterations": 12},
    )
    model = build_model(parse_scenario(data))
    x = simulate(model, "des").x[:, :, 0]
    # v = [[1/2, 1/2], [1/2, 1/2]]: x_a(k+1) = x_a(k)/2 + x_b(k-4)/2, x_b(t <= 0) = initial.
    expect = np.zeros((13, 2))
    expect[0] = [0.0, 1.0]
    for k in range(12):
        old = expect[max(k - 4, 0)]
        expect[k + 1] = 0.5 * expect[k] + 0.5 * old[::-1]
    np.testing.assert_allclose(x, expect, rtol=0, atol=1e-15)


def test_message_counts_follow_the_wiring():
    data = small(
        clusters={"count": 2, "size": 4, "graph": "path", "latency": 2.0},
        leaders={"graph": "path", "latency": 5.0},
        time={"iterations": 10},
    )
    result = simulate(build_model(parse_scenario(data)), "des")
    # Per iteration: followers of a 3-path send 1 + 2 + 1 = 4, leader to 3 followers,
    # so 7 per cluster, plus 1 per leader to the other leader.
    assert result.messages["sent"] == 10 * (2 * 7 + 2)
    # Sent at k, usable at k + d, delivered only when k + d <= 9 (the last update).
    assert result.messages["delivered"] == 8 * 2 * 7 + 5 * 2
    assert result.messages["in_flight"] == result.messages["sent"] - result.messages["delivered"]


def test_same_seed_same_bytes_and_other_seed_differs():
    data = small(clusters={"graph": "geometric", "radius": 0.9})
    a = simulate(build_model(parse_scenario(data)), "des").x
    b = simulate(build_model(parse_scenario(data)), "des").x
    assert a.tobytes() == b.tobytes()
    c = simulate(build_model(parse_scenario({**data, "seed": 4})), "des").x
    assert a.tobytes() != c.tobytes()


def test_messages_past_the_horizon_count_as_in_flight_and_are_never_scheduled():
    model = horizon_model(10, 1e9, 0, "delayed")
    result = simulate(model, "des")
    # 3 clusters of a leader and 3 followers on a path: 4 + 3 messages each per iteration;
    # leaders on a path: 4 directed links.  None of the leaders' messages arrives.
    assert result.messages["sent"] == 10 * (3 * 7 + 4)
    assert result.messages["delivered"] == 10 * 3 * 7
    assert result.messages["in_flight"] == 10 * 4


def test_flat_leaders_hear_their_followers_and_messages_follow_the_whole_graph():
    data = small(
        algorithm={"name": "flat"},
        clusters={"count": 2, "size": 4, "graph": "path", "latency": 2.0},
        leaders={"graph": "path", "latency": 5.0},
        time={"iterations": 10},
    )
    result = simulate(build_model(parse_scenario(data)), "des")
    # Per cluster and iteration: the 3-path's 4 directed links, leader to 3 followers and
    # 3 followers to the leader; 2 leader links.  Delivered when k + d <= 9.
    assert result.messages["sent"] == 10 * (2 * 10 + 2)
    assert result.messages["delivered"] == 8 * 2 * 10 + 5 * 2


def test_an_untraced_run_uses_plain_channels_and_a_traced_one_traces_every_send(monkeypatch):
    """Tracing is off the untraced path: no TracedChannel is made unless asked."""
    model = build_model(parse_scenario(small(time={"iterations": 6})))

    def refuse(*args, **kwargs):
        raise AssertionError("a TracedChannel in an untraced run")

    with monkeypatch.context() as m:
        m.setattr(channels.TracedChannel, "__init__", refuse)
        assert simulate(model, "des").trace is None
        with pytest.raises(AssertionError, match="TracedChannel"):
            simulate(model, "des", trace=True)
    result = simulate(model, "des", trace=True)
    assert len(result.trace) == result.messages["sent"]
