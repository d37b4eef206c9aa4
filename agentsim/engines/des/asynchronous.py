"""The event engine with agents on their own clocks (docs/model.md, "Asynchronous clocks").

Every agent is a SimPy process that ticks at its own times, in seconds
(:func:`agentsim.clocks.tick_times`).  At a tick ``t`` agent ``i``

1. **sends** its current state on each of its out-links: the message arrives
   ``L`` seconds later, ``L`` drawn from the link's medium, never rounded to
   any iteration, unless it is lost (loss, an outage of the link) and after
   quantization; under ``"consume"`` and ``"totals"`` the message carries
   the sender's share, the link's coefficient times the state (push-sum);
2. **updates**, after every send at ``t``, with one row of its algorithm's
   rule: its own state (the fresh self term) and, for each in-link, the
   freshest message arrived by ``t`` (before the first, what
   :func:`~agentsim.engines.base.before_start` says), by the receive rule of
   :func:`~agentsim.engines.inbox.receive`.

A message is "arrived by ``t``" when its arrival time is at most ``t`` plus
``1e-9 dt``: the exact-multiple rule of :func:`~agentsim.delays.delay_iterations`,
so clocks of period ``dt`` and offset zero over latencies that are multiples
of ``dt`` give the synchronous trajectory, float rounding notwithstanding.

The ticks are planned from the clocks before the run (:meth:`Batch.plan`):
in time order, ticks of distinct agents within one ``dt`` form a batch,
evaluated at once (sends, then reads at each tick's own time, then every
agent's row), which gives the same states as one tick at a time
(:class:`Batch` says why) at a fraction of the cost.  Each agent's process
waits, tick after tick, on the event of its tick's batch, one event a batch
shared by its agents (as the synchronous scheduler's agents share one event
an iteration), so a tick costs one process resume, not an event of its own.
Events at one time run in this order: the observation (``-1``), then the
ticks (``0``); SimPy orders equal times by priority, and every event is
scheduled at an absolute time (:class:`~agentsim.engines.des.clockwork.Clockwork`).
Deliveries are not events: a link keeps its messages in flight, and the
receiver takes those arrived by its tick.  The trajectory is sampled every
``dt`` seconds, row ``m`` the states at ``m * dt`` before any tick then.
The matrix engine has no asynchronous mode (it refuses it in one line).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import simpy

from agentsim.clocks import tick_times
from agentsim.engines.base import Recorder, inboxes_for, usable_delays
from agentsim.engines.des.clockwork import OBSERVE, SEND, Clockwork
from agentsim.engines.des.wires import Wires
from agentsim.engines.inbox import Inboxes
from agentsim.errors import ModelError
from agentsim.model import Model
from agentsim.result import Result
from agentsim.sinks import Sink

__all__ = ["Batch", "Setup", "check", "run"]


@dataclass
class Setup:
    """What both asynchronous engines (this one and gossip's) start from and end with."""

    model: Model
    env: Clockwork
    recorder: Recorder
    inboxes: Inboxes
    wires: Wires
    state: np.ndarray
    ticks: list[np.ndarray]

    @classmethod
    def of(cls, model: Model, sink: Sink | None, trace: bool) -> Setup:
        """The environment, the recorder (``x(0)`` recorded), the links, the states and
        every agent's ticks, drawn from the clock stream."""
        assert model.clocks is not None, "asynchronous clocks"
        recorder = Recorder(model, "des", sink)
        recorder.record(0, model.initial_state)
        update = model.algorithm.update(model, usable_delays(model))
        inboxes = inboxes_for(model, update)
        leader = np.zeros(model.network.n_agents, dtype=bool)
        leader[model.network.leaders] = True
        rng = np.random.default_rng(model.clock_seed)
        return cls(
            model,
            Clockwork(),
            recorder,
            inboxes,
            Wires(model, update, inboxes, trace),
            np.array(model.initial_state, dtype=float),
            tick_times(model.clocks, leader, model.horizon, rng),
        )

    def result(self, trace: bool) -> Result:
        """The finished run: the channels' reports, their counts and the trace."""
        reports = self.wires.reports(self.model.horizon)
        counts = {
            key: sum(getattr(r, key) for r in reports)
            for key in ("sent", "delivered", "lost", "stale", "in_flight")
        }
        return self.recorder.result(counts, self.wires.trace() if trace else None, reports)


class Batch:
    """Ticks gathered to be evaluated together (:meth:`~agentsim.engines.des.wires.Wires.tick`).

    A tick joins the batch unless its agent is in it already, or it falls in
    another iteration's ``dt`` (another entry of the leader schedule, and a
    sample in between): then the batch is evaluated first.  Evaluating a
    batch is the same as evaluating its ticks one by one, in time order:

    - every tick sends its agent's state before the agent's update, and an
      agent ticks once in a batch, so each send carries what it would;
    - a tick reads the messages arrived by its own time, and a message of the
      batch arrives no sooner than it was sent, so each read sees exactly the
      messages sent before it (at its time too: every send at a time comes
      before every update there), whatever the latencies, 0 included;
    - an update reads only its own agent's state and inbox.

    (``tests/test_asynchronous.py`` holds it against a plain event loop.)
    """

    def __init__(self, wires: Wires, state: np.ndarray, model: Model, sink: Sink):
        self.wires, self.state, self.sink = wires, state, sink
        self.dt, self.last = model.dt, model.iterations - 1
        self.estimate = model.algorithm.estimate
        self.agents: list[int] = []
        self.times: list[float] = []
        self.current = -1
        self.step = 0

    @staticmethod
    def plan(ticks: list[np.ndarray], dt: float, last: int) -> tuple[list[np.ndarray], list]:
        """Every tick's batch, by the rule above, and each batch's first time (seconds).

        ``ticks``: each agent's tick times, ascending.  Returns, per agent, the batch of
        each of its ticks, and per batch its first tick's time.  Ticks are taken in time
        order, ties by agent id; a batch closes at the first tick of an agent already in
        it or of another iteration.
        """
        sizes = [t.size for t in ticks]
        when = np.concatenate(ticks) if ticks else np.zeros(0)
        # stable: ties keep the concatenation's order, by agent id
        order = np.argsort(when, kind="stable")
        step = np.minimum(np.floor(when / dt + 1e-9).astype(np.int64), last)[order]
        first = _batch_starts(order, np.repeat(np.arange(len(ticks)), sizes), step)
        opens = np.zeros(when.size, dtype=np.int64)
        opens[first] = 1
        which = np.empty(when.size, dtype=np.int64)
        which[order] = np.cumsum(opens) - 1
        ptr = np.cumsum([0, *sizes])
        per_agent = [which[ptr[i] : ptr[i + 1]] for i in range(len(ticks))]
        return per_agent, when[order][first].tolist()

    def add(self, agent: int, t: float, b: int, k: int) -> None:
        """``agent`` ticks at ``t`` seconds, in batch ``b`` of iteration ``k``."""
        if b != self.current:
            self.flush()
            self.current, self.step = b, k
        self.agents.append(agent)
        self.times.append(t)

    def flush(self) -> None:
        """Evaluate the batch: every tick's send, then reads and updates."""
        if not self.agents:
            return
        agents = np.array(self.agents, dtype=np.int64)
        times = np.array(self.times)
        self.state[agents] = self.wires.tick(agents, times, self.step, self.state)
        self.agents, self.times = [], []
        if self.sink.wants_ticks:
            for i, t in zip(agents.tolist(), times.tolist(), strict=True):
                self.sink.tick(i, t, self.estimate(self.state[i : i + 1])[0])


def _batch_starts(order: np.ndarray, agent: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Where each batch starts, as positions in the time order ``order`` of the ticks.

    ``agent``: each tick's agent, the ticks grouped by agent, each agent's in time order;
    ``step``: each tick's iteration, in time order.  A batch from position ``s`` closes
    at the first later tick of an agent already in it, the earliest next tick of the
    agent of any tick from ``s`` on (a suffix minimum), or at the first tick of the next
    iteration, whichever comes first: only the walk from batch to batch is a loop.
    """
    n = order.size
    if not n:
        return np.zeros(0, dtype=np.int64)
    at = np.empty(n, dtype=np.int64)  # each tick's position in time order
    at[order] = np.arange(n)
    again = np.full(n, n, dtype=np.int64)  # the position of the agent's next tick (n: none)
    same = agent[1:] == agent[:-1]
    again[at[:-1][same]] = at[1:][same]
    repeat = np.minimum.accumulate(again[::-1])[::-1]
    ends = np.append(np.flatnonzero(np.diff(step)) + 1, n)  # each iteration's end
    closes = np.minimum(repeat, np.repeat(ends, np.diff(ends, prepend=0)))
    starts = [0]
    while (s := closes.item(starts[-1])) < n:
        starts.append(s)
    return np.array(starts, dtype=np.int64)


def check(model: Model) -> None:
    """Refuse, in one line, what the asynchronous engine cannot run."""
    update = model.algorithm.update(model, usable_delays(model))
    if update.mixed(model.algorithm.receive):
        raise ModelError(
            "Model",
            "clocks",
            model.algorithm.name,
            "push-sum leaders in the two-time-scale method run with synchronous clocks only",
        )
    if any(s.delay for s in update.selves):
        raise ModelError(
            "Model", "clocks", model.algorithm.name, "asynchronous clocks need a fresh self term"
        )


def run(model: Model, sink: Sink | None = None, trace: bool = False) -> Result:
    """Simulate ``model`` with every agent on its own clock; report to ``sink`` every ``dt``."""
    if model.clocks is None:
        raise ModelError("Model", "clocks", None, "must be Clocks for the asynchronous engine")
    check(model)
    net = model.network
    setup = Setup.of(model, sink, trace)
    env, recorder, wires, state, ticks = (
        setup.env,
        setup.recorder,
        setup.wires,
        setup.state,
        setup.ticks,
    )
    dt = model.dt
    batch = Batch(wires, state, model, recorder.sink)
    last = model.iterations - 1
    plan, starts = Batch.plan(ticks, dt, last)
    events: dict[int, simpy.Event] = {}

    def batch_event(b: int):
        """The event every tick of batch ``b`` waits on, at its first tick's time.

        The batches' first times increase strictly (an agent never ticks twice at one
        time), and a tick asks for its batch at its agent's previous tick, in an earlier
        batch: so the events fire in batch order, and none is asked for once fired.
        """
        if b not in events:
            event = env.at(starts[b], SEND)

            def fired(_: object) -> None:
                del events[b]

            event.callbacks.append(fired)
            events[b] = event
        return events[b]

    def agent(i: int, times: np.ndarray, batches: np.ndarray):
        down = wires.outages(i)
        steps = np.minimum(np.floor(times / dt + 1e-9).astype(np.int64), last).tolist()
        for t, b, k in zip(times.tolist(), batches.tolist(), steps, strict=True):
            yield batch_event(b)
            if down and any(start <= t < end for start, end in down):
                continue
            batch.add(i, t, b, k)

    def observe():
        for m in range(1, model.iterations + 1):
            t = m * dt
            yield env.at(t, OBSERVE)
            batch.flush()  # every tick before t
            recorder.record(m, state.copy(), wires.transit(t) if recorder.own else None)

    for i in range(net.n_agents):
        env.process(agent(i, ticks[i], plan[i]))
    env.run(until=env.process(observe()))
    return setup.result(trace)
