"""The grid of the paper's unspecified choices: its cells, its cache, and its section.

The grid takes minutes, so REPRODUCTION.md renders it from the committed
``agentsim/reproduce/data/choices.json``; these tests keep that file honest (it
covers the full cartesian product, its check texts are the claims' current ones,
and cells recomputed here give its verdicts) and check the rendering on
hand-made results.
"""

from __future__ import annotations

import importlib.util
import itertools
from pathlib import Path

import numpy as np
import pytest

from agentsim import build_model, load_scenario, simulate
from agentsim.reproduce import choices, choices_render
from agentsim.reproduce.choices import (
    GRAPH,
    GRIDS,
    HISTORY,
    LARGE,
    SMALL,
    WEIGHTS,
    Cell,
    Grid,
    GridResult,
    Verdict,
)
from agentsim.reproduce.claims import READINGS, SELF
from agentsim.reproduce.paper import CLAIMS

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="module")
def cached() -> GridResult:
    return choices.load()


# --- the grid's cells ------------------------------------------------------------------------


def test_the_grids_are_the_choices_the_issue_lists():
    assert SMALL.axes == (
        (GRAPH, ("complete", "path", "star")),
        (WEIGHTS, ("paper", "metropolis")),
        (SELF, ("delayed", "fresh")),
        (HISTORY, ("initial", "zero")),
    )
    assert LARGE.axes == (
        (GRAPH, ("ring", "path", "complete", "star")),
        (SELF, ("delayed", "fresh")),
        (HISTORY, ("initial", "zero")),
    )
    assert SMALL.claims == ("1a", "1b", "1c") and LARGE.claims == ("2",)
    assert {c for g in GRIDS for c in g.claims} == {c.id for c in CLAIMS}  # every claim


@pytest.mark.parametrize("grid", GRIDS, ids=lambda g: g.name)
def test_combinations_are_the_full_cartesian_product(grid):
    combos = grid.combinations()
    assert combos == list(itertools.product(*(values for _, values in grid.axes)))
    assert len(set(combos)) == len(combos) == {"small": 24, "large": 16}[grid.name]


def test_measure_plans_every_combination_once(monkeypatch):
    """The runner visits every combination but the self term (each sweep varies it) and
    every claim, once each; ``where`` sees them all (here it keeps none, so nothing runs)."""
    seen = []
    result = choices.measure(SCENARIOS, 1, where=lambda g, fixed, c: seen.append((g, fixed, c)))
    assert result.cells == () and result.runs == 0
    visited = [
        (g.name, tuple({**fixed, SELF: reading}[k] for k in g.keys), claim)
        for g, fixed, claim in seen
        for reading in READINGS
    ]
    expected = [(g.name, ch, c) for g in GRIDS for ch in g.combinations() for c in g.claims]
    assert sorted(visited) == sorted(expected) and len(visited) == len(set(visited))


def test_the_cached_grid_covers_the_product_once(cached):
    got = [(c.grid, c.choices, c.claim) for c in cached.cells]
    expected = [(g.name, ch, c) for g in GRIDS for ch in g.combinations() for c in g.claims]
    assert got == expected  # in order, once each


def test_the_cached_check_texts_are_the_claims_current_ones(cached):
    """The texts spell out the thresholds: a changed claim or constant makes the cache stale."""
    assert cached.checks == {c.id: tuple(check.text for check in c.checks) for c in CLAIMS}
    for cell in cached.cells:
        (claim,) = [c for c in CLAIMS if c.id == cell.claim]
        assert all(len(v.checks) == len(claim.checks) for v in cell.verdicts)


def test_the_files_own_choices_give_the_summarys_outcomes(cached):
    """The rows of the scenario files' own choices are the runs of the report's sections:
    their outcomes are the summary table's (``outcome label`` per group, as it writes them)."""
    summary = {}
    for line in (ROOT / "REPRODUCTION.md").read_text().splitlines():
        for claim in CLAIMS:
            if line.startswith(f"| {claim.id}. ") and claim.id not in summary:  # the first
                summary[claim.id] = [cell.strip() for cell in line.strip("|").split("|")][1:]
    assert set(summary) == {c.id for c in CLAIMS}
    for grid in GRIDS:
        own = cached.own[grid.name]
        for cell in cached.of(grid):
            choice = dict(zip(grid.keys, cell.choices, strict=True))
            if any(choice[k] != v for k, v in own.items()):
                continue
            words = "; ".join(
                v.outcome if v.label is None else f"{v.outcome} {v.label}" for v in cell.verdicts
            )
            assert words == summary[cell.claim][READINGS.index(choice[SELF])], cell


def test_the_history_choice_reaches_the_model():
    """The grid sets ``[initial] history`` as a scenario key: the engines must see it."""
    for history in ("initial", "zero"):
        sets = choices._sets({GRAPH: "path", WEIGHTS: "metropolis", HISTORY: history})
        model = build_model(load_scenario(SCENARIOS / "paper_small_beta1.toml", sets))
        assert model.history == history
        (v,) = model.network.leader_weights
        assert v[0, 2] == 0 and v[0, 1] > 0  # the chosen path of leaders 0 - 1 - 2


# Cells recomputed here (about 100 runs, a few seconds): the files' own choices and the
# zero history on the small network (1a, 1b), and the zero history on the large one.
RECOMPUTE = {
    ("small", ((GRAPH, "complete"), (WEIGHTS, "paper"), (HISTORY, "initial")), "1a"),
    ("small", ((GRAPH, "complete"), (WEIGHTS, "paper"), (HISTORY, "zero")), "1a"),
    ("small", ((GRAPH, "star"), (WEIGHTS, "paper"), (HISTORY, "zero")), "1b"),
    ("large", ((GRAPH, "ring"), (HISTORY, "zero")), "2"),
}


def test_recomputed_cells_match_the_cache(cached):
    def keep(grid, fixed, claim):
        return (grid.name, tuple(fixed.items()), claim) in RECOMPUTE

    fresh = choices.measure(SCENARIOS, 2, where=keep)
    assert len(fresh.cells) == 2 * len(RECOMPUTE)  # both readings of each
    by_key = {(c.grid, c.choices, c.claim): c for c in cached.cells}
    for cell in fresh.cells:
        assert cell == by_key[(cell.grid, cell.choices, cell.claim)], cell
    assert fresh.own == cached.own


def test_the_data_file_round_trips(tmp_path, cached):
    path = tmp_path / "c.json"
    choices.save(cached, path)
    assert choices.load(path) == cached
    assert path.read_text() == choices.DATA.read_text()  # the file is as save writes it


# --- rendering -------------------------------------------------------------------------------

TINY = Grid("tiny", "Tiny network", ("1a", "2"), ((GRAPH, ("ring", "path")), (SELF, READINGS)))


def _verdict(outcome: str, n: int) -> Verdict:
    """``n`` checks: all held (reproduces), none (does not), or only the first (partly)."""
    held = {"reproduces": n, "does not reproduce": 0}.get(outcome, 1)
    return Verdict(None, outcome, ("yes (5/5 seeds)",) * held + ("no (0/5 seeds)",) * (n - held))


def _result(outcomes: dict[tuple[str, str, str], str]) -> GridResult:
    """A hand-made result on :data:`TINY`: ``outcomes[(graph, reading, claim)]``."""
    n = {c.id: len(c.checks) for c in CLAIMS}
    cells = tuple(
        Cell(
            "tiny",
            ch,
            claim,
            (_verdict(outcomes[(*ch, claim)], n[claim]),),
            violates=ch[0] == "path",
        )
        for ch in TINY.combinations()
        for claim in TINY.claims
    )
    checks = {c.id: tuple(x.text for x in c.checks) for c in CLAIMS}
    own = {"tiny": {GRAPH: "ring"}}
    return GridResult(cells, own, checks, 123, 45.6, 2, 2, "tool --grid", 80.4, load=9.1)


def _render(result: GridResult) -> str:
    return "\n".join(choices_render.render(result, [TINY], CLAIMS))


MIXED = {
    ("ring", "delayed", "1a"): "reproduces",
    ("ring", "delayed", "2"): "partly reproduces",
    ("ring", "fresh", "1a"): "does not reproduce",
    ("ring", "fresh", "2"): "partly reproduces",
    ("path", "delayed", "1a"): "reproduces",
    ("path", "delayed", "2"): "does not reproduce",
    ("path", "fresh", "1a"): "partly reproduces",
    ("path", "fresh", "2"): "partly reproduces",
}


def test_the_table_has_a_row_per_combination_and_a_column_per_claim():
    text = _render(_result(MIXED))
    assert text.startswith(choices_render.TITLE + "\n")
    header = "| leader graph | self term | 1a | 2 | claims reproduced | assumptions |"
    assert header in text
    assert "| `ring` | `delayed` | yes | partly (1/5) | 1 of 2 | hold |" in text
    assert "| `path` | `delayed` | yes | no | 1 of 2 | violated |" in text
    assert "| `path` | `fresh` | partly (1/2) | partly (1/5) | 0 of 2 | violated |" in text
    assert "123 `matrix`-engine runs: `tool --grid` ran them in 46 s elapsed" in text
    assert "2 processes on a 2-core machine, using 80 s of processor time in all; the " in text
    assert "load average was 9.1 when it started, shared with other work (measured" in text


def test_the_combinations_reproducing_the_most_claims_are_named():
    text = _render(_result(MIXED))
    assert (
        "**Most claims on the tiny network:** 1 of 2, under 2 of its 4 combinations "
        "(leader graph, self term): (`ring`, `delayed`) (1a); (`path`, `delayed`) (1a)."
    ) in text
    assert choices_render.best(_result(MIXED), TINY) == (
        1,
        [(("ring", "delayed"), ["1a"]), (("path", "delayed"), ["1a"])],
    )
    both = {**MIXED, ("path", "fresh", "1a"): "reproduces", ("path", "fresh", "2"): "reproduces"}
    expected = "2 of 2, under 1 of its 4 combinations (leader graph, self term): (`path`, `fresh`)"
    assert expected in _render(_result(both))


def test_the_claim_no_combination_reproduces_is_said_plainly():
    text = _render(_result(MIXED))
    assert choices_render.never(_result(MIXED), [TINY]) == ["2"]
    assert (
        "**No combination reproduces claim 2** (tau_a small: clusters much sooner; tau_a = 15 s: "
        "not told apart (Fig. 7)): of the 4 combinations of the tiny network, it partly "
        "reproduces under 3 and does not reproduce under 1."
    ) in text
    (claim_2,) = [c for c in CLAIMS if c.id == "2"]
    first, *others = [check.text for check in claim_2.checks]
    quoted = "; ".join(f'"{t}"' for t in others)
    assert f"The checks no combination passes for every seed: {quoted}." in text
    assert f'"{first}"' not in text  # it held in the partly cells
    assert "Claim 1a reproduces under (leader graph, self term): (`ring`, `delayed`); " in text


def test_when_every_claim_reproduces_somewhere_or_none_anywhere():
    every = {**MIXED, ("ring", "fresh", "2"): "reproduces"}
    assert "Every claim reproduces under at least one combination." in _render(_result(every))
    nothing = dict.fromkeys(MIXED, "does not reproduce")
    text = _render(_result(nothing))
    assert "**Most claims on the tiny network:** none; no combination reproduces any" in text
    assert "**No combination reproduces claim 1a**" in text


def test_multi_group_claims_count_when_one_group_reproduces():
    """1b has a group per tolerance: it counts as reproduced when one of them reproduces."""
    groups = (Verdict("at 0.001", "partly reproduces", ("yes", "no")), _verdict("reproduces", 2))
    cell = Cell("small", ("complete", "paper", "fresh", "zero"), "1b", groups)
    assert cell.reproduces and not cell.partly
    assert [choices_render.word(v) for v in cell.verdicts] == ["partly (1/2)", "yes"]


def test_the_report_holds_the_section_of_the_cached_grid():
    section = "\n".join(choices_render.section())
    assert section == "\n".join(choices_render.render(choices.load()))
    assert f"\n{section}\n" in (ROOT / "REPRODUCTION.md").read_text()


def test_the_tool_reruns_the_grid_with_grid(monkeypatch, tmp_path):
    spec = importlib.util.spec_from_file_location("rp", ROOT / "tools" / "reproduce_paper.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    calls = []
    done = _result(MIXED)
    monkeypatch.setattr(tool.choices, "measure", lambda *a, **k: calls.append((a, k)) or done)
    monkeypatch.setattr(tool.choices, "save", lambda r: calls.append(r))
    monkeypatch.setattr(tool, "render", lambda: "text\n")
    assert tool.main(["--grid", "--jobs", "3", "--out", str(tmp_path / "R.md")]) == 0
    (args, kwargs), saved = calls
    assert args == (tool.SCENARIOS, 3) and saved is done
    assert kwargs["command"] == ".venv/bin/python tools/reproduce_paper.py --grid --jobs 3"


def test_the_zero_history_note_holds_for_the_leaders():
    """With ``delayed``, ``zero`` and ``beta = 1`` the leaders are 0 except at multiples of
    ``tau + 1``, where they are ``V^m X(0)`` (choices_render.ZERO_HISTORY_NOTE)."""
    sets = choices._sets({GRAPH: "path", WEIGHTS: "metropolis", HISTORY: "zero"})
    model = build_model(load_scenario(SCENARIOS / "paper_small_beta1.toml", sets))
    x = simulate(model, "matrix").x[:, list(model.network.leaders), 0]
    (v,) = model.network.leader_weights
    period = model.leader_delay + 1
    for k in range(x.shape[0]):
        m, r = divmod(k, period)
        expected = np.linalg.matrix_power(v, m) @ x[0] if r == 0 else np.zeros(3)
        np.testing.assert_allclose(x[k], expected, atol=1e-12)
