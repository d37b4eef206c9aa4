"""REPRODUCTION.md is what agentsim.reproduce generates today, and says what it claims."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from agentsim import build_model, load_scenario, reproduce

ROOT = Path(__file__).resolve().parent.parent


def _tool(name: str):
    """A tool of ``tools/`` as a module, loaded from its file (``tools`` is no package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tool():
    return _tool("reproduce_paper")


@pytest.fixture(scope="module")
def generated() -> str:
    return reproduce.report(ROOT / "scenarios")


def test_committed_reproduction_report_is_current(generated):
    committed = (ROOT / "REPRODUCTION.md").read_text()
    assert committed == generated, (
        "REPRODUCTION.md is stale: run `.venv/bin/python tools/reproduce_paper.py` and commit it"
    )


def test_report_covers_every_claim_under_both_readings(generated):
    headings = ("## 1a.", "## 1b.", "## 1c.", "## 2.", "## What the two-time-scale method buys")
    for heading in headings:
        assert generated.count(heading) == 1
    assert generated.count("**Outcome:** `delayed`: ") == 5  # 1b has two tolerances
    for word in ("reproduces", "does not reproduce"):
        assert word in generated
    for banned in ("wall", "seconds of wall", "2025", "2026"):
        assert banned not in generated


def test_check_mode_detects_staleness(tool, tmp_path, generated, monkeypatch):
    monkeypatch.setattr(tool, "render", lambda: generated)
    stale = tmp_path / "R.md"
    stale.write_text(generated + "x")
    assert tool.main(["--check", "--out", str(stale)]) == 1
    assert tool.main(["--out", str(stale)]) == 0
    assert stale.read_text() == generated
    assert tool.main(["--check", "--out", str(stale)]) == 0


def test_the_tool_renders_the_scenarios_beside_it(tool, monkeypatch):
    seen = []
    monkeypatch.setattr(tool.reproduce, "report", lambda scenarios: seen.append(scenarios) or "")
    assert tool.render() == "" and seen == [ROOT / "scenarios"]


def test_the_theory_tool_prints_or_checks_the_section_iii_part(tmp_path, capsys, generated):
    theory = _tool("reproduce_theory")
    assert theory.main([]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("## Section III") and generated.endswith(printed)
    out = tmp_path / "III.md"
    assert theory.main(["--check", "--out", str(out)]) == 1
    assert theory.main(["--out", str(out)]) == 0 and out.read_text() == printed
    assert theory.main(["--check", "--out", str(out)]) == 0


def test_the_three_large_scenarios_differ_only_in_tau_a():
    """REPRODUCTION.md runs paper_large.toml with clusters.latency = 0, 2, 15 and calls
    them the runs of the three files: they must be the same scenarios."""
    base = load_scenario(ROOT / "scenarios" / "paper_large.toml").to_dict()
    for tau_a, name in ((0, "paper_large_tau_a0.toml"), (15, "paper_large_tau_a15.toml")):
        other = load_scenario(ROOT / "scenarios" / name).to_dict()
        assert other["clusters"]["latency"] == [float(tau_a)] * 5
        strip = ("name", "description", "expect")
        same = {k: v for k, v in other.items() if k not in strip}
        expected = {k: v for k, v in base.items() if k not in strip}
        expected["clusters"] = {**expected["clusters"], "latency": [float(tau_a)] * 5}
        assert same == expected


def test_the_sweep_scenario_is_the_small_network():
    small = load_scenario(ROOT / "scenarios" / "paper_small.toml").to_dict()
    sweep = load_scenario(ROOT / "scenarios" / "paper_tau_sweep.toml").to_dict()
    for key in ("seed", "algorithm", "initial", "clusters", "leaders", "metrics"):
        assert sweep[key] == small[key], key


@pytest.mark.parametrize(
    "name", ["paper_small_beta1.toml", "paper_small.toml", "paper_tau_sweep.toml"]
)
def test_the_reports_v_equals_j_over_3_explanations_hold(name):
    """REPRODUCTION.md explains 1a and 1c by V = J/3; that is what these scenarios build."""
    model = build_model(load_scenario(ROOT / "scenarios" / name))
    (v,) = model.network.leader_weights
    np.testing.assert_allclose(v, np.full((3, 3), 1 / 3), atol=1e-15)
    assert model.cluster_delay == (0, 0, 0)
