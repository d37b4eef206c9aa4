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

With ``trace=True`` the channels are :class:`~agentsim.engines.des.channels.TracedChannel`
s reporting every message to a :class:`~agentsim.engines.trace.Tap`;
otherwise nothing of the trace is on the run's path.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import simpy

from agentsim.engines.base import Recorder, usable_delays
from agentsim.engines.des.agents import Agent, Rule
from agentsim.engines.des.channels import Channel, Inboxes, TracedChannel
from agentsim.engines.des.scheduler import Scheduler
from agentsim.engines.trace import Tap
from agentsim.model import Model
from agentsim.result import Result
from agentsim.sinks import Sink

__all__ = ["run"]


def run(model: Model, sink: Sink | None = None, trace: bool = False) -> Result:
    """Simulate ``model`` with agent processes and messages; report to ``sink``.

    ``trace``: also record every point-to-point message (:attr:`Result.trace`).
    """
    net = model.network
    env = simpy.Environment()
    recorder = Recorder(model, "des", sink)
    recorder.record(0, model.initial)

    delays = usable_delays(model)
    update = model.algorithm.update(model, delays)
    inboxes = Inboxes(update.senders(), model.initial)
    horizon = model.iterations
    tap = Tap(model.dim) if trace else None
    make = Channel if tap is None else partial(TracedChannel, tap=tap)
    channels = [
        make(env, name, latency, delay, inboxes, update.receivers(name), horizon)
        for name, (latency, delay) in update.channels().items()
    ]
    rule = Rule(update, inboxes)

    ring = delays.ring
    history = np.empty((ring, net.n_agents, model.dim))
    history[:] = model.initial

    def step(k: int) -> None:
        history[(k + 1) % ring] = rule.update(k, history)  # every read done first

    scheduler = Scheduler(
        env,
        model.dt,
        model.iterations,
        update=step,
        observe=lambda k: recorder.record(k, history[k % ring]),
    )
    leaders = set(net.leaders.tolist())
    for i in range(net.n_agents):  # in id order, the order each channel expects its batch
        out = [c for c in channels if c.fanout(i)]
        Agent(i, "leader" if i in leaders else "follower", scheduler, history, out)

    env.run(until=scheduler.process)
    sent = sum(c.sent for c in channels)
    delivered = sum(c.delivered for c in channels)
    messages = {"sent": sent, "delivered": delivered, "in_flight": sent - delivered}
    return recorder.result(messages, None if tap is None else tap.trace())
