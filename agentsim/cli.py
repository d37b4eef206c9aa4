"""The ``agentsim`` command line: ``run`` a scenario, ``check`` one without simulating.

``sweep``, ``compare`` and ``test`` (many runs of a scenario) live in
:mod:`agentsim.cli_batch`.

Any error the user caused (a bad scenario, an impossible network, an
unwritable output directory) is printed as one line on stderr and exits with
status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
import warnings
from collections.abc import Sequence

import numpy as np

from agentsim import __version__, cli_batch, theory
from agentsim.engines import ENGINES, Result, simulate
from agentsim.errors import AgentsimError, AssumptionWarning
from agentsim.metrics import MEASURES
from agentsim.model import Model, build_model
from agentsim.output import write_outputs
from agentsim.scenario import Scenario, load_scenario
from agentsim.sinks import Sink, Sinks

__all__ = ["main"]

USER_ERROR = 2
RERUN_URL = "rerun+http://127.0.0.1:9876/proxy"  # rerun_output.DEFAULT_URL, without importing rerun


class Progress(Sink):
    """Iteration counter on stderr, redrawn at most every 0.2 s, only on a terminal."""

    def __init__(self, stream=sys.stderr, every: float = 0.2):
        self.stream = stream
        self.every = every
        self.enabled = stream.isatty()

    def start(self, model: Model) -> None:
        self.total = model.iterations
        self.last = 0.0

    def iteration(self, k: int, x: np.ndarray, measures: dict[str, float]) -> None:
        now = time.monotonic()
        if self.enabled and (now - self.last >= self.every or k == self.total):
            self.last = now
            self.stream.write(f"\riteration {k}/{self.total}")
            self.stream.flush()

    def finish(self, result: Result) -> None:
        if self.enabled:
            self.stream.write("\r" + " " * 40 + "\r")
            self.stream.flush()


def _format_time(k: int | None, dt: float) -> str:
    if k is None:
        return "not reached"
    return f"{k} iterations ({k * dt:g} s)"


def describe(scenario: Scenario, model: Model) -> list[str]:
    """What a scenario simulates, one line per aspect (the output of ``check``)."""
    net = model.network
    c, lead = scenario.clusters, scenario.leaders
    sizes = ", ".join(str(s) for s in net.sizes)
    edges = ", ".join(str(g.number_of_edges()) for g in net.follower_graphs)
    pairs = [
        f"{lat:g} s -> {d}"
        for lat, d in zip(model.cluster_latency, model.cluster_delay, strict=True)
    ]
    delays = pairs[0] if len(set(pairs)) == 1 else ", ".join(pairs)
    graphs = len(net.schedule.graphs)
    lines = [
        f"scenario   {scenario.name} ({scenario.source}), seed {scenario.seed}",
        f"agents     {net.n_agents} in {net.n_clusters} clusters, sizes {sizes} (with leader)",
        f"followers  graph {c.graph!r}, edges per cluster {edges}, weights {c.weights!r}",
        f"leaders    graph {lead.graph!r} ({graphs} distinct), weights {lead.weights!r}, "
        f"agents {', '.join(str(i) for i in net.leaders)}",
        f"delays     leaders tau = {model.leader_latency:g} s -> {model.leader_delay} iterations; "
        f"clusters tau_a = {delays} iterations",
        f"algorithm  gamma = {model.gamma:g}, beta = {model.beta:g}, self term {model.self_term!r}",
        f"time       {model.iterations} iterations of dt = {model.dt:g} s "
        f"({model.iterations * model.dt:g} s); states of dim {model.dim}",
        f"tolerance  {model.tolerance:g}",
    ]
    if model.violations:
        lines += [f"violation  {v}" for v in model.violations]
    else:
        lines.append("assumptions 1-3 hold")
    return lines + theory.describe(theory.analyse(model))


def report(result: Result) -> list[str]:
    """The summary ``run`` prints: what ran, when each measure reached tolerance, cost."""
    model = result.model
    times = result.times()
    final = result.measures.final()
    lines = [
        f"engine     {result.engine}: {model.network.n_agents} agents, "
        f"{model.network.n_clusters} clusters, delays {model.leader_delay} (leaders) / "
        f"{', '.join(str(d) for d in model.cluster_delay)} (clusters) iterations",
        f"{'measure':10} {'final':>10}   time to {model.tolerance:g}",
    ]
    lines += [
        f"{name:10} {final[name]:10.3e}   {_format_time(times[name], model.dt)}"
        for name in MEASURES
    ]
    if result.messages:
        m = result.messages
        lines.append(
            f"messages   {m['sent']} sent, {m['delivered']} delivered, {m['in_flight']} in flight"
        )
    lines.append(f"wall       {result.wall_seconds:.3f} s")
    return lines


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="agentsim",
        description="Simulate two-time-scale consensus over clustered networks with delays.",
    )
    parser.add_argument("--version", action="version", version=f"agentsim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def scenario_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
        p.add_argument(
            "--set",
            dest="overrides",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a scenario key by its dotted name, e.g. leaders.latency=5 "
            "(repeatable; VALUE is a TOML value)",
        )

    run = sub.add_parser(
        "run",
        help="simulate a scenario and print a summary",
        description="Simulate a scenario, print a summary, optionally write outputs.",
    )
    scenario_args(run)
    run.add_argument(
        "--engine",
        choices=sorted(ENGINES),
        default="des",
        help="des: SimPy agents and messages (default); matrix: vectorised recursion",
    )
    run.add_argument(
        "--out",
        metavar="DIR",
        help="write trajectory.npz, network.npz and summary.json into DIR",
    )
    run.add_argument(
        "--rrd",
        metavar="FILE",
        help="save a Rerun recording of the run to FILE (open it with: rerun FILE)",
    )
    run.add_argument(
        "--spawn",
        action="store_true",
        help="open a Rerun viewer and stream the run to it as it runs",
    )
    run.add_argument(
        "--connect",
        nargs="?",
        const=RERUN_URL,
        metavar="URL",
        help=f"stream the run to a Rerun viewer that is already running (default {RERUN_URL})",
    )
    check = sub.add_parser(
        "check",
        help="validate a scenario and show what it would simulate",
        description="Validate a scenario file and its network, and print what it would "
        "simulate, without simulating.",
    )
    scenario_args(check)
    cli_batch.add_parsers(sub, scenario_args)
    return parser


def _simulate(args: argparse.Namespace, scenario: Scenario, model: Model) -> Result:
    """Simulate, streaming to Rerun when ``--rrd``/``--spawn``/``--connect`` ask for it.

    Only then is rerun imported.  The ``des`` engine streams every iteration
    as it completes; ``matrix`` is done in moments and sends its finished
    trajectory in one go.  What exists before the run (modules, the model)
    lives through it: ``gc.freeze`` keeps it out of the collector's passes over
    the many short-lived objects of a ``des`` run (measured: importing rerun
    otherwise slows ``des`` by 8 %), and ``gc.unfreeze`` hands it back after.
    """
    try:
        gc.freeze()
        if not (args.rrd or args.spawn or args.connect):
            return simulate(model, args.engine, Progress())
        from agentsim import rerun_output

        gc.freeze()
        where = {"rrd": args.rrd, "spawn": args.spawn, "connect": args.connect}
        with rerun_output.recording_session("agentsim", **where) as recording:
            live = args.engine == "des"
            sink = rerun_output.RerunSink(recording, scenario=scenario, live=live)
            return simulate(model, args.engine, Sinks([Progress(), sink]))
    finally:
        gc.unfreeze()


def _run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, args.overrides)
    model = build_model(scenario)
    warning = theory.lemma2_warning(theory.analyse(model))
    if warning:
        print(f"agentsim: warning: {warning}", file=sys.stderr)
    result = _simulate(args, scenario, model)
    for line in report(result):
        print(line)
    if args.rrd:
        print(f"recorded   {args.rrd} (open it with: rerun {args.rrd})")
    if args.out:
        written = write_outputs(args.out, result, scenario, __version__)
        print(f"wrote      {', '.join(str(p) for p in written)}")
    return 0


def _check(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, args.overrides)
    model = build_model(scenario)
    for line in describe(scenario, model):
        print(line)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``agentsim`` console script; returns the exit status."""
    args = _parser().parse_args(argv)
    commands = {"run": _run, "check": _check, **cli_batch.COMMANDS}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AssumptionWarning)
        try:
            status = commands[args.command](args)
        except AgentsimError as exc:
            print(f"agentsim: error: {exc}", file=sys.stderr)
            status = USER_ERROR
        except KeyboardInterrupt:
            print("agentsim: interrupted; no output was written", file=sys.stderr)
            status = 130
        finally:
            for w in caught:
                if issubclass(w.category, AssumptionWarning):
                    print(f"agentsim: warning: {w.message}", file=sys.stderr)
                else:
                    warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    return status


if __name__ == "__main__":
    sys.exit(main())
