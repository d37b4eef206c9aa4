"""Agents on their own clocks (docs/model.md, "Asynchronous clocks"): the synchronous limit, an
independent per-agent event loop written from the model page, every run recomputed from its own
trace, the channels in seconds, and push-sum's mass and limit."""

from __future__ import annotations

import dataclasses
import heapq
import math
from collections import defaultdict
from itertools import pairwise

import numpy as np
import pytest
from conftest import over
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agentsim import build_model, parse_scenario, simulate
from agentsim.channels.spec import (
    AgentFault,
    Bernoulli,
    Constant,
    Exponential,
    GilbertElliott,
    Latency,
    LinkFault,
    Lognormal,
    Medium,
    Quantize,
    Uniform,
)
from agentsim.clocks import Clock, Clocks, tick_times
from agentsim.engines.base import usable_delays
from agentsim.engines.des.asynchronous import Batch
from agentsim.result import LOST

ALGORITHMS = {
    "two_time_scale": {"name": "two_time_scale", "gamma": 0.4, "beta": 0.3},
    "flat": {"name": "flat", "alpha": 0.8},
    "push_sum": {"name": "push_sum"},
    "robust": {"name": "push_sum", "robust": True},
    "leaders_push_sum": {"name": "two_time_scale", "gamma": 0.4, "beta": 0.3},
    "leaders_robust": {"name": "two_time_scale", "gamma": 0.4, "beta": 0.3, "robust": True},
}
#: The two-time-scale method with push-sum leaders (docs/model.md, "Directed graphs and
#: push-sum"): a directed leader ring with out-degree weights, followers freshest.
PUSH_LEADERS = {"graph": "ring", "directed": True, "weights": "out_degree"}


#: A leader graph that switches every 3 iterations: the coefficients follow the schedule.
SWITCHING = {"graph": "switching", "graphs": ["path", "complete"], "period": 3}


def scenario(
    algorithm: str = "two_time_scale",
    *,
    sizes=(4, 4, 4),
    leaders: str = "path",
    dt: float = 1.0,
    iterations: int = 60,
    cluster_latency: float = 1.0,
    leader_latency: float = 2.5,
    clocks: dict | None = None,
    history: str | None = None,
    dim: int = 1,
    seed: int = 5,
) -> dict:
    """A small scenario; asynchronous with ``clocks`` (a ``[clocks]`` table), else synchronous
    with the fresh self term."""
    alg = dict(ALGORITHMS[algorithm])
    time = {"dt": dt, "iterations": iterations}
    if clocks is not None:
        time["clock"] = "asynchronous"
    elif algorithm == "two_time_scale":
        alg["self_term"] = "fresh"
    initial: dict = {"dim": dim}
    if history is not None:
        initial["history"] = history
    data = {
        "name": "async",
        "seed": seed,
        "time": time,
        "algorithm": alg,
        "clusters": {"sizes": list(sizes), "graph": "path", "latency": cluster_latency},
        "leaders": {**SWITCHING, "latency": leader_latency}
        if leaders == "switching"
        else {"graph": leaders, "latency": leader_latency},
        "initial": initial,
    }
    if clocks is not None:
        data["clocks"] = clocks
    if algorithm.startswith("leaders_"):
        data["leaders"] = {**PUSH_LEADERS, "latency": leader_latency}
    return data


def model(algorithm: str = "two_time_scale", **kw):
    return build_model(parse_scenario(scenario(algorithm, **kw)))


def run(m, engine: str = "des"):
    result = simulate(m, engine, trace=True)
    assert result.trace is not None
    return result


# --- what the model page says, independently of the engine ---------------------------------

OBSERVE, SEND, UPDATE = -1, 0, 1


def clock_ticks(m) -> list[np.ndarray]:
    """Every agent's ticks, drawn as the engine draws them (its own clock stream)."""
    leader = np.zeros(m.network.n_agents, dtype=bool)
    leader[m.network.leaders] = True
    return tick_times(m.clocks, leader, m.horizon, np.random.default_rng(m.clock_seed))


class Weights:
    """``C(k)``, dense ``(N, N)``: ``C[i, i]`` agent ``i``'s fresh self coefficient, ``C[i, j]``
    the coefficient of the link ``j -> i``, at the iteration ``k = floor(t / dt)`` of a tick."""

    def __init__(self, m):
        self.update = m.algorithm.update(m, usable_delays(m))
        self.at = m.network.schedule.at
        self.dt, self.last = m.dt, m.iterations - 1
        self._cache: dict[int, np.ndarray] = {}
        n = m.network.n_agents
        union = np.zeros((n, n), dtype=bool)
        for entry in np.unique(self.at[: m.iterations]).tolist():
            k = int(np.flatnonzero(self.at == entry)[0])
            union |= self.of(k) != 0
        np.fill_diagonal(union, False)
        self.links = {(int(j), int(i)) for i, j in zip(*np.nonzero(union), strict=True)}
        self.into = {i: sorted(j for j, r in self.links if r == i) for i in range(n)}
        self.out = {j: sorted(i for s, i in self.links if s == j) for j in range(n)}

    def of(self, k: int) -> np.ndarray:
        key = int(self.at[k])
        if key not in self._cache:
            self._cache[key] = sum(self.update.coefficients(k).values())
        return self._cache[key]

    def at_time(self, t: float) -> np.ndarray:
        return self.of(min(math.floor(t / self.dt + 1e-9), self.last))


def down(m, agent: int, t: float) -> bool:
    """Whether ``agent`` is down at ``t``: in ``[start, end)`` of one of its faults, a time
    within ``1e-9 dt`` of a bound counting as on it (the exact-multiple rule)."""
    eps = 1e-9 * m.dt
    return any(
        f.start - eps <= t < f.end - eps
        for f in m.faults
        if isinstance(f, AgentFault) and f.agent == agent
    )


def before(m) -> np.ndarray:
    return np.zeros_like(m.initial) if m.history == "zero" else m.initial.astype(float)


def reference(m, trace, exact_values: bool = True) -> np.ndarray:
    """Rows ``0 .. iterations`` of a freshest-message rule (``two_time_scale`` fresh, ``flat``),
    from a plain ``heapq`` event loop over every agent's ticks.

    Only each message's fate is read from ``trace``: its arrival time, or NaN when lost,
    keyed by ``(sender, receiver, sent_time)``.  What it carries, the order of events (at one
    time the observation, then every send, then every update), which message a link holds
    (the one of the latest send time among those arrived by the tick, within ``1e-9 dt``;
    before the first, :func:`before`), each agent's update and the samples (row ``m`` the
    states at ``m dt`` before any tick then) are computed here.  ``exact_values``: also
    check that every message of the trace carries the state computed here.
    """
    dt, eps = m.dt, 1e-9 * m.dt
    weights = Weights(m)
    assert {(int(j), int(i)) for j, i in zip(trace.sender, trace.receiver, strict=True)} == (
        weights.links
    ), "the engine sends on the links of the rule, and on no other"
    fate = {
        (int(j), int(i), float(s)): (float(a), v)
        for j, i, s, a, v in zip(
            trace.sender,
            trace.receiver,
            trace.sent_time,
            trace.arrival_time,
            trace.value,
            strict=True,
        )
    }
    prior = before(m)
    x = m.initial.astype(float).copy()
    waiting: dict[tuple[int, int], list] = defaultdict(list)  # (receiver, sender) -> messages
    held = {(i, j): (-math.inf, prior[j]) for j, i in weights.links}  # (sent time, value)
    events = [(float(t), SEND, i) for i, ts in enumerate(clock_ticks(m)) for t in ts.tolist()]
    events += [(k * dt, OBSERVE, k) for k in range(1, m.iterations + 1)]
    heapq.heapify(events)
    rows = [x.copy()]
    while events:
        t, phase, who = heapq.heappop(events)
        if phase == OBSERVE:
            rows.append(x.copy())
        elif phase == SEND:
            if down(m, who, t):
                continue
            for i in weights.out[who]:
                arrival, carried = fate.pop((who, i, t))
                if exact_values:
                    np.testing.assert_allclose(carried, x[who], rtol=0, atol=1e-12)
                if not math.isnan(arrival):
                    waiting[i, who].append((arrival, t, x[who].copy()))
            heapq.heappush(events, (t, UPDATE, who))
        else:
            i, c = who, weights.at_time(t)
            new = c[i, i] * x[i]
            for j in weights.into[i]:
                arrived = [(sent, v) for a, sent, v in waiting[i, j] if a <= t + eps]
                waiting[i, j] = [msg for msg in waiting[i, j] if msg[0] > t + eps]
                held[i, j] = max([held[i, j], *arrived], key=lambda pair: pair[0])
                new = new + c[i, j] * held[i, j][1]
            x[i] = new
    assert not fate, f"{len(fate)} messages in the trace were never sent here"
    assert len(rows) == m.iterations + 1
    return np.array(rows)


def recompute(m, trace, check_values: bool = True, carries: dict | None = None) -> np.ndarray:
    """Rows ``0 .. iterations`` of the states (``(s, w)`` for push-sum) from the trace alone.

    Agent by agent, a fold over its own ticks: what it hears is what the trace's messages to
    it carry, taken when they have arrived (``arrival <= t + 1e-9 dt``) by the receive rule
    (``"freshest"``: the one of the latest send time; ``"consume"``: each one once, at the
    first tick after it arrives; ``"totals"``: the freshest running total minus the one last
    used); a tick while the agent is down changes nothing.  ``check_values``: the messages
    it sends at each tick carry its state (its share ``C[r, i] x_i``, or the running total
    of its shares, for push-sum); ``carries``, a dict, gets that value for each message (by
    its trace row).  Row ``m`` is its state after its last tick before ``m dt``.
    """
    n, dt, eps = m.network.n_agents, m.dt, 1e-9 * m.dt
    weights = Weights(m)
    ticks = clock_ticks(m)
    state0 = m.initial_state.astype(float)
    ratio = getattr(m.algorithm, "push_sum_leaders", False)
    leaders = set(m.network.leaders.tolist())

    def policy_of(j: int, i: int) -> str:
        """The link ``j -> i``'s receive policy: with push-sum leaders, the leaders' links
        carry mass and every other link its sender's estimate ``(s / w, 1)``."""
        if ratio and j in leaders and i in leaders:
            return m.algorithm.leaders_receive
        return m.algorithm.receive

    def shown(x: np.ndarray) -> np.ndarray:
        return x / x[-1] if ratio else x

    fresh_prior = state0 if ratio else before(m)  # with push-sum leaders w(0) = 1 everywhere
    sample_times = np.arange(m.iterations + 1) * dt
    out = np.empty((m.iterations + 1, *state0.shape))
    arrived_ok = ~np.isnan(trace.arrival_time)
    for i in range(n):
        inbound = np.flatnonzero((trace.receiver == i) & arrived_ok)
        inbound = inbound[np.argsort(trace.arrival_time[inbound], kind="stable")]
        mine = np.flatnonzero(trace.sender == i)
        sent_at = defaultdict(list)
        for r in mine.tolist():
            sent_at[float(trace.sent_time[r])].append(r)
        policy = {j: policy_of(j, i) for j in weights.into[i]}
        nothing = np.zeros_like(state0[i])
        held = {  # (sent_time, value)
            j: (-math.inf, fresh_prior[j] if policy[j] == "freshest" else nothing)
            for j in weights.into[i]
        }
        used = {j: np.zeros_like(state0[i]) for j in weights.into[i]}
        totals: dict[int, np.ndarray] = defaultdict(lambda: np.zeros(state0.shape[1]))
        x = state0[i].copy()
        states, p = [x.copy()], 0
        for t in ticks[i].tolist():
            if down(m, i, t):
                assert t not in sent_at, "a down agent sends nothing"
                states.append(x.copy())
                continue
            c = weights.at_time(t)
            rows = sent_at.pop(t)
            assert {int(trace.receiver[r]) for r in rows} == set(weights.out[i])
            for r in rows:
                receiver = int(trace.receiver[r])
                sends = policy_of(i, receiver)
                if sends == "freshest":
                    want = shown(x)
                else:
                    want = totals[receiver] = totals[receiver] + c[receiver, i] * x
                    if sends == "consume":
                        want = c[receiver, i] * x
                if check_values:
                    np.testing.assert_allclose(trace.value[r], want, rtol=0, atol=1e-12)
                if carries is not None:
                    carries[r] = want
            taken = np.zeros_like(x)
            while p < inbound.size and trace.arrival_time[inbound[p]] <= t + eps:
                r = inbound[p]
                j, sent, value = int(trace.sender[r]), float(trace.sent_time[r]), trace.value[r]
                if policy[j] == "consume":
                    taken = taken + value
                elif sent > held[j][0]:
                    held[j] = (sent, value)
                p += 1
            new = c[i, i] * x + taken
            for j in held:
                if policy[j] == "freshest":
                    new = new + c[i, j] * held[j][1]
                elif policy[j] == "totals":
                    new = new + (held[j][1] - used[j])
                    used[j] = held[j][1]
            x = new
            states.append(x.copy())
        assert not sent_at, "every message it sent was sent at one of its ticks"
        count = np.searchsorted(ticks[i], sample_times, side="left")  # ticks before m dt
        out[:, i] = np.array(states)[count]
    return out


def consumed_at(m, trace) -> np.ndarray:
    """When each message is taken (plain push-sum): its receiver's first tick, while up, at or
    after its arrival (within ``1e-9 dt``) and not before it was sent; inf when never (or
    lost)."""
    ticks, eps = clock_ticks(m), 1e-9 * m.dt
    out = np.full(len(trace), math.inf)
    for r in range(len(trace)):
        a = trace.arrival_time[r]
        if math.isnan(a):
            continue
        i = int(trace.receiver[r])
        for t in ticks[i][np.searchsorted(ticks[i], a - eps, side="left") :].tolist():
            if t >= trace.sent_time[r] and not down(m, i, t):
                out[r] = t
                break
    return out


# --- the synchronous limit -----------------------------------------------------------------

#: (dt, cluster latency, leader latency): whole multiples of dt, off the grid, and the
#: exact-multiple rule (0.3 and 0.7 at dt 0.1 are 3 and 7 iterations, not one more;
#: 0.30000001 is one more).
LIMIT_LATENCIES = [
    (1.0, 1.0, 2.5),
    (1.0, 0.0, 3.0),
    (0.1, 0.3, 0.7),
    (0.1, 0.1 * 3, 0.1 * 7),
    (0.1, 0.30000001, 1.1),
    (0.25, 0.4, 0.75),
    (0.3, 0.9, 0.6),
]


def limit_pair(algorithm: str, dt: float, cl: float, ll: float, **kw):
    """The asynchronous model with every clock of period ``dt`` from 0, and its synchronous
    twin."""
    kw = {"dt": dt, "cluster_latency": cl, "leader_latency": ll, **kw}
    a = model(algorithm, clocks={}, **kw)
    s = model(algorithm, **kw)
    assert a.clocks.synchronous_limit(dt) and s.clocks is None
    return a, s


def assert_same_trajectory(a, s) -> None:
    ra, rs = run(a), run(s)
    np.testing.assert_allclose(ra.x, rs.x, rtol=0, atol=1e-12)
    if rs.states is not None:
        np.testing.assert_allclose(ra.states, rs.states, rtol=0, atol=1e-12)
    assert ra.measures.own.keys() == rs.measures.own.keys()
    for name, own in rs.measures.own.items():
        np.testing.assert_allclose(ra.measures.own[name], own, rtol=0, atol=1e-12)
    # every message of the synchronous run, sent at k dt, arrives exactly L later in seconds
    ta, ts = ra.trace, rs.trace
    assert len(ta) == len(ts)
    ka = np.lexsort((ta.receiver, ta.sender, ta.sent_time))
    ks = np.lexsort((ts.receiver, ts.sender, ts.sent))
    np.testing.assert_array_equal(ta.sender[ka], ts.sender[ks])
    np.testing.assert_array_equal(ta.receiver[ka], ts.receiver[ks])
    np.testing.assert_array_equal(ta.sent_time[ka], ts.sent[ks] * a.dt)
    np.testing.assert_allclose(ta.value[ka], ts.value[ks], rtol=0, atol=1e-12)
    lost = ts.usable[ks] == LOST
    np.testing.assert_array_equal(np.isnan(ta.arrival_time[ka]), lost)
    for ca, cs in zip(ra.channels, rs.channels, strict=True):
        # delivered when taken at a tick: in flight after the last one, as synchronously
        assert (ca.sent, ca.lost, ca.delivered, ca.stale, ca.in_flight) == (
            cs.sent,
            cs.lost,
            cs.delivered,
            cs.stale,
            cs.in_flight,
        )


@pytest.mark.parametrize(("dt", "cl", "ll"), LIMIT_LATENCIES)
@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
def test_periodic_clocks_of_period_dt_are_the_synchronous_model(algorithm, dt, cl, ll):
    a, s = limit_pair(algorithm, dt, cl, ll, iterations=40, dim=2)
    assert_same_trajectory(a, s)


def test_the_synchronous_limit_is_not_trivially_met():
    """One latency one dt longer, or the delayed self term, moves the trajectory."""
    a, s = limit_pair("two_time_scale", 0.1, 0.3, 0.7, iterations=40)
    _, longer = limit_pair("two_time_scale", 0.1, 0.30000001, 0.7, iterations=40)
    delayed = dataclasses.replace(
        s, algorithm=dataclasses.replace(s.algorithm, self_term="delayed")
    )
    x = run(a).x
    for other in (longer, delayed):
        assert np.abs(run(other).x - x).max() > 1e-6


@pytest.mark.parametrize("dt", [1.0, 0.1, 0.3])
@pytest.mark.parametrize("algorithm", ["two_time_scale", "flat", "robust"])
def test_the_synchronous_limit_holds_with_faults_and_rounding_on_the_grid(algorithm, dt):
    """Outages from and to times on the grid (``3 dt`` written as the decimal, which at
    dt = 0.3 lies above the tick ``3 * 0.3``) and nearest rounding: deterministic features
    apply as in synchronous mode, the exact-multiple rule included."""
    a, s = limit_pair(algorithm, dt, round(dt, 12), round(3 * dt, 12), iterations=30)
    q = Medium(Latency(Constant(round(2 * dt, 12))), quantize=Quantize(0.05))
    faults = (
        AgentFault(1, round(3 * dt, 12), round(9 * dt, 12)),
        AgentFault(int(a.network.leaders[1]), round(6 * dt, 12), round(7 * dt, 12)),
        LinkFault(0, int(a.network.leaders[1]), round(3 * dt, 12), round(12 * dt, 12)),
        LinkFault(5, 6, round(7 * dt, 12)),
    )
    a, s = (over(m, leaders=q, faults=faults) for m in (a, s))
    assert_same_trajectory(a, s)


@st.composite
def limit_models(draw):
    algorithm = draw(st.sampled_from(sorted(ALGORITHMS)))
    dt = draw(st.sampled_from([0.1, 0.25, 1.0, 0.3]))

    def latency() -> float:
        n = draw(st.integers(0, 4))
        kind = draw(st.sampled_from(["decimal", "product", "off"]))
        if kind == "decimal":
            return round(n * dt, 12)
        if kind == "product":
            return n * dt
        return round((n + draw(st.sampled_from([0.3, 0.5, 0.7]))) * dt, 12)

    two = algorithm.startswith("leaders_")  # a directed leader ring of two leaders at least
    sizes = tuple(draw(st.lists(st.integers(1, 4), min_size=2 if two else 1, max_size=3)))
    kw = {
        "sizes": sizes,
        "leaders": draw(st.sampled_from(["path", "complete"])),
        "iterations": draw(st.integers(5, 25)),
        "cluster_latency": latency(),
        "leader_latency": latency(),
        "dim": draw(st.integers(1, 2)),
        "seed": draw(st.integers(0, 1000)),
    }
    if algorithm in ("two_time_scale", "flat"):
        kw["history"] = draw(st.sampled_from(["initial", "zero"]))
    return limit_pair(algorithm, dt, kw.pop("cluster_latency"), kw.pop("leader_latency"), **kw)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
@given(pair=limit_models())
def test_the_synchronous_limit_on_random_small_scenarios(pair):
    assert_same_trajectory(*pair)


def test_a_batch_lists_its_agents_in_the_order_of_their_previous_ticks():
    """First ticks by agent id, then by where the agent's previous tick was listed: neither
    time order nor id order (the order of the channel stream's draws and of the sums)."""
    ticks = [np.array(t) for t in ([0.5, 1.2], [0.1, 1.1], [0.3, 0.6, 1.05], [0.7, 1.15])]
    plan = Batch.plan(ticks, 1.0, 5, [[], [(1.0, 2.0)], [], []])
    assert plan.start == [0.1, 0.6, 1.05]  # agent 2 again at 0.6, then iteration 1
    assert plan.step == [0, 0, 1]
    batches = [plan.agent[lo:hi].tolist() for lo, hi in pairwise(plan.ptr)]
    assert batches == [[0, 1, 2], [3, 2], [0, 3, 2]]  # agent 1 down at 1.1: listed, not run
    np.testing.assert_array_equal(plan.time, [0.5, 0.1, 0.3, 0.7, 0.6, 1.2, 1.15, 1.05])


# --- an independent implementation, and every run recomputed from its trace ---------------

MIXED = {
    "leaders": Medium(Latency(Uniform(0.5, 4.0)), loss=Bernoulli(0.2)),
    "clusters": (
        Medium(Latency(Exponential(0.1, 0.8), max=4.0)),
        Medium(Latency(Uniform(0.0, 2.0)), order="fifo", loss=GilbertElliott(0.2, 0.4)),
        Medium(Latency(Lognormal(0.7, 0.5), per="link")),
    ),
}
#: MIXED on four clusters, the fourth at latency 0 (its messages read at the tick they are
#: sent at by every agent ticking then).
MIXED4 = {**MIXED, "clusters": (*MIXED["clusters"], Medium.constant(0.0))}
#: Every latency at least 0.25 s: ticks closer than that cannot hear one another, and the
#: engine may evaluate them together.
POSITIVE = {
    "leaders": Medium(Latency(Uniform(0.5, 3.0)), loss=Bernoulli(0.2)),
    "clusters": (
        Medium(Latency(Exponential(0.25, 0.5), max=3.0)),
        Medium(Latency(Uniform(0.3, 1.0)), order="fifo", loss=GilbertElliott(0.2, 0.4)),
        Medium(Latency(Uniform(0.4, 0.6), per="link")),
        Medium.constant(0.25),
    ),
}
REFERENCE_CASES = {
    "random offsets, drift, leaders every 5 s": (
        {"offset": "random", "drift": 0.05, "leaders": {"period": 5.0}, "followers": {}},
        MIXED4,
        (),
    ),
    "jitter, followers every 0.5 s": (
        {"jitter": 0.4, "followers": {"period": 0.5, "offset": "random"}},
        MIXED4,
        (),
    ),
    "jitter above the period": ({"jitter": 2.5, "offset": "random"}, MIXED4, ()),
    "faults, zero offsets, leaders every 2 s": (
        {"leaders": {"period": 2.0}, "followers": {"drift": 0.1}},
        MIXED4,
        (AgentFault(5, 10.3, 21.7), AgentFault(0, 30.0), LinkFault(0, 4, 5.0, 40.0)),
    ),
    "constant latencies off the grid, drift": (
        {"drift": 0.3, "offset": "random"},
        {"leaders": Medium.constant(2.5), "clusters": Medium.constant(0.7)},
        (),
    ),
    "poisson clocks, leaders every 3 s on average": (
        {"poisson": True, "offset": "random", "leaders": {"period": 3.0}},
        MIXED4,
        (AgentFault(6, 12.0, 19.0),),
    ),
    "a switching leader graph": (
        {"offset": "random", "drift": 0.2, "leaders": {"period": 0.7}},
        MIXED4,
        (),
    ),
    "latencies of 0.25 s and more, many ticks per dt, switching leaders": (
        {
            "offset": "random",
            "drift": 0.2,
            "leaders": {"period": 0.3},
            "followers": {"period": 0.2, "jitter": 0.05},
        },
        POSITIVE,
        (AgentFault(7, 10.05, 14.5), LinkFault(0, 4, 3.3, 9.9)),
    ),
}


@pytest.mark.parametrize("history", ["initial", "zero"])
@pytest.mark.parametrize("algorithm", ["two_time_scale", "flat"])
@pytest.mark.parametrize("case", sorted(REFERENCE_CASES))
def test_an_independent_event_loop_gives_the_same_run(case, algorithm, history):
    clocks, media, faults = REFERENCE_CASES[case]
    leaders = "switching" if "switching" in case or "0.25 s" in case else "path"
    m = over(
        model(
            algorithm,
            leaders=leaders,
            sizes=(4, 4, 4, 3),
            clocks=clocks,
            iterations=50,
            history=history,
            dim=2,
            seed=3,
        ),
        **media,
        faults=faults,
        seed=8,
    )
    result = run(m)
    t = result.trace
    lost = np.isnan(t.arrival_time)
    if "leaders" in media and media["leaders"].loss is not None:
        assert lost.sum() > 20
    expected = reference(m, t)
    np.testing.assert_allclose(result.x, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(recompute(m, t), result.x, rtol=0, atol=1e-12)


def test_the_reference_can_fail():
    """Arrivals a second later break the reference, one sender's values changed break the
    recomputation from the trace: neither passes whatever the engine does."""
    m = over(model(clocks={"offset": "random", "drift": 0.1}, iterations=40), **MIXED, seed=2)
    result = run(m)
    t = result.trace
    assert np.abs(reference(m, t) - result.x).max() < 1e-12
    later = dataclasses.replace(t, arrival_time=t.arrival_time + 1.0)
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(reference(m, later), result.x, rtol=0, atol=1e-9)
    value = t.value + 0.5 * (t.sender == 2)[:, None]
    changed = dataclasses.replace(t, value=value)
    wrong = recompute(m, changed, check_values=False)
    assert np.abs(wrong - result.x).max() > 1e-6


@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
def test_a_run_with_every_feature_is_recomputed_from_its_trace(algorithm):
    media = {
        "leaders": Medium(
            Latency(Lognormal(2.0, 0.6), max=8.0), loss=Bernoulli(0.2), quantize=Quantize(0.05)
        ),
        "clusters": (
            Medium(Latency(Uniform(0.0, 2.0)), loss=GilbertElliott(0.1, 0.4)),
            Medium(Latency(Exponential(0.2, 0.5), per="link"), order="fifo"),
            Medium(Latency(Uniform(0.2, 1.2)), quantize=Quantize(0.1, "dither")),
        ),
    }
    clocks = {"offset": "random", "drift": 0.1, "leaders": {"period": 3.0, "jitter": 0.5}}
    faults = (AgentFault(2, 8.2, 20.0), LinkFault(0, 4, 30.0, 40.0), AgentFault(4, 44.5))
    m = over(model(algorithm, clocks=clocks, iterations=50, dim=2), **media, faults=faults)
    result = run(m)
    states = result.states if result.states is not None else result.x
    np.testing.assert_allclose(
        recompute(m, result.trace, check_values=False), states, rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
def test_many_messages_in_flight_on_each_link(algorithm):
    """Latencies up to 40 s over followers ticking every 0.25 s: up to 160 messages in flight
    on a link, overtaking one another."""
    media = {
        "leaders": Medium(Latency(Uniform(0.0, 40.0)), loss=Bernoulli(0.1)),
        "clusters": Medium(Latency(Uniform(0.5, 30.0))),
    }
    clocks = {"offset": "random", "followers": {"period": 0.25}, "leaders": {"period": 0.5}}
    m = over(model(algorithm, sizes=(3, 3), clocks=clocks, iterations=60), **media, seed=4)
    result = run(m)
    t = result.trace
    assert result.messages["in_flight"] > 200
    if m.algorithm.receive != "consume":  # (every message counts under "consume")
        assert result.messages["stale"] > 800
    states = result.states if result.states is not None else result.x
    np.testing.assert_allclose(recompute(m, t), states, rtol=0, atol=1e-12)
    if m.algorithm.receive == "freshest" and not algorithm.startswith("leaders_"):
        np.testing.assert_allclose(reference(m, t), result.x, rtol=0, atol=1e-12)


# --- the channels, in seconds --------------------------------------------------------------


def links_of(trace) -> dict[tuple[int, int], np.ndarray]:
    """The rows of each directed link ``(sender, receiver)``, in send order."""
    out: dict[tuple[int, int], list[int]] = defaultdict(list)
    for r, (j, i) in enumerate(zip(trace.sender.tolist(), trace.receiver.tolist(), strict=True)):
        out[j, i].append(r)
    return {key: np.array(rows) for key, rows in out.items()}


def leader_rows(m, trace) -> np.ndarray:
    lead = m.network.leaders
    return np.isin(trace.sender, lead) & np.isin(trace.receiver, lead)


CLOCKS = {"offset": "random", "drift": 0.05}

LATENCIES = {
    "uniform": (Latency(Uniform(0.5, 2.5)), 0.5, 2.5),
    "exponential": (Latency(Exponential(0.2, 1.0), max=3.0), 0.2, 3.0),
    "lognormal": (Latency(Lognormal(1.5, 0.5)), 0.0, math.inf),
}


@pytest.mark.parametrize("name", sorted(LATENCIES))
def test_latencies_lie_in_their_distribution_and_are_never_rounded(name):
    latency, low, high = LATENCIES[name]
    m = over(model(clocks=CLOCKS, iterations=300), leaders=Medium(latency), seed=4)
    result = run(m)
    t = result.trace
    rows = leader_rows(m, t)
    d = t.arrival_time[rows] - t.sent_time[rows]
    assert d.min() >= low - 1e-12 and d.max() <= high + 1e-12
    below = d[d < high - 1e-9]  # (a capped draw is the cap)
    assert (np.abs(below - np.rint(below)) > 1e-6).mean() > 0.95, "seconds, not iterations"
    draws = latency.sample(np.random.default_rng(0).random(200_000))
    assert abs(d.mean() - draws.mean()) <= 5 * draws.std() / math.sqrt(d.size)
    report = next(r for r in result.channels if r.name == "leaders")
    assert report.latency_mean == pytest.approx(d.mean(), rel=1e-12)
    # the report's are the drawn latencies; arrival - sent rounds them in the last bit
    assert report.latency_min == pytest.approx(d.min(), abs=1e-12)
    assert report.latency_max == pytest.approx(d.max(), abs=1e-12)
    inside = t.arrival_time[~rows] - t.sent_time[~rows]
    np.testing.assert_allclose(inside, 1.0, rtol=0, atol=1e-12)  # the constant 1 s clusters


def test_per_link_latency_is_one_draw_per_link():
    leaders = Medium(Latency(Uniform(1.0, 9.0), per="link"))
    m = over(model(clocks=CLOCKS, iterations=40), leaders=leaders)
    t = run(m).trace
    drawn = {}
    for key, rows in links_of(t).items():
        d = t.arrival_time[rows] - t.sent_time[rows]
        np.testing.assert_allclose(d, d[0], rtol=0, atol=1e-12)
        drawn[key] = d[0]
    lead = set(m.network.leaders.tolist())
    leader_links = [d for (j, i), d in drawn.items() if j in lead and i in lead]
    assert len(set(np.round(leader_links, 9))) == len(leader_links) > 2


@pytest.mark.parametrize("loss", [None, Bernoulli(0.3)])
def test_fifo_links_never_deliver_out_of_order(loss):
    latency = Latency(Exponential(0.0, 2.0), max=10.0)
    results = {}
    for order in ("fifo", "any"):
        m = over(model(clocks=CLOCKS, iterations=150), leaders=Medium(latency, order, loss))
        results[order] = run(m)
    t = results["fifo"].trace
    for key, rows in links_of(t).items():
        a = t.arrival_time[rows]
        a = a[~np.isnan(a)]
        assert (np.diff(a) >= 0).all(), key
    u = results["any"].trace
    overtaken = 0
    for rows in links_of(u).values():
        a = u.arrival_time[rows]
        a = a[~np.isnan(a)]
        overtaken += int((a[:-1] > np.minimum.accumulate(a[::-1])[::-1][1:]).sum())
    assert overtaken > 20, "the same draws reorder without fifo"
    np.testing.assert_array_equal(np.isnan(t.arrival_time), np.isnan(u.arrival_time))
    # fifo only holds a message back: never earlier than its own draw
    kept = ~np.isnan(t.arrival_time)
    assert (t.arrival_time[kept] >= u.arrival_time[kept]).all()


def test_the_lost_fraction_is_the_loss_probability_within_its_sampling_error():
    p = 0.3
    m = over(
        model(clocks=CLOCKS, iterations=300),
        clusters=Medium(Latency(Uniform(0.2, 1.5)), loss=Bernoulli(p)),
        seed=6,
    )
    result = run(m)
    t = result.trace
    lost = np.isnan(t.arrival_time)
    inside = ~leader_rows(m, t)
    n = int(inside.sum())
    assert abs(lost[inside].mean() - p) <= 5 * math.sqrt(p * (1 - p) / n)
    assert not lost[~inside].any(), "the leaders' channel loses nothing"
    assert sum(r.lost for r in result.channels) == int(lost.sum())
    for r in result.channels:
        assert r.sent == r.delivered + r.lost + r.stale + r.in_flight


def test_the_channel_reports_count_every_message_by_its_fate_in_seconds():
    """Lost: no arrival; delivered or stale (older than what the link held when it arrived):
    taken by its receiver at a tick, so arrived by the receiver's last tick; in flight: the
    others, as in the synchronous model (a message usable after the last update is in flight).
    Each is counted in the iteration its time falls in (lost: when sent; delivered, stale:
    when it arrived); the latencies are the trace's.  Several ticks per dt and latencies of
    0.25 s and more."""
    clocks = {**CLOCKS, "followers": {"period": 0.3}}
    m = over(model(sizes=(4, 4, 4, 3), clocks=clocks, iterations=80), **POSITIVE, seed=5)
    result = run(m)
    t = result.trace
    k_max = m.iterations - 1
    eps = 1e-9 * m.dt
    last_tick = np.array([times[-1] for times in clock_ticks(m)])
    lost = np.isnan(t.arrival_time)
    taken = ~lost & (t.arrival_time <= last_tick[t.receiver] + eps)
    sent_in = np.floor(t.sent_time / m.dt + 1e-9).astype(int)
    per = {key: sum(r.per_iteration[key] for r in result.channels) for key in ("lost", "stale")}
    per["delivered"] = sum(r.per_iteration["delivered"] for r in result.channels)
    np.testing.assert_array_equal(per["lost"], np.bincount(sent_in[lost], minlength=k_max + 1))
    arrived_in = np.minimum(np.floor(t.arrival_time[taken] / m.dt + 1e-9).astype(int), k_max)
    np.testing.assert_array_equal(
        per["delivered"] + per["stale"], np.bincount(arrived_in, minlength=k_max + 1)
    )
    lead = leader_rows(m, t)
    stale_total = 0
    for report, rows in ((result.channels[-1], lead), (None, ~lead)):
        d = t.arrival_time[rows] - t.sent_time[rows]
        reports = [report] if report is not None else list(result.channels[:-1])
        assert sum(r.sent for r in reports) == int(rows.sum())
        assert sum(r.lost for r in reports) == int(lost[rows].sum())
        assert sum(r.in_flight for r in reports) == int((~lost & ~taken)[rows].sum())
        assert sum(r.delivered + r.stale for r in reports) == int(taken[rows].sum())
        assert min(r.latency_min for r in reports) == pytest.approx(np.nanmin(d), abs=1e-12)
        assert max(r.latency_max for r in reports) == pytest.approx(np.nanmax(d), abs=1e-12)
        stale_total += sum(r.stale for r in reports)
    assert result.channels[-1].name == "leaders" and result.channels[-1].in_flight > 0
    # stale: a message that arrives after a later one of its link (no fifo on the leaders)
    overtaken = 0
    for rows in links_of(t).values():
        a = t.arrival_time[rows][taken[rows]]
        later = np.minimum.accumulate(a[::-1])[::-1]  # the earliest arrival from here on
        overtaken += int((a[:-1] > later[1:]).sum())
    assert stale_total == overtaken > 10


def test_gilbert_elliott_bursts_last_one_over_bad_to_good_sends():
    ge = GilbertElliott(0.05, 0.25)
    m = over(model(clocks=CLOCKS, iterations=600), clusters=Medium(Latency(Uniform(0, 1)), loss=ge))
    t = run(m).trace
    bursts = []
    lead = set(m.network.leaders.tolist())
    for (j, i), rows in links_of(t).items():
        if j in lead and i in lead:
            continue
        lost = np.isnan(t.arrival_time[rows]).astype(int)
        edges = np.diff(np.concatenate([[0], lost, [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        bursts += [b - a for a, b in zip(starts, stops, strict=True) if b < lost.size]
    bursts = np.array(bursts)
    mean, std = 1 / ge.bad_to_good, math.sqrt(1 - ge.bad_to_good) / ge.bad_to_good
    assert bursts.size > 300
    assert abs(bursts.mean() - mean) <= 5 * std / math.sqrt(bursts.size)


def test_a_link_fault_loses_exactly_the_messages_sent_during_it_both_ways():
    m0 = model("flat", clocks=CLOCKS, iterations=60)
    a, b = int(m0.network.leaders[1]), int(m0.network.leaders[1]) + 1
    start, end = 12.3, 30.5
    m = over(m0, leaders=Medium(Latency(Uniform(1.0, 6.0))), faults=(LinkFault(b, a, start, end),))
    t = run(m).trace
    on = ((t.sender == a) & (t.receiver == b)) | ((t.sender == b) & (t.receiver == a))
    during = (t.sent_time >= start) & (t.sent_time < end)
    np.testing.assert_array_equal(np.isnan(t.arrival_time), on & during)
    assert int((on & during).sum()) >= 2 * 17
    assert (on & ~during).sum() > 40, "the link works before and after"


@pytest.mark.parametrize("who", ["follower", "leader"])
def test_an_agent_fault_silences_and_freezes_the_agent_in_its_interval(who):
    m0 = model(clocks=CLOCKS, iterations=60)
    agent = int(m0.network.leaders[1]) if who == "leader" else 6
    start, end = 10.4, 25.6
    fault = AgentFault(agent, start, end)
    m = over(m0, leaders=Medium(Latency(Uniform(2.0, 4.0))), faults=(fault,))
    result = run(m)
    t, x = result.trace, result.x[:, agent, 0]
    sent = t.sent_time[t.sender == agent]
    assert not ((sent >= start) & (sent < end)).any(), "it sends nothing while down"
    assert (sent < start).any() and (sent >= end).any()
    hears = t.sent_time[t.receiver == agent]
    assert ((hears >= start) & (hears < end)).any(), "the others still send to it"
    rows = np.flatnonzero((np.arange(61) * m.dt >= start) & (np.arange(61) * m.dt <= end))
    assert rows.size == 15
    assert (x[rows] == x[rows[0]]).all(), "frozen at every sample in its interval"
    assert x[rows[0] - 2] != x[rows[0]] and x[rows[-1] + 2] != x[rows[0]], "and moves outside"
    ticks = clock_ticks(m)[agent]
    assert set(sent.tolist()) == set(ticks[(ticks < start) | (ticks >= end)].tolist())


def test_quantized_messages_carry_multiples_of_the_step_and_senders_keep_exact_states():
    step = 0.25
    for mode in ("nearest", "dither"):
        m = over(
            model(clocks=CLOCKS, iterations=40),
            leaders=Medium(Latency(Uniform(1, 3)), quantize=Quantize(step, mode)),
        )
        result = run(m)
        t = result.trace
        rows = leader_rows(m, t)
        v = t.value[rows] / step
        np.testing.assert_array_equal(v, np.rint(v))
        assert not np.allclose(t.value[~rows] / step, np.rint(t.value[~rows] / step))
        lead = result.x[:, m.network.leaders]
        assert not np.allclose(lead / step, np.rint(lead / step)), "the states are not rounded"
        carries: dict = {}
        assert np.abs(recompute(m, t, False, carries) - result.x).max() < 1e-12
        state = np.array([carries[r] for r in range(len(t))])
        np.testing.assert_allclose(t.value[~rows], state[~rows], rtol=0, atol=1e-12)
        exact = state[rows] / step
        if mode == "nearest":  # each carried value is the sender's state rounded
            np.testing.assert_array_equal(v, np.rint(exact))
        else:  # to one of the two grid points around it, up with probability the excess
            assert (v == np.floor(exact)).any() and (v == np.ceil(exact)).any()
            assert ((v == np.floor(exact)) | (v == np.ceil(exact))).all()
            up = v == np.ceil(exact)
            excess = exact - np.floor(exact)
            assert abs(up.sum() - excess.sum()) <= 5 * math.sqrt((excess * (1 - excess)).sum())


# --- push-sum ------------------------------------------------------------------------------

PUSH_CLOCKS = {"offset": "random", "drift": 0.1, "leaders": {"period": 2.0}}


def push_model(variant: str, iterations: int, dim: int = 1):
    """Push-sum on 9 agents (3 clusters of 3, complete leader graph) on their own clocks."""
    return model(
        variant,
        sizes=(3, 3, 3),
        leaders="complete",
        clocks=PUSH_CLOCKS,
        iterations=iterations,
        dim=dim,
    )


JITTER = {
    "leaders": Medium(Latency(Uniform(1.0, 6.0))),
    "clusters": Medium(Latency(Exponential(0.0, 1.5), max=8.0)),
}
LOSSY = {
    "leaders": Medium(Latency(Uniform(1.0, 6.0)), loss=Bernoulli(0.2)),
    "clusters": Medium(Latency(Uniform(0.0, 2.0)), loss=Bernoulli(0.2)),
}


@pytest.mark.parametrize("variant", ["push_sum", "robust"])
def test_push_sum_conserves_its_mass_at_every_sample(variant):
    """``sum_i s_i`` plus what the messages sent and not yet taken carry is ``sum_i x_i(0)``
    (and ``N`` for ``w``) at every sample, recomputed from the trace; the own measure says
    the same, with agents down for a while (their inboxes wait for them)."""
    faults = (AgentFault(2, 10.5, 30.2), AgentFault(0, 20.0, 25.0))
    m = over(push_model(variant, 80, dim=2), **JITTER, faults=faults, seed=3)
    result = run(m)
    t, states = result.trace, result.states
    np.testing.assert_allclose(recompute(m, t), states, rtol=0, atol=1e-12)
    total = states[0].sum(axis=0)
    np.testing.assert_allclose(total[-1], m.network.n_agents)
    times = np.arange(m.iterations + 1) * m.dt
    if variant == "push_sum":
        taken = consumed_at(m, t)
        for k, s in enumerate(times):
            moving = (t.sent_time < s) & (taken >= s)
            held = states[k].sum(axis=0) + t.value[moving].sum(axis=0)
            np.testing.assert_allclose(held, total, rtol=0, atol=1e-12)
        assert ((t.sent_time < 40) & (taken >= 40)).sum() > 5
    assert result.measures.own["mass_lost"].max() < 1e-12


def test_push_sum_on_own_clocks_reaches_the_exact_average():
    m = over(push_model("push_sum", 400), **JITTER, seed=2)
    result = run(m)
    assert np.abs(result.x[-1] - m.initial.mean(axis=0)).max() < 1e-9
    assert np.abs(result.x[0] - m.initial.mean(axis=0)).max() > 0.5


def test_robust_push_sum_reaches_the_exact_average_under_loss():
    m = over(push_model("robust", 400), **LOSSY, seed=2)
    result = run(m)
    t = result.trace
    assert np.isnan(t.arrival_time).mean() > 0.15
    assert np.abs(result.x[-1] - m.initial.mean(axis=0)).max() < 1e-9
    assert result.measures.own["mass_lost"].max() < 1e-9, "a lost total loses nothing"


def test_plain_push_sum_under_loss_loses_the_mass_of_its_lost_messages():
    m = over(push_model("push_sum", 300), **LOSSY, seed=2)
    result = run(m)
    t = result.trace
    mass = result.measures.own["mass_lost"]
    for k in (10, 100, 300):
        lost = t.value[(t.sent_time < k * m.dt) & np.isnan(t.arrival_time)].sum(axis=0)[0]
        assert mass[k] == pytest.approx(abs(lost), abs=1e-12)
    x = result.x[-1]
    assert np.ptp(x) < 1e-12, "it still agrees"
    assert np.abs(x - m.initial.mean(axis=0)).max() > 1e-2, "but not on the average"


# --- what the rest of the package makes of an asynchronous run -----------------------------


def test_push_sum_leaders_on_their_own_clocks_agree_on_the_leaders_exact_average(tmp_path):
    """Leaders every 3 s with drift and jitter over jittered, lossy links: the leaders' lazy
    push-sum (running totals) still agrees on the exact average of their initial values, and
    the followers on it too; ``check`` and ``run`` take the scenario."""
    from agentsim.analysis.agreement import agreement
    from agentsim.cli import main

    clocks = {"offset": "random", "drift": 0.1, "leaders": {"period": 3.0, "jitter": 0.5}}
    m = over(model("leaders_robust", clocks=clocks, iterations=1500), **LOSSY, seed=6)
    result = run(m)
    assert np.isnan(result.trace.arrival_time).mean() > 0.15
    average = m.initial[m.network.leaders].mean(axis=0)
    assert np.abs(result.x[-1] - average).max() < 1e-9
    assert np.abs(result.x[0] - average).max() > 0.5
    plain = over(model("leaders_push_sum", clocks=clocks, iterations=1500), **JITTER, seed=6)
    assert np.abs(run(plain).x[-1] - average).max() < 1e-9
    for it in (m, plain):  # the closed form is the conserved average on any clocks
        found = agreement(it)
        assert found.applies and np.array_equal(found.value, average), found

    path = tmp_path / "pushsum_leaders.toml"
    path.write_text(
        'name = "x"\n[time]\niterations = 5\nclock = "asynchronous"\n'
        "[clusters]\ncount = 2\nsize = 3\n"
        '[leaders]\ngraph = "edges"\nedges = [[0, 1], [1, 0]]\ndirected = true\n'
        'weights = "out_degree"\n'
    )
    assert main(["check", str(path)]) == 0
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0


def test_the_engine_refuses_a_delayed_self_term_on_own_clocks():
    """The scenario's rules refuse it first; a model built around them gets the same error
    from the engine."""
    from agentsim.errors import ModelError

    s = model()
    delayed = dataclasses.replace(s.algorithm, self_term="delayed")
    m = dataclasses.replace(s, algorithm=delayed, clocks=Clocks(Clock(1.0), Clock(1.0)))
    with pytest.raises(ModelError, match="asynchronous clocks need a fresh self term"):
        simulate(m, "des")


def test_record_every_keeps_every_such_sample():
    m = model(clocks={"offset": "random", "drift": 0.1}, iterations=40)
    every = run(m).x
    np.testing.assert_array_equal(run(dataclasses.replace(m, record_every=4)).x, every[::4])


def test_the_agreement_closed_form_is_not_claimed_for_agents_on_their_own_clocks():
    """The closed form (docs/model.md, "Where the network agrees") counts delays in common
    iterations: leaders on a 5 s clock over 3 s links agree elsewhere than it says."""
    from agentsim.analysis.agreement import agreement

    m = model(clocks={"leaders": {"period": 5.0}}, iterations=1500, leader_latency=3.0)
    x = simulate(m, "des").x[-1]
    assert np.ptp(x) < 1e-9
    found = agreement(m)
    assert not found.applies and "asynchronous" in found.reason, found
    sync = model(iterations=1500, leader_latency=3.0)
    claimed = agreement(sync).value
    assert np.abs(claimed - x).max() > 1e-3, "the synchronous value is not this run's"
