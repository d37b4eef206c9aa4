"""``--set KEY=VALUE`` overrides of a scenario's keys, applied before validation.

Schema-agnostic: the caller (:mod:`agentsim.scenario`) passes the tables and
keys that exist.  Unknown keys are errors with a did-you-mean, like unknown
keys in a file.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping, Sequence
from typing import Any

from agentsim.errors import MISSING, ScenarioError
from agentsim.validate import unknown_key

__all__ = ["apply", "split_override"]


def split_override(
    text: str, source: str, sections: Mapping[str, Sequence[str]], top_keys: Sequence[str]
) -> tuple[str, Any]:
    """``"KEY=VALUE"`` as ``(key, value)``: VALUE read as TOML, else as a plain string.

    ``key`` must be one of ``top_keys`` or ``SECTION.KEY`` of ``sections``.

    >>> split_override("leaders.latency=5", "--set", {"leaders": ("latency",)}, ())
    ('leaders.latency', 5)
    """
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise ScenarioError(source, text, MISSING, "expected KEY=VALUE, e.g. leaders.latency=5")
    try:
        parsed = tomllib.loads(f"v = {raw}")
        value = parsed["v"] if len(parsed) == 1 else raw
    except tomllib.TOMLDecodeError:
        value = raw
    section, _, sub = key.partition(".")
    if not sub:
        if key in sections:
            problem = f"is a table; set one of its keys, e.g. {key}.{sections[key][0]}=..."
            raise ScenarioError(source, key, value, problem)
        if key not in tuple(top_keys):
            raise unknown_key(source, key, value, tuple(top_keys) + tuple(sections))
    elif section not in sections:
        raise unknown_key(source, section, value, tuple(sections))
    elif "." in sub:
        problem = f"a key is KEY or SECTION.KEY, e.g. {section}.{sections[section][0]}"
        raise ScenarioError(source, key, value, problem)
    elif sub not in sections[section]:
        raise unknown_key(source, key, value, sections[section])
    return key, value


def apply(
    data: Mapping,
    overrides: Sequence[str],
    source: str,
    sections: Mapping[str, Sequence[str]],
    top_keys: Sequence[str],
    graph_kinds: Mapping[str, Mapping[str, Sequence[str]]],
) -> tuple[dict, frozenset[str]]:
    """A deep copy of ``data`` with ``overrides`` applied, and the dotted keys they set.

    When an override changes the ``graph`` of a section of ``graph_kinds``, the
    parameters of other graph kinds that came from ``data`` are dropped, so
    ``--set clusters.graph=complete`` works on a file that sets ``neighbors``.
    """
    out = {k: copy.deepcopy(dict(v) if isinstance(v, Mapping) else v) for k, v in data.items()}
    done: set[str] = set()
    for text in overrides:
        key, value = split_override(text, source, sections, top_keys)
        section, _, sub = key.partition(".")
        if sub:
            table = out.setdefault(section, {})
            if not isinstance(table, dict):
                raise ScenarioError(source, key, value, f"cannot be set: {section} is not a table")
            table[sub] = value
        else:
            out[key] = value
        done.add(key)
    for section, kinds in graph_kinds.items():
        table = out.get(section)
        graph = table.get("graph") if isinstance(table, dict) else None
        if f"{section}.graph" in done and isinstance(graph, str) and graph in kinds:
            for param in {p for params in kinds.values() for p in params}:
                if param not in kinds[graph] and f"{section}.{param}" not in done:
                    table.pop(param, None)
    return out, frozenset(done)
