"""The matrix engine: the same model as a vectorised recursion (Eq. (3) and its follower twin).

States live in a ring buffer of ``max delay + 1`` rows of shape ``(N, dim)``;
row ``k % H`` holds ``x(k)`` and, before it is first written, ``x(0)``, which is
the model's value of ``x(t)`` for ``t <= 0``.  Followers are grouped by their
cluster's delay, so the Python loop runs over distinct delays, never over
agents.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from agentsim.engines.base import Recorder, Result
from agentsim.model import Model
from agentsim.sinks import Sink

__all__ = ["run"]


def _follower_groups(model: Model) -> list[tuple[int, int, np.ndarray, sp.csr_array, np.ndarray]]:
    """Per distinct cluster delay ``d``: ``(d, s, rows, off-diagonal W rows, diagonal)``."""
    net = model.network
    w = net.weight_matrix()
    diag = w.diagonal()
    off = (w - sp.diags_array(diag)).tocsr()
    groups = []
    for d, s in sorted(set(zip(model.cluster_delay, model.cluster_self_delay, strict=True))):
        clusters = [
            a
            for a in range(net.n_clusters)
            if (model.cluster_delay[a], model.cluster_self_delay[a]) == (d, s)
        ]
        rows = np.concatenate([net.followers(a) for a in clusters]).astype(int)
        if rows.size:
            groups.append((d, s, rows, off[rows], diag[rows][:, None]))
    return groups


def run(model: Model, sink: Sink | None = None) -> Result:
    """Simulate ``model`` as a matrix recursion; report to ``sink``."""
    net = model.network
    leaders = net.leaders
    leader_of = leaders[net.cluster]
    recorder = Recorder(model, "matrix", sink)
    recorder.record(0, model.initial)

    ring = model.max_delay + 1
    buf = np.empty((ring, net.n_agents, model.dim))
    buf[:] = model.initial
    groups = _follower_groups(model)
    v_diag = np.stack([np.diag(v) for v in net.leader_weights])[:, :, None]
    v_off = np.stack([v - np.diag(np.diag(v)) for v in net.leader_weights])
    d_c, s_c = model.leader_delay, model.leader_self_delay
    g, b = model.gamma, model.beta

    for k in range(model.iterations):
        now = buf[k % ring]
        new = np.empty_like(now)
        for d, s, rows, off, diag in groups:
            past = buf[(k - d) % ring]
            own = buf[(k - s) % ring][rows]
            new[rows] = (1.0 - g) * (diag * own + off @ past) + g * past[leader_of[rows]]
        p = net.schedule.at[k]
        mix = v_diag[p] * buf[(k - s_c) % ring][leaders] + v_off[p] @ buf[(k - d_c) % ring][leaders]
        new[leaders] = (1.0 - b) * now[leaders] + b * mix
        buf[(k + 1) % ring] = new
        recorder.record(k + 1, new)
    return recorder.result()
