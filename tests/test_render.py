"""Tests of agentsim.reproduce.render: a claim's section and the report, on hand-made results."""

from __future__ import annotations

import dataclasses

from reproduce_helpers import hand_made

from agentsim.reproduce.claims import (
    Check,
    Claim,
    Measured,
    Sweep,
    Table,
    each_sweep,
)
from agentsim.reproduce.render import render_claim, render_report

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
