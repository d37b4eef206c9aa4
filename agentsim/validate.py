"""Validation of configuration tables: typed getters that raise :class:`ScenarioError`.

The scenario schema (:mod:`agentsim.scenario`) says which keys exist and what
they mean; this module does the checking every key needs: type (a bool is not a
number, a float is not an integer), finiteness, range, choice, index pairs, and
unknown keys with a did-you-mean.  Errors name the source, the dotted key, the
value and what would be valid.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NoReturn

from agentsim.errors import MISSING, ScenarioError, did_you_mean, toml_value

__all__ = [
    "INT64",
    "Context",
    "Edges",
    "Table",
    "alternatives",
    "is_int",
    "is_seq",
    "kind_of",
    "unknown_key",
]

Edges = tuple[tuple[int, int], ...]
#: The range of a TOML integer (64-bit, signed); Python's TOML reader takes larger ones.
INT64 = (-(2**63), 2**63 - 1)


def is_seq(value: object) -> bool:
    return isinstance(value, list | tuple)


def is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def kind_of(value: object) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, float):
        return "a float" if math.isfinite(value) else "a non-finite float"
    names = {int: "an integer", str: "a string", list: "a list", tuple: "a list", dict: "a table"}
    return names.get(type(value), "a table" if isinstance(value, Mapping) else type(value).__name__)


def alternatives(choices: Sequence[str]) -> str:
    return ", ".join(toml_value(c) for c in choices)


def unknown_key(source: str, key: str, value: object, allowed: Sequence[str]) -> ScenarioError:
    word = key.rpartition(".")[2]
    where = f"in [{key.rpartition('.')[0]}]" if "." in key else "at the top level"
    hint = did_you_mean(word, allowed)
    return ScenarioError(
        source, key, value, f"unknown key {where}; allowed: {alternatives(allowed)}{hint}"
    )


@dataclass
class Context:
    """Raises errors with the right source, and checks single values."""

    source: str
    overridden: frozenset[str]

    def fail(self, key: str, value: object, problem: str) -> NoReturn:
        from_set = key.split("[")[0] in self.overridden
        raise ScenarioError("--set" if from_set else self.source, key, value, problem)

    def number(self, key: str, value: Any, ok: Callable = bool, allowed: str = "") -> float:
        rule = f" {allowed}" if allowed else ""
        if not isinstance(value, int | float) or isinstance(value, bool):
            self.fail(key, value, f"must be a finite number{rule}, not {kind_of(value)}")
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            self.fail(key, value, f"must be a finite number{rule}")
        if allowed and not ok(x):
            self.fail(key, value, f"must be{rule}")
        return x

    def integer(self, key: str, value: Any, ok: Callable, allowed: str) -> int:
        if not is_int(value):
            self.fail(key, value, f"must be an integer {allowed}, not {kind_of(value)}")
        if not INT64[0] <= value <= INT64[1]:
            self.fail(key, value, f"must be an integer {allowed}; TOML integers are 64-bit")
        if not ok(value):
            self.fail(key, value, f"must be an integer {allowed}")
        return value

    def choice(self, key: str, value: Any, choices: Sequence[str]) -> str:
        if not isinstance(value, str) or value not in choices:
            hint = did_you_mean(value, choices) if isinstance(value, str) else ""
            self.fail(key, value, f"must be one of {alternatives(choices)}{hint}")
        return value

    def pairs(self, key: str, value: Any, n: int, what: str, where: str = "") -> Edges:
        """A list of ``[i, j]`` index pairs, ``0 <= i != j < n``."""
        if not is_seq(value):
            self.fail(key, value, f"must be a list of [i, j] pairs of {what} indices")
        for k, pair in enumerate(value):
            if not (is_seq(pair) and len(pair) == 2 and all(map(is_int, pair))):
                self.fail(f"{key}[{k}]", pair, "must be a pair [i, j] of integers")
            if pair[0] == pair[1]:
                self.fail(f"{key}[{k}]", pair, "is a self-loop; i and j must differ")
            if not all(0 <= i < n for i in pair):
                valid = f"in 0..{n - 1}" if n else "impossible: there are none"
                self.fail(
                    f"{key}[{k}]", pair, f"{what} indices must be {valid} ({n} {what}s{where})"
                )
        return tuple((int(i), int(j)) for i, j in value)


class Table:
    """One table of the scenario, its unknown keys already rejected."""

    def __init__(self, ctx: Context, name: str, data: Any, allowed: Sequence[str]):
        self.ctx, self.name = ctx, name
        if not isinstance(data, Mapping):
            ctx.fail(name, data, f"must be a table ([{name}]) with keys {alternatives(allowed)}")
        self.data = data
        for key, value in data.items():
            if key not in allowed:
                raise unknown_key(ctx.source, self.key(str(key)), value, allowed)

    def key(self, k: str) -> str:
        return f"{self.name}.{k}" if self.name else k

    def get(self, k: str, default: Any = MISSING) -> Any:
        return self.data.get(k, default)

    def raw(self, k: str, default: Any, what: str) -> Any:
        """The value of ``k`` as given, or MISSING; an error if it is absent without a default."""
        value = self.data.get(k, MISSING)
        if value is MISSING and default is MISSING:
            self.ctx.fail(self.key(k), MISSING, f"is required ({what})")
        return value

    def number(self, k: str, default: Any, ok: Callable, allowed: str) -> Any:
        value = self.raw(k, default, f"a finite number {allowed}")
        return default if value is MISSING else self.ctx.number(self.key(k), value, ok, allowed)

    def integer(self, k: str, default: Any, ok: Callable, allowed: str) -> Any:
        value = self.raw(k, default, f"an integer {allowed}")
        return default if value is MISSING else self.ctx.integer(self.key(k), value, ok, allowed)

    def choice(self, k: str, default: str, choices: Sequence[str]) -> str:
        return self.ctx.choice(self.key(k), self.data.get(k, default), choices)

    def latency(self, count: int | None) -> Any:
        """Seconds >= 0: one number, or (if ``count``) a list of one per cluster."""
        value = self.data.get("latency", 0.0)
        if count is None or not is_seq(value):
            return self.ctx.number(self.key("latency"), value, lambda x: x >= 0, ">= 0 (seconds)")
        if len(value) != count:
            self.ctx.fail(self.key("latency"), value, f"must have one entry per cluster ({count})")
        return tuple(
            self.ctx.number(f"{self.key('latency')}[{a}]", v, lambda x: x >= 0, ">= 0 (seconds)")
            for a, v in enumerate(value)
        )

    def graph(self, default: str, kinds: Mapping[str, Sequence[str]]) -> str:
        """Read ``graph``, one of ``kinds``, and reject the parameters of the other kinds."""
        graph = self.choice("graph", default, tuple(kinds))
        for k, value in self.data.items():
            users = [g for g, params in kinds.items() if k in params]
            if users and graph not in users:
                only = " or ".join(f"graph = {toml_value(g)}" for g in users)
                problem = f"applies only to {only} ({self.key('graph')} is {toml_value(graph)})"
                self.ctx.fail(self.key(k), value, problem)
        return graph
