"""agentsim.reproduce without simulating: the renderer on hand-made results, the rules on
synthetic outcomes that should pass and fail."""

from __future__ import annotations

import dataclasses

import pytest

from agentsim import parse_scenario
from agentsim.analysis.verdict import MeasureOutcome, Outcome
from agentsim.batch.sweep import Row, SweepResult, make_row, plan
from agentsim.reproduce.claims import (
    INDISTINCT,
    MUCH_SOONER,
    SELF,
    Check,
    Claim,
    Measured,
    Sweep,
    Table,
    each_sweep,
    evaluate,
)
from agentsim.reproduce.paper import CLAIM_1A, CLAIM_1B, CLAIM_1C, CLAIM_2, CLAIMS
from agentsim.reproduce.render import render_claim, render_report

SMALL = {
    "name": "hand",
    "seed": 4,
    "time": {"iterations": 100},
    "clusters": {"count": 2, "size": 3},
    "leaders": {"latency": 5.0},
}


def outcome(intra, leaders, network, verdict="consensus", oscillation="none", peaks=0):
    """An outcome with these times (seconds = iterations, None: never)."""

    def m(t, v="consensus", osc="none", p=0):
        return MeasureOutcome(t, None if t is None else float(t), 1e-4, v, osc, p)

    measures = {
        "intra": m(intra),
        "leaders": m(leaders, p=peaks),
        "global": m(network, verdict, oscillation),
    }
    return Outcome(1.0, 100, 1e-3, measures)


def row(values: dict, replicate: int = 0, **times) -> Row:
    return Row(0, values, replicate, replicate, outcome(**times))


def hand_made(times: dict[tuple[str, int], tuple], source="scenarios/hand.toml") -> Measured:
    """A sweep over both readings and 2 seeds whose rows hold ``times[(reading, seed)]``."""
    scenario = parse_scenario(SMALL, source)
    spec = plan(scenario, [f"{SELF}=delayed,fresh"], 2, "matrix")  # plans; runs nothing
    rows = tuple(
        make_row(run, spec.keys, outcome(*times[(run.values[0], run.replicate)]))
        for run in spec.runs
    )
    return Measured({"main": scenario}, {"main": SweepResult(spec, rows)})


SOONER = Check("clusters sooner", lambda g: g[0].seconds("intra") <= g[0].seconds("leaders") / 2)

CLAIM = Claim(
    id="9",
    title="Hand-made: clusters sooner",
    summary="clusters sooner (Fig. 0)",
    paper='(nowhere): "clusters agree sooner".',
    sweeps={"main": Sweep("hand.toml")},
    tables=[
        Table(
            "**Measured:**",
            lambda m: (
                ["run", "intra"],
                [[str(r.run), str(r.seconds("intra"))] for r in m.first.rows],
            ),
        )
    ],
    checks=[SOONER],
    notes=["Why: by hand."],
)


def test_render_claim_on_hand_made_rows():
    measured = hand_made(
        {("delayed", 0): (10, 40, 41), ("delayed", 1): (30, 40, 41), ("fresh", 0): (5, 30, 31)}
        | {("fresh", 1): (6, 30, 31)}
    )
    lines, outcomes = render_claim(CLAIM, measured)
    setting = (
        "**Setting:** `scenarios/hand.toml`: 6 agents in 2 clusters of 3, follower graphs "
        "`ring` with `metropolis` weights, leader graph `complete` with `metropolis` weights, "
        "`tau = 5 s`, `tau_a = 0 s`, `beta = 0.1`, `gamma = 0.5`, 100 iterations of "
        "`dt = 1 s`, `eps = 0.001`, seed 4."
    )
    assert lines == [
        "## 9. Hand-made: clusters sooner",
        "",
        '**Paper** (nowhere): "clusters agree sooner".',
        "",
        setting,
        "",
        "**Measured:**",
        "",
        "| run | intra |",
        "|---|---|",
        "| 0 | 10.0 |",
        "| 1 | 30.0 |",
        "| 2 | 5.0 |",
        "| 3 | 6.0 |",
        "",
        "| check | `delayed` | `fresh` |",
        "|---|---|---|",
        "| clusters sooner | partly (1/2 seeds) | yes (2/2 seeds) |",
        "",
        "**Outcome:** `delayed`: partly reproduces; `fresh`: reproduces.",
        "",
        "Why: by hand.",
    ]
    assert outcomes == {"delayed": "partly reproduces", "fresh": "reproduces"}


def test_render_report_has_header_summary_sections_and_tail():
    never = hand_made({(r, s): (40, 40, 41) for r in ("delayed", "fresh") for s in (0, 1)})
    text = render_report("# Title\n", [CLAIM], [never], ["## Tail", "", "end"])
    assert text == "\n".join(
        [
            "# Title",
            "",
            "## Summary",
            "",
            "| claim (paper) | `delayed` | `fresh` |",
            "|---|---|---|",
            "| 9. clusters sooner (Fig. 0) | does not reproduce | does not reproduce |",
            "",
            *render_claim(CLAIM, never)[0],
            "",
            "## Tail",
            "",
            "end",
            "",
        ]
    )


def test_groups_per_sweep_caption_and_label_the_outcomes():
    a = hand_made({(r, s): (10, 40, 41) for r in ("delayed", "fresh") for s in (0, 1)})
    b = hand_made({(r, s): (40, 40, 41) for r in ("delayed", "fresh") for s in (0, 1)}, "x/b.toml")
    both = Measured({"a": a.scenario, "b": b.scenario}, {"a": a.first, "b": b.first})
    claim = dataclasses.replace(CLAIM, groups=each_sweep)
    lines, outcomes = render_claim(claim, both)
    assert "Checks on `hand.toml`:" in lines and "Checks on `b.toml`:" in lines
    assert outcomes["fresh"] == "reproduces on `hand.toml`; does not reproduce on `b.toml`"


# --- the rules of the paper's claims on synthetic outcomes ---------------------------------


def _check(claim: Claim, starts: str) -> Check:
    (check,) = [c for c in claim.checks if c.text.startswith(starts)]
    return check


def test_every_claim_has_an_id_a_title_and_checks():
    assert [c.id for c in CLAIMS] == ["1a", "1b", "1c", "2"]
    assert all(c.checks and c.sweeps and c.tables for c in CLAIMS)


@pytest.mark.parametrize(
    ("intra", "leaders", "holds"),
    [(10, 40, True), (20, 40, True), (21, 40, False), (39, 40, False), (None, 40, False)],
)
def test_1b_much_sooner_is_at_most_half_the_leaders_time(intra, leaders, holds):
    assert MUCH_SOONER == 0.5
    check = _check(CLAIM_1B, "clusters much sooner")
    assert check.holds([row({}, intra=intra, leaders=leaders, network=50)]) is holds


@pytest.mark.parametrize(
    ("intra", "holds"), [(3.5, True), (7, True), (14, True), (3, False), (15, False)]
)
def test_1b_around_7_s_is_within_a_factor_of_2(intra, holds):
    check = _check(CLAIM_1B, "clusters around 7 s")
    assert check.text == "clusters around 7 s: intra in [3.5, 14] s"
    assert check.holds([row({}, intra=intra, leaders=50, network=50)]) is holds


def test_1a_needs_no_consensus_and_a_sustained_oscillation():
    no, sustained = CLAIM_1A.checks
    stuck = row({}, intra=None, leaders=None, network=None, verdict="no consensus",
                oscillation="sustained")  # fmt: skip
    agreed = row({}, intra=5, leaders=5, network=5, oscillation="damped")
    assert no.holds([stuck]) and sustained.holds([stuck])
    assert not no.holds([agreed]) and not sustained.holds([agreed])


def _sweep_rows(times_by_tau_a: dict[int, tuple]) -> list[Row]:
    return [
        row({"clusters.latency": a}, intra=i, leaders=ld, network=n)
        for a, (i, ld, n) in times_by_tau_a.items()
    ]


def test_2_rules_pass_on_the_papers_picture_and_fail_on_the_opposite():
    paper = _sweep_rows({0: (100, 400, 401), 2: (150, 400, 402), 15: (380, 400, 410)})
    opposite = _sweep_rows({0: (390, 400, 420), 2: (380, 400, 410), 15: (100, 400, 401)})
    held = [bool(c.holds(paper)) for c in CLAIM_2.checks]
    failed = [bool(c.holds(opposite)) for c in CLAIM_2.checks]
    assert held == [True] * 5 and failed == [False] * 5
    told_apart = _sweep_rows({0: (100, 400, 401), 2: (150, 400, 402), 15: (355, 400, 410)})
    assert INDISTINCT > 355 / 400 and not _check(CLAIM_2, "tau_a = 15").holds(told_apart)


def _tau_rows(iterations: list[int | None]) -> list[Row]:
    return [
        row({"leaders.latency": 2 * k}, intra=t, leaders=t, network=t)
        for k, t in enumerate(iterations)
    ]


def test_1c_linear_and_monotone_rules():
    rises, linear, monotone = CLAIM_1C.checks
    line = _tau_rows([50, 60, 70, 80, 90])
    flat = _tau_rows([54] * 5)
    bumpy = _tau_rows([50, 90, 40, 100, 60])
    assert rises.pooled and linear.pooled and not monotone.pooled
    assert rises.holds(line) and linear.holds(line) and monotone.holds(line)
    assert not rises.holds(flat) and not linear.holds(flat) and not monotone.holds(flat)
    assert not linear.holds(bumpy) and not monotone.holds(bumpy)
    assert not monotone.holds(_tau_rows([50, 60, None, 80, 90]))


def test_evaluate_words_per_seed_and_pooled():
    always = Check("always", lambda g: True)
    first_seed = Check("seed 0 only", lambda g: g[0].replicate == 0)
    pooled = Check("pooled", lambda g: len(g) == 3, pooled=True)
    rows = [row({}, s, intra=1, leaders=1, network=1) for s in range(3)]
    assert evaluate([always, pooled], rows) == (["yes (3/3 seeds)", "yes"], "reproduces")
    assert evaluate([first_seed], rows) == (["partly (1/3 seeds)"], "partly reproduces")
    never = Check("never", lambda g: False)
    assert evaluate([never], rows) == (["no (0/3 seeds)"], "does not reproduce")
    assert evaluate([always, never], rows)[1] == "partly reproduces"


# --- the flat baseline section ---------------------------------------------------------------


def test_the_baseline_section_computes_its_words_from_its_table():
    from agentsim.reproduce import baseline

    def rows(*times, final=0.5):
        out = []
        for seed, t in enumerate(times):
            r = row({}, seed, intra=t, leaders=t, network=t)
            if t is None:
                m = dataclasses.replace(r.outcome.measures["global"], final=final)
                measures = {**r.outcome.measures, "global": m}
                r = dataclasses.replace(
                    r, outcome=dataclasses.replace(r.outcome, measures=measures)
                )
            out.append(r)
        return tuple(out)

    fast = {"delayed": rows(50, 55), "fresh": rows(40, 45)}
    small = baseline.Comparison("small.toml", 10.0, 0.0, rows(1000, 1100), fast)
    large = baseline.Comparison("large.toml", 20.0, 2.0, rows(None, 900, final=0.25), fast)
    lines = baseline.render([small, large])
    text = "\n".join(lines)
    assert "| `small.toml` | 10, 0 | 1000 (1000-1100) | 50 (50-55) | 40 (40-45) | 20 |" in text
    assert "never (reached in 1/2 seeds); the others end at 0.25 |" in text
    none = baseline.Comparison("n.toml", 20.0, 2.0, rows(None, None, final=0.25), fast)
    assert "| never (ends at 0.25) |" in "\n".join(baseline.render([none]))
    assert f"> {baseline.HORIZON / 50:.0f} |" in text
    assert "at least 20 times sooner" in text and "on `large.toml` flat consensus" in text
    slower = baseline.Comparison("s.toml", 10.0, 0.0, rows(40, 40), fast)
    assert "flat consensus agrees sooner" in "\n".join(baseline.render([slower]))
