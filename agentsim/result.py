"""A finished run, as every engine returns it and every sink receives it, and its message trace.

A leaf of the core: it imports the model and the measures it describes, and
neither :mod:`agentsim.engines` nor :mod:`agentsim.sinks`, which both import it.
The engines collect a :class:`Trace` with :mod:`agentsim.engines.trace`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agentsim.analysis.metrics import Measures
from agentsim.channels.report import LOST, ChannelReport
from agentsim.model import Model

__all__ = ["LOST", "Result", "Trace"]

_FIELDS = ("sender", "receiver", "sent", "usable")
_TIMES = ("sent_time", "arrival_time")


@dataclass(frozen=True)
class Trace:
    """Every point-to-point message of a run, one row per message (one per receiver).

    Rows are in the order the messages were sent: by ``sent``, then sender id,
    then channel (the algorithm's term order), then receiver id.  Both engines
    give the same rows in the same order.

    Attributes
    ----------
    sender, receiver : numpy.ndarray of int64, shape (messages,)
        Agent ids.
    sent : numpy.ndarray of int64, shape (messages,)
        Iteration at which it was sent, ``0 .. iterations - 1``.
    usable : numpy.ndarray of int64, shape (messages,)
        Iteration from which the receiver may use it, ``sent + d`` with ``d``
        the channel's delay in iterations capped at ``iterations`` (as the
        engines simulate it, :class:`~agentsim.delays.Delays`); ``usable >=
        iterations`` means it arrives after the last update (in flight at the
        end), :data:`LOST` (``-1``) that it was lost.
    value : numpy.ndarray of float64, shape (messages, dim)
        What it carried: the sender's state ``x(sent)`` (after quantization,
        once channels quantize); for push-sum the ``dim + 1`` numbers of the
        message, ``a_ij (s_j, w_j)`` or the link's running totals.
    sent_time : numpy.ndarray of float64, shape (messages,), or None
        When it was sent, seconds (``sent * dt`` in a synchronous run).
    arrival_time : numpy.ndarray of float64, shape (messages,), or None
        When it arrived (or would have, after the end), seconds; NaN when lost.
        In a synchronous run ``sent_time`` plus the message's latency in
        seconds, before it is rounded to ``usable``'s iterations; on a FIFO
        link no sooner than the link's previous message not lost (held behind
        it, as ``usable`` is), as in an asynchronous run.

    An asynchronous run has no iterations: its ``sent`` and ``usable`` are
    None and its times are given.  A synchronous run's ``sent`` and ``usable``
    are given; both engines give its times too (a trace made by hand may
    leave them None, then :meth:`arrays` leaves them out).
    """

    sender: np.ndarray
    receiver: np.ndarray
    sent: np.ndarray | None
    usable: np.ndarray | None
    value: np.ndarray
    sent_time: np.ndarray | None = None
    arrival_time: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = self.sender.shape[0]
        if (self.sent is None or self.usable is None) and (
            self.sent_time is None or self.arrival_time is None
        ):
            raise ValueError("trace: without sent and usable iterations, give the times")
        for name in _TIMES:
            column = getattr(self, name)
            if column is not None and (column.dtype != np.float64 or column.shape != (n,)):
                raise ValueError(
                    f"trace {name}: want float64 of shape ({n},), got {column.dtype} {column.shape}"
                )
        for name in _FIELDS:
            column = getattr(self, name)
            if column is None and name in ("sent", "usable"):
                continue
            if column.dtype != np.int64 or column.shape != (n,):
                raise ValueError(
                    f"trace {name}: want int64 of shape ({n},), got {column.dtype} {column.shape}"
                )
        if self.value.dtype != np.float64 or self.value.ndim != 2 or len(self.value) != n:
            raise ValueError(
                f"trace value: want float64 of shape ({n}, dim), got "
                f"{self.value.dtype} {self.value.shape}"
            )
        for name in (*_FIELDS, "value", *_TIMES):
            if getattr(self, name) is not None:
                getattr(self, name).setflags(write=False)

    def __len__(self) -> int:
        """Number of messages."""
        return int(self.sender.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """``{name: array}`` of the columns given, as ``--trace`` writes them.

        ``sender``, ``receiver``, ``sent``, ``usable``, ``value``, ``sent_time``,
        ``arrival_time``, without those that are None.
        """
        names = (*_FIELDS, "value", *_TIMES)
        return {name: getattr(self, name) for name in names if getattr(self, name) is not None}

    @staticmethod
    def nbytes(messages: int, dim: int) -> int:
        """Bytes a trace of ``messages`` messages of ``dim`` holds: ``messages * (dim + 6) * 8``.

        Four int64 columns, ``dim`` float64 values and the two float64 times
        (an asynchronous trace, without ``sent`` and ``usable``, holds less).

        >>> Trace.nbytes(10_000 * 200 * 10, 1) / 1e6
        1120.0
        """
        return messages * (dim + len(_FIELDS) + len(_TIMES)) * 8


@dataclass(frozen=True)
class Result:
    """A finished run.

    Attributes
    ----------
    model : Model
    engine : str
        ``"des"`` or ``"matrix"``.
    x : numpy.ndarray, shape (len(recorded), N, dim)
        ``x[n]`` is the state of every agent at iteration ``recorded[n]``.
    recorded : numpy.ndarray of int
        The iterations kept in ``x``: all of ``0..iterations`` unless the
        scenario sets ``[time] record_every``.
    measures : Measures
        The three measures at every iteration.
    wall_seconds : float
        Wall-clock time of the simulation (not of building the network).
    messages : dict of str to int
        Point-to-point messages ``sent``, ``delivered`` and ``in_flight`` at the
        end, and over drawn channels also ``lost`` and ``stale`` (both engines);
        empty for the matrix engine on the paper's channels, where it passes no
        messages (:attr:`channels` has the counts either way).
    trace : Trace or None
        Every point-to-point message, when the run was asked for it; else None.
    channels : tuple of ChannelReport
        What happened on each channel (:mod:`agentsim.channels.report`), the
        same from both engines.
    states : numpy.ndarray, shape (len(recorded), N, columns), or None
        The algorithm's states where they are not the estimate ``x`` (push-sum's
        ``(s, w)``); None when they are.
    """

    model: Model
    engine: str
    x: np.ndarray
    recorded: np.ndarray
    measures: Measures
    wall_seconds: float
    messages: dict[str, int] = field(default_factory=dict)
    trace: Trace | None = None
    channels: tuple[ChannelReport, ...] = ()
    states: np.ndarray | None = None

    @property
    def t(self) -> np.ndarray:
        """Simulated time of every recorded iteration, seconds."""
        return self.recorded * self.model.dt

    def times(self) -> dict[str, int | None]:
        """Each measure's time to the model's tolerance, in iterations (None: not reached)."""
        return self.measures.times(self.model.tolerance)
