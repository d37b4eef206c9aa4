"""The event engine: one SimPy process per agent, explicit messages over latency channels.

Every follower and leader is an :class:`~agentsim.agents.Agent` process.
There is one :class:`~agentsim.channels.Channel` per cluster (latency
``tau_a``), carrying followers' states to their ``G_a`` neighbours and the
leader's state to its followers, and one for the leaders (latency ``tau``),
carrying each leader's state to every leader it is ever linked to.
"""

from __future__ import annotations

import numpy as np
import simpy

from agentsim.agents import Follower, Leader
from agentsim.channels import Channel, Inboxes
from agentsim.engines.base import Recorder, Result
from agentsim.model import Model
from agentsim.scheduler import Scheduler
from agentsim.sinks import Sink

__all__ = ["run"]


def _wiring(model: Model) -> tuple[list[list[int]], list[dict[int, list[int]]], dict]:
    """Who listens to whom: inbox senders per agent, receivers per sender per channel."""
    net = model.network
    leaders = net.leaders.tolist()
    union = net.schedule.union()
    senders: list[list[int]] = [[] for _ in range(net.n_agents)]
    cluster_receivers: list[dict[int, list[int]]] = []
    for a, g in enumerate(net.follower_graphs):
        ids = net.followers(a).tolist()
        receivers = {ids[i]: [ids[j] for j in sorted(g.neighbors(i))] for i in range(len(ids))}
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

    ring = model.max_delay + 1
    history = np.empty((ring, net.n_agents, model.dim))
    history[:] = model.initial
    scheduler = Scheduler(
        env, model.dt, model.iterations, observe=lambda k: recorder.record(k, history[k % ring])
    )

    senders, cluster_receivers, leader_receivers = _wiring(model)
    inboxes = Inboxes(senders, model.initial)
    cluster_channels = [
        Channel(env, f"cluster {a}", model.cluster_latency[a], model.cluster_delay[a], inboxes, rx)
        for a, rx in enumerate(cluster_receivers)
    ]
    leader_channel = Channel(
        env, "leaders", model.leader_latency, model.leader_delay, inboxes, leader_receivers
    )

    for a in range(net.n_clusters):
        w = net.follower_weights[a]
        g = net.follower_graphs[a]
        for local, i in enumerate(net.followers(a).tolist()):
            neighbours = sorted(g.neighbors(local))
            Follower(
                i,
                scheduler,
                history[:, i],
                model.cluster_self_delay[a],
                inboxes,
                [cluster_channels[a]],
                weights=w[local, neighbours],
                self_weight=w[local, local],
                gamma=model.gamma,
            )
        peers = sorted(net.schedule.union().neighbors(a))
        out = [
            c
            for c, rx in (
                (cluster_channels[a], cluster_receivers[a]),
                (leader_channel, leader_receivers),
            )
            if rx[int(leaders[a])]
        ]
        Leader(
            int(leaders[a]),
            scheduler,
            history[:, leaders[a]],
            model.leader_self_delay,
            inboxes,
            out,
            weights=net.leader_weights[:, a, peers],
            self_weights=net.leader_weights[:, a, a],
            graph_at=net.schedule.at,
            beta=model.beta,
        )

    env.run(until=scheduler.process)
    channels = [*cluster_channels, leader_channel]
    sent = sum(c.sent for c in channels)
    delivered = sum(c.delivered for c in channels)
    return recorder.result({"sent": sent, "delivered": delivered, "in_flight": sent - delivered})
