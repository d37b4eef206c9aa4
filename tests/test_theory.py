"""Section III's quantities by hand, and the simulation inside the bounds the paper proves.

Norms (agentsim/analysis/theory.py, "The norm"): the bounds are read with the spectral
norm of the ``(n, dim)`` matrices.  The property tests compare like with like
twice over:

1. the lemma's own quantity: ``||X(k) - 1 xbar(k)^T||_2`` (:func:`theory.spread`)
   against ``rate^k ||X(0)||_2``;
2. the per-agent series :func:`bounds.measured` returns, through
   ``max_i ||x_i - xbar|| <= ||X - 1 xbar^T||_2`` (a row's norm is at most the
   spectral norm) and ``max_{a,b} ||x_a - x_b|| <= 2 max_a ||x_a - xbar||`` (the
   ``leaders`` and ``global`` measures, bounded by twice Lemma 2 and Theorem 1).
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import replace
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agentsim import build_model, load_scenario, parse_scenario, simulate
from agentsim.analysis import bounds as B
from agentsim.analysis import theory as T
from agentsim.cli import main
from agentsim.errors import AssumptionWarning
from agentsim.network.weights import metropolis_weights, paper_weights

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "scenarios" / "paper_small.toml"
LARGE = ROOT / "scenarios" / "paper_large.toml"
GOLDEN = (1 + math.sqrt(5)) / 6  # sigma_2 of the Metropolis ring of 5: 1/3 + 2/3 cos(72 deg)
ATOL = 1e-9


def model_of(data: dict, overrides=()):
    base = {"name": "t", "seed": 1, "time": {"iterations": 40}}
    for key, value in data.items():
        base[key] = {**base.get(key, {}), **value} if isinstance(value, dict) else value
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AssumptionWarning)
        return build_model(parse_scenario(base, overrides=overrides))


def explicit(values, **over) -> dict:
    """Two clusters of 3 (followers on a path), complete leader graph, given 1-d values."""
    data = {
        "clusters": {"count": 2, "size": 3, "graph": "path", "latency": 0.0},
        "leaders": {"graph": "complete", "latency": 2.0},
        "algorithm": {"gamma": 0.5, "beta": 0.2},
        "initial": {"values": [[v] for v in values]},
    }
    for key, value in over.items():
        data[key] = {**data[key], **value}
    return data


# ---- the quantities, by hand -------------------------------------------------------------


@pytest.mark.parametrize(
    ("matrix", "expected"),
    [
        (metropolis_weights(nx.path_graph(3)), 2 / 3),  # eigenvalues 1, 2/3, 0
        (metropolis_weights(nx.complete_graph(4)), 0.0),  # J / 4
        (metropolis_weights(nx.cycle_graph(6)), 2 / 3),  # 1/3 + 2/3 cos(2 pi k / 6)
        (metropolis_weights(nx.cycle_graph(5)), GOLDEN),
        (metropolis_weights(nx.cycle_graph(4)), 1 / 3),  # 1, 1/3, 1/3, -1/3
        (paper_weights(nx.cycle_graph(4)), 1 / 3),  # regular: the same matrix
        (metropolis_weights(nx.star_graph(3)), 3 / 4),  # leaves' differences: 3/4
        (metropolis_weights(nx.path_graph(2)), 0.0),
        (np.ones((1, 1)), 0.0),
        (np.zeros((0, 0)), 0.0),
    ],
)
def test_second_singular_value_by_hand(matrix, expected):
    assert T.second_singular_value(matrix) == pytest.approx(expected, abs=1e-12)


def test_second_singular_value_takes_the_largest_magnitude_not_the_second_eigenvalue():
    # Eigenvalues 1 and -0.8: the proof needs |-0.8|, the norm of V on the complement of 1,
    # not "the second largest eigenvalue" (-0.8) the paper's text names.
    assert T.second_singular_value(np.array([[0.1, 0.9], [0.9, 0.1]])) == pytest.approx(0.8)


def test_beta_max_by_hand_and_at_its_limits():
    assert T.beta_max(2 / 3, 10) == pytest.approx(1 - (2 / 3) ** 0.1, rel=1e-12)
    assert T.beta_max(2 / 3, 10) == pytest.approx(0.039735, abs=1e-6)
    assert T.beta_max(GOLDEN, 20) == pytest.approx(0.030398, abs=1e-6)
    assert T.beta_max(0.0, 10) == 1.0  # 1 - exp(-inf)
    assert T.beta_max(0.5, 0) == 1.0  # ln(2)/0 = inf
    assert T.beta_max(1.0, 5) == 0.0 and T.beta_max(1.0, 0) == 0.0  # no beta works


def test_eta_by_hand_and_at_its_limits():
    assert T.eta(0.02, 2 / 3, 10) == pytest.approx(0.98 + (2 / 3) * 0.02 / 0.98**10, rel=1e-12)
    assert T.eta(0.3, 0.5, 0) == pytest.approx(1 - 0.3 * 0.5)  # tau = 0: 1 - beta (1 - delta)
    assert T.eta(1.0, 0.5, 0) == 0.5  # tau = 0, beta = 1: Y(k+1) = V Y(k), rate delta_C
    assert T.eta(0.25, 0.0, 7) == 0.75  # delta_C = 0: 1 - beta
    assert T.eta(1.0, 0.5, 3) is None and T.eta(1.0, 0.0, 3) is None  # divides by 0^tau
    assert T.eta(0.9, 0.5, 400) == math.inf  # beyond the float range, not an overflow error
    # At beta_max the rate is exactly 1: the boundary of Lemma 2's interval.
    assert T.eta(T.beta_max(2 / 3, 10), 2 / 3, 10) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    delta=st.floats(0.0, 0.999),
    tau=st.integers(1, 40),
    beta=st.floats(1e-4, 0.999),
)
def test_eta_below_one_exactly_when_beta_below_beta_max(delta, tau, beta):
    bmax = T.beta_max(delta, tau)
    if abs(beta - bmax) > 1e-9:
        assert (T.eta(beta, delta, tau) < 1) == (beta < bmax)


@pytest.mark.parametrize(
    ("count", "leaders", "delta"),
    [
        (3, {"graph": "path"}, 2 / 3),
        (5, {"graph": "complete"}, 0.0),
        (5, {"graph": "ring"}, GOLDEN),
        (6, {"graph": "ring"}, 2 / 3),
        (5, {"graph": "star"}, 0.8),  # star of 5: w = 1/5 on edges, leaves keep 4/5
        (5, {"graph": "switching", "graphs": ["complete", "ring"], "period": 5}, GOLDEN),
        # Only the graphs the run uses count: 40 iterations never reach graphs[1].
        (3, {"graph": "switching", "graphs": ["complete", "path"], "period": 50}, 0.0),
    ],
)
def test_delta_c_over_the_leader_graphs_used(count, leaders, delta):
    m = model_of({"clusters": {"count": count, "size": 2}, "leaders": leaders})
    assert T.analyse(m).delta_c == pytest.approx(delta, abs=1e-12)


def test_paper_small_satisfies_lemma_2_with_its_complete_leader_graph():
    th = T.analyse(build_model(load_scenario(SMALL)))
    # Three leaders, complete graph, paper weights: V = J/3, so delta_C = 0 and any beta < 1.
    assert th.delta_c == 0.0 and th.beta_max == 1.0 and th.tau == 10
    assert th.eta == pytest.approx(0.9) and th.lemma2_condition
    # Followers on a ring of 19 with weights 1/3: sigma = 1/3 + 2/3 cos(2 pi / 19).
    assert th.sigma == pytest.approx([1 / 3 + 2 / 3 * math.cos(2 * math.pi / 19)] * 3)
    assert th.gamma_over_beta == pytest.approx(5.0) and not th.separated
    assert th.lemma1 == th.lemma3 == th.theorem1 == (None,) * 3 and th.lemma2 is None


def test_paper_small_with_a_path_of_leaders_would_violate_lemma_2():
    th = T.analyse(
        build_model(load_scenario(SMALL, ["leaders.graph='path'", "leaders.weights='metropolis'"]))
    )
    assert th.delta_c == pytest.approx(2 / 3) and th.beta_max == pytest.approx(0.039735, abs=1e-6)
    assert not th.lemma2_condition and "violates" in th.lemma2


def test_paper_large_violates_lemma_2_with_its_ring_of_leaders():
    th = T.analyse(build_model(load_scenario(LARGE)))
    assert th.delta_c == pytest.approx(GOLDEN) and th.tau == 20
    assert th.beta_max == pytest.approx(1 - GOLDEN**0.05, rel=1e-12)  # 0.0304 < beta = 0.05
    assert not th.lemma2_condition and th.eta > 1
    assert th.separated  # gamma / beta = 10
    # tau_a = 2 s: the paper proves nothing for the followers either.
    assert all("tau_a = 2 s = 2 iterations" in r for r in th.lemma1)


# ---- where the paper proves nothing, the output says so -----------------------------------


def test_fresh_self_term_leaves_lemma_2_unproved_only_when_tau_is_positive():
    base = {"clusters": {"count": 3, "size": 3}, "leaders": {"graph": "path", "latency": 3.0}}
    fresh = model_of({**base, "algorithm": {"self_term": "fresh", "beta": 0.01}})
    curves = B.bound_curves(fresh)
    assert curves["leaders"].startswith("not applicable: self_term = 'fresh'")
    assert curves["to_leader_average"].startswith("not applicable: self_term = 'fresh'")
    # The followers' Eq. (1) does not involve the leaders' self term: Lemmas 1 and 3 still hold.
    assert isinstance(curves["followers_0"], np.ndarray)
    assert isinstance(curves["follower_lag_0"], np.ndarray)
    instant = model_of(
        {**base, "algorithm": {"self_term": "fresh"}, "leaders": {"graph": "path", "latency": 0}}
    )
    assert isinstance(B.bound_curves(instant)["leaders"], np.ndarray)  # tau = 0: both readings


def test_fresh_self_term_really_escapes_the_delayed_bound():
    # Why "not applicable" is needed: with x_l(k) as its own term, three leaders on V = J/3
    # (delta_C = 0, eta = 1 - beta) with tau = 2 and beta = 0.5 overshoot 2 eta^k ||X_l(0)||.
    data = {"clusters": {"count": 3, "size": 3}, "leaders": {"graph": "complete", "latency": 2}}
    delayed = model_of({**data, "algorithm": {"beta": 0.5}})
    fresh = replace(delayed, algorithm=replace(delayed.algorithm, self_term="fresh"))
    curve = B.bound_curves(delayed)["leader_spread"]
    spread = B.measured(simulate(fresh, "matrix").x, fresh)["leader_spread"]
    assert np.flatnonzero(spread > curve + ATOL)[0] == 5
    assert isinstance(B.bound_curves(fresh)["leader_spread"], str)


def test_tau_a_leaves_only_its_own_cluster_unproved():
    m = model_of({"clusters": {"count": 3, "size": 4, "latency": [0.0, 2.0, 0.0]}})
    curves = B.bound_curves(m)
    assert "cluster 1 has tau_a = 2 s = 2 iterations" in curves["followers_1"]
    assert "cluster 1" in curves["to_leader_average_1"] and "cluster 1" in curves["intra"]
    for key in ("followers_0", "followers_2", "to_leader_average_0", "leaders"):
        assert isinstance(curves[key], np.ndarray), key


def test_assumption_violations_and_out_of_range_beta_are_not_bounded():
    paper = model_of(
        {
            "allow_assumption_violations": True,
            "leaders": {"graph": "path", "weights": "paper"},
            "clusters": {"count": 3, "size": 3},
        }
    )
    assert "(Assumption 2)" in B.bound_curves(paper)["leaders"]
    steep = model_of(
        {
            "clusters": {"count": 3, "size": 3},
            "leaders": {"graph": "path", "latency": 3.0},
            "algorithm": {"beta": 0.5},
        }
    )
    assert "violates Lemma 2's condition" in B.bound_curves(steep)["leader_spread"]
    lonely = model_of({"clusters": {"sizes": [1, 3]}})
    assert B.bound_curves(lonely)["followers_0"] == "not applicable: cluster 0 has no followers"
    assert isinstance(B.bound_curves(lonely)["to_leader_average_0"], np.ndarray)


# ---- the curves, by hand -----------------------------------------------------------------


def test_curves_by_hand_on_two_clusters_of_three():
    # Agents: cluster 0 = leader 1, followers 3, -1; cluster 1 = leader -1, followers 2, 0.
    m = model_of(explicit([1, 3, -1, -1, 2, 0]))
    th = T.analyse(m)
    assert th.sigma == (0.0, 0.0) and th.delta_c == 0.0  # W_a = J/2 and V = J/2
    assert th.eta == pytest.approx(0.8) and th.p_max == 3.0
    assert th.residual == pytest.approx(2 * 3 * 0.2 / 0.5)
    k = np.arange(41)
    c = B.bound_curves(m)
    np.testing.assert_allclose(c["leader_spread"], 2 * 0.8**k * math.sqrt(2))
    np.testing.assert_allclose(c["leaders"], 4 * 0.8**k * math.sqrt(2))
    np.testing.assert_allclose(c["followers_0"], [math.sqrt(10)] + [0.0] * 40)
    np.testing.assert_allclose(c["follower_lag_0"], np.full(41, 2.4))  # leader at its average
    np.testing.assert_allclose(c["follower_lag_1"], 0.5**k * 2 + 2.4)
    theorem1 = 2 * 0.8**k * math.sqrt(2) + c["followers_1"] + c["follower_lag_1"]
    np.testing.assert_allclose(c["to_leader_average_1"], theorem1)
    np.testing.assert_allclose(c["global"], 2 * c["to_leader_average"])


def test_lemma_2_is_tight_up_to_its_factor_two_when_delta_c_is_zero():
    # V = J/2 kills the delayed term: Y_l(k+1) = (1 - beta) Y_l(k) = eta Y_l(k) exactly.
    m = model_of(explicit([1, 3, -1, -1, 2, 0]))
    x = simulate(m, "matrix").x
    spreads = np.array([T.spread(x[k, m.network.leaders]) for k in range(x.shape[0])])
    np.testing.assert_allclose(spreads / B.bound_curves(m)["leader_spread"], 0.5, rtol=1e-12)


def tight_followers() -> tuple:
    """Followers on a Metropolis path of 3, started on W's eigenvector (1, 0, -1) (value 2/3)."""
    m = model_of(
        {
            "clusters": {"count": 1, "size": 4, "graph": "path", "latency": 0.0},
            "initial": {"values": [[0.0], [1.0], [0.0], [-1.0]]},
            "algorithm": {"gamma": 0.5},
        }
    )
    x = simulate(m, "matrix").x
    followers = m.network.followers(0)
    y = np.array([T.spread(x[k, followers]) for k in range(x.shape[0])])
    return m, y


def test_lemma_1_with_exponent_k_is_attained():
    m, y = tight_followers()
    th = T.analyse(m)
    assert th.sigma[0] == pytest.approx(2 / 3)
    # ||Y(k)|| = (0.5 * 2/3)^k sqrt(2): the proved bound holds with equality.
    np.testing.assert_allclose(y, B.bound_curves(m)["followers_0"], rtol=1e-12)
    np.testing.assert_allclose(y, (1 / 3) ** np.arange(41) * math.sqrt(2), rtol=1e-12)


@pytest.mark.xfail(
    strict=True,
    reason="Lemma 1 as stated, ((1 - gamma) sigma_a)^(k+1) ||X_a(0)||, is false: the proof "
    "gives exponent k, and followers started on W_a's second eigenvector attain it",
)
def test_lemma_1_as_stated_in_the_paper():
    m, y = tight_followers()
    th = T.analyse(m)
    stated = T.lemma1_curve(th.gamma, th.sigma[0], th.followers_norm0[0], th.iterations, True)
    assert (y <= stated + ATOL).all()


def bipartite_followers() -> tuple:
    """Followers on K_{3,3} (Metropolis: W = (I + A)/4, eigenvalues 1, 1/4, -1/2), started on
    the eigenvector of -1/2: the second largest *eigenvalue* 1/4 is not the rate, |-1/2| is."""
    edges = [[i, j] for i in range(3) for j in range(3, 6)]
    m = model_of(
        {
            "clusters": {"count": 1, "size": 7, "graph": "edges", "edges": edges, "latency": 0.0},
            "initial": {"values": [[0.0]] + [[1.0]] * 3 + [[-1.0]] * 3},
            "algorithm": {"gamma": 0.5},
        }
    )
    x = simulate(m, "matrix").x
    y = np.array([T.spread(x[k, m.network.followers(0)]) for k in range(x.shape[0])])
    return m, y


def test_lemma_1_rate_is_the_second_singular_value():
    m, y = bipartite_followers()
    assert T.analyse(m).sigma[0] == pytest.approx(0.5)
    np.testing.assert_allclose(y, B.bound_curves(m)["followers_0"], rtol=1e-12)


@pytest.mark.xfail(
    strict=True,
    reason="Section III defines sigma_a as the second largest eigenvalue of W_a; on K_{3,3} "
    "(Assumption 1 holds) that is 1/4 while the followers contract at |-1/2| per step",
)
def test_lemma_1_with_sigma_read_as_the_second_largest_eigenvalue():
    m, y = bipartite_followers()
    w = m.network.follower_weights[0]
    second_eigenvalue = float(np.sort(np.linalg.eigvalsh(w))[-2])
    assert second_eigenvalue == pytest.approx(0.25)
    th = T.analyse(m)
    curve = T.lemma1_curve(th.gamma, second_eigenvalue, th.followers_norm0[0], th.iterations)
    assert (y <= curve + ATOL).all()


# ---- the simulation inside the bounds ----------------------------------------------------

LEADER_KINDS = ["path", "ring", "complete", "star", "switching", "random"]


@st.composite
def valid_scenarios(draw) -> dict:
    """Small scenarios that satisfy Assumptions 1-3, with tau_a = 0 and any tau."""
    count = draw(st.integers(1, 4))
    sizes = draw(st.lists(st.integers(1, 5), min_size=count, max_size=count))
    graph = draw(st.sampled_from(["ring", "path", "complete", "erdos_renyi"]))
    weights = "paper" if graph == "complete" and draw(st.booleans()) else "metropolis"
    kind = draw(st.sampled_from(LEADER_KINDS))
    leaders = {"graph": kind, "weights": "metropolis", "latency": draw(st.integers(0, 8))}
    if kind == "switching":
        names = st.sampled_from(["path", "ring", "complete", "star"])
        leaders["graphs"] = draw(st.lists(names, min_size=1, max_size=3))
    if kind in ("switching", "random"):
        leaders["period"] = draw(st.integers(1, 5))
    return {
        "seed": draw(st.integers(0, 2**16)),
        "clusters": {"sizes": sizes, "graph": graph, "weights": weights, "latency": 0.0},
        "leaders": leaders,
        "algorithm": {"gamma": draw(st.floats(0.05, 1.0)), "self_term": "delayed"},
        "initial": {"dim": draw(st.integers(1, 2))},
        "time": {"iterations": 60},
    }


@settings(max_examples=40, deadline=None)
@given(data=valid_scenarios(), share=st.floats(0.01, 0.99))
def test_simulation_stays_under_every_bound_when_the_assumptions_hold(data, share):
    if data["clusters"]["graph"] == "erdos_renyi":
        data["clusters"]["p"] = 0.7
    m = model_of(data)
    beta = share * T.analyse(m).beta_max  # inside Lemma 2's range
    m = replace(m, algorithm=replace(m.algorithm, beta=beta))
    th = T.analyse(m)
    assert th.lemma2_condition and th.lemma2 is None, th.lemma2
    x = simulate(m, "matrix").x
    curves = B.bound_curves(th)
    series = B.measured(x, m)
    slack = ATOL * max(1.0, th.p_max)
    for key, curve in curves.items():
        if isinstance(curve, str):  # only clusters without followers may lack a bound
            assert "has no followers" in curve, (key, curve)
            continue
        over = np.flatnonzero(series[key] > curve + slack)
        assert over.size == 0, f"{key} exceeds its bound at k = {over[:5]}"
    # The lemmas' own matrix quantities, norm for norm.
    net = m.network
    for k in range(x.shape[0]):
        assert T.spread(x[k, net.leaders]) <= curves["leader_spread"][k] + slack
        for a in range(net.n_clusters):
            if isinstance(curves[f"followers_{a}"], np.ndarray):
                assert T.spread(x[k, net.followers(a)]) <= curves[f"followers_{a}"][k] + slack
    report = B.compare(x, m)
    assert all(r["held"] for r in report.values() if r["applicable"])


@settings(max_examples=40, deadline=None)
@given(
    data=valid_scenarios(),
    self_term=st.sampled_from(["delayed", "fresh"]),
    beta=st.floats(0.01, 1.0),
    rule=st.sampled_from(["metropolis", "paper"]),
    tau_a=st.lists(st.integers(0, 4), min_size=4, max_size=4),
)
def test_every_state_stays_in_the_initial_hull(data, self_term, beta, rule, tau_a):
    """Eq. (9) for any scenario: each x_i(k) is a convex combination of the initial values.

    Started from the identity (dim = N, agent j at e_j), x_i(k) *is* its vector of
    combination weights, so the hull property for every initial value at once is
    "non-negative, summing to 1"; the run is linear in the initial values.
    """
    if data["clusters"]["graph"] == "erdos_renyi":
        data["clusters"]["p"] = 0.7
    count = len(data["clusters"]["sizes"])
    data["allow_assumption_violations"] = True
    data["clusters"] |= {"weights": rule, "latency": [float(t) for t in tau_a[:count]]}
    data["leaders"]["weights"] = rule
    data["algorithm"] |= {"self_term": self_term, "beta": beta}
    m = model_of(data)
    n = m.network.n_agents
    own = simulate(m, "matrix").x
    lo, hi = m.initial.min(axis=0), m.initial.max(axis=0)
    assert (own >= lo - ATOL).all() and (own <= hi + ATOL).all()
    weights = simulate(replace(m, initial=np.eye(n)), "matrix").x
    assert weights.min() >= -1e-12
    np.testing.assert_allclose(weights.sum(axis=2), 1.0, atol=1e-12)


# ---- check, run, summary.json ------------------------------------------------------------

TINY = """
name = "tiny"
seed = 5
[time]
iterations = 30
[algorithm]
beta = {beta}
[clusters]
count = 3
size = 4
graph = "path"
latency = 0.0
[leaders]
graph = "path"
weights = "metropolis"
latency = 3.0
"""


def tiny(tmp_path: Path, beta: float) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY.format(beta=beta))
    return path


def test_check_prints_the_theory(capsys):
    assert main(["check", str(SMALL)]) == 0
    out = capsys.readouterr().out
    assert "delta_C    0: largest second singular value of V(k)" in out
    assert "Lemma 2    beta = 0.1 satisfies Lemma 2's condition" in out
    assert "eta        0.9:" in out
    assert "Remark 1   gamma/beta = 5: gamma >> beta does not hold" in out
    assert "bound T1   applies to clusters 0, 1, 2" in out


def test_run_warns_when_lemma_2_fails_and_not_otherwise(tmp_path, capsys):
    assert main(["run", str(tiny(tmp_path, 0.5)), "--engine", "matrix"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("agentsim: warning: beta = 0.5 violates Lemma 2")
    assert main(["run", str(tiny(tmp_path, 0.05)), "--engine", "matrix"]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize("beta", [0.05, 1.0])
def test_summary_json_carries_the_theory(tmp_path, capsys, beta):
    out = tmp_path / "out"
    assert main(["run", str(tiny(tmp_path, beta)), "--engine", "matrix", "--out", str(out)]) == 0
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    th = json.loads(text)["theory"]
    assert th["delta_c"] == pytest.approx(2 / 3) and th["tau_iterations"] == 3
    assert th["beta_max"] == pytest.approx(1 - (2 / 3) ** (1 / 3))
    assert th["gamma_over_beta"] == pytest.approx(0.5 / beta)
    if beta == 1.0:
        assert th["eta"] is None and "divides by (1 - beta)^tau" in th["eta_reason"]
        assert th["bounds"]["leaders"]["applicable"] is False
        assert th["bounds"]["followers_0"]["held"] is True
    else:
        assert th["lemma2_condition"] and th["eta_reason"] is None
        assert all(b["held"] for b in th["bounds"].values() if b["applicable"])
        assert th["bounds"]["global"]["applicable"]


# Extreme values (issue 9): no traceback, no inf or NaN in summary.json


@pytest.mark.parametrize("tau", [10**9, 10**311], ids=["1e9", "1e311"])
def test_beta_max_and_eta_for_a_delay_beyond_the_float_range(tau):
    bmax = T.beta_max(0.5, tau)
    expect = math.exp(math.log(math.log(2)) - math.log(tau))  # ln 2 / tau
    assert 0 < bmax < 1e-8 and bmax == pytest.approx(expect, rel=1e-9)
    assert T.eta(0.1, 0.5, tau) == math.inf  # (1 - beta)^tau underflows: eta is huge
    # beta far below beta_max: (1 - beta)^tau ~ 1, eta = 1 - beta/2 to rounding, never inf.
    assert T.eta(bmax * 1e-6, 0.5, tau) <= 1.0


def test_eta_and_beta_max_of_tau_and_beta_at_the_float_limits():
    assert T.eta(5e-324, 0.5, 10**9) <= 1.0
    assert T.eta(5e-324, 0.0, 10**400) == 1.0
    assert T.beta_max(0.5, 2**2000) == 0.0  # ln 2 / tau underflows: no step is small enough
    assert T.beta_max(1e-300, 10**400) == 0.0


def test_lemma_2_holds_for_a_tiny_beta_although_eta_rounds_to_one():
    """beta = 5e-324 < beta_max: eta = 1 - beta (1 - delta) is below 1, if not in floats."""
    model = model_of(explicit([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], algorithm={"beta": 5e-324}))
    th = T.analyse(model)
    assert th.eta == 1.0 and th.lemma2_condition and th.lemma2 is None
    assert T.lemma2_warning(th) is None


@pytest.mark.parametrize(
    "over",
    [
        ["leaders.latency=1e308", "time.dt=1e-3"],
        ["time.dt=5e-324"],
        ["algorithm.beta=5e-324"],
        ["algorithm.gamma=5e-324"],
        ["algorithm.beta=1e-300", "leaders.latency=1e12"],
    ],
)
@pytest.mark.filterwarnings("ignore::agentsim.errors.HorizonWarning")
def test_theory_of_extreme_values_is_json_ready(over):
    model = model_of(explicit([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]), over)
    th = T.analyse(model)
    assert all(len(line) < 400 for line in T.describe(th))
    text = json.dumps(B.summary(model, simulate(model, "matrix").x), allow_nan=False)
    assert "tau_iterations" in text


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the measures' differences overflow
def test_initial_values_near_the_float_limit_give_finite_norms_where_they_exist():
    big = 1e308
    values = [big, -big, big, big, -big, big]
    model = model_of(explicit(values, algorithm={"gamma": 0.01, "beta": 0.2}))
    th = T.analyse(model)
    assert th.p_max == big and th.leaders_norm0 == pytest.approx(math.sqrt(2) * big)
    assert th.followers_norm0 == (pytest.approx(math.sqrt(2) * big),) * 2
    assert th.residual == math.inf  # 2 P beta / gamma = 4e309
    data = B.summary(model, simulate(model, "des").x)
    json.dumps(data, allow_nan=False)
    assert data["P"] == big and data["theorem1_residual"] is None
    assert "exceeds the float range" in data["theorem1_residual_reason"]


def test_matrix_norm_and_spread_of_huge_and_non_finite_entries():
    assert T.matrix_norm(np.array([[3e307], [4e307]])) == pytest.approx(5e307)
    assert T.matrix_norm(np.array([[1e308], [1e308]])) == pytest.approx(math.sqrt(2) * 1e308)
    assert T.matrix_norm(np.array([[1.5e308], [1.5e308]])) == math.inf  # beyond the range
    assert math.isnan(T.matrix_norm(np.array([[np.nan], [1.0]])))
    assert T.matrix_norm(np.array([[np.inf], [1.0]])) == math.inf
    assert T.spread(np.array([[1.5e308], [1.5e308]])) == 0.0  # the plain mean overflows
    assert T.spread(np.array([[1e308], [-1e308]])) == pytest.approx(math.sqrt(2) * 1e308)
    assert T.spread(np.array([[1.5e308], [-1.5e308]])) == math.inf


def test_describe_summarises_many_clusters_in_one_short_line():
    few = T.describe(T.analyse(model_of(explicit([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))))[0]
    assert few.startswith("sigma_a    0, 0:")  # two followers: W_a = J / 2
    many = model_of({"clusters": {"count": 40, "size": 4, "graph": "path", "latency": 0.0}})
    line = T.describe(T.analyse(many))[0]
    assert line.startswith("sigma_a    0.6667 in all 40 clusters:") and len(line) < 150
    mixed = {"count": 9, "sizes": [2, 4, 4, 4, 4, 4, 4, 4, 4], "graph": "path", "latency": 0.0}
    line = T.describe(T.analyse(model_of({"clusters": mixed})))[0]
    assert line.startswith("sigma_a    0 to 0.6667 over 9 clusters:")
