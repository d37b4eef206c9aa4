"""The receiving end both engines share: every link's inbox slot, and the update read from it.

:func:`receive` is the one receive rule, for every policy of
:mod:`agentsim.algorithms.base`: ``"freshest"`` and ``"totals"`` keep, per
link, the message of the largest send iteration (an older one arriving later
is stale, discarded); ``"consume"`` adds every message to what the link holds,
to be taken once by the next update.  The event engine's channels deliver
through :meth:`Inboxes.deliver`, the matrix engine's arrivals
(:class:`~agentsim.engines.matrix.Arrivals`) call it directly.

:class:`Inboxes` holds, for every link ``sender -> receiver``, what the rule
keeps (for ``"freshest"``, the freshest state received so far) and its send iteration.
Before the first message arrives a link holds what docs/model.md prescribes for
``t < 0``: the sender's initial value (``history = "initial"``) or zero
(``"zero"``); the engine passes it as ``initial``.

:class:`Rule` is the algorithm's update for every agent at once, from its
inbox and its own history.  The event engine uses both always; the matrix
engine uses them when the channels are not the paper's (random latency,
loss, quantization, faults), since then which message a link holds is no
longer a fixed delay.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from agentsim.algorithms.general import GeneralUpdate, Heard
from agentsim.algorithms.terms import LinearUpdate, Rows, same_schedule, sparse

__all__ = ["NEVER", "Inboxes", "Rule", "Wiring", "column_sums", "put", "receive"]

#: Send iteration recorded for a link that has received nothing yet.
NEVER = -1


def receive(
    policy: str,
    held: np.ndarray,
    held_sent: np.ndarray,
    sent: int | np.ndarray,
    values: np.ndarray,
    slots: np.ndarray | None = None,
) -> int:
    """Deliver messages into ``held`` (what each link holds) and ``held_sent`` (their send
    iterations), by the receive ``policy``; returns how many were kept.

    ``slots``: the links the messages are for (distinct), ``values`` one row
    each, ``sent`` their send iteration (one for all, or one each); None: one
    message per link of ``held``, ``sent[n] = -1`` where link ``n`` gets none
    (under ``"consume"`` its row of ``values`` must then be zero).
    """
    if policy == "consume":
        if slots is None:
            held += values
            return int(np.count_nonzero(np.asarray(sent) >= 0))
        put(held, slots, values, add=True)  # (held_sent is not read under "consume")
        return int(slots.size)
    if slots is None:
        fresh = np.asarray(sent) > held_sent
        np.copyto(held, values, where=fresh[:, None])
        np.copyto(held_sent, sent, where=fresh)
        return int(np.count_nonzero(fresh))
    fresher = held_sent[slots] < sent
    if not fresher.all():
        slots, values = slots[fresher], values[fresher]
        if np.ndim(sent):
            sent = np.asarray(sent)[fresher]
    held_sent[slots] = sent
    put(held, slots, values)
    return int(slots.size)


def column_sums(a: np.ndarray) -> np.ndarray:
    """``a.sum(axis=0)`` of a 2-D array, column by column (numpy's own is many times
    slower on a few columns of many rows)."""
    return np.array([a[:, c].sum() for c in range(a.shape[1])])


def put(target: np.ndarray, rows: np.ndarray, values: np.ndarray, add: bool = False) -> None:
    """``target[rows] = values`` (or ``+=``) for a 2-D ``target``, ``rows`` distinct.

    A column at a time, through the column's view: numpy's fancy indexing of
    whole rows of a narrow array is several times slower, and a
    ``(rows, column)`` pair somewhat slower, even for one column.
    """
    for c in range(target.shape[1]):
        column = target[:, c]
        if add:
            column[rows] += values[:, c]
        else:
            column[rows] = values[:, c]


class Inboxes:
    """The receiving ends of every link, for all agents at once.

    Agent ``i`` owns the contiguous slots ``offsets[i]:offsets[i+1]``, one per
    sender it listens to, in the order given by ``senders[i]``.  Only
    :meth:`Channel._deliver` writes here; each agent reads its own slots
    through :meth:`state_of`.

    Parameters
    ----------
    senders : sequence of sequence of int
        ``senders[i]``: the agents ``i`` receives from, in slot order.
    initial : numpy.ndarray, shape (N, columns)
        Initial values, which stand in for messages not yet received (zeros
        under the policies where the sender applies the coefficients).
    policy : str
        The receive policy (:func:`receive`).
    """

    @staticmethod
    def nbytes(links: int, agents: int, dim: int) -> int:
        """Bytes the inboxes of ``links`` links among ``agents`` agents hold.

        Per link its state (``dim`` floats), send iteration, sender and the two
        arrays of its sort key (five int64); per agent its offset.

        >>> Inboxes.nbytes(1_000, 100, 1)
        48808
        """
        return (links * (dim + 5) + agents + 1) * 8

    def __init__(
        self, senders: Sequence[Sequence[int]], initial: np.ndarray, policy: str = "freshest"
    ):
        self.policy = policy
        counts = np.array([len(s) for s in senders], dtype=int)
        self.offsets = np.concatenate([[0], np.cumsum(counts)])
        self.sender = np.fromiter((j for s in senders for j in s), dtype=int, count=counts.sum())
        self.state = np.array(initial[self.sender], dtype=float).reshape(-1, initial.shape[1])
        self.sent = np.full(self.sender.size, NEVER, dtype=np.int64)
        # Each link as one sortable key, receiver * N + sender, for vectorised lookups.
        keys = np.repeat(np.arange(counts.size), counts) * counts.size + self.sender
        self._by_key = np.argsort(keys, kind="stable")
        self._keys = keys[self._by_key]

    @property
    def n_agents(self) -> int:
        return self.offsets.size - 1

    def slots(self, receivers: ArrayLike, senders: ArrayLike) -> np.ndarray:
        """Global slot indices of the links ``senders[n] -> receivers[n]``."""
        receivers = np.asarray(receivers, dtype=np.int64)
        senders = np.asarray(senders, dtype=np.int64)
        keys = receivers * self.n_agents + senders
        pos = np.minimum(np.searchsorted(self._keys, keys), max(self._keys.size - 1, 0))
        missing = (
            np.flatnonzero(self._keys[pos] != keys) if self._keys.size else np.arange(keys.size)
        )
        if missing.size:
            n = missing[0]
            raise KeyError(f"agent {receivers[n]} does not listen to agent {senders[n]}")
        return self._by_key[pos]

    def slot(self, receiver: int, sender: int) -> int:
        """Global slot index of the link ``sender -> receiver``."""
        return int(self.slots([receiver], [sender])[0])

    def state_of(self, receiver: int) -> np.ndarray:
        """View of ``receiver``'s slots, shape ``(len(senders[receiver]), dim)``."""
        return self.state[self.offsets[receiver] : self.offsets[receiver + 1]]

    def sent_of(self, receiver: int) -> np.ndarray:
        """View of the send iterations of ``receiver``'s slots."""
        return self.sent[self.offsets[receiver] : self.offsets[receiver + 1]]

    def deliver(
        self, slots: np.ndarray, sent: int, values: np.ndarray, policy: str | None = None
    ) -> int:
        """Messages sent at iteration ``sent`` arrive on ``slots`` (distinct), by :func:`receive`.

        ``values``: shape ``(len(slots), columns)``.  Deliveries come in send order
        within an iteration.  Returns how many were kept (delivered): under
        ``"freshest"`` and ``"totals"`` those fresher than what their slot held,
        the others arrived older and are discarded (stale,
        :mod:`agentsim.channels.report`); under ``"consume"`` all.  ``policy``: the
        channel's, when it differs from the algorithm's (None: :attr:`policy`).
        """
        return receive(policy or self.policy, self.state, self.sent, sent, values, slots)


class Rule:
    """The algorithm's update for every agent at once, from its inbox and its own history.

    Each message term of ``update`` becomes a matrix over the inbox slots
    (coefficient ``M[i, j]`` on the slot of the link ``j -> i``), each self term
    a diagonal over the history ring; terms with the same schedule (and, for
    self terms, the same delay) are summed into one product.

    Under ``"consume"`` and ``"totals"`` the senders applied the coefficients
    (:mod:`agentsim.engines.outbox`): the update adds what each slot yields
    with coefficient 1 and marks it used, ``"consume"`` by emptying the slot,
    ``"totals"`` by remembering the total it read (``rho``), so the next
    update adds only the difference.  Agents that are down do not update, so
    their slots are left for their next update.  :attr:`consumed` counts what
    was taken.  The policy is per channel
    (:meth:`~agentsim.algorithms.terms.LinearUpdate.policies`): when they
    differ (push-sum leaders), only the slots of the other channels
    (:attr:`mass`) are taken, and the freshest ones are read with their
    coefficients.

    Parameters
    ----------
    update : LinearUpdate
        The algorithm's terms (:mod:`agentsim.algorithms.terms`).  A
        :class:`~agentsim.algorithms.general.GeneralUpdate` is evaluated by its
        ``combine`` over what the slots hold (:class:`Wiring`), not as products.
    inboxes : Inboxes
        Laid out for ``update.senders()``; the channels deliver into it.
    column : numpy.ndarray of int, optional
        Where each inbox slot's value is in ``state`` (a permutation of the
        slots); None: slot order, ``state = inboxes.state``.
    state : numpy.ndarray, shape (slots, columns), optional
        The values the update reads, in ``column`` order (read at every update).
    """

    def __init__(
        self,
        update: LinearUpdate,
        inboxes: Inboxes,
        column: np.ndarray | None = None,
        state: np.ndarray | None = None,
    ):
        self.inboxes = inboxes
        self.source = inboxes.state if state is None else state
        n, slots = update.n_agents, inboxes.sender.size
        policies = update.policies(inboxes.policy)
        weighted = {p for p in policies.values() if p != "freshest"}
        if len(weighted) > 1:
            raise ValueError(f"one algorithm's channels mix the policies {sorted(weighted)}")
        #: The policy of the links whose senders apply the shares ("freshest" when none).
        self.policy = next(iter(weighted), "freshest")
        at_column = np.arange(slots) if column is None else column
        # mass: the source rows under self.policy when the channels' policies differ
        self.mass: np.ndarray | None = None
        if weighted and len(weighted) < len(set(policies.values())):
            mass = np.zeros(slots, dtype=bool)
            for message in update.messages:
                if policies[message.channel] != "freshest":
                    c = sp.coo_array(message.pattern())
                    mass[at_column[inboxes.slots(c.row, c.col)]] = True
            self.mass = mass
        heard: list[tuple[np.ndarray | None, list]] = []
        self.used = np.zeros_like(self.source) if self.policy == "totals" else None
        self.consumed = np.zeros(self.source.shape[1])
        receiver = np.repeat(np.arange(inboxes.n_agents), np.diff(inboxes.offsets))
        self._receiver = np.empty_like(receiver)
        self._receiver[at_column] = receiver
        self.taken: Rows | None = None
        self.heard: list[Rows] = []
        self.own: list[tuple[int, Rows]] = []
        self.general: Wiring | None = None
        if isinstance(update, GeneralUpdate):
            self.general = Wiring(update, inboxes, at_column, self._receiver)
            return
        if self.policy != "freshest":
            if self.mass is None:
                heard.append((None, [sparse(receiver, at_column, np.ones(slots), n, slots)]))
            else:
                sel = self.mass[at_column]
                ones = np.ones(int(sel.sum()))
                self.taken = Rows([sparse(receiver[sel], at_column[sel], ones, n, slots)])
        for message in update.messages:
            if policies[message.channel] != "freshest":
                continue
            matrices = []
            for m in message.matrices:
                c = sp.coo_array(m)
                at_slot = inboxes.slots(c.row, c.col)
                if column is not None:
                    at_slot = column[at_slot]
                matrices.append(sparse(c.row, at_slot, c.data, n, slots))
            _join(heard, message.at, matrices)
        own: dict[int, list[tuple[np.ndarray | None, list]]] = {}
        for term in update.selves:
            _join(own.setdefault(term.delay, []), term.at, list(term.diagonals))
        self.heard = [Rows(m, at) for at, m in heard]
        self.own = [(d, Rows(m, at)) for d, group in own.items() for at, m in group]

    def update(self, k: int, history: np.ndarray, down: np.ndarray | None = None) -> np.ndarray:
        """``x(k+1)`` of every agent, shape ``(N, columns)``; reads, never writes, ``history``.

        ``down``: the agents that do not update at ``k`` (the engine keeps their
        state); what their slots hold is left for later.
        """
        ring = history.shape[0]
        if self.general is not None:
            return self.general.update(k, history[k % ring], self.source)
        state = self.source
        new: np.ndarray | None = None
        if self.policy != "freshest":
            taken = self._take(down)
            if self.taken is None:
                state = taken
            else:
                new = np.zeros(history.shape[1:])
                self.taken.add(k, taken, new)
        for product in self.heard:
            if product.full and new is None:
                new = product.value(k, state)
            else:
                new = np.zeros(history.shape[1:]) if new is None else new
                product.add(k, state, new)
        for d, product in self.own:
            if new is None:
                new = np.zeros(history.shape[1:])
            product.add(k, history[(k - d) % ring], new)
        return np.zeros(history.shape[1:]) if new is None else new

    def _take(self, down: np.ndarray | None) -> np.ndarray:
        """What the slots yield under ``"consume"`` or ``"totals"``, marked used (see above)."""
        held = self.source
        if self.mass is not None:
            return self._take_some(down, self.mass)
        taken = held.copy() if self.used is None else held - self.used
        if down is not None and down.size:
            waiting = np.isin(self._receiver, down)
            taken[waiting] = 0.0
            keep = ~waiting
            if self.used is None:
                held[keep] = 0.0
            else:
                self.used[keep] = held[keep]
        elif self.used is None:
            held.fill(0.0)
        else:
            self.used[...] = held
        self.consumed += column_sums(taken)
        return taken

    def _take_some(self, down: np.ndarray | None, mass: np.ndarray) -> np.ndarray:
        """:meth:`_take` on the rows ``mass`` only (the others are zero in what it returns)."""
        held = self.source
        if down is not None and down.size:
            mass = mass & ~np.isin(self._receiver, down)
        rows = np.flatnonzero(mass)
        taken = np.zeros_like(held)
        if self.used is None:
            taken[rows] = held[rows]
            held[rows] = 0.0
        else:
            taken[rows] = held[rows] - self.used[rows]
            self.used[rows] = held[rows]
        self.consumed += column_sums(taken)
        return taken


class Wiring:
    """A :class:`~agentsim.algorithms.general.GeneralUpdate` over the inbox slots: each
    slot's receiver, sender and coefficient (per schedule entry), in the order of the
    values :class:`Rule` reads, and the call of ``combine`` at every update."""

    def __init__(
        self, update: GeneralUpdate, inboxes: Inboxes, at_column: np.ndarray, receiver: np.ndarray
    ):
        self.combine = update.combine
        self.n_agents = update.n_agents
        self.receiver = receiver
        self.sender = np.empty_like(inboxes.sender)
        self.sender[at_column] = inboxes.sender
        self._parts: list[tuple[np.ndarray | None, list[tuple[np.ndarray, np.ndarray]]]] = []
        for term in update.messages:
            entries = []
            for m in term.matrices:
                c = sp.coo_array(m)
                entries.append((at_column[inboxes.slots(c.row, c.col)], np.asarray(c.data)))
            self._parts.append((term.at, entries))
        self._fixed: np.ndarray | None = None
        if all(at is None or len(e) == 1 for at, e in self._parts):
            self._fixed = self.weight(0)

    def weight(self, k: int) -> np.ndarray:
        """Every slot's coefficient at iteration ``k``, in value order."""
        if self._fixed is not None:
            return self._fixed
        out = np.zeros(self.receiver.size)
        for at, entries in self._parts:
            rows, data = entries[0 if at is None or len(entries) == 1 else int(at[k])]
            out[rows] = data
        return out

    def update(
        self, k: int, state: np.ndarray, values: np.ndarray, links: np.ndarray | None = None
    ) -> np.ndarray:
        """``combine(k, x(k), heard)``, checked and copied (the engines write into it).

        ``links``: the slots ``heard`` holds (None: every one), for an engine that updates
        some agents only (the asynchronous one: a batch); the rows of the others are
        computed from no messages, and not to be used.
        """
        weight = self.weight(k)
        receiver, sender = self.receiver, self.sender
        if links is not None:
            receiver, sender, values, weight = (
                receiver[links],
                sender[links],
                values[links],
                weight[links],
            )
        state, values = state.view(), values.view()
        state.flags.writeable = values.flags.writeable = False
        heard = Heard(self.n_agents, receiver, sender, values, weight)
        new = self.combine(k, state, heard)
        out = np.array(new, dtype=float)
        if out.shape != state.shape:
            raise ValueError(
                f"the algorithm's combine returned shape {out.shape} at iteration {k}, "
                f"not the state's {state.shape}"
            )
        return out


def _join(groups: list, at: np.ndarray | None, matrices: list) -> None:
    """Add ``matrices`` to the group of ``groups`` with the same schedule ``at``, or start one."""
    for n, (other, parts) in enumerate(groups):
        if same_schedule(other, at):
            groups[n] = (other, [a + b for a, b in zip(parts, matrices, strict=True)])
            return
    groups.append((at, list(matrices)))
