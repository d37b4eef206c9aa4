"""Cross-key rules of the scenario schema: what one key cannot say alone.

Each rule is run by its :class:`~agentsim.config.schema.Table` after the per-key
parsing (:data:`~agentsim.config.schema.Rule`), or before it for the cluster sizes
(:data:`~agentsim.config.schema.Resolve`): ``size`` / ``sizes`` / ``count``, the ring's
``neighbors`` against the smallest cluster, edge indices against the cluster
sizes, a directed graph's weight rule, ``flat`` against directed graphs,
``initial.values`` against the agents and ``low`` / ``high``, the
``[expect]`` bounds against each other and against the ``[sweep]`` table, and
each ``sweep.vary`` entry against the schema itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from agentsim.config import overrides
from agentsim.config.schema import PerCluster, Table
from agentsim.config.validate import Context, is_seq, kind_of
from agentsim.config.vary import Vary, parse_vary
from agentsim.errors import MISSING, ScenarioError, toml_value
from agentsim.network.topology import max_ring_neighbors
from agentsim.network.weights import DIRECTED_RULES, UNDIRECTED_RULES

__all__ = [
    "check_vary",
    "cluster_edges",
    "cluster_sizes",
    "directed_weights",
    "expect_bounds",
    "flat_undirected",
    "initial_range",
    "initial_values",
    "leader_edges",
    "push_sum_keys",
    "push_sum_leaders",
    "push_sum_leaders_keys",
    "ring_neighbors",
    "sweep_expect",
    "vary_entry",
]

#: ``[expect]`` keys that are checked on a sweep, so need a ``[sweep]`` table.
SWEEP_EXPECT = ("sweep_consensus", "slope_min", "slope_max", "r2_min")


def cluster_sizes(ctx: Context, table: Table, key: str, raw: Mapping) -> dict:
    """``count`` and ``sizes`` from ``size`` and ``count``, or from ``sizes`` alone."""
    size, sizes = raw.get("size", MISSING), raw.get("sizes", MISSING)
    count_key = table["count"]
    if size is not MISSING and sizes is not MISSING:
        ctx.fail(f"{key}.sizes", sizes, f"give exactly one of {key}.size and {key}.sizes")
    if sizes is not MISSING:
        sizes = table["sizes"].type.parse(ctx, f"{key}.sizes", sizes)
        count = raw.get("count", MISSING)
        count = len(sizes) if count is MISSING else count_key.type.parse(ctx, f"{key}.count", count)
        if count != len(sizes):
            ctx.fail(f"{key}.sizes", list(sizes), f"must have {key}.count = {count} entries")
        return {"count": count, "sizes": sizes}
    if size is MISSING:
        ctx.fail(
            f"{key}.size",
            MISSING,
            f"is required: give {key}.count and {key}.size (agents per cluster, "
            f"including the leader), or {key}.sizes (one per cluster)",
        )
    if "count" not in raw:
        ctx.fail(f"{key}.count", MISSING, count_key.missing(f"{key}.count"))
    count = count_key.type.parse(ctx, f"{key}.count", raw["count"])
    size = table["size"].type.parse(ctx, f"{key}.size", size)
    return {"count": count, "size": size, "sizes": (size,) * count}


def ring_neighbors(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """``neighbors`` must fit the ring of the smallest cluster."""
    if out["graph"] != "ring":
        return
    sizes, neighbors = out["sizes"], out["neighbors"]
    smallest = min(sizes)
    most = max_ring_neighbors(smallest - 1)
    if neighbors > most:
        a = sizes.index(smallest)
        ctx.fail(
            f"{key}.neighbors",
            neighbors,
            f"is too many for the smallest cluster, cluster {a} with {smallest - 1} followers: "
            f"its ring allows at most {most} (the largest even value below the followers)",
        )


def cluster_edges(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """Follower indices of each cluster's edges in ``0..sizes[a] - 2``."""
    if out.get("edges") is None:
        return
    declared = table["edges"].type
    assert isinstance(declared, PerCluster), "clusters.edges is declared per cluster"
    per_cluster = not declared.item.accepts(raw["edges"])
    for a, edges in enumerate(out["edges"]):
        where = f"{key}.edges[{a}]" if per_cluster else f"{key}.edges"
        ctx.indices_below(where, edges, out["sizes"][a] - 1, "follower", f" in cluster {a}")


def directed_weights(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """A directed graph takes ``in_degree`` or ``out_degree``; left out, ``in_degree``.

    ``in_degree`` (row-stochastic) is what consensus on a directed graph needs,
    so it stands in for the default ``metropolis``, which needs an undirected graph.
    """
    if not out.get("directed"):
        return
    if "weights" not in raw:
        out["weights"] = DIRECTED_RULES[0]
        return
    if out["weights"] in UNDIRECTED_RULES:
        allowed = " or ".join(map(toml_value, DIRECTED_RULES))
        ctx.fail(
            f"{key}.weights",
            out["weights"],
            f"needs an undirected graph; with {key}.directed = true use {allowed}",
        )


def flat_undirected(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """The flat baseline mixes with Metropolis weights, which need undirected graphs; gossip
    averages pairs, both ways."""
    name = out["algorithm"]["name"]
    if name not in ("flat", "gossip"):
        return
    why = (
        "its Metropolis weights on the whole graph need undirected graphs"
        if name == "flat"
        else "a pair averages both ways, over undirected graphs"
    )
    for section in ("clusters", "leaders"):
        if out[section].get("directed"):
            ctx.fail(
                f"{section}.directed",
                True,
                f'cannot be used with algorithm.name = "{name}": {why} '
                '(run "two_time_scale" on directed graphs)',
            )


def leader_edges(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """Cluster indices of ``leaders.edges`` in ``0..clusters.count - 1``."""
    edges = out["leaders"].get("edges")
    if edges is not None:
        ctx.indices_below("leaders.edges", edges, out["clusters"]["count"], "cluster")


def initial_range(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """``low < high`` with a finite range; neither with ``values``."""
    if "values" in raw:
        for k in ("low", "high"):
            if k in raw:
                ctx.fail(f"{key}.{k}", raw[k], f"cannot be given together with {key}.values")
        return
    low, high = out["low"], out["high"]
    shown = raw.get("high", high)
    if not low < high:
        ctx.fail(f"{key}.high", shown, f"must be greater than {key}.low = {toml_value(low)}")
    if not math.isfinite(high - low):
        ctx.fail(
            f"{key}.high",
            shown,
            f"the range {key}.high - {key}.low ({key}.low = {toml_value(low)}) "
            "must be finite, at most 1.8e308",
        )
    dim = out["dim"]
    if not math.isfinite((high - low) * math.sqrt(dim)):
        ctx.fail(
            f"{key}.high",
            shown,
            f"the initial states' largest distance, sqrt(dim) * (high - low) with "
            f"{key}.low = {toml_value(low)} and dim = {dim}, must be at most 1.8e308 "
            f"(the float range), or the measures of agreement overflow",
        )


def _spread_problem(rows: tuple[tuple[float, ...], ...]) -> str | None:
    """Why the box holding ``rows`` is too large for a float distance, or None.

    States stay in the box of the initial ones (every update is a convex
    combination), so every distance a measure takes is at most its diagonal.
    """
    columns = list(zip(*rows, strict=True))
    lows, highs = [min(c) for c in columns], [max(c) for c in columns]
    spans = [hi - lo for lo, hi in zip(lows, highs, strict=True)]
    if math.isfinite(math.hypot(*spans)):
        return None
    worst = max(range(len(lows)), key=lambda j: spans[j])
    return (
        "the initial states must lie within 1.8e308 of each other (the float range; the "
        "diagonal of the box holding them is larger), or the measures of agreement overflow; "
        f"component {worst} spans [{toml_value(lows[worst])}, {toml_value(highs[worst])}]"
    )


def initial_values(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """``initial.values``: one number or one list per agent, rows as long as ``dim``.

    Replaces the raw values by a tuple of ``dim``-tuples, and sets ``dim`` from them.
    """
    values, n_agents = out["initial"].get("values"), sum(out["clusters"]["sizes"])
    if values is None:
        return
    if not is_seq(values) or len(values) != n_agents:
        n = f"{len(values)} entries" if is_seq(values) else kind_of(values)
        ctx.fail("initial.values", values, f"must have one entry per agent ({n_agents}), not {n}")
    rows: tuple[tuple[float, ...], ...]
    if not is_seq(values[0]):
        rows = tuple((ctx.number(f"initial.values[{i}]", v),) for i, v in enumerate(values))
    else:
        dim = len(values[0])
        for i, row in enumerate(values):
            if not is_seq(row) or len(row) != dim or not dim:
                ctx.fail(
                    f"initial.values[{i}]",
                    row,
                    f"must be a non-empty list of numbers, as long as initial.values[0] ({dim})",
                )
        rows = tuple(
            tuple(ctx.number(f"initial.values[{i}][{j}]", x) for j, x in enumerate(row))
            for i, row in enumerate(values)
        )
    given = raw.get("initial", {})
    dim = len(rows[0])
    if "dim" in given and out["initial"]["dim"] != dim:
        shown = out["initial"]["dim"]
        ctx.fail("initial.dim", shown, f"must match initial.values, whose entries have {dim}")
    problem = _spread_problem(rows)
    if problem is not None:
        ctx.fail("initial.values", MISSING, problem)
    out["initial"].update(values=rows, dim=dim)


def expect_bounds(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """Each ``<x>_min`` at most its ``<x>_max``."""
    for low in (k for k in raw if k.endswith("_min")):
        high = low[: -len("_min")] + "_max"
        if high in out and out[low] > out[high]:
            shown = f"{key}.{high} = {toml_value(out[high])}"
            ctx.fail(f"{key}.{low}", out[low], f"must not exceed {shown}")


def sweep_expect(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """The ``[expect]`` keys checked on a sweep need a ``[sweep]`` table."""
    if "sweep" in out:
        return
    for k, value in raw.get("expect", {}).items():
        if k in SWEEP_EXPECT:
            ctx.fail(f"expect.{k}", value, "checks a sweep: it needs a [sweep] table")


def push_sum_keys(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """With ``push_sum``: no ``[initial] history`` (no message exists before t = 0), and
    a graph's ``weights`` is ``out_degree`` or left out (push-sum sets its own)."""
    if out["algorithm"]["name"] != "push_sum":
        return
    given = raw.get("initial", {})
    if isinstance(given, Mapping) and "history" in given:
        ctx.fail(
            "initial.history",
            given["history"],
            "does not apply to algorithm push_sum: no message exists before t = 0 (remove it)",
        )
    for section in ("clusters", "leaders"):
        mine = raw.get(section, {})
        if isinstance(mine, Mapping) and mine.get("weights", "out_degree") != "out_degree":
            ctx.fail(
                f"{section}.weights",
                mine["weights"],
                'push_sum mixes with out-degree weights of the whole graph: "out_degree" '
                "or leave it out",
            )


def push_sum_leaders(out: Mapping) -> bool:
    """Whether a scenario's (parsed) tables select the two-time-scale method with push-sum
    leaders: a directed leader graph with ``out_degree`` weights (docs/model.md,
    "Directed graphs and push-sum")."""
    leaders = out.get("leaders", {})
    return (
        out["algorithm"]["name"] == "two_time_scale"
        and bool(leaders.get("directed"))
        and leaders.get("weights") == "out_degree"
    )


def push_sum_leaders_keys(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """With push-sum leaders the self term is fresh (the default there; ``"delayed"`` is
    an error: it would not conserve the leaders' mass), and ``[initial] history`` does not
    apply (no message exists before t = 0 on the leaders' layer; followers read their
    neighbours' x(0) and their leader's z_l(0) = x_l(0) before the first message).
    Without them, ``robust = true`` is an error with two_time_scale."""
    why = 'with push-sum leaders (leaders.directed = true, leaders.weights = "out_degree")'
    algorithm = raw.get("algorithm", {})
    if not push_sum_leaders(out):
        tts = out["algorithm"]["name"] == "two_time_scale"
        if tts and isinstance(algorithm, Mapping) and algorithm.get("robust") is True:
            ctx.fail(
                "algorithm.robust",
                algorithm["robust"],
                f"applies to algorithm two_time_scale only {why} (remove it or set false)",
            )
        return
    if isinstance(algorithm, Mapping) and algorithm.get("self_term", "fresh") != "fresh":
        ctx.fail(
            "algorithm.self_term",
            algorithm["self_term"],
            f'must be "fresh" {why}: a delayed self term does not conserve the '
            'leaders\' mass (set "fresh" or remove it)',
        )
    out["algorithm"]["self_term"] = "fresh"
    given = raw.get("initial", {})
    if isinstance(given, Mapping) and "history" in given:
        ctx.fail(
            "initial.history",
            given["history"],
            f"does not apply {why}: no message exists before t = 0 (remove it)",
        )


#: Algorithms that run with asynchronous clocks only, and those that do not run with them.
ASYNCHRONOUS_ONLY = ("gossip",)


def clock_keys(ctx: Context, table: Table, key: str, raw: Mapping, out: dict) -> None:
    """``[clocks]`` only with ``time.clock = "asynchronous"``; no Poisson clock with jitter;
    gossip only with asynchronous clocks; and with them a fresh self term (the default
    there; ``"delayed"`` is an error: it has no meaning without a common iteration)."""
    asynchronous = out["time"]["clock"] == "asynchronous"
    name = out["algorithm"]["name"]
    if "clocks" in raw and not asynchronous:
        ctx.fail(
            "clocks",
            raw["clocks"],
            'applies only to time.clock = "asynchronous" (set it, or remove [clocks])',
        )
    if not asynchronous:
        if name in ASYNCHRONOUS_ONLY:
            ctx.fail(
                "algorithm.name",
                name,
                f'{name} runs with asynchronous clocks only: set time.clock = "asynchronous"',
            )
        return
    clocks = out.get("clocks") or {}
    for role in ("", "leaders", "followers"):
        mine = clocks if not role else clocks.get(role) or {}
        poisson = mine.get("poisson", clocks.get("poisson", False))
        jitter = mine.get("jitter", clocks.get("jitter", 0.0))
        if poisson and jitter:
            where = "clocks" if not role or "jitter" not in mine else f"clocks.{role}"
            ctx.fail(
                f"{where}.jitter",
                jitter,
                "a Poisson clock has no jitter (its intervals are already random): "
                "remove one of poisson and jitter",
            )
    algorithm = raw.get("algorithm", {})
    if name == "two_time_scale":
        if isinstance(algorithm, Mapping) and algorithm.get("self_term", "fresh") != "fresh":
            ctx.fail(
                "algorithm.self_term",
                algorithm["self_term"],
                'must be "fresh" with asynchronous clocks: a delayed self term reads the '
                "agent's own state one common delay ago, and asynchronous agents share no "
                'iteration (set "fresh" or remove it)',
            )
        out["algorithm"]["self_term"] = "fresh"


def vary_entry(ctx: Context, key: str, value: Any, out: dict) -> None:
    """Each ``sweep.vary`` entry is a ``--vary`` of a key of the schema."""
    from agentsim.config import scenario_keys  # the schema this rule belongs to

    schema = ctx.keys if ctx.keys is not None else scenario_keys.BUILT_IN
    for i, text in enumerate(value):
        try:
            vary = parse_vary(text, ctx.source)
            overrides.split_override(
                f"{vary.key}={vary.texts[0]}",
                ctx.source,
                schema.sections,
                schema.top_keys,
                tuple(schema.nested),
            )
            check_vary(vary, ctx.source)
        except ScenarioError as exc:
            ctx.fail(f"{key}[{i}]", text, f"{exc.key}: {exc.problem}")


def check_vary(vary: Vary, source: str = "--vary") -> None:
    """Refuse a ``--vary`` range that gives floats to an integer key of the schema.

    Raises
    ------
    ScenarioError
        Naming the key, the range and a float it gives (even an integral one,
        like the ``2.0`` of ``2.0:4.0``: an integer key never gets a float).
    """
    from agentsim.config.scenario_keys import INTEGER_KEYS

    floats = [v for v in vary.values if isinstance(v, float)]
    if not vary.range or vary.key not in INTEGER_KEYS or not floats:
        return
    odd = [v for v in floats if not v.is_integer()]
    gives = f"gives {toml_value(odd[0])}" if odd else f"gives floats ({toml_value(floats[0])}, ...)"
    raise ScenarioError(
        source,
        vary.key,
        MISSING,
        f"takes integers, but the range {vary.range} {gives}; "
        "give START, STOP and STEP as integers",
    )
