"""Bad and extreme input, as a demanding new user would give it: one class per section.

Every case checks the exit status, that a refusal is one ``agentsim: error:``
line naming the key or option, that nothing raised a traceback, and that no
file in the working directory was left, created or changed.  Add a case here
whenever a user finds a new way to break agentsim.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import TINY

from agentsim import engines
from agentsim.cli import main

ROOT = Path(__file__).resolve().parent.parent


def snapshot(directory: Path) -> dict[str, str]:
    """Every file and directory under ``directory``, with a digest of each file's bytes."""
    out = {}
    for path in sorted(directory.rglob("*")):
        rel = str(path.relative_to(directory))
        if path.is_symlink():
            out[rel] = f"-> {os.readlink(path)}"
        elif path.is_file():
            out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
        else:
            out[rel] = "dir" if path.is_dir() else "special"
    return out


@pytest.fixture
def work(tmp_path: Path, monkeypatch) -> Path:
    """A working directory holding ``tiny.toml``; the tests run agentsim inside it."""
    (tmp_path / "tiny.toml").write_text(TINY)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def refused(capsys, argv: list[str], *fragments: str, status: int = 2) -> str:
    """Run ``argv``; assert the exit status and one error line holding every fragment."""
    assert main(argv) == status
    err = capsys.readouterr().err.strip()
    lines = [line for line in err.splitlines() if not line.startswith("agentsim: warning:")]
    assert len(lines) == 1 and lines[0].startswith("agentsim: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], err
    return lines[0]


def unchanged_refusal(capsys, work: Path, argv: list[str], *fragments: str) -> str:
    before = snapshot(work)
    line = refused(capsys, argv, *fragments)
    assert snapshot(work) == before
    return line


@pytest.fixture
def no_simulation(monkeypatch):
    """Make any simulation fail loudly: what is refused must be refused before it."""

    def boom(*args, **kwargs):
        raise AssertionError("simulated although the input was refused")

    for name in list(engines.ENGINES):
        monkeypatch.setitem(engines.ENGINES, name, boom)


# --- 1. warnings never hang a command, and are printed once, as one line ------------------

WARNING_PROGRAM = textwrap.dedent(
    """
    import sys, warnings
    import numpy as np
    from agentsim.errors import AssumptionWarning

    original = np.random.default_rng

    def noisy(*args, **kwargs):
        for category in (RuntimeWarning, FutureWarning, UserWarning, AssumptionWarning):
            warnings.warn(f"a {category.__name__}\\nover two lines", category, stacklevel=2)
        return original(*args, **kwargs)

    np.random.default_rng = noisy
    from agentsim.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "tiny.toml", "--engine", "matrix"],
        ["check", "tiny.toml"],
        ["sweep", "tiny.toml", "--vary", "leaders.latency=1,2", "--jobs", "1"],
        ["compare", "tiny.toml", "--vary", "leaders.latency=1,2", "--jobs", "1"],
        ["test", "expect.toml", "--engine", "matrix"],
    ],
    ids=lambda argv: argv[0],
)
def test_every_command_ends_and_prints_each_warning_once(work, argv):
    (work / "expect.toml").write_text(TINY + "[expect]\nglobal_final_max = 100\n")
    done = subprocess.run(
        [sys.executable, "-c", WARNING_PROGRAM, *argv],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=work,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert "Traceback" not in done.stderr
    assert all(line.startswith("agentsim: warning: ") for line in lines), done.stderr
    for category in ("RuntimeWarning", "FutureWarning", "UserWarning"):
        assert sum(f"a {category} over two lines" in line for line in lines) == 1, done.stderr
    assert (
        sum(line == "agentsim: warning: a AssumptionWarning over two lines" for line in lines) == 1
    )


# --- 2. --vary accepts every key --set accepts ----------------------------------------------


@pytest.mark.parametrize("command", ["sweep", "compare"])
@pytest.mark.parametrize(
    "vary",
    [
        "clusters.count=2,3",
        "clusters.size=3,5",
        "initial.values=[1,2,3,4,5,6,7,8],[8,7,6,5,4,3,2,1]",
        "algorithm.self_term=delayed,fresh",
    ],
)
def test_vary_takes_what_set_takes(work, capsys, command, vary):
    before = snapshot(work)
    assert main([command, "tiny.toml", "--vary", vary, "--engine", "matrix", "--jobs", "1"]) == 0
    captured = capsys.readouterr()
    assert "error" not in captured.err
    assert len([line for line in captured.out.splitlines() if line.strip()]) >= 4
    assert snapshot(work) == before


# --- 3. large but valid values: no traceback, buffers sized by the run ------------------------


def test_a_delay_beyond_the_horizon_runs_and_says_so(work, capsys):
    assert main(["run", "tiny.toml", "--set", "leaders.latency=1e9"]) == 0
    captured = capsys.readouterr()
    warned = [line for line in captured.err.splitlines() if "leaders.latency" in line]
    assert len(warned) == 1 and warned[0].startswith("agentsim: warning: "), captured.err


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("time.iterations=1000000000000", "time.iterations"),
        ("clusters.size=1000000000000", "clusters.size"),
        ("initial.dim=1000000000000", "initial.dim"),
    ],
)
def test_what_cannot_fit_in_memory_is_refused_naming_the_key(
    work, capsys, no_simulation, command, override, key
):
    unchanged_refusal(capsys, work, [command, "tiny.toml", "--set", override], key, "available")


NUMERIC_KEYS = [
    "seed",
    "time.dt",
    "time.iterations",
    "time.record_every",
    "algorithm.gamma",
    "algorithm.beta",
    "initial.low",
    "initial.high",
    "initial.dim",
    "clusters.count",
    "clusters.size",
    "clusters.latency",
    "leaders.latency",
    "leaders.period",
    "metrics.tolerance",
    "clusters.neighbors clusters.graph=ring",
    "clusters.radius clusters.graph=geometric",
    "clusters.p clusters.graph=erdos_renyi",
    "clusters.max_tries clusters.graph=geometric",
    "leaders.p leaders.graph=random",
    "leaders.max_tries leaders.graph=random",
    "leaders.period leaders.graph=random",
]
EXTREMES = ["0", "-1", "9223372036854775807", "-9223372036854775808", "1.7e308", "-1.7e308"]
EXTREMES += ["5e-324", "inf", "nan", "1e-300"]


@pytest.mark.parametrize("case", NUMERIC_KEYS)
def test_every_numeric_key_at_its_extremes_runs_or_is_refused_in_one_line(work, capsys, case):
    key, *needs = case.split()
    context = [arg for need in needs for arg in ("--set", need)]
    for value in EXTREMES:
        for command in (["check"], ["run", "--engine", "matrix"]):
            argv = [command[0], "tiny.toml", *command[1:], *context, "--set", f"{key}={value}"]
            status = main(argv)
            err = capsys.readouterr().err
            assert status in (0, 2), (argv, err)
            assert all(line.startswith("agentsim: ") for line in err.splitlines()), (argv, err)
            if status == 2:
                errors = [line for line in err.splitlines() if "error:" in line]
                assert len(errors) == 1 and key in errors[0], (argv, err)
                break


@pytest.mark.parametrize(
    ("table", "overrides"),
    [
        (
            "clusters",
            [
                "clusters.graph=geometric",
                "clusters.size=30",
                "clusters.max_tries=9223372036854775807",
            ],
        ),
        ("clusters", ["clusters.graph=erdos_renyi", "clusters.p=1e-300", "clusters.size=30"]),
        ("leaders", ["leaders.graph=random", "leaders.p=1e-300", "clusters.count=6"]),
    ],
)
def test_graphs_that_cannot_be_drawn_end_and_name_file_and_key(work, capsys, table, overrides):
    argv = ["check", "tiny.toml"]
    for text in overrides:
        argv += ["--set", text]
    line = unchanged_refusal(capsys, work, argv)
    assert "tiny.toml" in line or "--set" in line
    assert f"{table}." in line


# --- 4. all or nothing ---------------------------------------------------------------------


def test_out_and_rrd_on_the_same_path_is_refused_before_running(work, capsys, no_simulation):
    unchanged_refusal(capsys, work, ["run", "tiny.toml", "--out", "x", "--rrd", "./x"], "--rrd")


@pytest.mark.parametrize("kind", ["symlink", "fifo"])
def test_rrd_never_replaces_a_symlink_or_fifo(work, capsys, no_simulation, kind):
    target = work / "target.rrd"
    target.write_text("keep")
    if kind == "symlink":
        (work / "r.rrd").symlink_to(target)
    else:
        os.mkfifo(work / "r.rrd")
    unchanged_refusal(capsys, work, ["run", "tiny.toml", "--rrd", "r.rrd"], "--rrd", "r.rrd")
    assert target.read_text() == "keep"


def test_a_failure_while_writing_leaves_the_old_outputs_and_no_recording(work, capsys, monkeypatch):
    assert main(["run", "tiny.toml", "--out", "out"]) == 0
    capsys.readouterr()
    before = snapshot(work)
    import numpy as np

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", full)
    line = refused(capsys, ["run", "tiny.toml", "--out", "out", "--rrd", "run.rrd"])
    assert "No space left" in line
    assert snapshot(work) == before


def test_sigterm_removes_every_partial_file(work):
    program = textwrap.dedent(
        """
        import os, signal, sys, time
        from agentsim import engines
        from agentsim.cli import main

        def slow(model, sink=None):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(30)

        engines.ENGINES["des"] = slow
        sys.exit(main(sys.argv[1:]))
        """
    )
    before = snapshot(work)
    done = subprocess.run(
        [sys.executable, "-c", program, "run", "tiny.toml", "--out", "out", "--rrd", "r.rrd"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=work,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("agentsim: terminated")
    assert snapshot(work) == before


# --- 5. errors before work ----------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "tiny.toml", "--out", "tiny.toml"],
        ["run", "tiny.toml", "--out", "tiny.toml/sub"],
        ["run", "tiny.toml", "--out", "n" * 300],
        ["run", "tiny.toml", "--out", ""],
        ["run", "tiny.toml", "--rrd", ""],
        ["run", "tiny.toml", "--rrd", "tiny.toml/r.rrd"],
        ["sweep", "tiny.toml", "--vary", "leaders.latency=1,2", "--out", "tiny.toml"],
        ["sweep", "tiny.toml", "--vary", "leaders.latency=1,2", "--out", ""],
        ["compare", "tiny.toml", "--vary", "leaders.latency=1,2", "--rrd", ""],
        ["compare", "tiny.toml", "--vary", "leaders.latency=1,2", "--rrd", "tiny.toml/c.rrd"],
    ],
    ids=lambda argv: " ".join(a if len(a) < 20 else a[:8] + "..." for a in argv),
)
def test_bad_outputs_are_refused_before_simulating(work, capsys, no_simulation, argv):
    option = next(a for a in argv if a in ("--out", "--rrd"))
    unchanged_refusal(capsys, work, argv, option)


# --- 6. no silent reinterpretation --------------------------------------------------------


def test_ring_neighbors_beyond_the_ring_is_an_error_naming_the_largest_value(work, capsys):
    line = unchanged_refusal(
        capsys,
        work,
        [
            "check",
            "tiny.toml",
            "--set",
            "clusters.graph=ring",
            "--set",
            "clusters.size=8",
            "--set",
            "clusters.neighbors=8",
        ],
        "clusters.neighbors",
    )
    assert "6" in line.partition("clusters.neighbors")[2]


# --- 7. messages --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("override", "fragments"),
    [
        ("a.b=1", ["a.b"]),
        ("name.x=1", ["name", "not a table"]),
        ("time.dt.x=1", ["time.dt", "not a table"]),
        ("leaders.latency=[1, 2", ["leaders.latency", "TOML"]),
        ("allow_assumption_violations=1", ["allow_assumption_violations"]),
    ],
)
def test_set_messages(work, capsys, override, fragments):
    unchanged_refusal(capsys, work, ["check", "tiny.toml", "--set", override], *fragments)


def test_values_are_shown_in_toml_syntax(work, capsys):
    line = unchanged_refusal(capsys, work, ["check", "tiny.toml", "--set", "time.dt=true"])
    assert "= true" in line and "True" not in line


@pytest.mark.parametrize("spec", ["clusters.count=2:4:0.5", "time.iterations=10:20:2.5"])
def test_a_fractional_range_on_an_integer_key_is_refused(work, capsys, no_simulation, spec):
    unchanged_refusal(capsys, work, ["sweep", "tiny.toml", "--vary", spec], spec.partition("=")[0])


def test_a_utf8_bom_is_accepted(work, capsys):
    (work / "bom.toml").write_bytes(b"\xef\xbb\xbf" + TINY.encode())
    assert main(["check", "bom.toml"]) == 0


@pytest.mark.parametrize(
    "argv", [["run"], ["sweep", "tiny.toml", "--jobs", "x"], ["bogus"], ["run", "t", "--nope"]]
)
def test_usage_errors_are_at_most_two_lines(capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0].startswith("usage: agentsim") and "error:" in err[1], err


def test_spawn_without_a_display_is_one_line(work, capsys, monkeypatch, no_simulation):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    import rerun

    def spawn(*args, **kwargs):
        raise AssertionError("spawned a viewer that cannot open: its log lines would show")

    monkeypatch.setattr(rerun, "spawn", spawn)
    unchanged_refusal(capsys, work, ["run", "tiny.toml", "--spawn"], "--spawn", "display")


def test_many_clusters_are_summarised(work, capsys):
    argv = ["--set", "clusters.count=125", "--set", "clusters.size=3", "--set", "time.iterations=5"]
    for command in (["check"], ["run", "--engine", "matrix"]):
        assert main([command[0], "tiny.toml", *command[1:], *argv]) == 0
        out = capsys.readouterr().out
        assert all(len(line) < 300 for line in out.splitlines()), out
        assert "125 clusters" in out


def test_agentsim_test_reports_every_file(work, capsys):
    (work / "bad.toml").write_text(TINY + "[expect]\nconsensos = true\n")
    (work / "good.toml").write_text(TINY + "[expect]\nglobal_final_max = 100\n")
    (work / "worse.toml").write_text("not toml at all [")
    assert main(["test", "bad.toml", "good.toml", "worse.toml", "--engine", "matrix"]) == 2
    captured = capsys.readouterr()
    assert "bad.toml" in captured.err and "worse.toml" in captured.err
    assert "PASS  good.toml" in captured.out


def test_sweep_reports_the_warnings_run_would_print_once_each(work, capsys):
    argv = ["--set", "leaders.latency=1e9"]
    assert main(["run", "tiny.toml", "--engine", "matrix", *argv]) == 0
    run_warnings = {line for line in capsys.readouterr().err.splitlines() if "warning" in line}
    assert run_warnings
    vary = ["--vary", "algorithm.beta=0.1,0.2", "--replicates", "2", "--jobs", "1"]
    assert main(["sweep", "tiny.toml", "--engine", "matrix", *argv, *vary]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert set(lines) == run_warnings and len(lines) == len(set(lines))


def test_executor_did_you_mean(work, capsys, no_simulation):
    unchanged_refusal(
        capsys,
        work,
        ["sweep", "tiny.toml", "--vary", "seed=1,2", "--executor", "loacl"],
        "--executor",
        "local",
    )


# --- 8. channel keys, [[faults]] and initial.history ------------------------------------------

UNIFORM_SET = 'leaders.latency={dist="uniform",low=5.0,high=15.0}'


@pytest.mark.parametrize("command", ["check", "run", "sweep", "compare"])
@pytest.mark.parametrize(
    ("overrides", "fragments"),
    [
        (['leaders.latency={dist="uniform",low=5.0,high=1.0}'], ["leaders.latency.high = 1.0"]),
        (['leaders.latency={dist="uniform",low=nan,high=1.0}'], ["leaders.latency.low = nan"]),
        ([UNIFORM_SET, "leaders.latency.max=2"], ["leaders.latency.max = 2", "least latency"]),
        (['leaders.latency={dist="gamma"}'], ['leaders.latency.dist = "gamma"', '"uniform"']),
        (
            ['clusters.latency={dist="empirical",values=[1,2],weights=[0,0]}'],
            ["clusters.latency.weights = [0, 0]"],
        ),
        (
            ['clusters.latency={dist="empirical",values=[1,2],weights=[1,-1]}'],
            ["clusters.latency.weights[1] = -1"],
        ),
        (['clusters.latency={dist="empirical",values=[]}'], ["clusters.latency.values = []"]),
        (["leaders.loss=1.5"], ["leaders.loss = 1.5", "[0, 1]"]),
        (['leaders.loss={model="bursty"}'], ['leaders.loss.model = "bursty"', "gilbert_elliott"]),
        (["leaders.quantize=-1"], ["leaders.quantize = -1"]),
        (['leaders.quantize={step=1,mode="up"}'], ['leaders.quantize.mode = "up"', '"dither"']),
        (["clusters.order=lifo"], ['clusters.order = "lifo"', '"fifo"']),
        ([UNIFORM_SET, "leaders.latency.hihg=3"], ["leaders.latency.hihg", 'did you mean "high"']),
        (["leaders.latency.high=3"], ["leaders.latency.high", "is 3.0, not a table"]),
        (["faults=[{agent=1,link=[0,1],start=0}]"], ["faults[0].link", "exactly one"]),
        (["faults=[{agent=1,start=3,end=3}]"], ["faults[0].end = 3", "greater than"]),
        (["faults=[{agent=8,start=0}]"], ["faults[0].agent = 8", "agents are 0..7"]),
        (["faults=[{link=[1,6],start=0}]"], ["faults[0].link = [1, 6]", "not a link"]),
        (["initial.history=zeros"], ['initial.history = "zeros"', 'did you mean "zero"']),
    ],
)
def test_bad_channel_values_are_one_line_naming_set_and_the_key(
    work, capsys, no_simulation, command, overrides, fragments
):
    sets = [arg for override in overrides for arg in ("--set", override)]
    argv = [command, "tiny.toml", *sets]
    if command in ("sweep", "compare"):
        argv += ["--vary", "seed=1,2", "--jobs", "1"]
    line = unchanged_refusal(capsys, work, argv, "--set: ", *fragments)
    assert "Traceback" not in line


@pytest.mark.parametrize(
    "case",
    [
        "leaders.loss",
        "clusters.loss",
        "leaders.quantize",
        "clusters.quantize",
        f"leaders.latency.high {UNIFORM_SET}",
        f"leaders.latency.low {UNIFORM_SET}",
        'leaders.latency.sigma leaders.latency={dist="lognormal",median=1,sigma=1}',
    ],
)
def test_every_channel_number_at_its_extremes_is_checked_or_refused_in_one_line(work, capsys, case):
    key, *needs = case.split()
    context = [arg for need in needs for arg in ("--set", need)]
    for value in EXTREMES:
        argv = ["check", "tiny.toml", *context, "--set", f"{key}={value}"]
        status = main(argv)
        err = capsys.readouterr().err
        assert status in (0, 2), (argv, err)
        assert all(line.startswith("agentsim: ") for line in err.splitlines()), (argv, err)
        if status == 2:
            errors = [line for line in err.splitlines() if "error:" in line]
            assert len(errors) == 1 and key.split(".")[0] in errors[0], (argv, err)
