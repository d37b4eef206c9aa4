"""The matrix engine: the same model as a vectorised recursion (Eq. (3) and its follower twin).

States live in a ring of ``min(max delay, iterations) + 1`` arrays of shape ``(N, dim)``
(the delays capped at the horizon, :func:`~agentsim.engines.base.usable_delays`);
slot ``k % H`` holds ``x(k)`` and, before it is first written, ``x(0)``, which is
the model's value of ``x(t)`` for ``t <= 0``.  Each iteration's new state is a
fresh array put in its slot, never written in place, so no slot is shared.
Followers are grouped by their cluster's delay, so the Python loop runs over
distinct delays, never over agents.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from agentsim.engines.base import Delays, Recorder, Result, usable_delays
from agentsim.model import Model
from agentsim.sinks import Sink

__all__ = ["run"]


def _follower_groups(
    model: Model, delays: Delays
) -> list[tuple[int, int, sp.csr_array, np.ndarray | None]]:
    """Eq. (1) as ``A @ x(k - d) + b * x(k - s)`` per distinct ``(d, s)`` of the clusters.

    ``A`` is ``(N, N)`` and zero outside the group's follower rows:
    ``(1 - gamma) w_ij`` off the diagonal and ``gamma`` in the column of each
    follower's leader; when ``s == d`` (the delayed reading) the self term
    ``(1 - gamma) w_ii`` joins ``A``'s diagonal and ``b`` is None.
    """
    net = model.network
    n, gamma = net.n_agents, model.gamma
    w = net.weight_matrix()
    diag = w.diagonal()
    leader_of = net.leaders[net.cluster]
    groups = []
    pairs = list(zip(delays.cluster, delays.cluster_self, strict=True))
    for d, s in sorted(set(pairs)):
        clusters = [a for a in range(net.n_clusters) if pairs[a] == (d, s)]
        rows = np.concatenate([net.followers(a) for a in clusters]).astype(int)
        if not rows.size:
            continue
        keep = sp.diags_array(np.isin(np.arange(n), rows).astype(float))
        pull = sp.csr_array((np.full(rows.size, gamma), (rows, leader_of[rows])), shape=(n, n))
        mixing = (1.0 - gamma) * (keep @ (w - sp.diags_array(diag))) + pull
        self_weight = (1.0 - gamma) * diag * np.isin(np.arange(n), rows)
        if s == d:
            groups.append((d, s, (mixing + sp.diags_array(self_weight)).tocsr(), None))
        else:
            groups.append((d, s, mixing.tocsr(), self_weight[:, None]))
    return groups


def run(model: Model, sink: Sink | None = None) -> Result:
    """Simulate ``model`` as a matrix recursion; report to ``sink``."""
    net = model.network
    leaders = net.leaders
    recorder = Recorder(model, "matrix", sink)
    recorder.record(0, model.initial)

    delays = usable_delays(model)
    ring = delays.ring
    buf = [model.initial.astype(float)] * ring  # row k % ring is x(k); x(0) until written
    groups = _follower_groups(model, delays)
    v_diag = [v.diagonal()[:, None] for v in net.leader_matrices]
    v_off = [(v - sp.diags_array(v.diagonal())).tocsr() for v in net.leader_matrices]
    d_c, s_c = delays.leader, delays.leader_self
    b = model.beta

    for k in range(model.iterations):
        new = None
        for d, s, mixing, self_weight in groups:
            term = mixing @ buf[(k - d) % ring]
            if self_weight is not None:
                term += self_weight * buf[(k - s) % ring]
            new = term if new is None else new + term
        if new is None:  # no followers at all
            new = np.zeros_like(buf[0])
        p = net.schedule.at[k]
        mix = v_diag[p] * buf[(k - s_c) % ring][leaders] + v_off[p] @ buf[(k - d_c) % ring][leaders]
        new[leaders] = (1.0 - b) * buf[k % ring][leaders] + b * mix
        buf[(k + 1) % ring] = new  # after every read: this slot held x(k - max delay)
        recorder.record(k + 1, new)
    return recorder.result()
