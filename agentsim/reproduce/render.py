"""The one renderer of the reproduction report: claims and their measured results to Markdown.

Nothing here runs a simulation: :func:`render_claim` reads a
:class:`~agentsim.reproduce.claims.Claim` and its
:class:`~agentsim.reproduce.claims.Measured` results, :func:`render_report` puts
the sections, a summary of every claim's outcome and any further sections
together.  The cell formats (:func:`fmt`, :func:`spread`, :func:`slope`) are here
so that every section writes numbers the same way.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from agentsim.config.scenario import Scenario
from agentsim.io.sweep_output import table
from agentsim.reproduce import figures
from agentsim.reproduce.claims import (
    READINGS,
    Check,
    Claim,
    Measured,
    Table,
    Text,
    evaluate,
)

__all__ = [
    "checks_table",
    "fmt",
    "markdown",
    "render_claim",
    "render_report",
    "setting",
    "slope",
    "spread",
]


def markdown(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table (:func:`agentsim.io.sweep_output.table` with ``markdown=True``)."""
    return table(header, rows, markdown=True)


def fmt(x: float | None, spec: str = "g") -> str:
    """A number with ``spec``; ``never`` for a time not reached.

    >>> fmt(12.0), fmt(None), fmt(0.4567, ".2f")
    ('12', 'never', '0.46')
    """
    return "never" if x is None else format(x, spec)


def slope(x: float | None) -> str:
    """A slope in iterations per second, to 2 decimals (polyfit's 1e-16 noise shows as 0.00).

    >>> slope(-1e-16), slope(4.968), slope(None)
    ('0.00', '4.97', 'none')
    """
    return "none" if x is None else f"{x:.2f}".replace("-0.00", "0.00")


def spread(values: Sequence[float | None], spec: str = "g") -> str:
    """The first value (the scenario's seed), and the range over all seeds.

    >>> spread([54, 60, 67]), spread([1, 1]), spread([3, None, 4])
    ('54 (54-67)', '1', '3 (reached in 2/3 seeds)')
    """
    first = fmt(values[0], spec)
    known = [v for v in values if v is not None]
    if len(known) == len(values):
        lo, hi = fmt(min(known), spec), fmt(max(known), spec)
        return first if lo == hi else f"{first} ({lo}-{hi})"
    reached = sum(v is not None for v in values)
    return f"{first} (reached in {reached}/{len(values)} seeds)"


def setting(s: Scenario) -> str:
    """What scenario ``s`` runs, read from the scenario itself (so the report cannot drift)."""
    c, ld, a = s.clusters, s.leaders, s.algorithm
    sizes = f"{c.count} clusters of {c.sizes[0]}" if len(set(c.sizes)) == 1 else f"sizes {c.sizes}"
    params = "".join(f", {k} {getattr(c, k):g}" for k in ("radius",) if c.graph == "geometric")
    tau_a = ", ".join(f"{x:g}" for x in sorted(set(c.latency)))
    return (
        f"`scenarios/{Path(s.source).name}`: {s.n_agents} agents in {sizes}, follower graphs "
        f"`{c.graph}`{params} with `{c.weights}` weights, leader graph `{ld.graph}` with "
        f"`{ld.weights}` weights, `tau = {ld.latency:g} s`, `tau_a = {tau_a} s`, "
        f"`beta = {a.beta:g}`, `gamma = {a.gamma:g}`, {s.time.iterations} iterations of "
        f"`dt = {s.time.dt:g} s`, `eps = {s.metrics.tolerance:g}`, seed {s.seed}"
    )


def checks_table(checks: Sequence[Check], rows: Mapping[str, list]) -> tuple[list[str], dict]:
    """The table of ``checks`` (one column per reading), the outcome line, and the outcomes."""
    results = {reading: evaluate(checks, rs) for reading, rs in rows.items()}
    lines = markdown(
        ["check", *(f"`{r}`" for r in rows)],
        [[c.text, *(results[r][0][i] for r in rows)] for i, c in enumerate(checks)],
    )
    outcomes = {r: results[r][1] for r in rows}
    lines += ["", "**Outcome:** " + "; ".join(f"`{r}`: {o}" for r, o in outcomes.items()) + "."]
    return lines, outcomes


def _text(text: Text, measured: Measured) -> str:
    return text(measured) if callable(text) else text


def _blocks(block: Text | Table, measured: Measured) -> list[list[str]]:
    if not isinstance(block, Table):
        return [[_text(block, measured)]]
    header, rows = block.build(measured)
    caption = [] if block.caption is None else [[_text(block.caption, measured)]]
    return [*caption, markdown(header, rows)]


def render_claim(claim: Claim, measured: Measured) -> tuple[list[str], dict[str, str]]:
    """The Markdown lines of ``claim``'s section, and its outcome per reading (for the summary).

    The section: the heading, the paper's words, the setting, every table, the
    checks of each group with its outcome, then the notes; blocks one blank line apart.
    """
    blocks = [
        [f"## {claim.id}. {claim.title}"],
        [f"**Paper** {claim.paper}"],
        *figures.blocks(claim.id),  # its figure, beside the paper's words (docs/figures/)
        [f"**Setting:** {setting(measured.scenario)}{_text(claim.setting_note, measured)}"],
    ]
    for t in claim.tables:
        blocks += _blocks(t, measured)
    outcomes: dict[str, list[str]] = {}
    for group in claim.groups(measured):
        if group.caption is not None:
            blocks.append([group.caption])
        lines, out = checks_table(claim.checks, group.rows)
        blocks.append(lines)
        for reading, word in out.items():
            label = "" if group.label is None else f" {group.label}"
            outcomes.setdefault(reading, []).append(word + label)
    for note in claim.notes:
        blocks += _blocks(note, measured)
    body: list[str] = []
    for block in blocks:
        body += [*([""] if body else []), *block]
    return body, {reading: "; ".join(words) for reading, words in outcomes.items()}


def render_report(
    header: str,
    claims: Sequence[Claim],
    measured: Sequence[Measured],
    tail: Sequence[str] = (),
) -> str:
    """The whole report: ``header``, the summary, each claim's section, then ``tail`` lines."""
    sections = [render_claim(c, m) for c, m in zip(claims, measured, strict=True)]
    rows = [
        [f"{claim.id}. {claim.summary}", *(outcomes[r] for r in READINGS)]
        for claim, (_, outcomes) in zip(claims, sections, strict=True)
    ]
    body = [header.rstrip(), "", "## Summary", ""]
    body += markdown(["claim (paper)", *(f"`{r}`" for r in READINGS)], rows)
    for lines, _ in sections:
        body += ["", *lines]
    if tail:
        body += ["", *tail]
    return "\n".join(body) + "\n"
