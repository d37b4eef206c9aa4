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
(:class:`Batch` says why) at a fraction of the cost.  Every agent is a
SimPy process, its clock: at each of its ticks (those not in an outage) it
wakes on its batch's event, one event a batch shared by its agents (as the
synchronous scheduler's agents share one event an iteration), and joins
the batch; the last to join evaluates it, every agent of it at once.  So a
tick costs one process resume, not an event of its own.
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
from itertools import pairwise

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

__all__ = ["Batch", "Plan", "Setup", "check", "run"]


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


@dataclass(frozen=True)
class Plan:
    """Every batch of a run (:meth:`Batch.plan`), in the order they are evaluated.

    Attributes
    ----------
    start : list of float
        Seconds: each batch's first tick, its event's time.
    step : list of int
        Each batch's iteration (every tick of a batch falls in it).
    ptr : numpy.ndarray of int, shape (batches + 1,)
        Batch ``b`` is the ticks ``ptr[b] : ptr[b + 1]`` of ``agent`` and ``time``.
    agent, time : numpy.ndarray, shape (ticks,)
        The agent and the time (seconds) of every tick that is evaluated (an agent that
        is down at a tick does not tick), batch after batch, each batch in its order.
    """

    start: list[float]
    step: list[int]
    ptr: np.ndarray
    agent: np.ndarray
    time: np.ndarray

    def of_agents(self, n: int) -> list[list[int]]:
        """For each of the ``n`` agents, the batches of its evaluated ticks, in order."""
        batch = np.repeat(np.arange(len(self.start)), np.diff(self.ptr))
        order = np.argsort(self.agent, kind="stable")  # by agent, each in batch order
        cuts = np.cumsum(np.bincount(self.agent, minlength=n))[:-1]
        return [part.tolist() for part in np.split(batch[order], cuts)]


class Batch:
    """Ticks evaluated together (:meth:`~agentsim.engines.des.wires.Wires.tick`).

    Ticks are taken in time order, ties by agent id: a tick joins the batch
    unless its agent is in it already, or it falls in another iteration's
    ``dt`` (another entry of the leader schedule, and a sample in between):
    then a new batch starts.  Evaluating a batch is the same as evaluating its
    ticks one by one, in time order:

    - every tick sends its agent's state before the agent's update, and an
      agent ticks once in a batch, so each send carries what it would;
    - a tick reads the messages arrived by its own time, and a message of the
      batch arrives no sooner than it was sent, so each read sees exactly the
      messages sent before it (at its time too: every send at a time comes
      before every update there), whatever the latencies, 0 included;
    - an update reads only its own agent's state and inbox.

    (``tests/test_asynchronous.py`` holds it against a plain event loop.)

    A batch lists its agents in the order of their previous ticks: first those
    ticking for the first time, by id, then the others as their previous ticks
    were listed, batch after batch.  The list orders the channel stream's
    draws and the sums over a batch.  It is the order in which the agents'
    processes come to wait on the batch's event, each from its tick before
    (those starting from the start, by id), counting a tick in an outage as
    a tick; the results do not depend on the order the processes wake in.
    """

    def __init__(self, wires: Wires, state: np.ndarray, model: Model, sink: Sink, plan: Plan):
        self.wires, self.state, self.sink, self.batches = wires, state, sink, plan
        self.estimate = model.algorithm.estimate
        self.joined = 0  # agents of the batch being joined that have woken
        self.sizes = np.diff(plan.ptr).tolist()

    @staticmethod
    def plan(
        ticks: list[np.ndarray], dt: float, last: int, down: list[list[tuple[float, float]]]
    ) -> Plan:
        """The batches of ``ticks``, by the rules above, each listed in its order.

        ``ticks``: each agent's tick times, ascending (seconds); ``dt``: seconds per
        iteration, ``last`` the last one; ``down``: each agent's outages ``[start, end)``
        in seconds (:meth:`~agentsim.engines.des.wires.Wires.outages`), in which its
        ticks are listed for the order but not evaluated.  The work is a few sorts and
        passes over every tick, with one step a batch in Python (none a tick).
        """
        sizes = [t.size for t in ticks]
        when = np.concatenate(ticks) if ticks else np.zeros(0)
        agent = np.repeat(np.arange(len(ticks)), sizes)
        order = np.argsort(when)
        if (np.diff(when[order]) == 0).any():  # ties by agent id: the concatenation's order
            order = np.argsort(when, kind="stable")
        step = np.minimum(np.floor(when / dt + 1e-9).astype(np.int64), last)[order]
        again = _next_ticks(order, agent)
        first = _batch_starts(again, step)
        listed = order[_listing(first, again, agent[order], len(ticks))]
        live = ~_outages(when, agent, sizes, down)[listed]
        # a batch keeps its place in the list: ticks first[b] .. first[b + 1] - 1
        batch = np.repeat(np.arange(first.size), np.diff(first, append=when.size))
        ptr = np.cumsum([0, *np.bincount(batch[live], minlength=first.size).tolist()])
        listed = listed[live]
        return Plan(
            when[order[first]].tolist(), step[first].tolist(), ptr, agent[listed], when[listed]
        )

    def join(self, b: int) -> None:
        """One more agent of batch ``b`` has woken at its tick; the last evaluates it."""
        self.joined += 1
        if self.joined == self.sizes[b]:
            self.joined = 0
            self.evaluate(b)

    def evaluate(self, b: int) -> None:
        """Evaluate batch ``b``: every tick's send, then reads and updates."""
        lo, hi = self.batches.ptr[b], self.batches.ptr[b + 1]
        if lo == hi:
            return
        agents, times = self.batches.agent[lo:hi], self.batches.time[lo:hi]
        self.state[agents] = self.wires.tick(agents, times, self.batches.step[b], self.state)
        if self.sink.wants_ticks:
            for i, t in zip(agents.tolist(), times.tolist(), strict=True):
                self.sink.tick(i, t, self.estimate(self.state[i : i + 1])[0])


def _next_ticks(order: np.ndarray, agent: np.ndarray) -> np.ndarray:
    """For each tick in time order, the position in time order of its agent's next tick
    (the number of ticks: none).

    ``order``: the time order of the ticks, grouped by agent, each agent's ascending;
    ``agent``: each tick's agent, in that grouping.
    """
    at = np.empty(order.size, dtype=np.int64)  # each tick's position in time order
    at[order] = np.arange(order.size)
    again = np.full(order.size, order.size, dtype=np.int64)
    same = np.flatnonzero(agent[1:] == agent[:-1])
    again[at[same]] = at[same + 1]
    return again


def _batch_starts(again: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Where each batch starts, as positions of the ticks in time order.

    ``again``: for each tick in time order, the position of its agent's next tick
    (``n``, the number of ticks: none); ``step``: each tick's iteration.  A batch from
    position ``s`` closes at the first later tick of an agent already in it, the earliest
    next tick of the agent of any tick from ``s`` on (a suffix minimum), or at the first
    tick of the next iteration, whichever comes first: only the walk from batch to batch
    is a loop.
    """
    n = again.size
    if not n:
        return np.zeros(0, dtype=np.int64)
    repeat = np.minimum.accumulate(again[::-1])[::-1]
    ends = np.append(np.flatnonzero(np.diff(step)) + 1, n)  # each iteration's end
    closes = np.minimum(repeat, np.repeat(ends, np.diff(ends, prepend=0)))
    starts = [0]
    while (s := closes.item(starts[-1])) < n:
        starts.append(s)
    return np.array(starts, dtype=np.int64)


def _listing(first: np.ndarray, again: np.ndarray, agent: np.ndarray, n: int) -> np.ndarray:
    """The ticks' positions in time order, batch after batch, each batch in :class:`Batch`'s
    order: agents ticking for the first time by id, the others by their previous tick's
    place in the list (one sort a batch, since a batch's order needs the earlier ones').

    ``first``: where each batch starts; ``again``: each tick's agent's next tick (its
    position, or the number of ticks); ``agent``: each tick's agent; ``n``: agents.
    """
    size = again.size
    key = agent - n  # the first tick of every agent: before every listed place
    out = np.empty(size, dtype=np.int64)
    bounds = np.append(first, size).tolist()
    for lo, hi in pairwise(bounds):
        mine = lo + np.argsort(key[lo:hi])
        out[lo:hi] = mine
        following = again[mine]
        has = following < size
        key[following[has]] = np.arange(lo, hi)[has]
    return out


def _outages(
    when: np.ndarray, agent: np.ndarray, sizes: list[int], down: list[list[tuple[float, float]]]
) -> np.ndarray:
    """Which ticks (``when``, seconds, of ``agent``, grouped by agent) fall in an outage of
    their agent, ``start <= t < end``."""
    out = np.zeros(when.size, dtype=bool)
    ptr = np.cumsum([0, *sizes]).tolist()
    for i, intervals in enumerate(down):
        t = when[ptr[i] : ptr[i + 1]]
        for start, end in intervals:
            out[ptr[i] : ptr[i + 1]] |= (start <= t) & (t < end)
    return out


def check(model: Model) -> None:
    """Refuse, in one line, what the asynchronous engine cannot run."""
    update = model.algorithm.update(model, usable_delays(model))
    if any(s.delay for s in update.selves):
        raise ModelError(
            "Model", "clocks", model.algorithm.name, "asynchronous clocks need a fresh self term"
        )


def run(model: Model, sink: Sink | None = None, trace: bool = False) -> Result:
    """Simulate ``model`` with every agent on its own clock; report to ``sink`` every ``dt``."""
    if model.clocks is None:
        raise ModelError("Model", "clocks", None, "must be Clocks for the asynchronous engine")
    check(model)
    setup = Setup.of(model, sink, trace)
    env, recorder, wires, state = setup.env, setup.recorder, setup.wires, setup.state
    dt = model.dt
    down = [wires.outages(i) for i in range(model.network.n_agents)]
    plan = Batch.plan(setup.ticks, dt, model.iterations - 1, down)
    batch = Batch(wires, state, model, recorder.sink, plan)

    events: dict[int, simpy.Event] = {}

    def batch_event(b: int) -> simpy.Event:
        """The event every tick of batch ``b`` waits on, at its first tick's time.

        The batches' first times increase strictly, and an agent asks for its next
        batch's event at its tick before, in an earlier batch: so the events fire in
        batch order, and none is asked for once fired.
        """
        if b not in events:
            event = events[b] = env.at(plan.start[b], SEND)

            def fired(_: object) -> None:
                del events[b]

            event.callbacks.append(fired)
        return events[b]

    def agent(batches: list[int]):
        """An agent's clock: it wakes at each of its ticks (those not in an outage) and
        joins its batch, which is evaluated once its last agent has joined."""
        for b in batches:
            yield batch_event(b)
            batch.join(b)

    def observe():
        for m in range(1, model.iterations + 1):
            t = m * dt
            yield env.at(t, OBSERVE)
            recorder.record(m, state.copy(), wires.transit(t) if recorder.own else None)

    for batches in plan.of_agents(model.network.n_agents):
        env.process(agent(batches))
    env.run(until=env.process(observe()))
    return setup.result(trace)
