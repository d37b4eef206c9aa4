"""Run the paper's Section IV experiments under both self-term readings; write REPRODUCTION.md.

Usage (from the repository root)::

    .venv/bin/python tools/reproduce_paper.py            # rewrite REPRODUCTION.md
    .venv/bin/python tools/reproduce_paper.py --check    # exit 1 if REPRODUCTION.md is stale

Each claim of Section IV is checked by rules written down here (the constants
below and each claim's ``checks``), on the scenarios in ``scenarios/``, for
both readings of the self term (MODEL.md, "Updates") and for
:data:`REPLICATES` seeds (the scenario's own, then seeds derived from it,
:func:`agentsim.sweep.replicate_seeds`).  Runs use the matrix engine, which the
test suite holds to the event engine to 1e-12, for speed.  The output holds no
wall times, dates or versions, so ``tests/test_reproduction.py`` can
regenerate it in memory and fail when the committed file is stale.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

if str(ROOT / "tools") not in sys.path:
    sys.path.insert(0, str(ROOT / "tools"))

import reproduce_theory  # noqa: E402

from agentsim import load_scenario  # noqa: E402
from agentsim.sweep import SerialExecutor, SweepResult, execute, fit_line, plan  # noqa: E402

SCENARIOS = ROOT / "scenarios"
OUTPUT = ROOT / "REPRODUCTION.md"
ENGINE = "matrix"
READINGS = ("delayed", "fresh")
#: Seeds per setting: the scenario's own and four derived from it.
REPLICATES = 5
#: "Much sooner": the clusters need at most this fraction of the leaders' time.
MUCH_SOONER = 0.5
#: "Cannot be told apart": the clusters need at least this fraction of the leaders' time.
INDISTINCT = 0.9
#: "Around" a reported time: within this factor of it, either way.
AROUND = 2.0
#: "Linear": a least-squares line with at least this R^2.
LINEAR_R2 = 0.9
#: A plot of states over [low, high] shows agreement once they are within this fraction of it.
PLOT_FRACTION = 0.01

SELF = "algorithm.self_term"


def run(file: str, vary: Sequence[str], replicates: int = REPLICATES, sets=()) -> SweepResult:
    """The sweep of ``scenarios/file`` over ``vary`` (self term first), serially."""
    scenario = load_scenario(SCENARIOS / file, sets)
    return execute(plan(scenario, vary, replicates, ENGINE), SerialExecutor())


def pick(result: SweepResult, **values) -> list[dict]:
    """Rows whose varied values match ``values`` (keys with ``__`` for ``.``)."""
    want = {k.replace("__", "."): v for k, v in values.items()}
    return [r for r in result.rows if all(r["values"][k] == v for k, v in want.items())]


def t(row: dict, measure: str) -> float | None:
    return row["measures"][measure]["time_seconds"]


def fmt(x: float | None, spec: str = "g") -> str:
    return "never" if x is None else format(x, spec)


def slope(x: float | None) -> str:
    """A slope in iterations per second, to 2 decimals (polyfit's 1e-16 noise shows as 0.00)."""
    return "none" if x is None else f"{x:.2f}".replace("-0.00", "0.00")


def spread(values: Sequence[float | None], spec: str = "g") -> str:
    """The first value (the scenario's seed), and the range over all seeds."""
    first = fmt(values[0], spec)
    if all(v is not None for v in values):
        lo, hi = fmt(min(values), spec), fmt(max(values), spec)
        return first if lo == hi else f"{first} ({lo}-{hi})"
    reached = sum(v is not None for v in values)
    return f"{first} (reached in {reached}/{len(values)} seeds)"


def ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


@dataclass
class Check:
    """One rule of a claim, evaluated on each seed's rows (or once, on all of them)."""

    text: str
    holds: Callable[[list[dict]], bool]
    pooled: bool = False


def times_row(reading: str, setting: str, rs: list[dict]) -> list[str]:
    """A table row: reading, setting, verdict, the three times and intra / leaders, over seeds."""
    return [
        f"`{reading}`",
        setting,
        network(rs[0]),
        spread([t(r, "intra") for r in rs]),
        spread([t(r, "leaders") for r in rs]),
        spread([t(r, "global") for r in rs]),
        spread([ratio(t(r, "intra"), t(r, "leaders")) for r in rs], ".2f"),
    ]


def by_seed(rows: list[dict]) -> list[list[dict]]:
    seeds = sorted({r["replicate"] for r in rows})
    return [[r for r in rows if r["replicate"] == s] for s in seeds]


def evaluate(checks: Sequence[Check], rows: list[dict]) -> tuple[list[str], str]:
    """Each check's result (``yes``/``no``, ``k/n seeds``) and the claim's outcome."""
    cells, fractions = [], []
    for check in checks:
        groups = [rows] if check.pooled else by_seed(rows)
        held = sum(bool(check.holds(g)) for g in groups)
        n = len(groups)
        fractions.append(held / n)
        word = "yes" if held == n else "no" if held == 0 else "partly"
        cells.append(word if check.pooled else f"{word} ({held}/{n} seeds)")
    if all(f == 1 for f in fractions):
        outcome = "reproduces"
    elif all(f == 0 for f in fractions):
        outcome = "does not reproduce"
    else:
        outcome = "partly reproduces"
    return cells, outcome


def checks_table(checks: Sequence[Check], per_reading: dict[str, list[dict]]) -> tuple[list, dict]:
    results = {reading: evaluate(checks, rows) for reading, rows in per_reading.items()}
    lines = table(
        ["check", *(f"`{r}`" for r in per_reading)],
        [[c.text, *(results[r][0][i] for r in per_reading)] for i, c in enumerate(checks)],
    )
    outcomes = {r: results[r][1] for r in per_reading}
    lines += ["", "**Outcome:** " + "; ".join(f"`{r}`: {o}" for r, o in outcomes.items()) + "."]
    return lines, outcomes


def setting(file: str) -> str:
    """What ``scenarios/file`` runs, read from the file itself (so the report cannot drift)."""
    s = load_scenario(SCENARIOS / file)
    c, ld, a = s.clusters, s.leaders, s.algorithm
    sizes = f"{c.count} clusters of {c.sizes[0]}" if len(set(c.sizes)) == 1 else f"sizes {c.sizes}"
    params = "".join(f", {k} {getattr(c, k):g}" for k in ("radius",) if c.graph == "geometric")
    tau_a = ", ".join(f"{x:g}" for x in sorted(set(c.latency)))
    return (
        f"`scenarios/{file}`: {s.n_agents} agents in {sizes}, follower graphs "
        f"`{c.graph}`{params} with `{c.weights}` weights, leader graph `{ld.graph}` with "
        f"`{ld.weights}` weights, `tau = {ld.latency:g} s`, `tau_a = {tau_a} s`, "
        f"`beta = {a.beta:g}`, `gamma = {a.gamma:g}`, {s.time.iterations} iterations of "
        f"`dt = {s.time.dt:g} s`, `eps = {s.metrics.tolerance:g}`, seed {s.seed}"
    )


def network(row: dict) -> str:
    return f"{row['verdict']}, oscillation {row['oscillation']}"


# --- claim 1a ------------------------------------------------------------------------------


def claim_1a() -> tuple[list[str], dict]:
    result = run("paper_small_beta1.toml", [f"{SELF}=delayed,fresh"])
    per = {r: pick(result, algorithm__self_term=r) for r in READINGS}
    rows = []
    for reading, rs in per.items():
        peaks = [r["measures"]["leaders"]["peaks"] for r in rs]
        rows.append(
            [
                f"`{reading}`",
                network(rs[0]),
                *(spread([t(r, m) for r in rs]) for m in ("intra", "leaders", "global")),
                spread(peaks),
            ]
        )
    checks = [
        Check(
            "no consensus: the network's verdict is `no consensus`",
            lambda g: g[0]["verdict"] == "no consensus",
        ),
        Check(
            "oscillation: the network's oscillation is `sustained`",
            lambda g: g[0]["oscillation"] == "sustained",
        ),
    ]
    check_lines, outcomes = checks_table(checks, per)
    lines = [
        "## 1a. Small network, beta = 1: oscillation, no consensus",
        "",
        "**Paper** (Section IV-A, Fig. 3): with `beta = 1` (no delay handling) and "
        '`tau = 10 s`, "the consensus over the clustered network is not achieved, i.e., '
        "there is an oscillation among the nodes' iterates\".",
        "",
        f"**Setting:** {setting('paper_small_beta1.toml')}.",
        "",
        "**Measured** (seconds to `eps = 1e-3`; first the scenario's seed, then the range "
        f"over {REPLICATES} seeds; peaks: rises and falls of the leaders' disagreement):",
        "",
        *table(
            ["self term", "network (scenario seed)", "intra", "leaders", "global", "leader peaks"],
            rows,
        ),
        "",
        *check_lines,
        "",
        "Why. With the `delayed` reading and `beta = 1` the leaders' recursion is "
        "`X(k+1) = V X(k - tau)`. Since `x(t) = x(0)` for `t <= 0`, every residue class "
        "of `k` modulo `tau + 1` starts from `X(0)`, so the leaders move in lockstep as "
        "`V^m X(0)`, which converges for any `V` with a positive diagonal; here "
        "`V = J/3` (complete graph on 3 leaders, paper weights) averages them in one "
        "iteration. With the `fresh` reading every update is a convex combination of "
        "current and delayed values with a positive self weight, which converges for any "
        "bounded delay on a connected graph; the delay makes the disagreement rise and "
        "fall on the way (the peaks above), but the swings shrink. Neither reading of "
        "Eq. (2)-(3) can oscillate without end with these weights.",
    ]
    return lines, outcomes


# --- claim 1b ------------------------------------------------------------------------------


def claim_1b() -> tuple[list[str], dict]:
    scenario = load_scenario(SCENARIOS / "paper_small.toml")
    eps = scenario.metrics.tolerance
    plot = PLOT_FRACTION * (scenario.initial.high - scenario.initial.low)
    tol = f"metrics.tolerance={eps!r},{plot!r}"
    result = run("paper_small.toml", [f"{SELF}=delayed,fresh", tol])
    lines = [
        "## 1b. Small network, beta = 0.1: consensus; clusters ~7 s, between clusters ~50 s",
        "",
        "**Paper** (Section IV-A, Fig. 4): with `beta = 0.1`, `gamma = 0.5` and "
        '`tau = 10 s` all agents reach consensus; "the consensus within each cluster is '
        'achieved around 7s, while the one between clusters happens at 50s".',
        "",
        f"**Setting:** {setting('paper_small.toml')}. The paper "
        "reads its times off a plot of the states; agentsim measures the first time "
        "after which a measure stays within a tolerance: the paper's stopping criterion "
        f"`eps = {eps:g}`, and `{plot:g}` ({PLOT_FRACTION:.0%} of the initial range "
        f"[{scenario.initial.low:g}, {scenario.initial.high:g}], about the thinnest gap a "
        'plot of the states shows). "Within each cluster" is the `intra` measure, '
        '"between clusters" the `leaders` measure.',
        "",
        f"**Measured** (seconds; scenario seed, then the range over {REPLICATES} seeds):",
        "",
    ]
    rows, per = [], {}
    for reading in READINGS:
        for tolerance in (eps, plot):
            rs = pick(result, algorithm__self_term=reading, metrics__tolerance=tolerance)
            per[(reading, tolerance)] = rs
            rows.append(times_row(reading, f"{tolerance:g}", rs))
    lines += table(
        [
            "self term",
            "tolerance",
            "network (scenario seed)",
            "intra",
            "leaders",
            "global",
            "intra / leaders",
        ],
        rows,
    )
    lo, hi = 7 / AROUND, 7 * AROUND
    lo2, hi2 = 50 / AROUND, 50 * AROUND

    def within(measure: str, a: float, b: float) -> Callable[[list[dict]], bool]:
        return lambda g: t(g[0], measure) is not None and a <= t(g[0], measure) <= b

    def sooner(g: list[dict]) -> bool:
        q = ratio(t(g[0], "intra"), t(g[0], "leaders"))
        return q is not None and q <= MUCH_SOONER

    checks = [
        Check("consensus: the network's verdict is `consensus`", lambda g: g[0]["consensus"]),
        Check(f"clusters much sooner: intra / leaders <= {MUCH_SOONER:g}", sooner),
        Check(f"clusters around 7 s: intra in [{lo:g}, {hi:g}] s", within("intra", lo, hi)),
        Check(
            f"between clusters around 50 s: leaders in [{lo2:g}, {hi2:g}] s",
            within("leaders", lo2, hi2),
        ),
    ]
    outcomes = {r: [] for r in READINGS}
    for tolerance in (eps, plot):
        sub = {r: per[(r, tolerance)] for r in READINGS}
        check_lines, out = checks_table(checks, sub)
        for r, o in out.items():
            outcomes[r].append(f"{o} at tolerance {tolerance:g}")
        lines += ["", f"Checks at tolerance `{tolerance:g}`:", "", *check_lines]
    lines += [
        "",
        "Why the `eps` times are late. A follower tracks its leader with step `gamma`, "
        "and the leader keeps moving while the leaders disagree, so `intra` stays above "
        "`1e-3` until the leaders have nearly agreed: at the paper's own criterion the "
        "clusters cannot look agreed long before the leaders do. The paper's 7 s is a "
        "plot-level reading, which the second tolerance approximates.",
    ]
    return lines, {r: "; ".join(o) for r, o in outcomes.items()}


# --- claim 1c ------------------------------------------------------------------------------


def claim_1c() -> tuple[list[str], dict]:
    scenario = load_scenario(SCENARIOS / "paper_tau_sweep.toml")
    (spec,) = scenario.sweep.vary
    result = run("paper_tau_sweep.toml", [f"{SELF}=delayed,fresh", spec])
    taus = list(dict.fromkeys(r["values"]["leaders.latency"] for r in result.rows))
    per = {reading: pick(result, algorithm__self_term=reading) for reading in READINGS}

    def fit(rows: list[dict]):
        return fit_line(
            [r["values"]["leaders.latency"] for r in rows],
            [r["measures"]["intra"]["time_iterations"] for r in rows],
        )

    rows = []
    for tau in taus:
        cells = [f"{tau:g}"]
        for reading in READINGS:
            rs = [r for r in per[reading] if r["values"]["leaders.latency"] == tau]
            cells.append(spread([r["measures"]["intra"]["time_iterations"] for r in rs]))
        rows.append(cells)
    fits = {reading: fit(per[reading]) for reading in READINGS}
    fit_rows = []
    for reading, f in fits.items():
        r2 = "undefined (constant times)" if f.r2 is None else f"{f.r2:.3f}"
        fit_rows.append(
            [
                f"`{reading}`",
                slope(f.slope),
                fmt(f.intercept, ".4g"),
                r2,
                f"{f.n} ({f.skipped} skipped)",
            ]
        )

    def increasing(g: list[dict]) -> bool:
        ordered = sorted(g, key=lambda r: r["values"]["leaders.latency"])
        times = [r["measures"]["intra"]["time_iterations"] for r in ordered]
        steps = list(itertools.pairwise(times))
        return None not in times and all(a <= b for a, b in steps) and times[-1] > times[0]

    checks = [
        Check(
            "times grow with tau: the line rises by at least 1 iteration over the range "
            "(all seeds pooled)",
            lambda g: (fit(g).slope or 0) * (max(taus) - min(taus)) >= 1,
            pooled=True,
        ),
        Check(
            f"linear: R^2 >= {LINEAR_R2:g} (all seeds pooled)",
            lambda g: (fit(g).r2 or 0) >= LINEAR_R2,
            pooled=True,
        ),
        Check("monotone: iterations never fall as tau grows, and rise overall", increasing),
    ]
    check_lines, outcomes = checks_table(checks, per)
    aside = run(
        "paper_tau_sweep.toml",
        [f"{SELF}=delayed,fresh", spec],
        1,
        ["leaders.graph=path", "leaders.weights=metropolis"],
    )
    aside_rows = []
    for reading in READINGS:
        f = fit(pick(aside, algorithm__self_term=reading))
        r2 = "undefined" if f.r2 is None else f"{f.r2:.3f}"
        aside_rows.append([f"`{reading}`", slope(f.slope), r2, f"{f.skipped}"])
    lines = [
        "## 1c. Iterations to eps = 1e-3 grow linearly with tau",
        "",
        "**Paper** (Section IV-A, Fig. 5): with the stopping criterion "
        '`||x_i - x_l|| <= 1e-3`, "the number of iterations seems to depend linearly on '
        'tau". The paper does not list its values of tau.',
        "",
        f"**Setting:** {setting('paper_tau_sweep.toml')}; the sweep `{spec}`. The time "
        "is the `intra` measure's (the paper's criterion), in iterations.",
        "",
        f"**Measured** (iterations; scenario seed, then the range over {REPLICATES} seeds):",
        "",
        *table(["tau (s)", *(f"`{r}`" for r in READINGS)], rows),
        "",
        "Least-squares line of iterations against tau, all seeds pooled:",
        "",
        *table(["self term", "slope (iterations per s)", "intercept", "R^2", "runs"], fit_rows),
        "",
        *check_lines,
        "",
        "Why `delayed` is flat. With 3 leaders and paper weights, `V = J/3`, so "
        "`V X(k - tau)` is the leaders' average at `k - tau`. The update preserves that "
        "average (`V` is doubly stochastic and all past states start at `X(0)`), so the "
        "leaders' disagreement is exactly `(1 - beta)^k` times its start, for every tau: "
        "the delay has no effect at all. It matters once `V` is not `J/r`. Aside, the "
        "same sweep (scenario seed) with a path of leaders and Metropolis weights:",
        "",
        *table(
            ["self term", "slope (iterations per s)", "R^2", "runs not reaching eps"], aside_rows
        ),
    ]
    return lines, outcomes


# --- claim 2 -------------------------------------------------------------------------------


def claim_2() -> tuple[list[str], dict]:
    values = (0, 2, 15)
    result = run(
        "paper_large.toml",
        [f"{SELF}=delayed,fresh", f"clusters.latency={','.join(map(str, values))}"],
    )
    per = {r: pick(result, algorithm__self_term=r) for r in READINGS}
    rows = []
    for reading in READINGS:
        for tau_a in values:
            rs = [r for r in per[reading] if r["values"]["clusters.latency"] == tau_a]
            rows.append(times_row(reading, f"{tau_a:g}", rs))

    def q(g: list[dict], tau_a: float) -> float | None:
        (row,) = [r for r in g if r["values"]["clusters.latency"] == tau_a]
        return ratio(t(row, "intra"), t(row, "leaders"))

    def faster(measure: str) -> Callable[[list[dict]], bool]:
        def holds(g: list[dict]) -> bool:
            times = [
                t(r, measure) for r in sorted(g, key=lambda r: r["values"]["clusters.latency"])
            ]
            return None not in times and all(a < b for a, b in itertools.pairwise(times))

        return holds

    checks = [
        *(
            Check(
                f"tau_a = {a}: clusters much sooner, intra / leaders <= {MUCH_SOONER:g}",
                lambda g, a=a: (q(g, a) or 1) <= MUCH_SOONER,
            )
            for a in (0, 2)
        ),
        Check("smaller tau_a, faster clusters: intra time grows with tau_a", faster("intra")),
        Check("smaller tau_a, faster network: global time grows with tau_a", faster("global")),
        Check(
            f"tau_a = 15: not told apart, intra / leaders >= {INDISTINCT:g}",
            lambda g: (q(g, 15) or 0) >= INDISTINCT,
        ),
    ]
    check_lines, outcomes = checks_table(checks, per)
    lines = [
        "## 2. Large network: small tau_a, clusters agree much sooner; "
        "tau_a = 15 s, not told apart",
        "",
        "**Paper** (Section IV-B, Fig. 7): 400 agents, `tau = 20 s`, `tau_a` in {0, 2, 15} s: "
        '"when the intra-cluster delay is small compared to the inter-cluster delay [...] '
        "the convergence inside each cluster is reached much faster than that across "
        "clusters. Moreover, network convergence, both intra-cluster and inter-cluster, is "
        'faster as the intra-cluster delay is smaller"; with `tau_a = 15 s` "the '
        'convergence inside clusters cannot be distinguished from that between clusters".',
        "",
        f"**Setting:** {setting('paper_large.toml')}, with `clusters.latency` set to "
        f"{', '.join(map(str, values))} (the same runs as `paper_large_tau_a0.toml`, "
        "`paper_large.toml` and `paper_large_tau_a15.toml`, a test checks). Metropolis "
        "weights because the paper's rule is not doubly stochastic on geometric graphs; "
        "the paper does not say which leader graph it used.",
        "",
        f"**Measured** (seconds; scenario seed, then the range over {REPLICATES} seeds, each "
        "seed drawing its own graphs and initial values):",
        "",
        *table(
            [
                "self term",
                "tau_a (s)",
                "network (scenario seed)",
                "intra",
                "leaders",
                "global",
                "intra / leaders",
            ],
            rows,
        ),
        "",
        *check_lines,
        "",
        "The leaders' time does not depend on `tau_a` at all: leaders never hear their "
        "followers (Eq. (2)), so their recursion is the same for every `tau_a`. What "
        "`tau_a` changes is how long the followers lag behind their moving leader.",
    ]
    return lines, outcomes


HEADER = f"""# Reproducing the paper's Section IV

Generated by `tools/reproduce_paper.py`; do not edit by hand (`tests/test_reproduction.py`
regenerates it and fails when this file is stale). Regenerate with

    .venv/bin/python tools/reproduce_paper.py

**How it is measured.** Every experiment of Section IV is a scenario in `scenarios/`
(each file says which figure it is). Each is run under both readings of the self term
(MODEL.md, "Updates"): `delayed` (the agent's own value as old as its neighbours', the
matrix form Eq. (3) that the paper analyses) and `fresh` (its current value, as Eq. (2)
reads), for {REPLICATES} seeds: the scenario's own and {REPLICATES - 1} derived from it
(`agentsim.sweep.replicate_seeds`). Runs use the `matrix` engine for speed; the test
suite holds it to the `des` engine (agents exchanging messages) to 1e-12 on every
scenario. A measure's time to tolerance is the first iteration after which it stays
within tolerance to the end of the run; `dt = 1 s`, so seconds equal iterations.
"Consensus" and "oscillation" are the rules of `agentsim/verdict.py`: consensus when
the whole network's disagreement (`global`) ends within tolerance; "no consensus" when
it ends above it and its envelope over the last third of the run does not shrink by
10 %; oscillation `sustained` when it keeps rising and falling there without the swing
shrinking, `damped` when it rose and fell at least twice before agreeing.

A check that holds for every seed is "yes", for none "no"; a claim reproduces when all
its checks are "yes", does not reproduce when all are "no", and partly otherwise. The
thresholds are constants of the tool: "much sooner" is at most {MUCH_SOONER:g} of the
time, "cannot be told apart" at least {INDISTINCT:g} of it, "around" a reported time
within a factor {AROUND:g}, "linear" an R^2 of at least {LINEAR_R2:g}.
"""


CLAIMS = [
    "1a. beta = 1: oscillation, no consensus (Fig. 3)",
    "1b. beta = 0.1: consensus; clusters ~7 s, between clusters ~50 s (Fig. 4)",
    "1c. iterations to 1e-3 linear in tau (Fig. 5)",
    "2. tau_a small: clusters much sooner; tau_a = 15 s: not told apart (Fig. 7)",
]


def render() -> str:
    """The whole of REPRODUCTION.md."""
    sections = [claim_1a(), claim_1b(), claim_1c(), claim_2()]
    summary = ["## Summary", ""]
    rows = [
        [claim, *(outcomes[r] for r in READINGS)]
        for claim, (_, outcomes) in zip(CLAIMS, sections, strict=True)
    ]
    summary += table(["claim (paper)", *(f"`{r}`" for r in READINGS)], rows)
    body = [HEADER.rstrip(), "", *summary]
    for lines, _ in sections:
        body += ["", *lines]
    body += ["", *reproduce_theory.section()]
    return "\n".join(body) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if REPRODUCTION.md is stale")
    parser.add_argument(
        "--out", type=Path, default=OUTPUT, help="where to write (default: %(default)s)"
    )
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        current = args.out.read_text() if args.out.exists() else ""
        if current != text:
            print(f"{args.out} is stale: run tools/reproduce_paper.py", file=sys.stderr)
            return 1
        return 0
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
