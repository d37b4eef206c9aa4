"""Rerun recordings, read back with rerun-sdk's own reader (``rerun.chunk``) and ``rerun rrd``.

No test opens a window: ``--connect`` and ``--spawn`` stream to a headless
``rerun --save`` receiver started here, on a free loopback port.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from agentsim import build_model, load_scenario, simulate
from agentsim.analysis import bounds, theory
from agentsim.analysis.metrics import time_to_tolerance
from agentsim.cli import RERUN_URL, main
from agentsim.errors import OutputError
from agentsim.io import rerun as ro
from agentsim.io import transaction
from agentsim.sinks import Sink, Sinks

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "scenarios" / "paper_small.toml"

TINY = """
name = "tiny-rerun"
seed = 3
[time]
dt = 0.5
iterations = 30
[initial]
dim = {dim}
[clusters]
sizes = [4, 5, 3]
graph = "path"
latency = 0.5
[leaders]
graph = "switching"
graphs = ["path", "complete"]
period = 7
latency = 1.0
[metrics]
tolerance = 0.2
"""


def _rerun_binary() -> Path:
    import rerun_cli

    return Path(rerun_cli.__file__).parent / "rerun"


def scenario(tmp_path: Path, dim: int = 1):
    path = tmp_path / f"tiny{dim}.toml"
    path.write_text(TINY.format(dim=dim))
    return load_scenario(path)


def record(path: Path, scn, engine: str = "des", **kwargs):
    """Simulate ``scn`` into ``path`` through a RerunSink; return the result."""
    model = build_model(scn)
    with ro.recording_session("agentsim-test", rrd=path) as rec:
        sink = ro.RerunSink(rec, scenario=scn, live=kwargs.pop("live", engine == "des"), **kwargs)
        return simulate(model, engine, sink)


def read(path: Path, store: str = "recording") -> dict:
    """``{entity: {"static": {column: value}, "rows": {column: (iteration, sim_time, rows)}}}``.

    Static columns keep their last row (a list: one component batch); temporal rows are
    sorted by iteration.  A blueprint's rows (on its own timeline) all count as static.
    """
    reader = RrdReader(path)
    entry = reader.recordings()[0] if store == "recording" else reader.blueprints()[0]
    out: dict = {}
    for chunk in reader.stream(store=entry):
        batch = chunk.to_record_batch()
        entity = out.setdefault(chunk.entity_path, {"static": {}, "rows": {}})
        names = batch.schema.names
        timelines = set(chunk.timeline_names)
        columns = {
            n: batch.column(i)
            for i, n in enumerate(names)
            if n not in timelines and (":" in n or "." not in n)
        }
        if chunk.is_static or store == "blueprint":
            for n, c in columns.items():
                entity["static"][n] = c.to_pylist()[-1]
            continue
        it = batch.column(names.index("iteration")).to_numpy()
        st = batch.column(names.index("sim_time")).cast("int64").to_numpy()
        for n, c in columns.items():
            old = entity["rows"].get(n, (np.empty(0, int), np.empty(0, int), []))
            entity["rows"][n] = (np.r_[old[0], it], np.r_[old[1], st], old[2] + c.to_pylist())
    for entity in out.values():
        for n, (it, st, vals) in entity["rows"].items():
            order = np.argsort(it, kind="stable")
            entity["rows"][n] = (it[order], st[order], [vals[i] for i in order])
    return out


def scalars(data: dict, entity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    it, st, vals = data[entity]["rows"]["Scalars:scalars"]
    return it, st, np.array(vals, dtype=float)


def verify(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(_rerun_binary()), "rrd", "verify", str(path)], capture_output=True, text=True
    )


# -- what a recording holds -----------------------------------------------------------------


def test_every_agent_on_both_timelines_equals_the_trajectory(tmp_path):
    scn = scenario(tmp_path)
    result = record(tmp_path / "r.rrd", scn)
    data = read(tmp_path / "r.rrd")
    net, k = result.model.network, np.arange(result.x.shape[0])
    groups = {"/states/leaders": net.leaders}
    for a, size in enumerate(net.sizes):
        groups[f"/states/cluster_{a}"] = np.arange(net.leaders[a], net.leaders[a] + size)
    for entity, ids in groups.items():
        it, st, values = scalars(data, entity)
        np.testing.assert_array_equal(it, k)
        np.testing.assert_array_equal(st, np.rint(k * 0.5e9).astype(np.int64))
        np.testing.assert_array_equal(values, result.x[:, ids, 0])
        names = data[entity]["static"]["SeriesLines:names"]
        assert [int(n.split()[1]) for n in names] == ids.tolist()
    for name in ("intra", "leaders", "global"):
        it, _, values = scalars(data, f"/measures/{name}")
        np.testing.assert_array_equal(values[:, 0], result.measures.values[name])
        _, _, logged = scalars(data, f"/measures_log10/{name}")
        np.testing.assert_allclose(
            logged[:, 0], np.log10(np.maximum(result.measures.values[name], ro.LOG_FLOOR))
        )
    _, _, tol = scalars(data, "/measures/tolerance")
    assert (tol == 0.2).all() and tol.shape == (31, 1)
    assert verify(tmp_path / "r.rrd").returncode == 0


def test_matrix_sends_the_finished_trajectory_in_one_column_per_entity(tmp_path):
    scn = scenario(tmp_path)
    result = record(tmp_path / "m.rrd", scn, engine="matrix")
    data = read(tmp_path / "m.rrd")
    it, _, values = scalars(data, "/states/cluster_1")
    np.testing.assert_array_equal(it, np.arange(31))
    np.testing.assert_array_equal(values, result.x[:, 4:9, 0])
    chunks = [c for c in RrdReader(tmp_path / "m.rrd").stream() if not c.is_static]
    per_entity = {}
    for c in chunks:
        per_entity[c.entity_path] = per_entity.get(c.entity_path, 0) + 1
    assert per_entity["/states/cluster_1"] == 1


def test_states_of_dim_2_are_shown_per_component(tmp_path):
    scn = scenario(tmp_path, dim=2)
    result = record(tmp_path / "d.rrd", scn)
    data = read(tmp_path / "d.rrd")
    for c in (0, 1):
        _, _, values = scalars(data, f"/states/cluster_0/dim_{c}")
        np.testing.assert_array_equal(values, result.x[:, 0:4, c])
        names = data[f"/states/cluster_0/dim_{c}"]["static"]["SeriesLines:names"]
        assert names[1] == f"agent 1 [{c}]"
    assert "/states/cluster_0" not in data


def test_the_graph_has_every_agent_every_edge_and_each_leader_graph_when_it_switches(tmp_path):
    scn = scenario(tmp_path)
    result = record(tmp_path / "g.rrd", scn)
    net = result.model.network
    data = read(tmp_path / "g.rrd")
    nodes = data["/network/clusters"]["static"]
    assert nodes["GraphNodes:node_ids"] == [str(i) for i in range(net.n_agents)]
    positions = np.array(nodes["GraphNodes:positions"])
    assert len({tuple(p) for p in positions}) == net.n_agents  # stable and distinct
    edges = {frozenset((e["first"], e["second"])) for e in nodes["GraphEdges:edges"]}
    assert edges == {frozenset((str(i), str(j))) for i, j in net.follower_edges()}
    it, _, colours = data["/network/clusters"]["rows"]["GraphNodes:colors"]
    np.testing.assert_array_equal(it, np.arange(31))
    assert all(len(c) == net.n_agents for c in colours)
    assert colours[0] != colours[-1]  # the colours follow the states
    it, _, logged = data["/network/leaders"]["rows"]["GraphEdges:edges"]
    np.testing.assert_array_equal(it, [0, 7, 14, 21, 28])  # period 7: path, complete, ...
    leaders = net.leaders
    for k, row in zip(it, logged, strict=True):
        graph = net.schedule.graphs[net.schedule.at[k]]
        want = {frozenset((str(leaders[a]), str(leaders[b]))) for a, b in graph.edges()}
        assert {frozenset((e["first"], e["second"])) for e in row} == want
    assert data["/network/leaders"]["static"]["GraphNodes:node_ids"] == [str(i) for i in leaders]


def test_agreement_events_sit_at_the_iteration_they_name(tmp_path):
    scn = scenario(tmp_path)
    result = record(tmp_path / "e.rrd", scn)
    net, x, tol = result.model.network, result.x, 0.2
    it, st, rows = read(tmp_path / "e.rrd")["/events"]["rows"]["TextLog:text"]
    texts = [row[0] for row in rows]
    expected = {}
    for a in range(net.n_clusters):
        ids = net.followers(a)
        gap = np.linalg.norm(x[:, ids] - x[:, [net.leaders[a]]], axis=2).max(axis=1)
        expected[f"cluster {a} "] = time_to_tolerance(gap, tol)
    expected["the leaders "] = result.times()["leaders"]
    expected["the network "] = result.times()["global"]
    assert len(texts) == len(expected)
    for who, k in expected.items():
        (i,) = [j for j, t in enumerate(texts) if t.startswith(who)]
        assert it[i] == (30 if k is None else k) and st[i] == it[i] * 5e8
        assert ("agrees" in texts[i]) == (k is not None)


def test_the_recording_says_what_produced_it(tmp_path):
    scn = scenario(tmp_path)
    record(tmp_path / "s.rrd", scn)
    data = read(tmp_path / "s.rrd")
    (text,) = data["/scenario"]["static"]["TextDocument:text"]
    resolved = json.loads(text.split("```json\n", 1)[1].split("```", 1)[0])
    assert resolved == json.loads(json.dumps(scn.to_dict()))
    prop = data["/__properties/agentsim"]["static"]
    assert json.loads(prop["scenario"][0]) == resolved and prop["source"] == [str(scn.source)]


def test_default_blueprint_opens_on_leaders_clusters_measures_and_graph(tmp_path):
    scn = scenario(tmp_path)
    record(tmp_path / "b.rrd", scn)
    views = {}
    for parts in read(tmp_path / "b.rrd", store="blueprint").values():
        static = parts["static"]
        if "ViewBlueprint:space_origin" in static:
            (origin,) = static["ViewBlueprint:space_origin"]
            views[origin] = static["ViewBlueprint:class_identifier"][0]
    want = {"/states/leaders": "TimeSeries", "/measures_log10": "TimeSeries", "/network": "Graph"}
    want |= {f"/states/cluster_{a}": "TimeSeries" for a in range(3)}
    want |= {"/measures": "TimeSeries", "/measures_log10/clusters": "TimeSeries"}
    want |= {"/theory": "TextDocument", "/theory/bounds": "TextLog", "/events": "TextLog"}
    assert want.items() <= views.items()


def test_a_prefix_holds_a_whole_run_so_runs_can_share_a_recording(tmp_path):
    scn = scenario(tmp_path)
    model = build_model(scn)
    with ro.recording_session("agentsim-test", rrd=tmp_path / "p.rrd") as rec:
        for prefix in ("variants/tau_a=2", "variants/tau_a=15"):
            sink = ro.RerunSink(rec, prefix, scn, blueprint=prefix.endswith("2"))
            result = simulate(model, "des", sink)
            sink.log_series("bound", np.full(31, 3.0), "a bound")
    data = read(tmp_path / "p.rrd")
    for prefix in ("/variants/tau_a\\=2", "/variants/tau_a\\=15"):
        _, _, values = scalars(data, f"{prefix}/states/leaders")
        np.testing.assert_array_equal(values, result.x[:, model.network.leaders, 0])
        it, _, bound = scalars(data, f"{prefix}/measures/bound")
        np.testing.assert_array_equal(it, np.arange(31))
        assert (bound == 3.0).all()
        _, _, log_bound = scalars(data, f"{prefix}/measures_log10/bound")
        np.testing.assert_allclose(log_bound, np.log10(3.0))
        assert data[f"{prefix}/measures/bound"]["static"]["SeriesLines:names"] == ["a bound"]
    ours = [e for e in data if not e.startswith("/__properties")]
    assert all(e.startswith("/variants/") for e in ours)


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # read while still being written
def test_states_are_sent_as_iterations_complete(tmp_path):
    """At iteration 20 of 30 the file already holds iterations 0..20 (flushed every iteration)."""
    scn = scenario(tmp_path)
    path = tmp_path / "live.rrd"
    rec = rr.RecordingStream("agentsim-test")
    rec.set_sinks(rr.FileSink(path))
    seen = []

    class Probe(Sink):
        def iteration(self, k, x, measures):
            if k == 20:
                rec.flush()
                chunks = RrdReader(path).stream()
                its = [
                    c.to_record_batch().column("iteration").to_numpy()
                    for c in chunks
                    if c.entity_path == "/states/leaders" and not c.is_static
                ]
                seen.append(np.concatenate(its))

    sink = ro.RerunSink(rec, scenario=scn, flush_seconds=0.0)
    simulate(build_model(scn), "des", Sinks([sink, Probe()]))
    ro.close_recording(rec)
    np.testing.assert_array_equal(np.sort(seen[0]), np.arange(21))


# -- the command line ---------------------------------------------------------------------


def test_cli_rrd_of_the_paper_small_network_verifies_and_matches_outputs(tmp_path, capsys):
    rrd, out = tmp_path / "small.rrd", tmp_path / "out"
    assert main(["run", str(SMALL), "--rrd", str(rrd), "--out", str(out)]) == 0
    assert f"open it with: rerun {rrd}" in capsys.readouterr().out
    done = verify(rrd)
    assert done.returncode == 0, done.stderr
    x = np.load(out / "trajectory.npz")["x"]
    data = read(rrd)
    for a in range(3):
        it, st, values = scalars(data, f"/states/cluster_{a}")
        np.testing.assert_array_equal(values, x[:, 20 * a : 20 * a + 20, 0])
        assert (it[0], it[-1], st[-1]) == (0, 300, 300 * 10**9)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "small.rrd"]


class Boom(OutputError):
    pass


@pytest.mark.parametrize("error", [Boom("disk on fire"), KeyboardInterrupt()])
def test_a_failed_or_interrupted_run_leaves_no_recording(tmp_path, monkeypatch, error, capsys):
    real = ro.RerunSink.iteration

    def failing(self, k, x, measures):
        real(self, k, x, measures)
        if k == 10:
            raise error

    monkeypatch.setattr(ro.RerunSink, "iteration", failing)
    scn_path = tmp_path / "s.toml"
    scn_path.write_text(TINY.format(dim=1))
    rrd = tmp_path / "rec" / "run.rrd"
    status = main(["run", str(scn_path), "--rrd", str(rrd)])
    assert status == (2 if isinstance(error, Boom) else 130)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # rec/ made, then removed


def test_a_recording_in_a_transaction_appears_only_when_it_commits(tmp_path):
    out, rrd = tmp_path / "out", tmp_path / "r.rrd"
    with transaction.preflight(out=out, rrd=rrd, files=["a"]) as outputs:
        with ro.recording_session("agentsim-test", outputs=outputs) as rec:
            rec.log("x", rr.TextLog("hello"), static=True)
        outputs.write({"a": lambda f: f.write(b"a")})
        assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == []
    assert verify(rrd).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "r.rrd"]


def test_without_rerun_flags_rerun_is_never_imported(tmp_path):
    scn_path = tmp_path / "s.toml"
    scn_path.write_text(TINY.format(dim=1))
    code = (
        "import sys; from agentsim.cli import main; "
        f"assert main(['run', {str(scn_path)!r}]) == 0; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('rerun', 'rerun_bindings')]; "
        "assert not bad, bad"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr


def test_cli_connect_url_default_is_rerun_output_default():
    assert RERUN_URL == ro.DEFAULT_URL


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_receiver(port: int, save: Path) -> subprocess.Popen:
    """A headless Rerun server that saves whatever is streamed to it: a viewer without a window."""
    proc = subprocess.Popen(
        [str(_rerun_binary()), "--port", str(port), "--bind", "127.0.0.1", "--save", str(save)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return proc
        except OSError:
            time.sleep(0.1)
    proc.kill()
    pytest.fail("the rerun receiver did not start")


def stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def same_data(a: Path, b: Path) -> bool:
    """``rerun rrd compare``: the two recordings hold the same data (polls while ``a`` grows)."""
    deadline = time.monotonic() + 10
    while True:
        done = subprocess.run(
            [str(_rerun_binary()), "rrd", "compare", "--unordered", str(a), str(b)],
            capture_output=True,
        )
        if done.returncode == 0 or time.monotonic() > deadline:
            return done.returncode == 0
        time.sleep(0.2)


def test_connect_streams_to_a_running_viewer_and_rrd_saves_the_same(tmp_path, capsys):
    port = free_port()
    received = tmp_path / "received.rrd"
    proc = start_receiver(port, received)
    try:
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        args = ["run", tiny_path(tmp_path), "--connect", url, "--rrd", str(tmp_path / "f.rrd")]
        assert main(args) == 0
        assert same_data(received, tmp_path / "f.rrd")
    finally:
        stop(proc)


def test_spawn_with_rrd_shows_live_and_saves(tmp_path, monkeypatch):
    """--spawn --rrd: a viewer is spawned on the port, streamed to, and the file is kept too."""
    port = free_port()
    received = tmp_path / "received.rrd"
    spawned = []

    def fake_spawn(*, port, connect, executable_path, recording):
        assert connect is False and recording is not None
        spawned.append(start_receiver(port, received))

    monkeypatch.setattr(ro.rr, "spawn", fake_spawn)
    monkeypatch.setenv("DISPLAY", ":99")  # the window is faked; the display check passes
    scn = scenario(tmp_path)
    try:
        rec = ro.open_recording(
            "agentsim-test", rrd=tmp_path / "f.rrd", spawn=True, spawn_port=port
        )
        simulate(build_model(scn), "des", ro.RerunSink(rec, scenario=scn))
        assert ro.close_recording(rec) == tmp_path / "f.rrd"
        assert spawned and same_data(received, tmp_path / "f.rrd")
    finally:
        for proc in spawned:
            stop(proc)


def tiny_path(tmp_path: Path) -> str:
    """The tiny scenario as a file in ``tmp_path``."""
    path = tmp_path / "tiny.toml"
    path.write_text(TINY.format(dim=1))
    return str(path)


@pytest.mark.parametrize(
    ("args", "expect"),
    [
        (["--connect", "http://127.0.0.1:1/"], "not a Rerun viewer URL"),
        (["--connect", "rerun+http://127.0.0.1:{port}/proxy"], "no Rerun viewer is listening"),
        (["--rrd", "/proc/agentsim/x.rrd"], "--rrd '/proc/agentsim/x.rrd': cannot write in"),
        (["--rrd", "{tmp}"], "is a directory"),
    ],
)
def test_rerun_errors_are_one_line_and_exit_2(tmp_path, capsys, args, expect):
    args = [a.format(port=free_port(), tmp=tmp_path) for a in args]
    assert main(["run", tiny_path(tmp_path), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("agentsim: error: ") and expect in err[0]
    assert [p.name for p in tmp_path.iterdir()] == ["tiny.toml"]


# -- thinned trajectories -----------------------------------------------------------------


@pytest.mark.parametrize("engine", ["des", "matrix"])
def test_a_thinned_run_logs_states_where_recorded_and_measures_at_every_iteration(tmp_path, engine):
    scn = load_scenario(tiny_path(tmp_path), ["time.record_every=4"])
    result = record(tmp_path / "t.rrd", scn, engine=engine)
    recorded = result.recorded
    np.testing.assert_array_equal(recorded, [0, 4, 8, 12, 16, 20, 24, 28, 30])
    net = result.model.network
    data = read(tmp_path / "t.rrd")
    groups = {"/states/leaders": net.leaders}
    for a, size in enumerate(net.sizes):
        groups[f"/states/cluster_{a}"] = np.arange(net.leaders[a], net.leaders[a] + size)
    for entity, ids in groups.items():
        it, st, values = scalars(data, entity)
        np.testing.assert_array_equal(it, recorded)
        np.testing.assert_array_equal(st, np.rint(recorded * 0.5e9).astype(np.int64))
        np.testing.assert_array_equal(values, result.x[:, ids, 0])
    it, _, _ = data["/network/clusters"]["rows"]["GraphNodes:colors"]
    np.testing.assert_array_equal(it, recorded)
    every = np.arange(31)
    for name in ("intra", "leaders", "global"):
        it, st, values = scalars(data, f"/measures/{name}")
        np.testing.assert_array_equal(it, every)
        np.testing.assert_array_equal(st, np.rint(every * 0.5e9).astype(np.int64))
        np.testing.assert_array_equal(values[:, 0], result.measures.values[name])
    it, _, per_cluster = scalars(data, "/measures/clusters")
    np.testing.assert_array_equal(it, every)
    np.testing.assert_array_equal(per_cluster, result.measures.cluster_intra)
    it, _, _ = data["/network/leaders"]["rows"]["GraphEdges:edges"]
    np.testing.assert_array_equal(it, [0, 7, 14, 21, 28])  # switches, not thinned: 7 % 4 != 0
    events = read(tmp_path / "t.rrd")["/events"]["rows"]["TextLog:text"]
    for a in range(net.n_clusters):
        k = time_to_tolerance(result.measures.cluster_intra[:, a], 0.2)
        (i,) = [j for j, row in enumerate(events[2]) if row[0].startswith(f"cluster {a} ")]
        assert events[0][i] == (30 if k is None else k)


# -- the paper's bounds -------------------------------------------------------------------

BOUNDED = TINY.format(dim=1).replace("latency = 0.5", "latency = 0.0") + (
    "[algorithm]\nbeta = 0.05\ngamma = 0.5\n"
)
"""The tiny scenario with tau_a = 0 and a small beta: every bound of the paper applies."""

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
