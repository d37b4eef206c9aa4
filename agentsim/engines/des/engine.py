"""The event engine: one SimPy process per agent, explicit messages over latency channels.

Every follower and leader is an :class:`~agentsim.engines.des.agents.Agent` process that
sends its state every iteration; the update phase applies the model's
algorithm to every agent's own inbox and history (:class:`~agentsim.engines.des.agents.Rule`).
Everything is derived from the algorithm's terms
(:class:`~agentsim.algorithms.terms.LinearUpdate`): one
:class:`~agentsim.engines.des.channels.Channel` per message term's channel (the
intra-cluster links of the clusters that share one ``tau_a``, so a delivery
event serves all of them; the leader links, with latency ``tau``), whose
routes are the term's links, and the inbox layout.

Delays are capped at the horizon (:func:`~agentsim.engines.base.usable_delays`):
the history ring keeps ``min(max delay, iterations) + 1`` states, and a channel
stores no message that would arrive after the last update (it counts it in flight).

When the channels are not the paper's (:attr:`~agentsim.model.Model.ideal_channels`
is false), every channel is a :class:`~agentsim.engines.des.links.LinkChannel`
drawing from the channel stream, agents with outages are
:class:`~agentsim.engines.des.agents.FaultyAgent` s, and the update keeps
the state of the agents that are down.

With ``trace=True`` the constant channels are :class:`~agentsim.engines.des.channels.TracedChannel`
s reporting every message to a :class:`~agentsim.engines.trace.Tap`;
otherwise nothing of the trace is on the run's path.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import simpy

from agentsim.channels.report import constant_reports, totals
from agentsim.engines.base import (
    Recorder,
    history_ring,
    inboxes_for,
    link_stream,
    usable_delays,
)
from agentsim.engines.des import asynchronous, gossip
from agentsim.engines.des.agents import Agent, FaultyAgent
from agentsim.engines.des.channels import Channel, TracedChannel
from agentsim.engines.des.links import LinkChannel
from agentsim.engines.des.scheduler import Scheduler
from agentsim.engines.inbox import Rule
from agentsim.engines.trace import Chunks, Tap
from agentsim.model import Model
from agentsim.result import Result
from agentsim.sinks import Sink

__all__ = ["nbytes", "run"]

# Measured with tracemalloc (peak traced bytes of ``simulate`` on a built model,
# Python 3.12, numpy 2), fitted as a * agents + b * edges over ring and complete
# follower graphs of 4,000 and 40,000 agents in clusters of 80 and one cluster
# of 1,000 and 2,000 followers; rounded up.
#: Python objects per agent (SimPy process, Agent, routes): measured ~1,250.
AGENT_BYTES = 1_300
#: Per follower-graph edge (wiring lists, weight dicts, CSR): measured ~560-585.
EDGE_BYTES = 600
#: Per message in flight (a Message tuple, a numpy view of a ring row, its batch
#: slot): measured ~180-200 from runs of 4,000 agents with delays of 10 and 50.
MESSAGE_BYTES = 200


def nbytes(agents: int, edges: int, in_flight: int = 0) -> int:
    """Bytes of Python objects the engine makes for ``agents`` agents and ``edges`` edges.

    ``in_flight``: messages on the channels at once.  Its arrays (the inboxes,
    the history) are not included: :meth:`Inboxes.nbytes`, the caller's ring.
    """
    return agents * AGENT_BYTES + edges * EDGE_BYTES + in_flight * MESSAGE_BYTES


def run(model: Model, sink: Sink | None = None, trace: bool = False) -> Result:
    """Simulate ``model`` with agent processes and messages; report to ``sink``.

    ``trace``: also record every point-to-point message (:attr:`Result.trace`).
    With asynchronous clocks (:attr:`~agentsim.model.Model.clocks`) every agent
    ticks on its own: :func:`agentsim.engines.des.asynchronous.run`.
    """
    if model.asynchronous:
        own = gossip.run if model.algorithm.name == "gossip" else asynchronous.run
        return own(model, sink, trace)
    net = model.network
    env = simpy.Environment()
    recorder = Recorder(model, "des", sink)
    recorder.record(0, model.initial_state)

    delays = usable_delays(model)
    update = model.algorithm.update(model, delays)
    policy = model.algorithm.receive
    policies = update.policies(policy)
    inboxes = inboxes_for(model, update)
    horizon = model.iterations
    # The senders apply the coefficients under "consume" and "totals": every link, then,
    # carries its own value, which only the link channels compute.
    links = not model.ideal_channels or policy != "freshest" or update.mixed(policy)
    stream = link_stream(model, update, inboxes) if links else None
    tap = Tap(model.dim, model.dt) if trace and stream is None else None
    chunks = None
    make: Callable[..., Channel]
    if stream is not None:
        columns = model.columns
        chunks = (
            Chunks(stream.channel, stream.sender, stream.receiver, columns, model.dt, stream.fifo)
            if trace
            else None
        )
        make = partial(LinkChannel, stream=stream, chunks=chunks, update=update)
        channels: list[Channel] = [
            make(env, n, latency, d, inboxes, update.receivers(n), horizon, policy=policies[n])
            for n, (latency, d) in update.channels().items()
        ]
    else:
        make = Channel if tap is None else partial(TracedChannel, tap=tap)
        channels = [
            make(env, name, latency, delay, inboxes, update.receivers(name), horizon)
            for name, (latency, delay) in update.channels().items()
        ]
    rule = Rule(update, inboxes)

    ring = delays.ring
    history = history_ring(model, ring)

    def step(k: int) -> None:
        history[(k + 1) % ring] = rule.update(k, history)  # every read done first

    def frozen_step(k: int) -> None:
        assert stream is not None
        down = stream.down(k)
        new = rule.update(k, history, down)
        if down.size:
            new[down] = history[k % ring][down]
        history[(k + 1) % ring] = new

    outboxes = [c.outbox for c in channels if isinstance(c, LinkChannel) and c.outbox is not None]

    def observe(k: int) -> None:
        transit = None
        if outboxes and recorder.own:
            transit = sum(box.sent for box in outboxes) - rule.consumed
        recorder.record(k, history[k % ring], transit)

    scheduler = Scheduler(
        env,
        model.dt,
        model.iterations,
        update=step if stream is None or not stream.frozen_agents.size else frozen_step,
        observe=observe,
        begin=None if stream is None else stream.draw,
    )
    leaders = set(net.leaders.tolist())
    for i in range(net.n_agents):  # in id order, the order each channel expects its batch
        out = [c for c in channels if c.fanout(i)]
        role = "leader" if i in leaders else "follower"
        outages = [] if stream is None else stream.outages(i)
        if outages:
            FaultyAgent(i, role, scheduler, history, out, outages)
        else:
            Agent(i, role, scheduler, history, out)

    env.run(until=scheduler.process)
    if stream is not None:
        reports = stream.log.reports()
        traced = None if chunks is None else chunks.trace()
        return recorder.result(totals(reports), traced, reports)
    sent = sum(c.sent for c in channels)
    delivered = sum(c.delivered for c in channels)
    messages = {"sent": sent, "delivered": delivered, "in_flight": sent - delivered}
    reports = constant_reports(update.constant_channels(), horizon)
    return recorder.result(messages, None if tap is None else tap.trace(), reports)
