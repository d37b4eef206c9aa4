"""Helpers shared by several test files."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from agentsim import build_model, parse_scenario
from agentsim.algorithms import LinearUpdate
from agentsim.config.validate import Context
from agentsim.engines.base import usable_delays
from agentsim.errors import HorizonWarning, ScenarioError


def one_line_error(capsys, *fragments: str) -> str:
    """Assert stderr is one ``agentsim: error: ...`` line holding every fragment; return it."""
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("agentsim: error: "), err
    for fragment in fragments:
        assert fragment in err, err
    return err


def snapshot(directory: Path) -> dict[str, bytes]:
    """Every file under ``directory`` (relative path -> bytes)."""
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def names(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def failing(exc: BaseException):
    def write(f):
        f.write(b"half a file")
        raise exc

    return write


CTX = Context("case.toml", frozenset())


def problem(type_, value, key="k", env=None) -> ScenarioError:
    """The error ``type_`` raises on ``value``."""
    with pytest.raises(ScenarioError) as info:
        type_.parse(CTX, key, value, env)
    assert "\n" not in str(info.value)
    return info.value


def model_of(algorithm: dict, **over):
    """A small model of three clusters (sizes 4, 1, 3) running ``algorithm``."""
    data = {
        "name": "alg",
        "seed": 5,
        "time": {"iterations": 20},
        "algorithm": algorithm,
        "clusters": {"sizes": [4, 1, 3], "graph": "path", "latency": [1.0, 0.0, 1.0]},
        "leaders": {"graph": "switching", "graphs": ["path", "complete"], "period": 2},
    }
    data.update(over)
    return build_model(parse_scenario(data))


def terms(model) -> LinearUpdate:
    """The linear update the algorithm of ``model`` gives, without an engine."""
    return model.algorithm.update(model, usable_delays(model))


def small(**over) -> dict:
    """A scenario: three clusters of five on a leader path, the sections of ``over`` merged in."""
    data = {
        "name": "t",
        "seed": 3,
        "time": {"iterations": 40},
        "clusters": {"count": 3, "size": 5},
        "leaders": {"graph": "path", "latency": 3.0},
    }
    for section, values in over.items():
        if isinstance(values, dict):
            data.setdefault(section, {}).update(values)
        else:
            data[section] = values
    if "sizes" in data["clusters"]:
        del data["clusters"]["size"]
    return data


def horizon_model(iterations: int, leader: float, cluster: float, self_term: str):
    """A model whose delays may reach past ``iterations`` (it warns so)."""
    data = small(
        time={"iterations": iterations},
        clusters={"count": 3, "size": 4, "graph": "path", "latency": cluster},
        leaders={"graph": "path", "latency": leader},
        algorithm={"self_term": self_term},
    )
    with pytest.warns(HorizonWarning):
        return build_model(parse_scenario(data))


class Terminal(io.StringIO):
    """A text stream that says it is a terminal, so progress bars draw on it."""

    def isatty(self) -> bool:
        return True
