"""Where the network agrees: the exact agreement value of a linear delayed update.

The paper proves that the agents agree, not on what (docs/model.md, "Where
the network agrees").  Write the update as ``x(k+1) = sum_d C_d x(k - d)``
(:class:`~agentsim.algorithms.terms.LinearUpdate`, every term with one fixed
matrix) and let ``R`` be the agents that hear no one outside themselves: the
leaders of the two-time-scale method, everyone in ``flat``.  With ``pi`` the
left Perron vector of ``C = sum_d C_d`` on ``R`` (``pi^T C = pi^T``; all ones
when ``C`` is column-stochastic, as with symmetric doubly stochastic weights)::

    Q(k) = pi^T x(k) + sum_d pi^T C_d sum_{s = k-d}^{k-1} x(s)

never changes, so if ``R`` agrees, it agrees on ``c = Q(0) / sum_b mu_b``
with ``mu = pi + sum_d d C_d^T pi``; ``Q(0)`` reads ``x(s)`` for ``s < 0`` from
``[initial] history`` (``p`` or 0).  Everyone else only tracks ``R`` and ends
at ``c`` too.  Delays here are the true ones, in iterations.

It does not apply to a switching or random leader graph, drawn latencies,
loss, outages or quantization: :func:`agreement` then says why in one phrase,
as the bounds do.

>>> import numpy as np
>>> from agentsim.analysis.agreement import settle
>>> c = [np.array([[0.0, 0.5], [0.5, 0.0]])]  # two agents averaging, one step late
>>> settle([np.eye(2) * 0.5, c[0]], [0, 1], np.array([[1.0], [3.0]]), "initial").tolist()
[2.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import spsolve

from agentsim.algorithms.general import GeneralUpdate
from agentsim.analysis.assumptions import fault_reason, medium_reasons
from agentsim.channels.spec import AgentFault, Bernoulli, LinkFault
from agentsim.delays import Delays, iterations_text

if TYPE_CHECKING:
    from agentsim.model import Model

__all__ = ["Agreement", "agreement", "deciders", "distance", "settle"]

#: A relative shift below this is rounding (:meth:`Agreement.describe`).
ROUNDING = 1e-9

#: The longest delay, iterations, whose multiples the closed form computes exactly in floats.
LONGEST = 2**53

#: Column sums within this of 1 make ``pi`` all ones (exactly, with no solve).
COLUMN_TOLERANCE = 1e-12


@dataclass(frozen=True)
class Agreement:
    """The value a run's agents agree on, if they agree, and the average it is measured from.

    Attributes
    ----------
    applies : bool
        Whether the closed form holds for the model.
    value : numpy.ndarray, shape (dim,), or None
        ``c``, per state component; None when it does not apply.
    initial_average : numpy.ndarray, shape (dim,)
        The average of the initial values of the agents that decide ``c``
        (the leaders, or everyone for ``flat``).
    reason : str or None
        Why it does not apply, one phrase naming the key; None when it does.
    """

    applies: bool
    value: np.ndarray | None
    initial_average: np.ndarray
    reason: str | None = None

    @property
    def shift(self) -> float | None:
        """``||c - average|| / ||average||``; None when it does not apply or the average is 0."""
        if self.value is None:
            return None
        scale = float(np.linalg.norm(self.initial_average))
        if scale == 0.0:
            return None
        return float(np.linalg.norm(self.value - self.initial_average)) / scale

    def as_dict(self) -> dict:
        """``summary.json``'s ``theory.agreement``."""
        return {
            "applies": self.applies,
            "value": None if self.value is None else self.value.tolist(),
            "initial_average": self.initial_average.tolist(),
            "reason": self.reason,
        }

    def describe(self) -> str:
        """One line for ``check`` and ``run``.

        >>> a = Agreement(True, np.array([1.0479]), np.array([0.9702]))
        >>> a.describe()
        'agents agree on 1.0479 (their initial average 0.9702, shifted by 8.01%)'
        >>> Agreement(False, None, np.array([0.5]), "loss").describe()
        'the closed form does not apply: loss (initial average 0.5)'
        """
        average = _vector(self.initial_average)
        if self.value is None:
            return f"the closed form does not apply: {self.reason} (initial average {average})"
        shift = self.shift
        if shift is None:
            moved = ""
        elif shift < ROUNDING:
            moved = ", the same to rounding"
        else:
            moved = f", shifted by {100 * shift:.3g}%"
        return f"agents agree on {_vector(self.value)} (their initial average {average}{moved})"


def _vector(v: np.ndarray) -> str:
    """``0.97`` for one component, ``[0.97, 1.2]`` for several (5 significant digits)."""
    parts = [f"{x:.5g}" for x in v.tolist()]
    return parts[0] if len(parts) == 1 else "[" + ", ".join(parts) + "]"


def deciders(total: sp.csr_array) -> np.ndarray | None:
    """The agents that hear no one outside themselves, if they are one strongly connected class.

    ``total[i, j] != 0`` means ``i`` hears ``j``.  None when there are several
    such classes (then the network does not agree on one value).

    >>> deciders(sp.csr_array(np.array([[1.0, 0.0], [0.5, 0.5]]))).tolist()
    [0]
    """
    n, label = connected_components(total, directed=True, connection="strong")
    coo = sp.coo_array(total)
    across = label[coo.row] != label[coo.col]
    heard = np.zeros(n, dtype=bool)
    heard[label[coo.row[across]]] = True  # the class of i hears someone outside it
    roots = np.flatnonzero(~heard)
    if roots.size != 1:
        return None
    return np.flatnonzero(label == roots[0])


def _perron(total: sp.csr_array) -> np.ndarray:
    """``pi`` with ``pi^T total = pi^T``: ones if ``total`` is column-stochastic, else solved.

    Normalised to sum to the number of agents, so that it is all ones in the
    column-stochastic case.
    """
    n = total.shape[0]
    if np.all(np.abs(np.asarray(total.sum(axis=0)).ravel() - 1.0) <= COLUMN_TOLERANCE):
        return np.ones(n)
    system = sp.lil_array(sp.eye_array(n) - total.T)
    system[0, :] = np.ones(n)
    rhs = np.zeros(n)
    rhs[0] = float(n)
    return np.asarray(spsolve(sp.csc_array(system), rhs), dtype=float).ravel()


def settle(
    matrices: Sequence[np.ndarray | sp.csr_array],
    delays: Sequence[int],
    initial: np.ndarray,
    history: str,
) -> np.ndarray:
    """``c = Q(0) / sum mu`` for ``x(k+1) = sum_q matrices[q] x(k - delays[q])`` on one class.

    ``initial`` is ``(n, dim)``; ``history`` is ``"initial"`` (``x(s) = p`` for
    ``s < 0``) or ``"zero"``.  The class must be closed (rows sum to 1 over it).
    """
    parts = [sp.csr_array(m) for m in matrices]
    total = _sum(parts)
    pi = _perron(total)
    q0 = pi @ initial
    mu = pi.copy()
    for m, d in zip(parts, delays, strict=True):
        if d == 0:
            continue
        weight = m.T @ pi  # (pi^T C_d)_b
        mu += float(d) * weight
        if history == "initial":
            q0 = q0 + float(d) * (weight @ initial)
    return np.asarray(q0 / mu.sum(), dtype=float)


def _sum(parts: Sequence[sp.csr_array]) -> sp.csr_array:
    """The sum of sparse arrays of one shape (at least one)."""
    total = parts[0]
    for m in parts[1:]:
        total = sp.csr_array(total + m)
    return total


def _reason(model: Model) -> str | None:
    """Why the closed form does not hold for ``model``'s graph and channels, or None."""
    used = np.unique(model.network.schedule.at)
    if used.size > 1:
        return (
            f"the leader graph changes during the run ({used.size} graphs), "
            "and the closed form needs a fixed one"
        )
    if model.max_delay > LONGEST:
        return (
            f"a delay of {iterations_text(model.max_delay)} iterations is beyond the "
            "closed form's floating-point arithmetic"
        )
    clusters, leaders = model.media
    reasons = [*medium_reasons("leaders", [leaders]), *medium_reasons("clusters", clusters)]
    if (fault := fault_reason(model.faults)) is not None:
        reasons.append(fault)
    return reasons[0] if reasons else None


def agreement(model: Model) -> Agreement:
    """The exact agreement value of ``model``'s run, or why it has none (module docstring)."""
    if model.algorithm.receive != "freshest":
        return _conserved(model)
    if getattr(model.algorithm, "push_sum_leaders", False):  # conserved on any clocks
        return _conserved(model, leaders=True)
    if model.clocks is not None:
        return _asynchronous(model)
    update = model.algorithm.update(
        model,
        Delays(
            model.cluster_delay,
            model.cluster_self_delay,
            model.leader_delay,
            model.leader_self_delay,
        ),
    )
    if isinstance(update, GeneralUpdate):
        reason = f"{model.algorithm.name}'s update is not linear, and the closed form needs one"
        return Agreement(False, None, model.initial.mean(axis=0), reason)
    merged = [
        (delay, ms[0 if at is None else int(at[0])] if len(ms) > 1 else ms[0])
        for delay, ms, at in update.merged()
    ]
    ids = deciders(_sum([sp.csr_array(m) for _, m in merged]))
    everyone = model.initial.mean(axis=0)
    if ids is None:
        reason = "the network has several groups that hear no one outside them"
        return Agreement(False, None, everyone, reason)
    average = model.initial[ids].mean(axis=0)
    why = _reason(model)
    if why is not None:
        return Agreement(False, None, average, why)
    blocks = [sp.csr_array(m)[ids][:, ids] for _, m in merged]
    value = settle(blocks, [d for d, _ in merged], model.initial[ids], model.history)
    return Agreement(True, value, average)


def _asynchronous(model: Model) -> Agreement:
    """With asynchronous clocks: gossip over instant links keeps the mean, so the agents
    agree on the exact average; no closed form otherwise."""
    average = model.initial.mean(axis=0)
    clusters, leaders = model.media
    instant = all(m.ideal and m.latency.nominal == 0 for m in (*clusters, leaders))
    if model.algorithm.name == "gossip":
        if instant and not model.faults:
            return Agreement(True, average, average)
        return Agreement(
            False,
            None,
            average,
            "gossip's exchanges over latency, loss or outages overlap and move the mean",
        )
    reason = (
        'time.clock = "asynchronous": the closed form is for the synchronous iteration, '
        "every agent updating at every step"
    )
    return Agreement(False, None, average, reason)


def _conserved(model: Model, leaders: bool = False) -> Agreement:
    """Push-sum's value: the exact average of ``x(0)``, by construction, while no mass is lost.

    Plain push-sum loses the mass of every lost message; the robust variant
    loses none (a later total carries it) unless a channel never delivers.
    Rounded messages lose mass either way; drawn latencies, a switching
    leader graph and outages that end lose none.

    ``leaders``: the two-time-scale method with push-sum leaders, whose
    leaders agree on the exact average of *their* initial values (the mass
    is the leaders' only, on the leaders' channel) and whose followers track
    them (an agent down for good never does).
    """
    ids = model.network.leaders if leaders else slice(None)
    average = model.initial[ids].mean(axis=0)
    clusters, medium = model.media
    if leaders:
        robust = getattr(model.algorithm, "robust", False)
        channels = [("leaders", [medium])]
    else:
        robust = model.algorithm.receive == "totals"
        channels = [("leaders", [medium]), ("clusters", list(clusters))]
    features = ("quantize",) if robust else ("loss", "quantize")
    reasons = [r for name, media in channels for r in medium_reasons(name, media, features)]
    if robust:
        reasons += [
            f"{name}.loss = 1: a channel that never delivers keeps its totals"
            for name, media in channels
            if any(isinstance(m.loss, Bernoulli) and m.loss.p >= 1.0 for m in media)
        ]
    lost = [f for f in model.faults if isinstance(f, LinkFault)] if not robust else []
    if leaders:  # only a leader link carries mass
        lead = set(model.network.leaders.tolist())
        lost = [f for f in lost if f.a in lead and f.b in lead]
    forever = [f for f in model.faults if isinstance(f, AgentFault) and f.end == float("inf")]
    if lost or forever:
        reasons.append(fault_reason([*lost, *forever]) or "")
    if reasons:
        return Agreement(False, None, average, f"{reasons[0]}, so push-sum loses mass")
    return Agreement(True, average, average)


def distance(predicted: Agreement, final: np.ndarray) -> float | None:
    """The largest distance ``max_i ||x_i - c||`` of the states ``final`` ``(N, dim)`` from
    the predicted value; None when it does not apply.  ``[expect] agreement_max`` checks it.

    >>> distance(Agreement(True, np.array([1.0]), np.array([1.0])), np.array([[1.0], [1.5]]))
    0.5
    """
    if predicted.value is None:
        return None
    return float(np.max(np.linalg.norm(final - predicted.value, axis=1)))
