"""Scenario files: load a TOML file, apply ``--set`` overrides, validate.

A scenario describes one run of the model in ``MODEL.md``: the clustered
network, the step sizes, the latencies and the initial values.  Times are in
seconds (``dt``, latencies) or in iterations (``iterations``, ``period``), as
each field says.  Every problem is a :class:`~agentsim.errors.ScenarioError`
naming the file, the dotted key, the bad value and what would be valid.
"""

from __future__ import annotations

import copy
import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from agentsim import overrides as overrides_module
from agentsim.errors import MISSING, ScenarioError, toml_value
from agentsim.metrics import MEASURES
from agentsim.overrides import graph_excludes
from agentsim.topology import MAX_TRIES, STATIC_LEADER_GRAPHS, max_ring_neighbors
from agentsim.validate import (
    Context,
    Edges,
    Table,
    alternatives,
    is_seq,
    kind_of,
)
from agentsim.vary import Vary, parse_vary
from agentsim.verdict import OSCILLATIONS, STATES
from agentsim.weights import RULES

__all__ = [
    "AlgorithmSpec",
    "ClustersSpec",
    "ExpectSpec",
    "InitialSpec",
    "LeadersSpec",
    "MetricsSpec",
    "Scenario",
    "SweepSpec",
    "TimeSpec",
    "apply_overrides",
    "check_vary",
    "load_scenario",
    "parse_scenario",
]

#: Follower graph kinds and the parameters that apply to each.
CLUSTER_GRAPHS = {
    "ring": ("neighbors",),
    "geometric": ("radius", "max_tries"),
    "complete": (),
    "path": (),
    "erdos_renyi": ("p", "max_tries"),
    "edges": ("edges",),
}
#: Leader graph kinds and the parameters that apply to each.
LEADER_GRAPHS = {
    "path": (),
    "ring": (),
    "complete": (),
    "star": (),
    "edges": ("edges",),
    "switching": ("graphs", "period"),
    "random": ("p", "period", "max_tries"),
}
WEIGHTS = RULES
SELF_TERMS = ("delayed", "fresh")
SECTIONS = {
    "time": ("dt", "iterations", "record_every"),
    "algorithm": ("gamma", "beta", "self_term"),
    "initial": ("low", "high", "dim", "values"),
    "clusters": (
        *("count", "size", "sizes", "graph", "neighbors", "radius", "p", "max_tries"),
        *("edges", "weights", "latency"),
    ),
    "leaders": ("graph", "edges", "graphs", "period", "p", "max_tries", "weights", "latency"),
    "metrics": ("tolerance",),
    "sweep": ("vary", "replicates", "measure"),
    "expect": (
        *("consensus", "verdict", "oscillates", "oscillation"),
        *(f"{m}_{what}" for m in MEASURES for what in ("time_min", "time_max", "final_max")),
        *("sweep_consensus", "slope_min", "slope_max", "r2_min"),
    ),
}
#: ``[expect]`` keys that are checked on a sweep, so need a ``[sweep]`` table.
SWEEP_EXPECT = ("sweep_consensus", "slope_min", "slope_max", "r2_min")
TOP_KEYS = ("name", "description", "seed", "allow_assumption_violations")
#: Keys that take integers only (a ``--vary`` range must give them integers).
INTEGER_KEYS = (
    *("seed", "time.iterations", "time.record_every", "initial.dim", "clusters.count"),
    *("clusters.size", "clusters.neighbors", "clusters.max_tries", "leaders.period"),
    *("leaders.max_tries", "sweep.replicates"),
)


def _dropping(*keys: str):
    return lambda _value: keys


#: Keys that exclude others of their table: an override of one drops the others
#: from the file's own table (see :func:`agentsim.overrides.apply`).
EXCLUDES = {
    "clusters.graph": graph_excludes(CLUSTER_GRAPHS),
    "leaders.graph": graph_excludes(LEADER_GRAPHS),
    "clusters.size": _dropping("sizes"),
    "clusters.sizes": _dropping("size", "count"),  # the sizes say how many clusters
    "initial.values": _dropping("low", "high"),
    "initial.low": _dropping("values"),
    "initial.high": _dropping("values"),
}


@dataclass(frozen=True, slots=True)
class TimeSpec:
    """``dt``: seconds per iteration (> 0); ``iterations``: number of iterations (>= 1).

    ``record_every``: keep the states of every this many iterations (and the last)
    in the trajectory; the measures are still computed at every iteration.
    """

    dt: float = 1.0
    iterations: int = 200
    record_every: int = 1


@dataclass(frozen=True, slots=True)
class AlgorithmSpec:
    """Step sizes ``gamma`` (followers) and ``beta`` (leaders), both in (0, 1].

    ``self_term`` is ``"delayed"`` (own value as old as the neighbours') or ``"fresh"``.
    """

    gamma: float = 0.5
    beta: float = 0.1
    self_term: str = "delayed"


@dataclass(frozen=True, slots=True)
class InitialSpec:
    """Initial states: uniform in ``[low, high)^dim``, or explicit ``values``.

    ``values`` holds one ``dim``-tuple per agent, in agent order, or is None.
    """

    low: float = -4.0
    high: float = 4.0
    dim: int = 1
    values: tuple[tuple[float, ...], ...] | None = None


@dataclass(frozen=True, slots=True)
class ClustersSpec:
    """The clusters and their follower graphs.

    Attributes
    ----------
    count : int
        Number of clusters ``r``.
    sizes : tuple of int
        Agents per cluster, each including its leader (so ``sizes[a] - 1`` followers).
    graph : str
        Follower graph kind, one of :data:`CLUSTER_GRAPHS`.
    neighbors, radius, p, max_tries, edges
        Graph parameters; only those of ``graph`` are meaningful.  ``edges`` holds
        one tuple of local follower pairs per cluster (or None).
    weights : str
        ``"metropolis"`` or ``"paper"``.
    latency : tuple of float
        Seconds, one per cluster; a single number is broadcast.
    """

    count: int
    sizes: tuple[int, ...]
    graph: str = "ring"
    neighbors: int = 2
    radius: float = 0.3
    p: float | None = None
    max_tries: int = 100
    edges: tuple[Edges, ...] | None = None
    weights: str = "metropolis"
    latency: tuple[float, ...] | float = 0.0

    def __post_init__(self) -> None:
        lat = self.latency
        lat = tuple(map(float, lat)) if is_seq(lat) else (float(lat),) * self.count
        object.__setattr__(self, "latency", lat)


@dataclass(frozen=True, slots=True)
class LeadersSpec:
    """The leader graph ``G_C(k)``.

    ``period`` is in iterations; ``latency`` (the paper's tau) in seconds.  Only the
    parameters of ``graph`` are meaningful: ``edges`` (cluster index pairs) for
    ``"edges"``, ``graphs`` and ``period`` for ``"switching"``, ``p``, ``period`` and
    ``max_tries`` for ``"random"``.
    """

    graph: str = "complete"
    edges: Edges | None = None
    graphs: tuple[str, ...] | None = None
    period: int = 1
    p: float = 0.5
    max_tries: int = 100
    weights: str = "metropolis"
    latency: float = 0.0


@dataclass(frozen=True, slots=True)
class MetricsSpec:
    """``tolerance``: the agreement threshold eps (> 0)."""

    tolerance: float = 1e-3


@dataclass(frozen=True, slots=True)
class SweepSpec:
    """The sweep a scenario file holds (run by ``agentsim sweep`` without ``--vary``).

    ``vary``: ``"KEY=SPEC"`` strings, as for ``--vary``; ``replicates`` >= 1 seeds per
    point; ``measure``: whose time to tolerance the ``[expect]`` fit keys check.
    """

    vary: tuple[str, ...]
    replicates: int = 1
    measure: str = "intra"


@dataclass(frozen=True, slots=True)
class ExpectSpec:
    """What a run of the scenario must show (``agentsim test``), as ``(key, value)`` pairs.

    Keys (see :mod:`agentsim.expect`): ``consensus``, ``oscillates`` (bool);
    ``verdict``, ``oscillation`` (:mod:`agentsim.verdict` names); ``<measure>_time_min``,
    ``<measure>_time_max`` (seconds) and ``<measure>_final_max``; with a ``[sweep]``:
    ``sweep_consensus``, ``slope_min``, ``slope_max``, ``r2_min``.
    """

    checks: tuple[tuple[str, Any], ...] = ()

    def as_dict(self) -> dict[str, Any]:
        return dict(self.checks)


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    """A validated scenario.

    ``source`` (file path), ``raw`` (the data it was parsed from, before
    overrides; None when built directly) and ``overrides`` (the ``--set``
    strings applied to ``raw``) do not take part in ``==``.
    """

    name: str
    description: str = ""
    seed: int = 0
    allow_assumption_violations: bool = False
    time: TimeSpec = field(default_factory=TimeSpec)
    algorithm: AlgorithmSpec = field(default_factory=AlgorithmSpec)
    initial: InitialSpec = field(default_factory=InitialSpec)
    clusters: ClustersSpec
    leaders: LeadersSpec = field(default_factory=LeadersSpec)
    metrics: MetricsSpec = field(default_factory=MetricsSpec)
    sweep: SweepSpec | None = None
    expect: ExpectSpec = field(default_factory=ExpectSpec)
    source: str = field(default="<scenario>", compare=False)
    raw: Mapping | None = field(default=None, compare=False, repr=False)
    overrides: tuple[str, ...] = field(default=(), compare=False, repr=False)

    @property
    def n_agents(self) -> int:
        """Total number of agents ``N`` (leaders included)."""
        return sum(self.clusters.sizes)

    def origin(self, key: str) -> str:
        """Where the value of dotted ``key`` came from: ``"--set"``, or the file.

        >>> parse_scenario({"name": "a", "clusters": {"count": 1, "size": 2}}, "a.toml",
        ...                ["leaders.latency=3"]).origin("leaders.latency[0]")
        '--set'
        """
        bare = key.split("[")[0]
        if any(text.partition("=")[0].strip() == bare for text in self.overrides):
            return "--set"
        return self.source

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved scenario as plain JSON-serialisable data (no ``source``)."""
        c, ld, ini = self.clusters, self.leaders, self.initial
        initial: dict[str, Any] = {"dim": ini.dim}
        if ini.values is None:
            initial.update(low=ini.low, high=ini.high)
        else:
            rows = [list(v) for v in ini.values]
            initial["values"] = [r[0] for r in rows] if ini.dim == 1 else rows
        clusters = {"count": c.count, "sizes": list(c.sizes), "graph": c.graph}
        for key in CLUSTER_GRAPHS[c.graph]:
            clusters[key] = _lists(getattr(c, key))
        clusters.update(weights=c.weights, latency=list(c.latency))
        leaders: dict[str, Any] = {"graph": ld.graph}
        for key in LEADER_GRAPHS[ld.graph]:
            value = getattr(ld, key)
            leaders[key] = value if key not in ("edges", "graphs") else _lists(value)
        leaders.update(weights=ld.weights, latency=ld.latency)
        extra: dict[str, Any] = {}
        if self.sweep is not None:
            extra["sweep"] = {**_plain(self.sweep), "vary": list(self.sweep.vary)}
        if self.expect.checks:
            extra["expect"] = self.expect.as_dict()
        return {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "allow_assumption_violations": self.allow_assumption_violations,
            "time": _plain(self.time),
            "algorithm": _plain(self.algorithm),
            "initial": initial,
            "clusters": clusters,
            "leaders": leaders,
            "metrics": _plain(self.metrics),
            **extra,
        }


def _plain(spec: Any) -> dict[str, Any]:
    return {f.name: getattr(spec, f.name) for f in fields(spec)}


def _lists(value: Any) -> Any:
    return [_lists(v) for v in value] if isinstance(value, tuple) else value


def _clusters(ctx: Context, t: Table) -> ClustersSpec:
    at_least_1 = (lambda n: n >= 1), ">= 1"
    size, sizes = t.get("size"), t.get("sizes")
    if size is not MISSING and sizes is not MISSING:
        ctx.fail("clusters.sizes", sizes, "give exactly one of clusters.size and clusters.sizes")
    if sizes is not MISSING:
        if not is_seq(sizes) or not sizes:
            ctx.fail("clusters.sizes", sizes, "must be a non-empty list of integers >= 1")
        sizes = tuple(
            ctx.integer(f"clusters.sizes[{a}]", s, *at_least_1) for a, s in enumerate(sizes)
        )
        count = t.integer("count", len(sizes), *_COUNT)
        if count != len(sizes):
            ctx.fail("clusters.sizes", list(sizes), f"must have clusters.count = {count} entries")
    elif size is not MISSING:
        count = t.integer("count", MISSING, *_COUNT)
        sizes = (t.integer("size", MISSING, *at_least_1),) * count
    else:
        ctx.fail(
            "clusters.size",
            MISSING,
            "is required: give clusters.count and clusters.size (agents per cluster, "
            "including the leader), or clusters.sizes (one per cluster)",
        )
    graph = t.graph("ring", CLUSTER_GRAPHS)
    edges = None
    if graph == "edges":
        value = t.raw("edges", MISSING, "a list of [i, j] follower pairs, or one per cluster")
        per_cluster = (
            is_seq(value) and bool(value) and all(is_seq(e) and all(map(is_seq, e)) for e in value)
        )
        if per_cluster and len(value) != count:
            ctx.fail("clusters.edges", value, f"must have one edge list per cluster ({count})")
        lists = value if per_cluster else [value] * count
        keys = [f"clusters.edges[{a}]" if per_cluster else "clusters.edges" for a in range(count)]
        edges = tuple(
            ctx.pairs(keys[a], lists[a], sizes[a] - 1, "follower", f" in cluster {a}")
            for a in range(count)
        )
    p_default = MISSING if graph == "erdos_renyi" else None
    neighbors = t.integer("neighbors", 2, lambda n: n >= 2 and n % 2 == 0, ">= 2 and even")
    if graph == "ring":
        _check_ring(ctx, neighbors, sizes)
    return ClustersSpec(
        count=count,
        sizes=sizes,
        graph=graph,
        neighbors=neighbors,
        radius=t.number("radius", 0.3, lambda x: x > 0, "> 0"),
        p=t.number("p", p_default, lambda x: 0 < x <= 1, "in (0, 1]"),
        max_tries=t.integer("max_tries", 100, *_TRIES),
        edges=edges,
        weights=t.choice("weights", "metropolis", WEIGHTS),
        latency=t.latency(count),
    )


#: The most clusters a scenario may have (its sizes are held one per cluster
#: before any memory estimate can refuse a run too large).
MAX_CLUSTERS = 1_000_000
_COUNT = (lambda n: 1 <= n <= MAX_CLUSTERS), f"in 1..{MAX_CLUSTERS}"

#: ``max_tries`` of a random graph: at least one draw, at most :data:`MAX_TRIES`.
_TRIES = (lambda n: 1 <= n <= MAX_TRIES), f"in 1..{MAX_TRIES}"


def _check_ring(ctx: Context, neighbors: int, sizes: Sequence[int]) -> None:
    """``clusters.neighbors`` must fit the ring of the smallest cluster."""
    smallest = min(sizes)
    most = max_ring_neighbors(smallest - 1)
    if neighbors > most:
        a = sizes.index(smallest)
        ctx.fail(
            "clusters.neighbors",
            neighbors,
            f"is too many for the smallest cluster, cluster {a} with {smallest - 1} followers: "
            f"its ring allows at most {most} (the largest even value below the followers)",
        )


def _leaders(ctx: Context, t: Table, count: int) -> LeadersSpec:
    graph = t.graph("complete", LEADER_GRAPHS)
    edges = graphs = None
    if graph == "edges":
        value = t.raw("edges", MISSING, "a list of [a, b] cluster index pairs")
        edges = ctx.pairs("leaders.edges", value, count, "cluster")
    if graph == "switching":
        value = t.raw(
            "graphs", MISSING, f"a non-empty list of {alternatives(STATIC_LEADER_GRAPHS)}"
        )
        if not is_seq(value) or not value:
            ctx.fail(
                "leaders.graphs",
                value,
                f"must be a non-empty list of {alternatives(STATIC_LEADER_GRAPHS)}",
            )
        graphs = tuple(
            ctx.choice(f"leaders.graphs[{i}]", g, STATIC_LEADER_GRAPHS) for i, g in enumerate(value)
        )
    return LeadersSpec(
        graph=graph,
        edges=edges,
        graphs=graphs,
        period=t.integer("period", 1, lambda n: n >= 1, ">= 1 (iterations)"),
        p=t.number("p", 0.5, lambda x: 0 < x <= 1, "in (0, 1]"),
        max_tries=t.integer("max_tries", 100, *_TRIES),
        weights=t.choice("weights", "metropolis", WEIGHTS),
        latency=t.latency(None),
    )


def _initial(ctx: Context, t: Table, n_agents: int) -> InitialSpec:
    values = t.get("values")
    if values is MISSING:
        low = t.number("low", -4.0, bool, "")
        high = t.number("high", 4.0, bool, "")
        raw_high = t.get("high", high)
        if not low < high:
            ctx.fail(
                "initial.high", raw_high, f"must be greater than initial.low = {toml_value(low)}"
            )
        if not math.isfinite(high - low):
            ctx.fail(
                "initial.high",
                raw_high,
                f"the range initial.high - initial.low (initial.low = {toml_value(low)}) "
                "must be finite, at most 1.8e308",
            )
        return InitialSpec(low, high, t.integer("dim", 1, lambda n: n >= 1, ">= 1"))
    for k in ("low", "high"):
        if k in t.data:
            ctx.fail(f"initial.{k}", t.data[k], "cannot be given together with initial.values")
    if not is_seq(values) or len(values) != n_agents:
        n = f"{len(values)} entries" if is_seq(values) else kind_of(values)
        ctx.fail("initial.values", values, f"must have one entry per agent ({n_agents}), not {n}")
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
    dim = t.integer("dim", len(rows[0]), lambda n: n >= 1, ">= 1")
    if dim != len(rows[0]):
        ctx.fail(
            "initial.dim", dim, f"must match initial.values, whose entries have {len(rows[0])}"
        )
    return InitialSpec(dim=dim, values=rows)


def _sweep(ctx: Context, t: Table, present: bool) -> SweepSpec | None:
    if not present:
        return None
    value = t.raw("vary", MISSING, 'a list of "KEY=SPEC" strings, e.g. ["leaders.latency=0:20:2"]')
    if not is_seq(value) or not value or not all(isinstance(v, str) for v in value):
        ctx.fail("sweep.vary", value, 'must be a non-empty list of "KEY=SPEC" strings')
    for i, text in enumerate(value):
        try:
            vary = parse_vary(text, ctx.source)
            overrides_module.split_override(
                f"{vary.key}={vary.texts[0]}", ctx.source, SECTIONS, TOP_KEYS
            )
            check_vary(vary, ctx.source)
        except ScenarioError as exc:
            ctx.fail(f"sweep.vary[{i}]", text, f"{exc.key}: {exc.problem}")
    return SweepSpec(
        vary=tuple(value),
        replicates=t.integer("replicates", 1, lambda n: n >= 1, ">= 1"),
        measure=t.choice("measure", "intra", MEASURES),
    )


def _expect(ctx: Context, t: Table, sweep: bool) -> ExpectSpec:
    checks: list[tuple[str, Any]] = []
    for key, value in t.data.items():
        dotted = t.key(key)
        if key in SWEEP_EXPECT and not sweep:
            ctx.fail(dotted, value, "checks a sweep: it needs a [sweep] table")
        if key in ("consensus", "oscillates", "sweep_consensus"):
            if not isinstance(value, bool):
                ctx.fail(dotted, value, "must be true or false")
        elif key == "verdict":
            value = ctx.choice(dotted, value, STATES)
        elif key == "oscillation":
            value = ctx.choice(dotted, value, OSCILLATIONS)
        elif key in ("slope_min", "slope_max"):
            value = ctx.number(dotted, value)
        elif key == "r2_min":
            value = ctx.number(dotted, value, lambda x: 0 <= x <= 1, "in [0, 1]")
        else:
            unit = " (seconds)" if "_time_" in key else ""
            value = ctx.number(dotted, value, lambda x: x >= 0, f">= 0{unit}")
        checks.append((key, value))
    given = dict(checks)
    lows = [k for k in given if k.endswith("_min")]
    for low in lows:
        high = low[: -len("_min")] + "_max"
        if high in given and given[low] > given[high]:
            ctx.fail(
                t.key(low), given[low], f"must not exceed {t.key(high)} = {toml_value(given[high])}"
            )
    return ExpectSpec(tuple(checks))


def check_vary(vary: Vary, source: str = "--vary") -> None:
    """Refuse a ``--vary`` range that gives floats to a key of :data:`INTEGER_KEYS`.

    Raises
    ------
    ScenarioError
        Naming the key, the range and a float it gives (even an integral one,
        like the ``2.0`` of ``2.0:4.0``: an integer key never gets a float).
    """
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


def apply_overrides(data: dict, overrides: Sequence[str], source: str = "--set") -> dict:
    """Return a new nested dict: ``data`` with each ``"dotted.key=value"`` applied.

    The value is read as a TOML value (a bare word that is not one is a plain
    string).  An override of a key of :data:`EXCLUDES` drops the keys it excludes
    that came from ``data``: a new ``graph`` drops the parameters of other graph
    kinds, ``size`` drops ``sizes`` (and back), ``values`` drops ``low`` and ``high``.
    """
    return overrides_module.apply(data, overrides, source, SECTIONS, TOP_KEYS, EXCLUDES)[0]


def parse_scenario(
    data: Mapping, source: str = "<scenario>", overrides: Sequence[str] = ()
) -> Scenario:
    """Validate scenario ``data`` (as read from TOML), after ``overrides``.

    Parameters
    ----------
    data : Mapping
        The scenario's tables and keys.
    source : str
        Where ``data`` came from, for error messages.
    overrides : sequence of str
        ``"dotted.key=value"`` strings, see :func:`apply_overrides`.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> s = parse_scenario({"name": "demo", "clusters": {"count": 3, "size": 20}},
    ...                    overrides=["leaders.latency=10"])
    >>> s.n_agents, s.clusters.sizes, s.leaders.latency, s.time.dt
    (60, (20, 20, 20), 10.0, 1.0)
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(source, "", data, "a scenario must be a table of keys")
    raw = copy.deepcopy(dict(data))
    data, overridden = overrides_module.apply(
        data, overrides, "--set", SECTIONS, TOP_KEYS, EXCLUDES
    )
    ctx = Context(source, overridden)
    top = Table(ctx, "", data, TOP_KEYS + tuple(SECTIONS))
    tables = {s: Table(ctx, s, data.get(s, {}), keys) for s, keys in SECTIONS.items()}
    name = top.get("name")
    if not isinstance(name, str) or not name.strip():
        ctx.fail("name", name, "is required: a non-empty string")
    description = top.get("description", "")
    if not isinstance(description, str):
        ctx.fail("description", description, f"must be a string, not {kind_of(description)}")
    allow = top.get("allow_assumption_violations", False)
    if not isinstance(allow, bool):
        ctx.fail("allow_assumption_violations", allow, "must be true or false")
    if "clusters" not in data:
        ctx.fail("clusters", MISSING, "the [clusters] table is required")
    t, a, m = tables["time"], tables["algorithm"], tables["metrics"]
    clusters = _clusters(ctx, tables["clusters"])
    return Scenario(
        name=name,
        description=description,
        seed=top.integer("seed", 0, lambda n: n >= 0, ">= 0"),
        allow_assumption_violations=allow,
        time=TimeSpec(
            dt=t.number("dt", 1.0, lambda x: x > 0, "> 0 (seconds per iteration)"),
            iterations=t.integer("iterations", 200, lambda n: n >= 1, ">= 1"),
            record_every=t.integer("record_every", 1, lambda n: n >= 1, ">= 1 (iterations)"),
        ),
        algorithm=AlgorithmSpec(
            gamma=a.number("gamma", 0.5, lambda x: 0 < x <= 1, "in (0, 1]"),
            beta=a.number("beta", 0.1, lambda x: 0 < x <= 1, "in (0, 1]"),
            self_term=a.choice("self_term", "delayed", SELF_TERMS),
        ),
        initial=_initial(ctx, tables["initial"], sum(clusters.sizes)),
        clusters=clusters,
        leaders=_leaders(ctx, tables["leaders"], clusters.count),
        metrics=MetricsSpec(m.number("tolerance", 1e-3, lambda x: x > 0, "> 0")),
        sweep=(sweep := _sweep(ctx, tables["sweep"], "sweep" in data)),
        expect=_expect(ctx, tables["expect"], sweep is not None),
        source=source,
        raw=raw,
        overrides=tuple(overrides),
    )


def load_scenario(path: str | os.PathLike, overrides: Sequence[str] = ()) -> Scenario:
    """Read the TOML scenario file at ``path`` and validate it (see :func:`parse_scenario`).

    The file is UTF-8, with or without a byte order mark.
    """
    source = str(os.fspath(path))
    try:
        with open(path, "rb") as f:
            data = tomllib.loads(f.read().decode("utf-8-sig"))
    except FileNotFoundError:
        raise ScenarioError(source, "", MISSING, "no such scenario file") from None
    except OSError as e:
        raise ScenarioError(source, "", MISSING, f"cannot read: {e.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ScenarioError(source, "", MISSING, f"not valid TOML: {e}") from None
    return parse_scenario(data, source, overrides)
