"""Tests of agentsim.io.rerun.bounds: the paper's bounds plotted with the measures they bound."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rerun_helpers import TINY, read, record, scalars

from agentsim import build_model, load_scenario
from agentsim.analysis import bounds, theory
from agentsim.io import rerun as ro

BOUNDED = TINY.format(dim=1).replace("latency = 0.5", "latency = 0.0") + (
    "[algorithm]\nbeta = 0.05\ngamma = 0.5\n"
)


RESULTS = {"intra": "Lemma 1 + Lemma 3", "leaders": "2 x Lemma 2", "global": "2 x Theorem 1"}


def bounded(tmp_path: Path, *overrides: str):
    path = tmp_path / "bounded.toml"
    path.write_text(BOUNDED)
    return load_scenario(path, list(overrides))


def bound_log(data: dict) -> list[tuple[str, str]]:
    """``(level, text)`` of every ``theory/bounds`` entry, all at iteration 0."""
    it, _, texts = data["/theory/bounds"]["rows"]["TextLog:text"]
    _, _, levels = data["/theory/bounds"]["rows"]["TextLog:level"]
    assert (it == 0).all()
    return [(lv[0], t[0]) for lv, t in zip(levels, texts, strict=True)]


def test_each_bound_is_logged_at_the_start_on_the_plot_of_the_measure_it_bounds(tmp_path):
    scn = bounded(tmp_path)
    model = build_model(scn)
    curves = bounds.bound_curves(model)
    assert not any(isinstance(c, str) for c in curves.values())
    path = tmp_path / "b.rrd"
    with ro.recording_session("agentsim-test", rrd=path) as rec:
        ro.RerunSink(rec, scenario=scn).start(model)  # nothing simulated yet
    data = read(path)
    assert data["/states/leaders"]["rows"] == {}
    k = np.arange(31)
    for m, result in RESULTS.items():
        it, st, values = scalars(data, f"/measures/{m}/bound")
        np.testing.assert_array_equal(it, k)
        np.testing.assert_array_equal(st, np.rint(k * 0.5e9).astype(np.int64))
        np.testing.assert_array_equal(values[:, 0], curves[m])
        it, _, logged = scalars(data, f"/measures_log10/{m}/bound")
        np.testing.assert_array_equal(it, k)
        np.testing.assert_allclose(logged[:, 0], np.log10(np.maximum(curves[m], ro.LOG_FLOOR)))
        names = data[f"/measures/{m}/bound"]["static"]["SeriesLines:names"]
        assert names == [f"bound on {m}: {result}"]
    for a in range(3):
        it, _, values = scalars(data, f"/measures/clusters/bound_{a}")
        np.testing.assert_array_equal(it, k)
        want = curves[f"followers_{a}"] + curves[f"follower_lag_{a}"]
        np.testing.assert_array_equal(values[:, 0], want)
    log = bound_log(data)
    assert len(log) == 6 and all(level == "INFO" for level, _ in log)
    (text,) = data["/theory"]["static"]["TextDocument:text"]
    for line in theory.describe(theory.analyse(model)):
        assert line in text
    for key in bounds.statements(3):
        assert f"| `{key}` |" in text


def test_the_run_stays_under_each_bound_in_the_recording(tmp_path):
    scn = bounded(tmp_path)
    record(tmp_path / "u.rrd", scn)
    data = read(tmp_path / "u.rrd")
    pairs = [(f"/measures/{m}", f"/measures/{m}/bound", 0) for m in RESULTS]
    pairs += [("/measures/clusters", f"/measures/clusters/bound_{a}", a) for a in range(3)]
    for series, bound, column in pairs:
        it, _, measured = scalars(data, series)
        bit, _, limit = scalars(data, bound)
        np.testing.assert_array_equal(it, bit)
        assert (measured[:, column] <= limit[:, 0] + 1e-9).all(), series


@pytest.mark.parametrize(
    ("overrides", "missing", "kept"),
    [
        (["algorithm.self_term='fresh'"], ["leaders", "global"], ["intra"]),
        (["clusters.latency=0.5"], ["intra", "global"], ["leaders"]),
    ],
    ids=["fresh-tau>0", "tau_a>0"],
)
def test_where_the_paper_proves_nothing_no_bound_is_plotted_and_the_log_says_why(
    tmp_path, overrides, missing, kept
):
    scn = bounded(tmp_path, *overrides)
    curves = bounds.bound_curves(build_model(scn))
    record(tmp_path / "n.rrd", scn)
    data = read(tmp_path / "n.rrd")
    log = bound_log(data)
    (doc,) = data["/theory"]["static"]["TextDocument:text"]
    for m in missing:
        reason = curves[m]
        assert isinstance(reason, str) and reason.startswith("not applicable: ")
        assert f"/measures/{m}/bound" not in data and f"/measures_log10/{m}/bound" not in data
        (entry,) = [e for e in log if e[1].startswith(f"no bound on {m} ")]
        assert entry[0] == "WARN" and reason in entry[1]
        assert f"| `{m}` | " in doc and reason in doc
    for m in kept:
        _, _, values = scalars(data, f"/measures/{m}/bound")
        np.testing.assert_array_equal(values[:, 0], curves[m])
    clusters = [e for e in data if e.startswith("/measures/clusters/bound_")]
    assert len(clusters) == (0 if "intra" in missing else 3)
