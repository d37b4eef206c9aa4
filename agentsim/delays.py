"""Delays: latency in seconds becomes delay in iterations, and the delays an engine uses.

A message of latency ``L`` seconds sent at iteration ``k`` is usable from
iteration ``k + d`` with ``d = ceil(L / dt)`` (:func:`delay_iterations`);
:class:`Delays` holds the delays an engine simulates, capped at the horizon
(:func:`agentsim.engines.base.usable_delays` computes them from a model).
The algorithms read them, and the model computes its true delays here, so this
module imports nothing of the package.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import TypeVar

import numpy as np

__all__ = ["Delays", "delay_iterations", "delays_capped", "iterations_text"]

#: Relative tolerance within which ``latency / dt`` counts as a whole number.
EXACT = 1e-9


def delay_iterations(latency: float, dt: float) -> int:
    """Iterations ``d`` after which a message of ``latency`` seconds is usable.

    ``d = ceil(latency / dt)``, except that a ratio within a relative ``1e-9``
    of a whole number is that number, so exact multiples map exactly even
    when floating point says otherwise.

    >>> delay_iterations(10.0, 1.0), delay_iterations(0.3, 0.1), delay_iterations(2.5, 1.0)
    (10, 3, 3)
    >>> delay_iterations(0.0, 0.5), delay_iterations(1e308, 1e-3) > 10**310
    (0, True)
    """
    if not (latency >= 0 and math.isfinite(latency)):
        raise ValueError(f"latency must be finite and >= 0 seconds, got {latency!r}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be finite and > 0 seconds, got {dt!r}")
    ratio = latency / dt
    if math.isinf(ratio):
        return _ceil_unless_whole(Fraction(latency) / Fraction(dt), Fraction(EXACT))
    return _ceil_unless_whole(ratio, EXACT)


# Floats, or exact fractions where the float ratio overflows; one of them throughout.
_Ratio = TypeVar("_Ratio", float, Fraction)


def _ceil_unless_whole(ratio: _Ratio, exact: _Ratio) -> int:
    whole = round(ratio)
    if abs(ratio - whole) <= exact * max(1, whole):
        return int(whole)
    return math.ceil(ratio)


def delays_capped(
    latency: np.ndarray,
    dt: float,
    cap: int,
    out: np.ndarray | None = None,
    scratch: tuple[np.ndarray, ...] | None = None,
) -> np.ndarray:
    """:func:`delay_iterations` of every latency (seconds, finite, >= 0), capped at ``cap``.

    Elementwise: the same whole-number rule, so a latency array gives exactly
    the delays the scalar function gives, up to the cap.  ``out`` (int64) and
    ``scratch`` (four float arrays and one bool array of the same shape) spare
    the allocations of a call per iteration.

    >>> delays_capped(np.array([10.0, 0.3 / 0.1, 2.5, 1e308]), 1.0, 50).tolist()
    [10, 3, 3, 50]
    """
    latency = np.asarray(latency, dtype=float)
    if scratch is None:
        scratch = (*(np.empty_like(latency) for _ in range(4)), np.empty(latency.shape, bool))
    ratio, whole, diff, tolerance, exact = scratch
    with np.errstate(over="ignore"):
        np.divide(latency, dt, out=ratio)
    np.minimum(ratio, float(cap) + 1.0, out=ratio)
    np.rint(ratio, out=whole)
    np.subtract(ratio, whole, out=diff)
    np.abs(diff, out=diff)
    np.maximum(whole, 1.0, out=tolerance)
    tolerance *= EXACT
    np.less_equal(diff, tolerance, out=exact)
    np.ceil(ratio, out=ratio)
    np.copyto(ratio, whole, where=exact)
    np.minimum(ratio, float(cap), out=ratio)
    if out is None:
        return ratio.astype(np.int64)
    out[...] = ratio
    return out


def iterations_text(n: int) -> str:
    """A count of iterations for messages: exact up to 15 digits, else ``~1.23e+45``.

    Delays can be ints far beyond the float range (:func:`delay_iterations`),
    which ``f"{n:g}"`` cannot format and ``str`` spells out in hundreds of digits.

    >>> iterations_text(1000), iterations_text(10**15), iterations_text(123 * 10**400)
    ('1000', '~1.00e+15', '~1.23e+402')
    """
    digits = str(n)
    if len(digits) <= 15:
        return digits
    return f"~{digits[0]}.{digits[1:3]}e+{len(digits) - 1}"


@dataclass(frozen=True)
class Delays:
    """The delays an engine simulates, in iterations, each capped at the run's ``iterations``.

    With updates ``k = 0 .. iterations - 1``, a term ``x(k - d)`` with
    ``d >= iterations`` always reads ``t <= -1``, the initial value, and so
    does ``x(k - iterations)``: capping changes no state, and no buffer needs
    more than ``iterations + 1`` slots however long the latency.  The model
    keeps the true delays (:attr:`~agentsim.model.Model.leader_delay`, ...).

    Attributes
    ----------
    cluster, cluster_self : tuple of int
        ``min(d_a, iterations)`` and ``min(s_a, iterations)`` of each cluster.
    leader, leader_self : int
        ``min(d_C, iterations)`` and ``min(s_C, iterations)``.
    ring : int
        States a history ring keeps: the longest capped delay + 1.
    """

    cluster: tuple[int, ...]
    cluster_self: tuple[int, ...]
    leader: int
    leader_self: int

    @property
    def ring(self) -> int:
        return max((*self.cluster, self.leader)) + 1
