"""The exception hierarchy of agentsim.

Every error a user can cause derives from :class:`AgentsimError`, so the command
line can print it as one line and exit with status 2.  Errors carry the
offending value and what would have been valid, as attributes and in the
message.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "MISSING",
    "AgentsimError",
    "AssumptionError",
    "AssumptionWarning",
    "ExecutorError",
    "NetworkError",
    "OutputError",
    "ScenarioError",
    "did_you_mean",
]


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


MISSING = _Missing()
"""Stands for "no value" in a :class:`ScenarioError` about an absent key."""


class AgentsimError(Exception):
    """Base class of every error agentsim raises on purpose."""


class ScenarioError(AgentsimError):
    """A scenario file, or an override of it, is not valid.

    Parameters
    ----------
    source : str
        The file (or ``"--set"``) the bad value came from.
    key : str
        Dotted key of the bad value, for example ``"leaders.latency"``.
    value : object
        The offending value, or :data:`MISSING` when a required key is absent.
    problem : str
        What is wrong, and what would be valid.
    """

    def __init__(self, source: str, key: str, value: object, problem: str):
        self.source = source
        self.key = key
        self.value = value
        self.problem = problem
        where = f"{source}: {key}" if key else str(source)
        shown = "" if value is MISSING else f" = {value!r}"
        super().__init__(f"{where}{shown}: {problem}")


class NetworkError(AgentsimError):
    """A network cannot be built as asked (for example no connected draw)."""


class AssumptionError(AgentsimError):
    """The network violates one of the paper's Assumptions 1-3."""


class AssumptionWarning(UserWarning):
    """An assumption violation that the scenario explicitly allows."""


class OutputError(AgentsimError):
    """An output file or directory cannot be written."""


class ExecutorError(AgentsimError):
    """Runs cannot be executed where asked: a bad ``--executor``, or a cluster out of reach."""


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest candidate, or ``""``.

    >>> did_you_mean("latncy", ["latency", "graph"])
    " (did you mean 'latency'?)"
    >>> did_you_mean("zzz", ["latency"])
    ''
    """
    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
