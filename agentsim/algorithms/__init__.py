"""Algorithms: what a run computes, as one object both engines derive everything from.

An algorithm says which links carry messages and how each agent's new state
follows from its own history and its inbox, as linear delayed terms
(:class:`~agentsim.algorithms.terms.LinearUpdate`):

- ``two_time_scale`` (:class:`TwoTimeScale`): the paper's Algorithm 1, Eq. (1)-(3).
- ``flat`` (:class:`Flat`): ordinary delayed consensus over the whole graph, the baseline.
"""

from __future__ import annotations

from agentsim.algorithms.flat import Flat
from agentsim.algorithms.terms import LinearUpdate, MessageTerm, Rows, SelfTerm
from agentsim.algorithms.two_time_scale import SELF_TERMS, TwoTimeScale

__all__ = [
    "ALGORITHMS",
    "PARAMETERS",
    "SELF_TERMS",
    "Algorithm",
    "Flat",
    "LinearUpdate",
    "MessageTerm",
    "Rows",
    "SelfTerm",
    "TwoTimeScale",
]

Algorithm = TwoTimeScale | Flat

#: Algorithm names and their classes.
ALGORITHMS = {"two_time_scale": TwoTimeScale, "flat": Flat}
#: The ``[algorithm]`` parameters that apply to each algorithm.
PARAMETERS = {"two_time_scale": ("gamma", "beta", "self_term"), "flat": ("alpha",)}
