"""Tests of agentsim.reproduce.baseline: the flat baseline section, from a hand-made table."""

from __future__ import annotations

import dataclasses

from reproduce_helpers import row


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
