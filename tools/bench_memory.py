"""Peak memory of matrix-engine runs: does it grow with the horizon, and what does 1M agents cost?

Usage::

    .venv/bin/python tools/bench_memory.py                   # 100,000 agents, 100 and 1000 its
    .venv/bin/python tools/bench_memory.py --clusters 12500      # 1,000,000 agents
    .venv/bin/python tools/bench_memory.py --graph ring --horizons 100

Each run happens in a fresh child process (``multiprocessing`` spawn), which
builds the network from ``scenarios/paper_large.toml`` with ``--clusters``
clusters of 80 and ``[time] record_every`` equal to the horizon (so the
trajectory keeps two states), simulates it with the ``matrix`` engine, and
reports its peak resident memory (``ru_maxrss``) after building and after
simulating.  The engine keeps ``max delay + 1`` states whatever the horizon,
so the peak after simulating should not depend on it.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "paper_large.toml"


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _measure(clusters: int, iterations: int, graph: str, queue) -> None:
    import agentsim

    over = [
        f"clusters.count={clusters}",
        f"clusters.graph={graph}",
        f"time.iterations={iterations}",
        f"time.record_every={iterations}",
    ]
    start = time.perf_counter()
    model = agentsim.build_model(agentsim.load_scenario(SCENARIO, over))
    built, build_peak = time.perf_counter() - start, _peak_mib()
    start = time.perf_counter()
    agentsim.simulate(model, "matrix")
    queue.put((built, build_peak, time.perf_counter() - start, _peak_mib()))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--clusters", type=int, default=1250, help="clusters of 80 agents")
    p.add_argument("--graph", default="geometric", help="follower graph kind")
    p.add_argument("--horizons", type=int, nargs="+", default=[100, 1000])
    args = p.parse_args(argv)
    ctx = mp.get_context("spawn")
    print(f"{args.clusters * 80} agents, follower graph {args.graph!r}, matrix engine")
    print(f"{'iterations':>10} {'build s':>8} {'peak MiB':>9} {'run s':>7} {'peak MiB':>9}")
    for iterations in args.horizons:
        queue = ctx.Queue()
        proc = ctx.Process(target=_measure, args=(args.clusters, iterations, args.graph, queue))
        proc.start()
        built, build_peak, ran, peak = queue.get()
        proc.join()
        print(f"{iterations:>10} {built:8.1f} {build_peak:9.0f} {ran:7.1f} {peak:9.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
