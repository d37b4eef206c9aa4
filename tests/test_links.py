"""Both engines over drawn channels (docs/model.md, "Channels beyond uniform latency"), checked
against the message trace: latency, loss, bursts, order, per-link delays, outages, the delayed
self term, a run recomputed from its trace, engine agreement, the convex hull and the seed."""

from __future__ import annotations

import dataclasses
import math
from functools import cache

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
    Empirical,
    Exponential,
    GilbertElliott,
    Latency,
    LinkFault,
    Lognormal,
    Medium,
    Quantize,
    Uniform,
)
from agentsim.channels.stream import fault_iterations
from agentsim.delays import delays_capped
from agentsim.engines.base import inboxes_for, link_stream, usable_delays
from agentsim.result import LOST

ENGINES = ("des", "matrix")


@cache
def base(
    iterations: int = 60,
    algorithm: tuple = (),
    sizes: tuple[int, ...] = (4, 4, 4),
    leaders: str = "path",
    dim: int = 1,
):
    """A small model on constant channels (1 s in the clusters, 3 s between leaders)."""
    data = {
        "name": "links",
        "seed": 5,
        "time": {"iterations": iterations},
        "clusters": {"sizes": list(sizes), "graph": "path", "latency": 1.0},
        "leaders": {"graph": leaders, "latency": 3.0},
        "algorithm": dict(algorithm),
        "initial": {"dim": dim},
    }
    return build_model(parse_scenario(data))


def run(model, engine: str = "des"):
    result = simulate(model, engine, trace=True)
    assert result.trace is not None
    return result


def leader_rows(model, trace) -> np.ndarray:
    leaders = model.network.leaders
    return np.isin(trace.sender, leaders) & np.isin(trace.receiver, leaders)


def links_of(trace) -> dict[tuple[int, int], np.ndarray]:
    """The rows of each directed link ``(sender, receiver)``, in send order."""
    out: dict[tuple[int, int], list[int]] = {}
    for n, (j, i) in enumerate(zip(trace.sender.tolist(), trace.receiver.tolist(), strict=True)):
        out.setdefault((j, i), []).append(n)
    return {key: np.array(rows) for key, rows in out.items()}


def before(model) -> np.ndarray:
    return np.zeros_like(model.initial) if model.history == "zero" else model.initial


def recompute(model, trace) -> np.ndarray:
    """``x(0 .. iterations)`` from the trace, the algorithm's terms and the faults alone.

    At iteration ``k`` the link ``j -> i`` holds the message of largest ``sent`` among those
    with ``0 <= usable <= k``, or :func:`before` until the first; self terms read the
    recomputed trajectory (``before`` for ``t < 0``); an agent down at ``k`` keeps ``x(k)``.
    """
    update = model.algorithm.update(model, usable_delays(model))
    n, iterations, dim = model.network.n_agents, model.iterations, model.dim
    prior = before(model)
    down = np.zeros((iterations, n), dtype=bool)
    for f in model.faults:
        if isinstance(f, AgentFault):
            first, stop = fault_iterations(f, model.dt, iterations)
            down[first:stop, f.agent] = True
    x = np.empty((iterations + 1, n, dim))
    x[0] = model.initial
    key = trace.receiver * n + trace.sender
    for k in range(iterations):
        held = np.broadcast_to(prior[None, :, :], (n, n, dim)).copy()  # [i, j]
        ok = np.flatnonzero((trace.usable >= 0) & (trace.usable <= k))
        order = ok[np.lexsort((trace.sent[ok], key[ok]))]
        last = np.flatnonzero(np.diff(np.append(key[order], -1)) != 0)  # freshest per link
        rows = order[last]
        held[trace.receiver[rows], trace.sender[rows]] = trace.value[rows]
        new = np.zeros((n, dim))
        for t in update.messages:
            c = t.matrices[0 if t.at is None else t.at[k]].toarray()
            new += np.einsum("ij,ijd->id", c, held)
        for s in update.selves:
            c = s.diagonals[0 if s.at is None else s.at[k]]
            new += c[:, None] * (x[k - s.delay] if k >= s.delay else prior)
        new[down[k]] = x[k][down[k]]
        x[k + 1] = new
    return x


# --- each feature, from the trace ---------------------------------------------------------

DISTRIBUTIONS = {
    "uniform": (Latency(Uniform(5.0, 15.0)), 5.0, 15.0),
    "exponential": (Latency(Exponential(2.0, 4.0), max=20.0), 2.0, 20.0),
    "lognormal": (Latency(Lognormal(6.0, 0.5), max=25.0), 0.0, 25.0),
    "empirical": (Latency(Empirical((2.0, 7.0, 11.0), (1.0, 2.0, 1.0))), 2.0, 11.0),
}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("name", sorted(DISTRIBUTIONS))
def test_trace_delays_lie_within_each_distribution_and_report_its_mean(name, engine):
    latency, low, high = DISTRIBUTIONS[name]
    m = over(base(250), leaders=Medium(latency))
    result = run(m, engine)
    t = result.trace
    rows = leader_rows(m, t) & (t.usable < m.iterations)
    d = t.usable[rows] - t.sent[rows]
    assert d.min() >= math.ceil(low) and d.max() <= math.ceil(high)
    report = next(r for r in result.channels if r.name == "leaders")
    n = int(rows.sum())
    assert low <= report.latency_min and report.latency_max <= high
    draws = latency.sample(np.random.default_rng(0).random(200_000))
    assert abs(report.latency_mean - draws.mean()) <= 5 * draws.std() / math.sqrt(n)
    # the delays are the ceilings of latencies averaging the reported mean
    assert report.latency_mean <= d.mean() + 0.5 and d.mean() <= report.latency_mean + 1.5
    if name == "empirical":
        assert set(np.unique(d).tolist()) == {2, 7, 11}
        assert (d == 7).mean() == pytest.approx(0.5, abs=5 * math.sqrt(0.25 / n))
    # the cluster channels stay constant: 1 s, usable exactly one iteration later
    inside = ~leader_rows(m, t) & (t.usable < m.iterations)
    assert (t.usable[inside] - t.sent[inside] == 1).all()


@pytest.mark.parametrize("engine", ENGINES)
def test_exact_multiples_map_exactly_on_both_engines(engine):
    """Latencies that are whole multiples of ``dt = 0.1`` (0.3 s, 0.7 s, 1.1 s), never one
    iteration more; 0.30000001 s is one more."""
    values = (0.1 * 3, 0.7, 1.1, 0.30000001)
    m = dataclasses.replace(base(60), dt=0.1)
    m = over(m, leaders=Medium(Latency(Empirical(values, (1.0,) * 4))))
    t = run(m, engine).trace
    rows = leader_rows(m, t) & (t.usable < m.iterations)
    assert set((t.usable[rows] - t.sent[rows]).tolist()) == {3, 4, 7, 11}
    inside = ~leader_rows(m, t) & (t.usable < m.iterations)
    assert set((t.usable[inside] - t.sent[inside]).tolist()) == {10}  # 1 s at dt 0.1


@pytest.mark.parametrize("engine", ENGINES)
def test_the_lost_fraction_is_the_loss_probability_within_a_few_sigma(engine):
    p = 0.3
    m = over(base(300), clusters=Medium(Latency(Constant(1.0)), loss=Bernoulli(p)))
    result = run(m, engine)
    t = result.trace
    inside = ~leader_rows(m, t)
    lost = t.usable[inside] == LOST
    n = lost.size
    assert abs(lost.mean() - p) <= 4 * math.sqrt(p * (1 - p) / n)
    assert (t.usable[~inside] != LOST).all(), "the leaders' channel loses nothing"
    assert sum(r.lost for r in result.channels) == int(lost.sum())


@pytest.mark.parametrize("engine", ENGINES)
def test_gilbert_elliott_mean_burst_is_one_over_bad_to_good(engine):
    ge = GilbertElliott(0.05, 0.25)
    m = over(base(500), clusters=Medium(Latency(Uniform(0.5, 2.0)), loss=ge))
    t = run(m, engine).trace
    bursts = []
    for (j, i), rows in links_of(t).items():
        if j in m.network.leaders and i in m.network.leaders:
            continue
        lost = (t.usable[rows] == LOST).astype(int)
        assert (np.diff(t.sent[rows]) == 1).all(), "a link sends every iteration"
        edges = np.diff(np.concatenate([[0], lost, [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        bursts += [b - a for a, b in zip(starts, stops, strict=True) if b < lost.size]
    bursts = np.array(bursts)
    mean, std = 1 / ge.bad_to_good, math.sqrt(1 - ge.bad_to_good) / ge.bad_to_good
    assert bursts.size > 300
    assert abs(bursts.mean() - mean) <= 5 * std / math.sqrt(bursts.size)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("loss", [None, Bernoulli(0.2)])
def test_fifo_links_never_deliver_out_of_order(engine, loss):
    latency = Latency(Exponential(1.0, 6.0), max=30.0)
    results = {}
    for order in ("fifo", "any"):
        m = over(base(200), leaders=Medium(latency, order=order, loss=loss))
        results[order] = run(m, engine)
    t = results["fifo"].trace
    for (j, i), rows in links_of(t).items():
        u = t.usable[rows]
        u = u[u != LOST]
        assert (np.diff(u) >= 0).all(), (j, i)
    overtaken = 0  # messages a later one of their link overtakes: none on fifo
    for rows in links_of(results["any"].trace).values():
        u = results["any"].trace.usable[rows]
        u = u[u != LOST]
        later = np.minimum.accumulate(u[::-1])[::-1]  # the earliest usable from here on
        overtaken += int((u[:-1] > later[1:]).sum())
    assert overtaken > 20, "the same draws reorder without fifo"
    fifo = next(r for r in results["fifo"].channels if r.name == "leaders")
    anyorder = next(r for r in results["any"].channels if r.name == "leaders")
    assert fifo.lost == anyorder.lost and fifo.sent == anyorder.sent
    # fifo holds messages back, so they arrive in bunches: of a bunch the freshest is taken
    bunched = 0
    for rows in links_of(t).values():
        u = t.usable[rows]
        bunched += int((np.diff(u[u != LOST]) == 0).sum())
    assert bunched > 0
    # in seconds: a message's arrival is held until its link's previous one not lost has
    # arrived (as on agents' own clocks), and its usable iteration is the first at or after it
    free = results["any"].trace
    held = 0
    for (j, i), rows in links_of(t).items():
        ok = rows[~np.isnan(t.arrival_time[rows])]
        drawn = free.arrival_time[links_of(free)[j, i]]
        assert np.array_equal(np.isnan(drawn), np.isnan(t.arrival_time[rows]))
        want = np.maximum.accumulate(drawn[~np.isnan(drawn)])
        assert np.array_equal(t.arrival_time[ok], want), (j, i)
        held += int((want > drawn[~np.isnan(drawn)]).sum())
        first = np.ceil(t.arrival_time[ok] / m.dt - 1e-9).astype(np.int64)
        np.testing.assert_array_equal(np.minimum(first, t.sent[ok] + m.iterations), t.usable[ok])
    assert held > 20


@pytest.mark.parametrize("engine", ENGINES)
def test_per_link_latency_is_constant_on_each_link_and_differs_between_links(engine):
    m = over(
        base(80, sizes=(5, 5, 5, 5)),
        leaders=Medium(Latency(Lognormal(10.0, 0.6), per="link")),
        clusters=Medium(Latency(Uniform(0.0, 12.0), per="link")),
    )
    t = run(m, engine).trace
    delays = {}
    for key, rows in links_of(t).items():
        d = (t.usable[rows] - t.sent[rows])[t.usable[rows] < m.iterations]
        assert d.size and (d == d[0]).all(), key
        delays[key] = int(d[0])
    assert len(set(delays.values())) >= 6, "heterogeneous across links"
    pairs = [(j, i) for j, i in delays if (i, j) in delays]
    assert any(delays[j, i] != delays[i, j] for j, i in pairs), "each direction draws once"


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("who", ["follower", "leader"])
def test_a_crashed_agent_is_frozen_sends_nothing_and_recovers(engine, who):
    m0 = base(60)
    agent = int(m0.network.leaders[1]) if who == "leader" else 6
    m = over(
        m0,
        leaders=Medium(Latency(Uniform(2.0, 4.0))),
        faults=(AgentFault(agent, 10.0, 25.0),),
    )
    result = run(m, engine)
    x, t = result.x[:, agent], result.trace
    assert (x[10:26] == x[10]).all(), "frozen from its first down iteration to its restart"
    assert not np.allclose(x[25], x[26]) and not np.allclose(x[9], x[10])
    mine = t.sender == agent
    sent = t.sent[mine]
    assert not ((sent >= 10) & (sent < 25)).any(), "it sends nothing while down"
    assert set(sent.tolist()) == set(range(10)) | set(range(25, 60))
    hears = t.sent[t.receiver == agent]
    assert ((hears >= 10) & (hears < 25)).any(), "the others still send to it"
    clean = run(over(m0, leaders=Medium(Latency(Uniform(2.0, 4.0)))), engine)
    np.testing.assert_array_equal(clean.x[:11], result.x[:11])  # nothing changes before
    fanout = int(mine.sum()) // 45
    assert sum(r.sent for r in clean.channels) - sum(r.sent for r in result.channels) == (
        15 * fanout
    )


@pytest.mark.parametrize("engine", ENGINES)
def test_an_agent_that_never_recovers_stays_frozen(engine):
    m = over(base(40), leaders=Medium(Latency(Uniform(2.0, 4.0))), faults=(AgentFault(2, 5.5),))
    result = run(m, engine)
    assert (result.x[6:, 2] == result.x[6, 2]).all()
    assert result.trace.sent[result.trace.sender == 2].max() == 5


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("case", ["leaders, two_time_scale", "leader-follower, flat"])
def test_a_link_outage_loses_exactly_the_messages_sent_during_it_both_ways(engine, case):
    if case.startswith("leaders"):
        m0 = base(60)
        a, b = int(m0.network.leaders[0]), int(m0.network.leaders[1])
    else:
        m0 = base(60, algorithm=(("name", "flat"),))
        a, b = int(m0.network.leaders[1]), int(m0.network.leaders[1]) + 1
    m = over(
        m0,
        leaders=Medium(Latency(Uniform(1.0, 6.0))),
        clusters=Medium(Latency(Exponential(0.0, 2.0))),
        faults=(LinkFault(b, a, 12.0, 30.5),),
    )
    t = run(m, engine).trace
    on = ((t.sender == a) & (t.receiver == b)) | ((t.sender == b) & (t.receiver == a))
    during = (t.sent >= 12) & (t.sent < 31)
    np.testing.assert_array_equal(t.usable == LOST, on & during)
    assert {(int(s), int(r)) for s, r in zip(t.sender[on], t.receiver[on], strict=True)} == {
        (a, b),
        (b, a),
    }
    assert int((on & during).sum()) == 2 * 19


@pytest.mark.parametrize("engine", ENGINES)
def test_the_delayed_self_term_uses_the_nominal_delay(engine):
    """Eq. (1)-(2) by hand, from the trace and the network's weights: with jittered channels
    the self term reads ``x(k - ceil(nominal / dt))``, never the mean's or a drawn delay."""
    m = over(
        base(50),
        leaders=Medium(Latency(Uniform(1.0, 9.0), nominal_seconds=6.0)),  # mean 5, nominal 6
        clusters=Medium(Latency(Uniform(0.5, 3.5), nominal_seconds=3.0)),  # mean 2, nominal 3
    )
    result = run(m, engine)
    x, t, net = result.x, result.trace, m.network
    gamma, beta = m.gamma, m.beta
    w = net.weight_matrix().toarray()
    leaders = net.leaders.tolist()

    def heard(i: int, j: int, k: int) -> np.ndarray:
        rows = np.flatnonzero(
            (t.receiver == i) & (t.sender == j) & (t.usable >= 0) & (t.usable <= k)
        )
        return m.initial[j] if not rows.size else t.value[rows[np.argmax(t.sent[rows])]]

    def own(i: int, k: int, s: int) -> np.ndarray:
        return x[k - s, i] if k >= s else m.initial[i]

    def error(s_leader: int, s_cluster: int) -> float:
        worst = 0.0
        for k in range(m.iterations):
            v = net.leader_matrices[int(net.schedule.at[k])].toarray()
            for a, lead in enumerate(leaders):
                mix = v[a, a] * own(lead, k, s_leader) + sum(
                    v[a, b] * heard(lead, leaders[b], k) for b in range(len(leaders)) if b != a
                )
                want = (1 - beta) * x[k, lead] + beta * mix
                worst = max(worst, float(np.abs(want - x[k + 1, lead]).max()))
            for i in range(net.n_agents):
                if i in leaders:
                    continue
                lead = leaders[net.cluster[i]]
                mix = w[i, i] * own(i, k, s_cluster) + sum(
                    w[i, j] * heard(i, j, k) for j in np.flatnonzero(w[i]) if j != i
                )
                want = (1 - gamma) * mix + gamma * heard(i, lead, k)
                worst = max(worst, float(np.abs(want - x[k + 1, i]).max()))
        return worst

    assert error(6, 3) < 1e-12
    assert error(5, 3) > 1e-6, "not the mean's delay on the leaders"
    assert error(6, 2) > 1e-6, "not the mean's delay in the clusters"


# --- the whole run -------------------------------------------------------------------------

JITTER_LOSS_QUANTIZE = {
    "leaders": Medium(
        Latency(Lognormal(4.0, 0.7), max=15.0), loss=Bernoulli(0.2), quantize=Quantize(0.05)
    ),
    "clusters": (
        Medium(Latency(Uniform(0.0, 3.0)), loss=GilbertElliott(0.1, 0.4)),
        Medium(
            Latency(Exponential(0.5, 1.0), per="link"),
            order="fifo",
            quantize=Quantize(0.1, "dither"),
        ),
        Medium(Latency(Empirical((0.0, 1.0, 2.5), (1.0, 1.0, 2.0))), loss=Bernoulli(0.1)),
    ),
}
ALGORITHMS = {
    "delayed": (("self_term", "delayed"),),
    "fresh": (("self_term", "fresh"),),
    "flat": (("name", "flat"), ("alpha", 0.8)),
}


@pytest.mark.parametrize("history", ["initial", "zero"])
@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
@pytest.mark.parametrize("engine", ENGINES)
def test_a_run_is_recomputed_from_its_trace(engine, algorithm, history):
    m = over(
        base(60, algorithm=ALGORITHMS[algorithm], dim=2),
        **JITTER_LOSS_QUANTIZE,
        faults=(AgentFault(5, 8.0, 20.0), LinkFault(0, 4, 30.0, 40.0)),
        history=history,
        seed=7,
    )
    result = run(m, engine)
    t = result.trace
    assert (t.usable == LOST).sum() > 50 and (t.usable - t.sent > 3).any()
    np.testing.assert_allclose(recompute(m, t), result.x, rtol=0, atol=1e-12)
    # and the check can fail: messages usable one iteration later, or one sender's values
    # changed, break it
    usable = np.where(t.usable >= 0, t.usable + 1, t.usable)
    value = t.value + 0.5 * (t.sender == 2)[:, None]
    for u, v in ((usable, t.value), (t.usable, value)):
        wrong = dataclasses.replace(t, usable=u, value=v)
        assert np.abs(recompute(m, wrong) - result.x).max() > 1e-9


def test_quantized_messages_carry_rounded_values_and_senders_keep_exact_states():
    m = over(base(40), leaders=Medium(Latency(Constant(3.0)), quantize=Quantize(0.25)))
    result = run(m)
    t, x = result.trace, result.x
    rows = leader_rows(m, t)
    np.testing.assert_array_equal(
        t.value[rows], 0.25 * np.rint(x[t.sent[rows], t.sender[rows]] / 0.25)
    )
    np.testing.assert_array_equal(t.value[~rows], x[t.sent[~rows], t.sender[~rows]])
    assert not np.allclose(x[:, m.network.leaders] / 0.25, np.rint(x[:, m.network.leaders] / 0.25))


def assert_engines_agree(m) -> tuple:
    des, matrix = run(m, "des"), run(m, "matrix")
    np.testing.assert_allclose(des.x, matrix.x, rtol=0, atol=1e-12)
    for name in ("sender", "receiver", "sent", "usable", "sent_time", "arrival_time"):
        a, b = getattr(des.trace, name), getattr(matrix.trace, name)
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name
    np.testing.assert_allclose(des.trace.value, matrix.trace.value, rtol=0, atol=1e-12)
    if not m.ideal_channels:  # the matrix engine counts messages only over drawn channels
        assert des.messages == matrix.messages
    assert len(des.channels) == len(matrix.channels)
    for a, b in zip(des.channels, matrix.channels, strict=True):
        assert a.summary() == b.summary() and a.name == b.name
        for key in ("delivered", "lost", "stale"):
            np.testing.assert_array_equal(a.per_iteration[key], b.per_iteration[key])
    return des, matrix


@st.composite
def latencies(draw) -> Latency:
    kind = draw(st.sampled_from(["constant", "uniform", "exponential", "lognormal", "empirical"]))
    small = st.integers(0, 12).map(lambda n: n / 2)
    if kind == "constant":
        return Latency(Constant(draw(small)))
    if kind == "uniform":
        low = draw(small)
        dist = Uniform(low, low + draw(small))
    elif kind == "exponential":
        dist = Exponential(draw(small), draw(st.floats(0.1, 4.0)))
    elif kind == "lognormal":
        dist = Lognormal(draw(st.floats(0.2, 5.0)), draw(st.floats(0.0, 1.2)))
    else:
        values = draw(st.lists(small, min_size=1, max_size=4, unique=True))
        dist = Empirical(tuple(values), tuple(float(n + 1) for n in range(len(values))))
    cap = draw(st.one_of(st.just(math.inf), st.floats(dist.minimum, dist.minimum + 8)))
    per = draw(st.sampled_from(["message", "link"]))
    nominal = draw(st.one_of(st.none(), small))
    return Latency(dist, max=cap, per=per, nominal_seconds=nominal)


@st.composite
def media(draw) -> Medium:
    loss = draw(
        st.sampled_from(
            [
                None,
                Bernoulli(0.0),
                Bernoulli(0.25),
                GilbertElliott(0.2, 0.4),
                GilbertElliott(0.3, 0.5, 0.1, 0.8),
            ]
        )
    )
    quantize = draw(st.sampled_from([None, Quantize(0.1), Quantize(0.3, "dither")]))
    order = draw(st.sampled_from(["any", "fifo"]))
    return Medium(draw(latencies()), order=order, loss=loss, quantize=quantize)


@st.composite
def channel_models(draw):
    algorithm = draw(st.sampled_from(sorted(ALGORITHMS)))
    sizes = tuple(draw(st.lists(st.integers(1, 4), min_size=1, max_size=3)))
    leaders = draw(st.sampled_from(["path", "complete"]))
    m0 = base(25, ALGORITHMS[algorithm], sizes, leaders, draw(st.integers(1, 2)))
    n, lead = m0.network.n_agents, m0.network.leaders.tolist()
    faults = []
    for _ in range(draw(st.integers(0, 2))):
        start = draw(st.integers(0, 20))
        end = draw(st.one_of(st.just(math.inf), st.integers(start + 1, 30).map(float)))
        if draw(st.booleans()):
            faults.append(AgentFault(draw(st.integers(0, n - 1)), float(start), end))
        elif len(lead) > 1:
            faults.append(LinkFault(lead[0], lead[1], float(start), end))
        elif sizes[0] > 1:
            faults.append(LinkFault(0, 1, float(start), end))
    per_cluster = draw(st.booleans())
    clusters = tuple(draw(media()) for _ in sizes) if per_cluster else draw(media())
    return over(
        m0,
        leaders=draw(media()),
        clusters=clusters,
        faults=faults,
        seed=draw(st.integers(0, 2**16)),
        history=draw(st.sampled_from(["initial", "zero"])),
    )


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
@given(m=channel_models())
def test_both_engines_agree_on_every_combination_of_features(m):
    des, matrix = assert_engines_agree(m)
    np.testing.assert_allclose(recompute(m, des.trace), matrix.x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
def test_both_engines_agree_on_a_switching_leader_graph_with_everything_on(algorithm):
    data = {
        "name": "switch",
        "seed": 2,
        "time": {"iterations": 40},
        "clusters": {"sizes": [3, 1, 4], "graph": "path", "latency": 1.0},
        "leaders": {"graph": "switching", "graphs": ["path", "complete"], "period": 3},
        "algorithm": dict(ALGORITHMS[algorithm]),
    }
    m = over(
        build_model(parse_scenario(data)),
        **JITTER_LOSS_QUANTIZE,
        faults=(AgentFault(4, 3.0, 9.0), LinkFault(0, 3, 5.0, 20.0)),
    )
    assert_engines_agree(m)


def drawn(model, trace) -> tuple[np.ndarray, np.ndarray]:
    """Each row's latency (seconds) and usable iteration as a fresh channel stream of ``model``
    draws them, replayed apart from any engine."""
    update = model.algorithm.update(model, usable_delays(model))
    inboxes = inboxes_for(model, update)
    stream = link_stream(model, update, inboxes)
    latency = np.empty((model.iterations, stream.sender.size))
    usable = np.empty((model.iterations, stream.sender.size), dtype=np.int64)
    for k in range(model.iterations):
        sends = stream.draw(k)
        latency[k], usable[k] = sends.latency, sends.usable
    link = stream.link_of_slot[inboxes.slots(trace.receiver, trace.sender)]
    return latency[trace.sent, link], usable[trace.sent, link]


@pytest.mark.parametrize("engine", ENGINES)
def test_trace_times_are_the_sent_time_and_the_latency_the_stream_drew(engine):
    """dt = 0.5 s.  Every row's arrival is its sent time plus the latency drawn for that
    message, not rounded to iterations, NaN exactly when it is lost; one in flight at the end
    keeps its own; a fifo link's message held behind an earlier one arrives with it."""
    dt = 0.5
    fifo = Medium(Latency(Uniform(0.0, 4.0)), order="fifo", quantize=Quantize(0.1, "dither"))
    clusters = (*JITTER_LOSS_QUANTIZE["clusters"][::2], fifo)
    m = over(
        dataclasses.replace(base(40), dt=dt),
        leaders=JITTER_LOSS_QUANTIZE["leaders"],
        clusters=clusters,
        faults=(AgentFault(3, 5.0, 9.0),),
        seed=11,
    )
    t = run(m, engine).trace
    latency, usable = drawn(m, t)
    np.testing.assert_array_equal(usable, t.usable)  # the rows are the stream's messages
    assert np.array_equal(t.sent_time, t.sent * dt)
    lost = t.usable == LOST
    assert lost.any() and not lost.all()
    assert np.array_equal(np.isnan(t.arrival_time), lost)
    on_fifo = m.network.cluster[t.receiver] == 2
    on_fifo &= m.network.cluster[t.sender] == 2
    free = ~lost & ~on_fifo
    assert np.array_equal(t.arrival_time[free], t.sent_time[free] + latency[free])
    seconds = t.arrival_time[~lost] - t.sent_time[~lost]
    assert (np.abs(seconds / dt - np.rint(seconds / dt)) > 1e-6).any()  # not whole iterations
    # fifo: a message usable later than its latency says (held behind an earlier one) arrives
    # when that one does, in seconds: the link's running latest arrival
    held = ~lost & (t.usable > t.sent + delays_capped(latency, dt, m.iterations))
    assert held.any() and on_fifo[held].all()
    for (j, i), rows in links_of(t).items():
        ok = rows[~lost[rows]]
        if on_fifo[ok].any():
            want = np.maximum.accumulate(t.sent_time[ok] + latency[ok])
            assert np.array_equal(t.arrival_time[ok], want), (j, i)
    assert (t.arrival_time[held] > t.sent_time[held] + latency[held]).all()
    late = (t.usable >= m.iterations) & ~held
    assert late.any() and (t.arrival_time[late] > (m.iterations - 1) * dt).all()


# --- invariants ----------------------------------------------------------------------------

HULL_CASES = {
    "jitter": {
        "leaders": Medium(Latency(Uniform(0.0, 12.0))),
        "clusters": Medium(Latency(Exponential(0.0, 3.0))),
    },
    "loss": {
        "leaders": Medium(Latency(Uniform(1.0, 5.0)), loss=Bernoulli(0.5)),
        "clusters": Medium(Latency(Constant(1.0)), loss=GilbertElliott(0.3, 0.2)),
    },
    "faults": {
        "leaders": Medium(Latency(Lognormal(3.0, 1.0), per="link")),
        "faults": (AgentFault(0, 5.0, 40.0), AgentFault(6, 0.0), LinkFault(4, 8, 0.0, 70.0)),
    },
}


@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
@pytest.mark.parametrize("case", sorted(HULL_CASES))
def test_without_quantization_every_state_stays_in_the_initial_convex_hull(case, algorithm):
    m = over(base(80, ALGORITHMS[algorithm], dim=2), **HULL_CASES[case], seed=3)
    x = run(m, "matrix").x
    lo, hi = m.initial.min(axis=0), m.initial.max(axis=0)
    assert (x >= lo - 1e-12).all() and (x <= hi + 1e-12).all()
    assert np.ptp(x[-1], axis=0).max() < np.ptp(m.initial, axis=0).min(), "and it contracts"


def test_with_zero_history_the_hull_is_that_of_the_initial_values_and_zero():
    m = over(base(60, dim=2), **HULL_CASES["loss"], history="zero")
    m = dataclasses.replace(m, initial=np.abs(m.initial) + 1.0)  # all positive, so 0 is outside
    x = run(m, "matrix").x
    assert x.min() < m.initial.min() - 0.1, "zeros pull the states out of the initial hull"
    assert x.min() >= 0.0 and (x <= m.initial.max(axis=0) + 1e-12).all()


def grid_hull(initial: np.ndarray, step: float, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """The smallest interval, per component, that holds the initial values and is closed under
    rounding: nearest ``[min(m, q(m)), max(M, q(M))]``, dither ``[floor(m), ceil(M)]`` (on the
    grid of ``step``)."""
    lo, hi = initial.min(axis=0), initial.max(axis=0)
    if mode == "nearest":
        return np.minimum(lo, step * np.rint(lo / step)), np.maximum(hi, step * np.rint(hi / step))
    return step * np.floor(lo / step), step * np.ceil(hi / step)


@pytest.mark.parametrize("algorithm", sorted(ALGORITHMS))
@pytest.mark.parametrize("mode", ["nearest", "dither"])
@pytest.mark.parametrize("step", [0.3, 0.7, 2.5])
def test_with_quantization_states_stay_within_the_rounded_hull(step, mode, algorithm):
    """Nearest rounding moves a value by at most ``step / 2``, and never past the rounding of
    the extreme initial value: the states stay within ``step / 2`` of the hull.  Dithering
    moves a value up to (not including) a whole ``step``: within ``step``, not ``step / 2``."""
    medium = Medium(Latency(Uniform(0.0, 4.0)), loss=Bernoulli(0.2), quantize=Quantize(step, mode))
    m = over(base(80, ALGORITHMS[algorithm], dim=2), leaders=medium, clusters=medium, seed=4)
    x = run(m, "matrix").x
    lo0, hi0 = m.initial.min(axis=0), m.initial.max(axis=0)
    lo, hi = grid_hull(m.initial, step, mode)
    assert (x >= lo - 1e-12).all() and (x <= hi + 1e-12).all()
    slack = step / 2 if mode == "nearest" else step
    assert (x > lo0 - slack).all() and (x < hi0 + slack).all()
    assert (lo0 - lo <= slack + 1e-12).all() and (hi - hi0 <= slack + 1e-12).all()


def test_dither_can_leave_the_hull_by_more_than_half_a_step():
    """A lone leader holds 10.1, 0.1 above the grid: dithering rounds its messages up to 11,
    0.9 above it, with probability 0.1, and its follower (gamma = 1) takes them as they come."""
    step = 1.0
    m0 = base(30, (("gamma", 1.0),), sizes=(2,))
    initial = np.array([[10.1], [0.0]])
    medium = Medium(Latency(Constant(1.0)), quantize=Quantize(step, "dither"))
    m = dataclasses.replace(over(m0, leaders=medium, clusters=medium, seed=0), initial=initial)
    x = run(m, "des").x
    assert x.max() == 11.0, "gamma = 1: the follower takes its leader's message, rounded up"
    assert x.max() - initial.max() > step / 2


@pytest.mark.parametrize("engine", ENGINES)
def test_same_seed_same_bytes(engine):
    m = over(base(60), **JITTER_LOSS_QUANTIZE, faults=(AgentFault(3, 5.0, 9.0),), seed=11)
    a, b = run(m, engine), run(m, engine)
    assert a.x.tobytes() == b.x.tobytes()
    for name, column in a.trace.arrays().items():
        assert column.tobytes() == b.trace.arrays()[name].tobytes(), name
    assert [r.summary() for r in a.channels] == [r.summary() for r in b.channels]
    # a SeedSequence is not consumed by a run: a fresh model of the same seed is the same
    fresh = dataclasses.replace(m, channel_seed=np.random.SeedSequence(11))
    assert run(fresh, engine).x.tobytes() == a.x.tobytes()


def test_another_channel_seed_changes_the_trajectory_not_the_network_or_initial_values():
    m0 = base(60)
    initial, weights = m0.initial.copy(), m0.network.weight_matrix().toarray()
    a = run(over(m0, **JITTER_LOSS_QUANTIZE, seed=1), "matrix")
    b = run(over(m0, **JITTER_LOSS_QUANTIZE, seed=2), "matrix")
    assert not np.array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.x[0], b.x[0])
    assert a.model.network is b.model.network is m0.network
    np.testing.assert_array_equal(m0.initial, initial)
    np.testing.assert_array_equal(m0.network.weight_matrix().toarray(), weights)
    # and the constant channels run as before: a drawn-but-ideal model is not a different one
    ideal = over(m0, leaders=Medium.constant(3.0), clusters=Medium.constant(1.0))
    assert ideal.ideal_channels
    assert run(ideal, "des").x.tobytes() == run(m0, "des").x.tobytes()


def test_delays_beyond_the_matrix_arrival_ring_wait_apart_and_still_agree():
    """Latencies up to 150 s: longer than the matrix engine's arrival ring (DEPTH iterations),
    so those messages wait in its late list; both engines, the trace and the counts agree."""
    from agentsim.engines.matrix import DEPTH

    leaders = Medium(Latency(Uniform(0.0, 150.0)), loss=Bernoulli(0.1))
    m = over(base(240), leaders=leaders, seed=3)
    des, matrix = run(m, "des"), run(m, "matrix")
    late = (des.trace.usable - des.trace.sent >= DEPTH) & (des.trace.usable < m.iterations)
    assert late.sum() > 50
    np.testing.assert_allclose(des.x, matrix.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(recompute(m, des.trace), matrix.x, rtol=0, atol=1e-12)
    assert des.messages == matrix.messages and des.messages["stale"] > 0
    for a, b in zip(des.channels, matrix.channels, strict=True):
        assert a.summary() == b.summary()
