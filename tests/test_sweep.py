"""Sweeps: planning, replicate seeds, executors, determinism, fits and the files written."""

from __future__ import annotations

import json
import pickle
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from agentsim import build_model, parse_scenario, simulate
from agentsim.analysis.metrics import MEASURES
from agentsim.batch import sweep
from agentsim.batch.sweep import (
    SerialExecutor,
    SweepError,
    execute,
    fit_line,
    outcome,
    plan,
    replicate_seeds,
    run_one,
)
from agentsim.errors import ScenarioError
from agentsim.io.sweep_output import csv_text, json_data, table_lines, write_sweep

TINY = {
    "name": "tiny",
    "seed": 5,
    "time": {"iterations": 40},
    "clusters": {"count": 2, "size": 4, "graph": "path", "latency": 1.0},
    "leaders": {"graph": "path", "latency": 3.0},
}


def tiny(**tables) -> object:
    data = {**TINY, **tables}
    return parse_scenario(data, source="tiny.toml")


# --- planning ----------------------------------------------------------------------------


def test_plan_is_the_product_times_replicates_in_order():
    p = plan(tiny(), ["leaders.latency=0:4:2", "algorithm.self_term=delayed,fresh"], 2, "matrix")
    assert p.keys == ("leaders.latency", "algorithm.self_term")
    assert len(p.runs) == 3 * 2 * 2
    assert [r.index for r in p.runs] == list(range(12))
    first, last = p.runs[0], p.runs[-1]
    assert first.values == (0, "delayed") and first.replicate == 0
    assert last.values == (4, "fresh") and last.replicate == 1
    assert first.overrides == ("leaders.latency=0", "algorithm.self_term=delayed", "seed=5")
    # Every point shares the replicates' seeds (common random numbers).
    assert {r.seed for r in p.runs if r.replicate == 0} == {5}
    assert len({r.seed for r in p.runs if r.replicate == 1}) == 1


def test_replicate_seeds_are_derived_reproducibly_and_prefix_stable():
    seeds = replicate_seeds(5, 4)
    assert seeds[0] == 5 and len(set(seeds)) == 4
    assert seeds == replicate_seeds(5, 4)
    assert replicate_seeds(5, 2) == seeds[:2]
    assert replicate_seeds(6, 4)[1:] != seeds[1:]
    expected = int(np.random.SeedSequence(5).spawn(1)[0].generate_state(1)[0])
    assert seeds[1] == expected
    assert all(0 <= s < 2**32 for s in seeds[1:])


def test_replicates_really_draw_different_networks_and_values():
    p = plan(tiny(), ["leaders.latency=3"], 3, "matrix")
    answers = [run_one(p.data, "tiny.toml", r.overrides, "matrix") for r in p.runs]
    finals = {a.outcome.measures["global"].final for a in answers}
    assert len(finals) == 3


def test_plan_uses_the_scenarios_sweep_table():
    s = tiny(sweep={"vary": ["leaders.latency=0,3"], "replicates": 2})
    p = plan(s, engine="matrix")
    assert p.keys == ("leaders.latency",) and p.replicates == 2 and len(p.runs) == 4
    # --vary and --replicates replace the table's.
    p2 = plan(s, ["clusters.latency=0,1,2"], 1, "matrix")
    assert p2.keys == ("clusters.latency",) and len(p2.runs) == 3


def test_plan_errors():
    with pytest.raises(ScenarioError, match="nothing to vary"):
        plan(tiny())
    with pytest.raises(ScenarioError, match='did you mean "latency"') as info:
        plan(tiny(), ["leaders.latncy=1,2"])
    assert info.value.source == "--vary"
    with pytest.raises(ScenarioError, match=">= 0") as info:
        plan(tiny(), ["leaders.latency=2,-1"])
    assert (info.value.source, info.value.key, info.value.value) == (
        "--vary",
        "leaders.latency",
        -1,
    )
    with pytest.raises(ScenarioError, match="varied twice"):
        plan(tiny(), ["leaders.latency=1", "leaders.latency=2"])
    with pytest.raises(ScenarioError, match=">= 1"):
        plan(tiny(), ["leaders.latency=1"], replicates=0)


def test_varying_the_seed_makes_it_the_runs_seed():
    p = plan(tiny(), ["seed=3,4"], 1, "matrix")
    assert [r.seed for r in p.runs] == [3, 4]
    assert [r.overrides for r in p.runs] == [("seed=3",), ("seed=4",)]
    with pytest.raises(ScenarioError, match="not both"):
        plan(tiny(), ["seed=3,4"], 2, "matrix")
    with pytest.raises(ValueError, match="unknown engine"):
        plan(tiny(), ["seed=3"], 1, "fast")


def test_base_overrides_apply_to_every_run():
    p = plan(tiny(), ["leaders.latency=0,3"], 1, "matrix", overrides=["time.iterations=7"])
    answer = run_one(p.data, "tiny.toml", p.runs[1].overrides, "matrix")
    assert answer.outcome.iterations == 7


# --- running -----------------------------------------------------------------------------


def test_a_sweep_point_is_the_same_run_as_run_with_set():
    s = tiny()
    result = execute(plan(s, ["leaders.latency=0,5"], 1, "des"), SerialExecutor())
    direct = simulate(build_model(parse_scenario(TINY, overrides=["leaders.latency=5"])), "des")
    assert result.rows[1].values == {"leaders.latency": 5}
    assert result.rows[1].outcome == outcome(direct)


def test_outcome_holds_times_finals_and_verdicts():
    result = simulate(build_model(tiny()), "matrix")
    o = outcome(result)
    times, finals = result.times(), result.measures.final()
    for name in MEASURES:
        m = o.measures[name]
        assert m.time_iterations == times[name] and m.final == finals[name]
        assert m.time_seconds == (None if times[name] is None else times[name] * 1.0)
    assert o.consensus == (o.verdict == "consensus") == (times["global"] is not None)
    json.dumps(o.to_dict(), allow_nan=False)


def _files(result, directory):
    write_sweep(directory, result, "test")
    return (directory / "sweep.csv").read_bytes(), (directory / "sweep.json").read_bytes()


def test_serial_and_two_processes_give_byte_identical_files(tmp_path):
    p = plan(tiny(), ["leaders.latency=0:6:2"], 2, "matrix")
    serial = execute(p, SerialExecutor())
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = execute(p, pool)
    assert _files(serial, tmp_path / "a") == _files(parallel, tmp_path / "b")
    assert [row.run for row in parallel.rows] == list(range(8))
    assert parallel.rows == serial.rows  # the typed rows came back through pickling intact


def test_completion_order_does_not_matter(monkeypatch):
    p = plan(tiny(), ["leaders.latency=0:6:2"], 1, "matrix")
    forward = execute(p, SerialExecutor())
    monkeypatch.setattr(sweep, "as_completed", lambda fs: list(fs)[::-1])
    seen = []
    backward = execute(p, SerialExecutor(), lambda done, total: seen.append((done, total)))
    assert csv_text(forward) == csv_text(backward)
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]


def test_files_hold_no_wall_times(tmp_path):
    result = execute(plan(tiny(), ["leaders.latency=0,3"], 1, "matrix"), SerialExecutor())
    csv_bytes, json_bytes = _files(result, tmp_path)
    assert b"wall" not in csv_bytes and b"wall" not in json_bytes


def test_a_failing_run_is_a_sweep_error_naming_it():
    data = {**TINY, "clusters": {**TINY["clusters"], "graph": "geometric", "max_tries": 1}}
    s = parse_scenario({**data, "clusters": {**data["clusters"], "size": 30}}, "geo.toml")
    with pytest.raises(SweepError, match=r"run 0 \(clusters.radius=0.01, seed=5\) failed"):
        execute(plan(s, ["clusters.radius=0.01"], 1, "matrix"), SerialExecutor())


def test_assumption_warnings_come_back_from_the_workers():
    data = {**TINY, "allow_assumption_violations": True}
    s = parse_scenario({**data, "clusters": {**TINY["clusters"], "weights": "paper"}}, "w.toml")
    with ProcessPoolExecutor(max_workers=2) as pool:
        result = execute(plan(s, ["leaders.latency=0,3"], 1, "matrix"), pool)
    assert len(result.warnings) >= 1 and "Assumption" in result.warnings[0]


# --- fits --------------------------------------------------------------------------------


def test_fit_line_exact_and_noisy():
    f = fit_line([0, 2, 4, 6], [10, 14, 18, 22])
    assert (f.slope, f.intercept, f.n, f.skipped) == (pytest.approx(2), pytest.approx(10), 4, 0)
    assert f.r2 == pytest.approx(1.0)
    noisy = fit_line([0, 1, 2, 3], [0.0, 2.0, 1.0, 3.0])
    assert noisy.slope == pytest.approx(0.8) and noisy.r2 == pytest.approx(0.64)


def test_fit_line_skips_unreached_and_handles_degenerate_cases():
    f = fit_line([0, 1, 2], [5.0, None, 9.0])
    assert (f.n, f.skipped) == (2, 1) and f.slope == pytest.approx(2.0)
    flat = fit_line([0, 1, 2], [7, 7, 7])
    assert (flat.slope, flat.intercept, flat.r2) == (0.0, 7.0, None)
    one = fit_line([0, 1, 2], [None, 3, None])
    assert (one.slope, one.intercept, one.r2, one.n, one.skipped) == (None, None, None, 1, 2)
    same_x = fit_line([1, 1], [2, 3])
    assert same_x.slope is None


def test_fits_only_for_one_numeric_key():
    two = execute(
        plan(tiny(), ["leaders.latency=0,3", "clusters.latency=0,1"], 1, "matrix"), SerialExecutor()
    )
    assert two.fits() is None and json_data(two, "t")["fit"] is None
    words = execute(
        plan(tiny(), ["algorithm.self_term=delayed,fresh"], 1, "matrix"), SerialExecutor()
    )
    assert words.fits() is None
    one = execute(plan(tiny(), ["leaders.latency=0:9:3"], 1, "matrix"), SerialExecutor())
    fits = one.fits()
    assert set(fits) == set(MEASURES)
    x = [0, 3, 6, 9]
    y = [row.outcome.measures["leaders"].time_iterations for row in one.rows]
    assert fits["leaders"] == fit_line(x, y)
    assert json_data(one, "t")["fit"]["measures"]["leaders"] == fit_line(x, y).as_dict()


# --- table and files ---------------------------------------------------------------------


def test_table_and_csv_columns():
    s = tiny(time={"iterations": 3})
    result = execute(plan(s, ["leaders.latency=0,3"], 2, "matrix"), SerialExecutor())
    lines = table_lines(result)
    assert lines[1].split()[:5] == ["run", "leaders.latency", "rep", "seed", "intra"]
    assert len(lines) == 2 + 4 + 4  # heading, header, 4 runs, fit heading + 3 measures
    assert "-" in lines[2].split()  # 3 iterations: nothing reaches 1e-3
    rows = csv_text(result).splitlines()
    header = rows[0].split(",")
    assert header[:4] == ["run", "leaders.latency", "replicate", "seed"]
    assert header[-3:] == ["consensus", "verdict", "oscillation"]
    cells = dict(zip(header, rows[1].split(","), strict=True))
    assert cells["intra_time_iterations"] == "" and cells["consensus"] == "false"
    assert cells["verdict"] in ("converging", "no consensus")
    data = json_data(result, "9.9")
    assert data["agentsim"] == "9.9" and data["vary"] == {"leaders.latency": [0, 3]}
    assert data["replicates"] == 2 and len(data["runs"]) == 4 and data["scenario"]["name"] == "tiny"


def test_list_values_in_csv_are_json():
    s = tiny(clusters={**TINY["clusters"]})
    result = execute(plan(s, ["clusters.latency=[0,1],[1,0]"], 1, "matrix"), SerialExecutor())
    assert csv_text(result).splitlines()[1].startswith('0,"[0, 1]",0,5,')


# --- issue 9: every key --set takes, on the file's own table -----------------------------


def _parsed_runs(p):
    return [parse_scenario(p.data, p.scenario.source, r.overrides) for r in p.runs]


def test_vary_count_on_a_file_that_gives_size():
    p = plan(tiny(), ["clusters.count=2,3"], 1, "matrix")
    assert [s.clusters.sizes for s in _parsed_runs(p)] == [(4, 4), (4, 4, 4)]
    assert p.data == TINY  # the file's own table, not its to_dict()


def test_vary_size_and_sizes_on_files_written_either_way():
    p = plan(tiny(), ["clusters.size=3,5"], 1, "matrix")
    assert [s.clusters.sizes for s in _parsed_runs(p)] == [(3, 3), (5, 5)]
    listed = {k: v for k, v in TINY["clusters"].items() if k not in ("count", "size")}
    sized = parse_scenario({**TINY, "clusters": {**listed, "sizes": [4, 6]}}, "s.toml")
    p = plan(sized, ["clusters.size=2,3", "clusters.count=2"], 1, "matrix")
    assert [s.clusters.sizes for s in _parsed_runs(p)] == [(2, 2), (3, 3)]
    p = plan(tiny(), ["clusters.sizes=[2,3],[3,4,5]"], 1, "matrix")
    assert [s.clusters.sizes for s in _parsed_runs(p)] == [(2, 3), (3, 4, 5)]


def test_vary_initial_values_on_a_file_using_default_low_and_high():
    values = ",".join(str([i] * 8) for i in range(2))
    p = plan(tiny(), [f"initial.values={values}"], 1, "matrix")
    assert [s.initial.values for s in _parsed_runs(p)] == [((0.0,),) * 8, ((1.0,),) * 8]
    answer = run_one(p.data, "tiny.toml", p.runs[1].overrides, "matrix")
    assert answer.outcome.measures["global"].final < 1e-12  # all agree from the start


def test_the_scenarios_own_overrides_come_first_in_every_run():
    s = parse_scenario(TINY, "tiny.toml", ["time.iterations=7"])
    p = plan(s, ["clusters.size=3,5"], 1, "matrix", overrides=["leaders.latency=1"])
    assert p.runs[0].overrides == (
        "time.iterations=7",
        "leaders.latency=1",
        "clusters.size=3",
        "seed=5",
    )
    answer = run_one(p.data, "tiny.toml", p.runs[1].overrides, "matrix")
    assert answer.outcome.iterations == 7


def test_a_conflict_in_the_file_names_the_file_not_a_key_the_user_never_wrote():
    s = parse_scenario({**TINY, "clusters": {"sizes": [4, 4], "graph": "path"}}, "f.toml")
    with pytest.raises(ScenarioError) as info:
        plan(s, ["clusters.count=3"], 1, "matrix")
    assert (info.value.source, info.value.key) == ("f.toml", "clusters.sizes")
    assert "clusters.count = 3 entries" in str(info.value)


@pytest.mark.parametrize(
    "spec", ["clusters.count=2:4:0.5", "time.iterations=10:20:2.5", "clusters.size=2.0:4.0"]
)
def test_a_float_range_on_an_integer_key_is_refused_by_plan(spec):
    with pytest.raises(ScenarioError, match="takes integers") as info:
        plan(tiny(), [spec], 1, "matrix")
    assert (info.value.source, info.value.key) == ("--vary", spec.partition("=")[0])


def test_invalid_toml_in_vary_is_refused_by_plan():
    with pytest.raises(ScenarioError, match="not valid TOML") as info:
        plan(tiny(), ["initial.values=[1, 2"], 1, "matrix")
    assert info.value.key == "initial.values"


def test_run_one_keeps_every_warning_once_each(monkeypatch):
    import warnings as w

    real = sweep.build_model

    def noisy(scenario):
        for _ in range(2):
            w.warn("overflow encountered\nin subtract", RuntimeWarning, stacklevel=1)
            w.warn("an allowed violation", sweep.AgentsimWarning, stacklevel=1)
        return real(scenario)

    monkeypatch.setattr(sweep, "build_model", noisy)
    p = plan(tiny(), ["leaders.latency=0"], 1, "matrix")
    answer = run_one(p.data, "tiny.toml", p.runs[0].overrides, "matrix")
    assert answer.warnings == (
        "RuntimeWarning: overflow encountered in subtract",
        "an allowed violation",
    )


def test_a_failing_run_comes_back_as_data_not_raised():
    data = {**TINY, "clusters": {**TINY["clusters"], "graph": "geometric", "max_tries": 1}}
    bad = {**data, "clusters": {**data["clusters"], "size": 30, "radius": 0.01}}
    answer = run_one(bad, "geo.toml", (), "matrix")
    assert answer.outcome is None and answer.warnings == ()
    assert isinstance(answer.error, str) and "\n" not in answer.error and answer.error
    assert pickle.loads(pickle.dumps(answer)) == answer


def test_an_answer_pickles_whole_and_reads_by_attribute():
    answer = run_one(TINY, "tiny.toml", (), "matrix")
    back = pickle.loads(pickle.dumps(answer))
    assert back == answer and back.error is None
    assert type(back.outcome.measures["intra"]).__name__ == "MeasureOutcome"
    assert list(back.outcome.measures) == list(MEASURES)
