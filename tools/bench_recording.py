"""What recording a run for Rerun costs: a benchmark, not a test.

1. The ``des`` engine on the 400-agent scenario (``scenarios/paper_large.toml``)
   with and without a recording: in-process, ``simulate`` alone against
   ``simulate`` streaming through a live :class:`~agentsim.io.rerun.RerunSink`
   to an ``.rrd`` (closing the file included); and the whole command,
   ``agentsim run`` against ``agentsim run --rrd``, as subprocesses: their own
   ``wall`` line (the simulation) and the whole process (which adds importing
   rerun).  Target: recording adds at most 25 % to the wall time.
2. Writing a finished trajectory, the ``matrix`` engine's path
   (``RerunSink(live=False)``: start, finish, close), in agent-states per
   second, ``(iterations + 1) * N`` states per recording.  Target: at least
   5 million per second.

Runs alternate (with, without, with, ...) so that load from elsewhere on the
machine falls on both sides; the table gives the median and the fastest of
``--repeats`` runs of each.  Usage::

    .venv/bin/python tools/bench_recording.py [--repeats 5] [--scenario FILE] [--set KEY=VALUE]
"""

from __future__ import annotations

import argparse
import gc
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from agentsim import build_model, load_scenario, simulate
from agentsim.io import rerun as ro

ROOT = Path(__file__).resolve().parent.parent


def _recorded(model, scenario, path: Path, engine: str = "des"):
    with ro.recording_session("agentsim-bench", rrd=path) as rec:
        return simulate(model, engine, ro.RerunSink(rec, scenario=scenario, live=engine == "des"))


def _finished(model, scenario, result, path: Path) -> None:
    with ro.recording_session("agentsim-bench", rrd=path) as rec:
        sink = ro.RerunSink(rec, scenario=scenario, live=False)
        sink.start(model)
        sink.finish(result)


def _timed(times: dict[str, list[float]], name: str, fn, *args, **kwargs) -> None:
    """Append the wall time of ``fn(*args, **kwargs)`` to ``times[name]``."""
    start = time.perf_counter()
    fn(*args, **kwargs)
    times.setdefault(name, []).append(time.perf_counter() - start)


def _command(*args: str, walls: list[float]) -> None:
    """Run ``agentsim run ARGS``; append the simulation wall time it reports to ``walls``."""
    done = subprocess.run(
        [sys.executable, "-m", "agentsim.cli", "run", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    if done.returncode:
        raise SystemExit(done.stderr)
    (line,) = [w for w in done.stdout.splitlines() if w.startswith("wall ")]
    walls.append(float(line.split()[1]))


def _row(name: str, times: list[float]) -> str:
    return f"{name:44} {statistics.median(times):9.3f} {min(times):9.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper_large.toml"))
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, args.overrides)
    over = [a for o in args.overrides for a in ("--set", o)]
    model = build_model(scenario)
    net = model.network
    states = (model.iterations + 1) * net.n_agents
    gc.freeze()  # as `agentsim run` does before simulating
    print(f"{scenario.name}: {net.n_agents} agents, {model.iterations} iterations, dim {model.dim}")
    times: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "bench.rrd"
        _recorded(model, scenario, rrd)  # warm up
        matrix = simulate(model, "matrix")
        plain = times.setdefault("agentsim run: its 'wall' line", [])
        recorded = times.setdefault("agentsim run --rrd: its 'wall' line", [])
        for _ in range(args.repeats):
            _timed(times, "des, no recording", simulate, model, "des")
            _timed(times, "des, live RerunSink to .rrd", _recorded, model, scenario, rrd)
            _timed(times, "agentsim run (process)", _command, args.scenario, *over, walls=plain)
            _timed(
                times,
                "agentsim run --rrd (process)",
                _command,
                *(args.scenario, *over, "--rrd", str(rrd)),
                walls=recorded,
            )
            name = "finished trajectory to .rrd (matrix path)"
            _timed(times, name, _finished, model, scenario, matrix, rrd)
        size = rrd.stat().st_size
    print(f"{'wall seconds':44} {'median':>9} {'fastest':>9}")
    for name, ts in times.items():
        print(_row(name, ts))
    for base, rec in (
        ("des, no recording", "des, live RerunSink to .rrd"),
        ("agentsim run: its 'wall' line", "agentsim run --rrd: its 'wall' line"),
        ("agentsim run (process)", "agentsim run --rrd (process)"),
    ):
        extra = statistics.median(times[rec]) / statistics.median(times[base]) - 1.0
        print(f"recording adds {100 * extra:5.1f} % to {base!r} (median; target <= 25 %)")
    rate = states / statistics.median(times["finished trajectory to .rrd (matrix path)"])
    print(
        f"finished trajectory: {states} agent-states, {size / 2**20:.1f} MiB, "
        f"{rate / 1e6:.1f} million agent-states/s (median; target >= 5)"
    )


if __name__ == "__main__":
    main()
