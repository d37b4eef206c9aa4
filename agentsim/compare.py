"""Variants of one scenario side by side: when clusters, leaders and the network agreed.

``agentsim compare`` is a sweep (:mod:`agentsim.sweep`) of one run per variant,
read for the paper's question of intra- versus inter-cluster delays: per
variant, the time (seconds) at which the clusters agreed internally (the
``intra`` measure reached tolerance), the leaders agreed (``leaders``) and the
whole network agreed (``global``), and the ratios clusters / leaders and
clusters / network.  A ratio well below 1 means the clusters agreed long before
the network did; near 1, the two cannot be told apart.

With ``--rrd``, :func:`record_variants` runs the variants one after another in
this process, each through its own :class:`~agentsim.rerun_output.RerunSink`
under ``variants/<label>`` of one recording, and opens the recording on a
comparison tab: one plot per measure holding that measure of every variant
(``log10``), one colour and legend entry per variant.  Each variant's own
layout follows in further tabs.  Rerun is imported only then.
"""

from __future__ import annotations

import os
from typing import Any

from agentsim.engines import simulate
from agentsim.metrics import MEASURES
from agentsim.model import build_model
from agentsim.scenario import parse_scenario
from agentsim.sweep import Plan, SweepResult, make_row, outcome, ratio
from agentsim.sweep_output import format_value, table

__all__ = ["compare_lines", "labels", "record_variants", "variants"]

#: Line colours of the variants in the comparison plots (0xRRGGBB), in turn.
PALETTE = (0x1F77B4, 0xFF7F0E, 0x2CA02C, 0xD62728, 0x9467BD, 0x8C564B, 0xE377C2, 0x17BECF)


def labels(plan: Plan) -> list[str]:
    """One label per run, ``KEY=VALUE`` joined by commas, keys shortened when unambiguous.

    A key is shortened to its last part (``clusters.latency`` to ``latency``)
    when no other varied key ends the same way.
    """
    keys = plan.keys
    tails = [k.rpartition(".")[2] for k in keys]
    short = [t if tails.count(t) == 1 else k for k, t in zip(keys, tails, strict=True)]
    out = []
    for run in plan.runs:
        parts = [
            f"{s}={format_value(v).replace('/', '_')}"
            for s, v in zip(short, run.values, strict=True)
        ]
        if plan.replicates > 1:
            parts.append(f"rep={run.replicate}")
        out.append(",".join(parts))
    return out


def variants(result: SweepResult) -> list[dict[str, Any]]:
    """Per run: label, varied values, the three times (seconds), their ratios, the verdict."""
    names = labels(result.plan)
    out = []
    for row in result.rows:
        m = row["measures"]
        clusters, leaders, network = (
            m[name]["time_seconds"] for name in ("intra", "leaders", "global")
        )
        out.append(
            {
                "label": names[row["run"]],
                "values": row["values"],
                "clusters_seconds": clusters,
                "leaders_seconds": leaders,
                "network_seconds": network,
                "clusters_over_leaders": ratio(clusters, leaders),
                "clusters_over_network": ratio(clusters, network),
                "verdict": row["verdict"],
                "oscillation": row["oscillation"],
            }
        )
    return out


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:g}"


def _ratio(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def compare_lines(result: SweepResult) -> list[str]:
    """The table ``agentsim compare`` prints."""
    header = [
        "variant",
        "clusters",
        "leaders",
        "network",
        "clusters/leaders",
        "clusters/network",
        "verdict",
        "oscillation",
    ]
    rows = [
        [
            v["label"],
            _seconds(v["clusters_seconds"]),
            _seconds(v["leaders_seconds"]),
            _seconds(v["network_seconds"]),
            _ratio(v["clusters_over_leaders"]),
            _ratio(v["clusters_over_network"]),
            v["verdict"],
            v["oscillation"],
        ]
        for v in variants(result)
    ]
    plan = result.plan
    head = (
        f"compare    {plan.scenario.name}: {len(rows)} variants on {plan.engine}; seconds until "
        "the clusters (intra), leaders and network (global) stay within tolerance ('-': never)"
    )
    return [head, *table(header, rows)]


def _blueprint(rr, rrb, prefixes: list[str], models: list, labels_: list[str]):
    """Comparison tab (one plot per measure, every variant in it), then each variant's tab."""
    from agentsim.rerun_output import blueprint_container

    roots = ["/" + "/".join(rr.escape_entity_path_part(p) for p in x.split("/")) for x in prefixes]
    plots = []
    for m in MEASURES:
        paths = [f"{root}/measures_log10/{m}" for root in roots]
        overrides = {
            path: rr.SeriesLines.from_fields(
                names=label, colors=(PALETTE[i % len(PALETTE)] << 8) | 0xFF, widths=2.0
            ).visualizer()
            for i, (path, label) in enumerate(zip(paths, labels_, strict=True))
        }
        plots.append(
            rrb.TimeSeriesView(
                origin="/variants", contents=paths, name=f"{m} (log10)", overrides=overrides
            )
        )
    compare = rrb.Vertical(*plots, name="compare")
    own = [blueprint_container(m, p) for m, p in zip(models, prefixes, strict=True)]
    return rrb.Blueprint(rrb.Tabs(compare, *own), rrb.TimePanel(timeline="iteration"))


def record_variants(sweep: Plan, rrd: str | os.PathLike) -> SweepResult:
    """Run every variant of ``sweep`` here, in order, into one Rerun recording at ``rrd``.

    Each run reports to its own ``RerunSink(recording, prefix=f"variants/{label}")``;
    the file appears only if every run succeeds.  Returns the same result as
    :func:`agentsim.sweep.execute` would.
    """
    import rerun as rr
    import rerun.blueprint as rrb

    from agentsim import rerun_output

    names = labels(sweep)
    rows, models, prefixes = [], [], []
    with rerun_output.recording_session("agentsim-compare", rrd=rrd) as recording:
        for run, label in zip(sweep.runs, names, strict=True):
            scenario = parse_scenario(sweep.data, sweep.scenario.source, run.overrides)
            model = build_model(scenario)
            prefix = f"variants/{label}"
            sink = rerun_output.RerunSink(recording, prefix, scenario, live=False, blueprint=False)
            result = simulate(model, sweep.engine, sink)
            rows.append(make_row(run, sweep.keys, outcome(result)))
            models.append(model)
            prefixes.append(prefix)
        recording.send_blueprint(_blueprint(rr, rrb, prefixes, models, names))
    return SweepResult(sweep, tuple(rows))
