"""The event engine: one SimPy process per agent, explicit messages over latency channels.

Every follower and leader is an :class:`~agentsim.agents.Agent` process that
sends its state every iteration; the update phase applies Eq. (1) and (2) to
every agent's own inbox (:class:`~agentsim.agents.FollowerRule`,
:class:`~agentsim.agents.LeaderRule`).
Intra-cluster links (followers to their ``G_a`` neighbours, a leader to its
followers) travel on one :class:`~agentsim.channels.Channel` per distinct
``tau_a``: clusters with the same latency share a medium, so a delivery
event serves all of them.  Leader links (each leader to every leader it is
ever linked to) travel on their own channel, with latency ``tau``.

Delays are capped at the horizon (:func:`~agentsim.engines.base.usable_delays`):
the history ring keeps ``min(max delay, iterations) + 1`` states, and a channel
stores no message that would arrive after the last update (it counts it in flight).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import simpy

from agentsim.agents import Agent, FollowerRule, LeaderRule
from agentsim.channels import Channel, Inboxes
from agentsim.engines.base import Delays, Recorder, Result, usable_delays
from agentsim.model import Model
from agentsim.scheduler import Scheduler
from agentsim.sinks import Sink

__all__ = ["run"]


def _mixing(model: Model) -> tuple[sp.csr_array, np.ndarray]:
    """The follower weights without their diagonal, rows sorted, and the diagonal.

    Row ``i`` of the first holds ``w_ij`` for the ``G_a`` neighbours ``j`` of follower ``i``.
    """
    w = model.network.weight_matrix()
    diagonal = w.diagonal()
    off = (w - sp.diags_array(diagonal)).tocsr()
    off.eliminate_zeros()
    off.sort_indices()
    return off, diagonal


def _wiring(
    model: Model, off: sp.csr_array
) -> tuple[list[list[int]], list[dict[int, list[int]]], dict]:
    """Who listens to whom: inbox senders per agent, receivers per sender per channel."""
    net = model.network
    leaders = net.leaders.tolist()
    union = net.schedule.union()
    senders: list[list[int]] = [[] for _ in range(net.n_agents)]
    cluster_receivers: list[dict[int, list[int]]] = []
    for a in range(net.n_clusters):
        ids = net.followers(a).tolist()
        receivers = {i: off.indices[off.indptr[i] : off.indptr[i + 1]].tolist() for i in ids}
        for i in ids:
            senders[i] = [*receivers[i], leaders[a]]
        receivers[leaders[a]] = ids
        cluster_receivers.append(receivers)
    leader_receivers = {}
    for a in range(net.n_clusters):
        peers = [leaders[b] for b in sorted(union.neighbors(a))]
        senders[leaders[a]] = peers
        leader_receivers[leaders[a]] = peers
    return senders, cluster_receivers, leader_receivers


def run(model: Model, sink: Sink | None = None) -> Result:
    """Simulate ``model`` with agent processes and messages; report to ``sink``."""
    net = model.network
    leaders = net.leaders
    env = simpy.Environment()
    recorder = Recorder(model, "des", sink)
    recorder.record(0, model.initial)

    off, diagonal = _mixing(model)
    senders, cluster_receivers, leader_receivers = _wiring(model, off)
    inboxes = Inboxes(senders, model.initial)
    delays = usable_delays(model)
    horizon = model.iterations
    by_latency: dict[float, list[int]] = {}
    for a, latency in enumerate(model.cluster_latency):
        by_latency.setdefault(latency, []).append(a)
    cluster_channels: list[Channel] = [None] * net.n_clusters  # type: ignore[list-item]
    for latency, clusters in by_latency.items():
        receivers = {s: rx for a in clusters for s, rx in cluster_receivers[a].items()}
        delay = delays.cluster[clusters[0]]
        name = f"clusters at {latency:g} s"
        channel = Channel(env, name, latency, delay, inboxes, receivers, horizon)
        for a in clusters:
            cluster_channels[a] = channel
    leader_channel = Channel(
        env, "leaders", model.leader_latency, delays.leader, inboxes, leader_receivers, horizon
    )
    followers, rule = _follower_rule(model, delays, inboxes, off, diagonal)
    leader_rule = LeaderRule(
        leaders,
        net.leader_matrices,
        net.schedule.at,
        delays.leader_self,
        model.beta,
        inboxes,
    )

    ring = delays.ring
    history = np.empty((ring, net.n_agents, model.dim))
    history[:] = model.initial

    def update(k: int) -> None:
        row = history[(k + 1) % ring]
        new_followers = rule.update(k, history)
        new_leaders = leader_rule.update(k, history)
        row[followers] = new_followers
        row[leaders] = new_leaders

    scheduler = Scheduler(
        env,
        model.dt,
        model.iterations,
        update=update,
        observe=lambda k: recorder.record(k, history[k % ring]),
    )
    for a in range(net.n_clusters):
        for i in net.followers(a).tolist():
            Agent(i, "follower", scheduler, history, [cluster_channels[a]])
        lead = int(leaders[a])
        out = [c for c in (cluster_channels[a], leader_channel) if c.fanout(lead)]
        Agent(lead, "leader", scheduler, history, out)

    env.run(until=scheduler.process)
    channels = [*{id(c): c for c in cluster_channels}.values(), leader_channel]
    sent = sum(c.sent for c in channels)
    delivered = sum(c.delivered for c in channels)
    return recorder.result({"sent": sent, "delivered": delivered, "in_flight": sent - delivered})


def _follower_rule(
    model: Model, delays: Delays, inboxes: Inboxes, off: sp.csr_array, diagonal: np.ndarray
) -> tuple[np.ndarray, FollowerRule]:
    """Eq. (1) for every follower of every cluster, over the inbox layout."""
    net = model.network
    ids = np.flatnonzero(np.isin(np.arange(net.n_agents), net.leaders, invert=True))
    weights = [
        dict(
            zip(
                off.indices[off.indptr[i] : off.indptr[i + 1]].tolist(),
                off.data[off.indptr[i] : off.indptr[i + 1]].tolist(),
                strict=True,
            )
        )
        for i in ids.tolist()
    ]
    self_delays = np.asarray(delays.cluster_self)[net.cluster[ids]]
    leader_of = net.leaders[net.cluster[ids]]
    rule = FollowerRule(ids, weights, diagonal[ids], self_delays, leader_of, model.gamma, inboxes)
    return ids, rule
