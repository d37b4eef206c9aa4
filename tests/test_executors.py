"""Executors: parsing --executor, local pools, a Dask cluster giving a local run's bytes, errors."""

from __future__ import annotations

import os
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from conftest import one_line_error

from agentsim.batch import executors
from agentsim.batch.executors import (
    ExclusiveExecutor,
    ExecutorSpec,
    dask_executor,
    environment,
    exclusive,
    open_executor,
    parse_executor,
)
from agentsim.batch.sweep import SerialExecutor, execute, plan
from agentsim.cli import main
from agentsim.config.scenario import parse_scenario
from agentsim.errors import ExecutorError

# Random follower graphs under the paper's weights break Assumption 1 differently in every
# draw, so each run brings its own warnings and their order in sweep.json is tested too.
SCENARIO = """
name = "tiny"
seed = 5
allow_assumption_violations = true
[time]
iterations = 150
[algorithm]
beta = 0.3
[clusters]
count = 3
size = 5
graph = "erdos_renyi"
p = 0.6
weights = "paper"
[leaders]
graph = "path"
latency = 2.0
"""

SWEEP = ["--vary", "leaders.latency=0,3", "--replicates", "3"]


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(SCENARIO)
    return path


# --- parsing -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (None, ExecutorSpec("local")),
        ("local", ExecutorSpec("local")),
        ("dask://127.0.0.1:8786", ExecutorSpec("dask", "tcp://127.0.0.1:8786")),
        ("dask://scheduler.lan", ExecutorSpec("dask", "tcp://scheduler.lan:8786")),
        ("dask://[::1]:9000", ExecutorSpec("dask", "tcp://[::1]:9000")),
    ],
)
def test_parse_executor(text, expected):
    spec = parse_executor(text)
    assert spec == expected
    assert parse_executor(str(spec)) == spec


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("dask", "expected local or dask://HOST:PORT"),
        ("ray://host:1", "expected local or dask://HOST:PORT"),
        ("tcp://10.0.0.5:8786", "did you mean dask://10.0.0.5:8786?"),
        ("loacl", 'did you mean "local"?'),
        ("dsak://host:1", "did you mean dask://host:1?"),
        ("dask://", "no host"),
        ("dask://:8786", "no host"),
        ("dask://host:port", "1-65535"),
        ("dask://host:70000", "1-65535"),
        ("dask://host:0", "1-65535"),
        ("dask://host:8786/path", "nothing may follow"),
        ("dask://user@host:8786", "nothing may follow"),
    ],
)
def test_parse_executor_rejects(text, fragment):
    with pytest.raises(ExecutorError, match="--executor") as info:
        parse_executor(text)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_local_executor_is_serial_for_one_job_or_run_else_a_pool():
    with open_executor("local", 1, 10) as one, open_executor(None, 4, 1) as single:
        assert isinstance(one, SerialExecutor) and isinstance(single, SerialExecutor)
    with open_executor("local", 4, 3) as pool:
        assert pool._max_workers == 3


# --- one run at a time per process -----------------------------------------------------------


def test_exclusive_runs_one_call_at_a_time_per_process():
    inside, overlaps = [], []
    lock = threading.Lock()

    def call(k: int) -> int:
        with lock:
            inside.append(k)
            overlaps.append(len(inside) > 1)
        time.sleep(0.02)
        with lock:
            inside.remove(k)
        return k

    with ThreadPoolExecutor(4) as pool:
        answers = [f.result() for f in [pool.submit(exclusive, call, k) for k in range(8)]]
    assert answers == list(range(8)) and len(overlaps) == 8 and not any(overlaps)


def test_a_sweep_on_threads_behind_exclusive_matches_a_serial_one():
    p = plan(parse_scenario_text(), ["leaders.latency=0,3"], 3, "matrix")
    serial = execute(p, SerialExecutor())
    with ExclusiveExecutor(ThreadPoolExecutor(4)) as threaded:
        result = execute(p, threaded)
    assert result.rows == serial.rows and result.warnings == serial.warnings
    assert len(serial.warnings) > 3


def parse_scenario_text():
    import tomllib

    return parse_scenario(tomllib.loads(SCENARIO), source="tiny.toml")


# --- a Dask cluster on loopback --------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
    ) as local:
        yield local.scheduler_address.replace("tcp://", "dask://")


def test_a_sweep_on_dask_writes_the_bytes_of_a_local_run(cluster, scenario, tmp_path, capsys):
    args = ["sweep", str(scenario), *SWEEP]
    assert main([*args, "--jobs", "1", "--out", str(tmp_path / "local")]) == 0
    local = capsys.readouterr()
    assert main([*args, "--executor", cluster, "--out", str(tmp_path / "dask")]) == 0
    remote = capsys.readouterr()
    for name in ("sweep.csv", "sweep.json"):
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes()
    # The table and the assumption warnings too, in the same order.
    assert remote.out.replace("dask", "local") == local.out.replace("dask", "local")
    assert remote.err == local.err and local.err.count("agentsim: warning: ") > 3


def test_compare_on_dask_prints_what_a_local_run_does(cluster, scenario, capsys):
    args = ["compare", str(scenario), "--vary", "clusters.latency=0,3", "--engine", "matrix"]
    assert main([*args, "--jobs", "1"]) == 0
    local = capsys.readouterr().out
    assert main([*args, "--executor", cluster]) == 0
    assert capsys.readouterr().out == local


def test_dask_executor_checks_the_workers_and_closes_its_client(cluster):
    address = cluster.replace("dask://", "tcp://")
    with dask_executor(address, timeout=5) as executor:
        assert executor.submit(environment).result(timeout=30) == environment()
        assert executor.submit(os.getpid).result(timeout=30) != os.getpid()  # on a worker
        client = executor.inner._client
    assert client.status == "closed"


def test_dask_with_jobs_or_rrd_is_a_usage_error(scenario, tmp_path, capsys):
    args = ["sweep", str(scenario), *SWEEP, "--executor", "dask://127.0.0.1:8786", "--jobs", "2"]
    assert main(args) == 2
    one_line_error(capsys, "--jobs is for local processes", "dask://127.0.0.1:8786")
    rrd = str(tmp_path / "c.rrd")
    args = ["compare", str(scenario), "--vary", "clusters.latency=0,3", "--rrd", rrd]
    assert main([*args, "--executor", "dask://127.0.0.1:8786"]) == 2
    one_line_error(capsys, "--rrd runs the variants here")
    args = ["compare", str(scenario), "--vary", "clusters.latency=0,3", "--out", str(tmp_path)]
    assert main([*args, "--executor", "dask://127.0.0.1:8786"]) == 2
    one_line_error(capsys, "--out runs the variants here")


# --- errors reaching a cluster -----------------------------------------------------------------


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_nothing_listening_is_a_quick_one_line_error(scenario, monkeypatch, capsys):
    pytest.importorskip("distributed")
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 0.5)
    port = free_port()
    start = time.perf_counter()
    assert main(["sweep", str(scenario), *SWEEP, "--executor", f"dask://127.0.0.1:{port}"]) == 2
    assert time.perf_counter() - start < 5
    one_line_error(capsys, f"no Dask scheduler answered at tcp://127.0.0.1:{port} within 0.5 s")


def test_a_scheduler_without_workers_is_an_error():
    distributed = pytest.importorskip("distributed")
    options = {"processes": True, "host": "127.0.0.1", "dashboard_address": ":0"}
    with (
        distributed.LocalCluster(n_workers=0, **options) as empty,
        pytest.raises(ExecutorError, match=r"has no worker after 0\.5 s") as info,
        dask_executor(empty.scheduler_address, timeout=0.5),
    ):
        pass
    assert f"dask worker {empty.scheduler_address}" in str(info.value)


def test_without_distributed_the_error_names_the_extra(scenario, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed: ImportError
    assert main(["sweep", str(scenario), *SWEEP, "--executor", "dask://127.0.0.1:8786"]) == 2
    one_line_error(capsys, "needs the distributed package", 'pip install -e ".[distributed]"')


def test_malformed_executor_is_a_one_line_error_before_anything_runs(scenario, capsys):
    assert main(["sweep", str(scenario), *SWEEP, "--executor", "dask://host:port"]) == 2
    one_line_error(capsys, "--executor 'dask://host:port'", "1-65535")


class FakeClient:
    def __init__(self, answer):
        self.answer = answer

    def run(self, fn):
        if isinstance(self.answer, Exception):
            raise self.answer
        return self.answer


def test_workers_with_other_versions_or_without_agentsim_are_refused():
    ours = environment()
    same = FakeClient({"tcp://w1:1": dict(ours), "tcp://w2:2": dict(ours)})
    executors._check_workers(same, "tcp://s:8786")
    other = FakeClient({"tcp://w1:1": dict(ours), "tcp://w2:2": {**ours, "numpy": "0.1"}})
    with pytest.raises(ExecutorError, match=r"worker tcp://w2:2 of tcp://s:8786 has numpy 0\.1"):
        executors._check_workers(other, "tcp://s:8786")
    broken = FakeClient(ModuleNotFoundError("No module named 'agentsim'"))
    with pytest.raises(ExecutorError, match=r"cannot run agentsim .*No module named 'agentsim'"):
        executors._check_workers(broken, "tcp://s:8786")
