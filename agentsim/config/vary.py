"""``--vary KEY=SPEC``: which values a sweep gives a scenario key, and their product.

``SPEC`` is either

- a **list** of TOML values separated by commas: ``0,2,15``, ``delayed,fresh``
  (a bare word that is not a TOML value is a string, but an item that starts
  like a number, string, list or table must be valid TOML), ``[0,2,15],[15,2,0]``
  (commas inside brackets or quotes do not split); or
- a **range** ``START:STOP`` or ``START:STOP:STEP`` of numbers (``STEP`` defaults
  to 1): ``START, START + STEP, ...`` up to and **including** ``STOP`` when it
  lies on the grid, so ``0:20:2`` is the eleven values ``0, 2, ..., 20``.  All
  integers give integers; otherwise floats, computed in exact decimal
  arithmetic on the numbers as written, so that ``0:1:0.1`` gives ``0.3``, not
  ``0.30000000000000004``.

Each value keeps the text that sets it, so a run is the scenario with the
override ``KEY=TEXT`` (the syntax of ``--set``).  This module only reads the
syntax; whether ``KEY`` exists and the value is valid is checked by
:mod:`agentsim.config.scenario` when the run's scenario is parsed.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from decimal import ROUND_FLOOR, Decimal
from typing import Any

from agentsim.config.overrides import parse_value
from agentsim.errors import MISSING, ScenarioError

__all__ = ["MAX_VALUES", "Vary", "parse_spec", "parse_vary", "product"]

#: A range longer than this is an error (a typo like ``0:1000000`` would run forever).
MAX_VALUES = 10_000


@dataclass(frozen=True, slots=True)
class Vary:
    """One varied key: ``values`` (parsed) and ``texts`` (as TOML override values).

    ``range`` is the ``START:STOP[:STEP]`` spec the values came from, or ``""``
    for a list.
    """

    key: str
    values: tuple[Any, ...]
    texts: tuple[str, ...]
    range: str = ""

    @property
    def numeric(self) -> bool:
        """True when every value is an int or a float (not a bool)."""
        return all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values)


def _split(spec: str, sep: str) -> list[str]:
    """Split ``spec`` at ``sep`` outside brackets and quotes."""
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(spec):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == sep and depth == 0:
            parts.append(spec[start:i])
            start = i + 1
    parts.append(spec[start:])
    return [p.strip() for p in parts]


def _number(text: str, source: str, key: str) -> int | float | None:
    value = parse_value(text, source, key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return value if isinstance(value, int) or math.isfinite(value) else None


def _range(parts: list[str], source: str, key: str, spec: str) -> list[tuple[Any, str]]:
    numbers = [_number(p, source, key) for p in parts]
    if len(parts) not in (2, 3) or any(n is None for n in numbers):
        raise ScenarioError(
            source, key, spec, "a range is START:STOP or START:STOP:STEP of finite numbers"
        )
    given = [n for n in numbers if n is not None]  # all of them: None was refused above
    start, stop, step = (*given, 1) if len(given) == 2 else given
    integral = all(isinstance(n, int) for n in (start, stop, step))
    # Exact decimal arithmetic on the numbers as written: 0:1:0.1 gives 0.3, not
    # 0.30000000000000004, and no intermediate overflows.
    first, last, by = (
        Decimal(n) if isinstance(n, int) else Decimal(repr(n)) for n in (start, stop, step)
    )
    if by == 0 or (last - first) * by < 0:
        raise ScenarioError(
            source, key, spec, f"the step must be non-zero and lead from {start} to {stop}"
        )
    span = ((last - first) / by).to_integral_value(rounding=ROUND_FLOOR)
    if span >= MAX_VALUES:
        many = f"{int(span) + 1} values" if span < 10**12 else "more values"
        raise ScenarioError(source, key, spec, f"gives {many}, more than {MAX_VALUES}")
    count = int(span) + 1
    out = []
    for i in range(count):
        x = start + i * step if integral else float(first + i * by)
        out.append((x, repr(x)))
    return out


def parse_spec(spec: str, source: str = "--vary", key: str = "") -> list[tuple[Any, str]]:
    """The ``(value, text)`` pairs of a list or range ``spec``.

    >>> [v for v, _ in parse_spec("0:20:5")]
    [0, 5, 10, 15, 20]
    >>> [v for v, _ in parse_spec("0:1:0.25")]
    [0.0, 0.25, 0.5, 0.75, 1.0]
    >>> parse_spec("delayed, fresh")
    [('delayed', 'delayed'), ('fresh', 'fresh')]
    >>> [v for v, _ in parse_spec("[0, 2],[2, 0]")]
    [[0, 2], [2, 0]]
    """
    spec = spec.strip()
    if not spec:
        raise ScenarioError(source, key, MISSING, "needs values: a list 0,2,15 or a range 0:20:2")
    colon = _split(spec, ":")
    if len(colon) > 1:
        return _range(colon, source, key, spec)
    items = _split(spec, ",")
    if any(not item for item in items):
        raise ScenarioError(source, key, spec, "has an empty item; separate values by commas")
    return [(parse_value(item, source, key), item) for item in items]


def parse_vary(text: str, source: str = "--vary") -> Vary:
    """Read ``"KEY=SPEC"``.

    >>> v = parse_vary("leaders.latency=0:30:10")
    >>> v.key, v.values, v.texts, v.numeric
    ('leaders.latency', (0, 10, 20, 30), ('0', '10', '20', '30'), True)
    """
    key, sep, spec = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(
            source, text, MISSING, "expected KEY=SPEC, e.g. leaders.latency=0:20:2 or 0,2,15"
        )
    pairs = parse_spec(spec, source, key)
    ranged = spec.strip() if len(_split(spec.strip(), ":")) > 1 else ""
    return Vary(key, tuple(v for v, _ in pairs), tuple(t for _, t in pairs), ranged)


def product(varies: Sequence[Vary]) -> list[tuple[tuple[Any, ...], tuple[str, ...]]]:
    """Every combination, the first key varying slowest: ``[(values, overrides), ...]``.

    >>> [o for _, o in product([parse_vary("a.x=1,2"), parse_vary("b.y=3,4")])]
    [('a.x=1', 'b.y=3'), ('a.x=1', 'b.y=4'), ('a.x=2', 'b.y=3'), ('a.x=2', 'b.y=4')]
    """
    keys = [v.key for v in varies]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ScenarioError("--vary", dup, MISSING, "is varied twice; give each key once")
    combos = itertools.product(*(zip(v.values, v.texts, strict=True) for v in varies))
    return [
        (
            tuple(value for value, _ in combo),
            tuple(f"{k}={text}" for k, (_, text) in zip(keys, combo, strict=True)),
        )
        for combo in combos
    ]
