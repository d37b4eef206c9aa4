"""The algorithm seam: each algorithm's terms, checked against MODEL.md without the engines."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agentsim import build_model, parse_scenario
from agentsim.algorithms import Flat, LinearUpdate, MessageTerm, Rows, SelfTerm, TwoTimeScale
from agentsim.algorithms.terms import sparse
from agentsim.engines.base import usable_delays
from agentsim.errors import ScenarioError

ROOT = Path(__file__).resolve().parent.parent


def model_of(algorithm: dict, **over):
    data = {
        "name": "alg",
        "seed": 5,
        "time": {"iterations": 20},
        "algorithm": algorithm,
        "clusters": {"sizes": [4, 1, 3], "graph": "path", "latency": [1.0, 0.0, 1.0]},
        "leaders": {"graph": "switching", "graphs": ["path", "complete"], "period": 2},
    }
    data.update(over)
    return build_model(parse_scenario(data))


def terms(model) -> LinearUpdate:
    return model.algorithm.update(model, usable_delays(model))


def test_two_time_scale_links_are_the_papers():
    model = model_of({"gamma": 0.3, "beta": 0.2})
    update = terms(model)
    # clusters 0 and 2 share tau_a = 1 s: one channel; cluster 1 (no followers) its own.
    assert update.channels() == {
        "clusters at 1 s": (1.0, 1),
        "clusters at 0 s": (0.0, 0),
        "leaders": (0.0, 0),
    }
    # cluster 0: leader 0, followers 1-2-3 on a path; cluster 2: leader 5, followers 6-7.
    assert update.receivers("clusters at 1 s") == {
        0: [1, 2, 3],
        1: [2],
        2: [1, 3],
        3: [2],
        5: [6, 7],
        6: [7],
        7: [6],
    }
    assert update.receivers("clusters at 0 s") == {}
    # Leaders never hear followers; they hear every leader they are ever linked to.
    assert update.receivers("leaders") == {0: [4, 5], 4: [0, 5], 5: [0, 4]}
    assert update.senders()[0] == [4, 5] and update.senders()[2] == [0, 1, 3]


def test_a_zero_weight_is_still_a_link_that_carries_messages():
    """gamma = 1 zeroes (1 - gamma) w_ij, but MODEL.md still has followers send to neighbours."""
    update = terms(model_of({"gamma": 1.0}))
    assert update.receivers("clusters at 1 s")[1] == [2]


@pytest.mark.parametrize("algorithm", [{"self_term": "delayed"}, {"name": "flat", "alpha": 0.6}])
def test_every_row_is_a_convex_combination(algorithm):
    model = model_of(algorithm)
    update = terms(model)
    for k in range(model.iterations):
        total = sum(update.coefficients(k).values())
        assert (total >= -1e-15).all()
        np.testing.assert_allclose(total.sum(axis=1), 1.0, rtol=0, atol=1e-14)


def test_flat_weights_are_metropolis_on_the_whole_graph():
    model = model_of({"name": "flat", "alpha": 0.5})
    update = terms(model)
    net = model.network
    for k in (0, 2):  # path, then complete leaders
        g = net.schedule.graphs[net.schedule.at[k]]
        c = update.coefficients(k)
        # Leader 0 of cluster 0 (3 followers) on a path of leaders 0 - 4 - 5: degree 3 + 1.
        deg0 = 3 + g.degree(0)
        assert c[1][1, 0] == pytest.approx(0.5 / (1 + max(2, deg0)))  # follower 1: degree 2
        assert c[1][0, 1] == c[1][1, 0]  # undirected: the leader hears its follower
        deg4, deg5 = g.degree(1), 2 + g.degree(2)
        assert c[0][0, 4] == pytest.approx(0.5 / (1 + max(deg0, deg4)))
        if g.has_edge(0, 2):
            assert c[0][0, 5] == pytest.approx(0.5 / (1 + max(deg0, deg5)))
        else:
            assert c[0][0, 5] == 0.0
        own = 1 - sum(c[d][0].sum() for d in c) + c[0][0, 0]
        assert c[0][0, 0] == pytest.approx(own)


def test_flat_and_two_time_scale_share_the_network_and_initial_values():
    a = model_of({"gamma": 0.3, "beta": 0.2}, seed=11)
    b = model_of({"name": "flat"}, seed=11)
    assert a.network.edges[0].tolist() == b.network.edges[0].tolist()
    assert a.network.schedule.at.tolist() == b.network.schedule.at.tolist()
    np.testing.assert_array_equal(a.initial, b.initial)
    geo = {"sizes": [6, 6], "graph": "geometric", "radius": 0.7}
    c = model_of({}, seed=3, clusters=geo)
    d = model_of({"name": "flat"}, seed=3, clusters=geo)
    assert [e.tolist() for e in c.network.edges] == [e.tolist() for e in d.network.edges]
    np.testing.assert_array_equal(c.initial, d.initial)


def test_model_keeps_the_algorithm_and_two_time_scale_parameters():
    m = model_of({"gamma": 0.3, "beta": 0.2, "self_term": "fresh"})
    assert m.algorithm == TwoTimeScale(0.3, 0.2, "fresh")
    assert (m.gamma, m.beta, m.self_term) == (0.3, 0.2, "fresh")
    assert m.cluster_self_delay == (0, 0, 0)
    f = model_of({"name": "flat", "alpha": 0.25})
    assert f.algorithm == Flat(0.25)
    assert f.cluster_self_delay == (0, 0, 0) and f.leader_self_delay == 0
    with pytest.raises(AttributeError, match="gamma applies to algorithm two_time_scale only"):
        _ = f.gamma


def test_a_link_on_two_channels_is_refused():
    m = sparse([0], [1], [0.5], 2)
    update = LinearUpdate(2, (MessageTerm("a", 0.0, 0, (m,)), MessageTerm("b", 1.0, 1, (m,))), ())
    with pytest.raises(ValueError, match="two channels"):
        update.senders()


def test_a_message_term_with_a_diagonal_is_refused():
    with pytest.raises(ValueError, match="nonzero diagonal"):
        MessageTerm("a", 0.0, 0, (sparse([0], [0], [1.0], 2),))


def test_merged_sums_terms_of_the_same_delay_and_schedule_only():
    at = np.array([0, 1, 0])
    m0, m1 = sparse([0], [1], [0.25], 2), sparse([0], [1], [0.5], 2)
    update = LinearUpdate(
        2,
        (MessageTerm("c", 1.0, 1, (m0, m1), at),),
        (
            SelfTerm(1, (np.array([0.75, 1.0]), np.array([0.5, 1.0])), at),
            SelfTerm(1, (np.array([0.0, 0.0]),)),  # static: not merged with the scheduled one
        ),
    )
    merged = list(update.merged())
    assert [(d, len(ms), a is not None) for d, ms, a in merged] == [(1, 2, True), (1, 1, False)]
    assert merged[0][1][1].toarray().tolist() == [[0.5, 0.5], [0.0, 1.0]]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(2, 12),
    dim=st.integers(1, 3),
    density=st.floats(0.0, 1.0),
    diagonal=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_rows_equals_the_full_product(n, dim, density, diagonal, seed):
    rng = np.random.default_rng(seed)
    used = rng.random(n) < density
    if diagonal:
        matrices = [np.where(used, rng.random(n), 0.0) for _ in range(2)]
        full = [np.diag(m) for m in matrices]
    else:
        dense = [np.where(used[:, None], rng.random((n, n)), 0.0) for _ in range(2)]
        matrices = [sparse(*np.nonzero(d), d[np.nonzero(d)], n) for d in dense]
        full = dense
    at = np.array([1, 0, 1])
    product = Rows(matrices, at)
    src = rng.random((n, dim))
    for k in range(3):
        out = np.ones((n, dim))
        product.add(k, src, out)
        np.testing.assert_allclose(out, 1.0 + full[at[k]] @ src, rtol=0, atol=1e-14)
    assert product.full == (used.sum() * 2 > n)


# [algorithm] in scenarios, and what check / run / summary.json say for flat

BASE = {"name": "s", "clusters": {"count": 2, "size": 3}}


def test_algorithm_name_defaults_to_two_time_scale_and_flat_alpha_to_1():
    assert parse_scenario(BASE).algorithm.name == "two_time_scale"
    flat = parse_scenario({**BASE, "algorithm": {"name": "flat"}})
    assert (flat.algorithm.name, flat.algorithm.alpha) == ("flat", 1.0)
    assert flat.to_dict()["algorithm"] == {"name": "flat", "alpha": 1.0}
    assert parse_scenario(flat.to_dict()) == flat


@pytest.mark.parametrize(
    ("algorithm", "key", "fragment"),
    [
        (
            {"name": "flat", "gamma": 0.5},
            "algorithm.gamma",
            'applies only to name = "two_time_scale"',
        ),
        ({"name": "flat", "self_term": "fresh"}, "algorithm.self_term", "two_time_scale"),
        ({"alpha": 0.5}, "algorithm.alpha", 'applies only to name = "flat"'),
        ({"name": "flat", "alpha": 0}, "algorithm.alpha", "in (0, 1]"),
        ({"name": "flat", "alpha": 1.5}, "algorithm.alpha", "in (0, 1]"),
        ({"name": "gossip"}, "algorithm.name", '"two_time_scale", "flat"'),
    ],
)
def test_algorithm_keys_that_do_not_apply_are_errors(algorithm, key, fragment):
    with pytest.raises(ScenarioError) as info:
        parse_scenario({**BASE, "algorithm": algorithm}, "f.toml")
    assert info.value.key == key and fragment in str(info.value)
    assert str(info.value).startswith("f.toml: ")


def test_set_algorithm_name_drops_the_other_algorithms_parameters_from_the_file():
    data = {**BASE, "algorithm": {"gamma": 0.3, "self_term": "fresh"}}
    flat = parse_scenario(data, "f.toml", ["algorithm.name=flat"])
    assert flat.algorithm.name == "flat"
    back = parse_scenario(
        {**BASE, "algorithm": {"name": "flat", "alpha": 0.5}},
        "f.toml",
        ["algorithm.name=two_time_scale"],
    )
    assert back.algorithm.name == "two_time_scale"
    with pytest.raises(ScenarioError, match=r"--set: algorithm\.gamma"):
        parse_scenario(data, "f.toml", ["algorithm.name=flat", "algorithm.gamma=0.2"])


def test_vary_algorithm_name_runs_both_on_a_file_that_sets_gamma():
    from agentsim.batch.sweep import SerialExecutor, execute, plan

    data = {**BASE, "time": {"iterations": 30}, "algorithm": {"gamma": 0.4}}
    result = execute(
        plan(parse_scenario(data), ["algorithm.name=two_time_scale,flat"]), SerialExecutor()
    )
    assert [row.values["algorithm.name"] for row in result.rows] == ["two_time_scale", "flat"]
    assert result.rows[0].outcome != result.rows[1].outcome


def test_theory_says_not_applicable_for_flat():
    from agentsim.analysis import bounds, theory

    m = model_of({"name": "flat"})
    th = theory.analyse(m)
    assert th.reason is not None and "Algorithm 1" in th.reason and "flat" in th.reason
    assert theory.describe(th) == [f"bounds     not applicable: {th.reason}"]
    assert theory.lemma2_warning(th) is None
    curves = bounds.bound_curves(m)
    assert all(isinstance(c, str) and c.startswith("not applicable: ") for c in curves.values())
    s = bounds.summary(m)
    assert s == {"algorithm": "flat", "applicable": False, "reason": th.reason}
    two = bounds.summary(model_of({"gamma": 0.5}))
    assert two["applicable"] is True and two["algorithm"] == "two_time_scale"


def test_run_flat_with_rrd_and_out_end_to_end(tmp_path, capsys):
    import json

    from agentsim.cli import main

    rrd, out = tmp_path / "x.rrd", tmp_path / "o"
    assert (
        main(
            [
                "run",
                str(ROOT / "scenarios" / "paper_small_flat.toml"),
                "--rrd",
                str(rrd),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    printed = capsys.readouterr()
    assert "algorithm flat" in printed.out and "warning" not in printed.err
    assert rrd.stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["algorithm"] == {"name": "flat", "alpha": 1.0}
    assert summary["theory"]["applicable"] is False
    assert all(not row["applicable"] for row in summary["theory"]["bounds"].values())
    assert main(["check", str(ROOT / "scenarios" / "paper_small_flat.toml")]) == 0
    text = capsys.readouterr().out
    assert "algorithm  flat: alpha = 1" in text and "bounds     not applicable" in text
