"""Progress bars on the terminal, drawn with tqdm: iterations of a run, runs of a sweep.

A bar is drawn only when its stream is a terminal (``isatty()``); on a pipe, a
file or a captured stream it writes nothing.  A finished bar is cleared, so
nothing of it is left among the command's output.  Part of the command line,
not of the simulation core, which reports to sinks and never prints.
"""

from __future__ import annotations

import sys
from typing import TextIO

import numpy as np
from tqdm import tqdm

from agentsim.model import Model
from agentsim.result import Result
from agentsim.sinks import Sink

__all__ = ["Progress", "ProgressBar", "bar", "print_above"]


class _Bar(tqdm):
    monitor_interval = 0  # no monitor thread: a command's only threads are its own


def bar(total: int, desc: str, unit: str, stream: TextIO, every: float = 0.2) -> tqdm:
    """A tqdm bar of ``total`` ``unit``\\ s on ``stream``, disabled unless it is a terminal.

    Redrawn at most every ``every`` seconds, and cleared when closed.
    """
    return _Bar(
        total=total,
        desc=desc,
        unit=unit,
        file=stream,
        disable=not stream.isatty(),
        leave=False,
        mininterval=every,
        dynamic_ncols=True,
    )


def print_above(text: str, stream: TextIO) -> None:
    """Print ``text`` as a line on ``stream``, above any bar drawn there, which is then redrawn."""
    with tqdm.external_write_mode(file=stream):
        print(text, file=stream, flush=True)


class Progress(Sink):
    """A bar of the iterations done on ``stream`` (stderr), only on a terminal.

    Cleared when the run finishes or, through :meth:`close`, fails.
    """

    def __init__(self, stream: TextIO | None = None, every: float = 0.2):
        self.stream = stream or sys.stderr
        self.every = every
        self.bar: tqdm | None = None

    def start(self, model: Model) -> None:
        self.close()
        self.bar = bar(model.iterations, "iterations", "it", self.stream, self.every)

    def iteration(self, k: int, x: np.ndarray, measures: dict[str, float]) -> None:
        if self.bar is not None:
            self.bar.update(k - self.bar.n)

    def finish(self, result: Result) -> None:
        self.close()

    def close(self) -> None:
        """Clear the bar; nothing when there is none."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class ProgressBar:
    """``progress(done, total)`` for :func:`agentsim.batch.sweep.execute`: a bar of finished runs.

    On ``stream`` (stderr), only on a terminal; cleared when the last run is
    done or on :meth:`close` (a context manager closes it on leaving).
    """

    def __init__(self, stream: TextIO | None = None, every: float = 0.2):
        self.stream = stream or sys.stderr
        self.every = every
        self.bar: tqdm | None = None

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            self.bar = bar(total, "runs", "run", self.stream, self.every)
        self.bar.update(done - self.bar.n)
        if done >= total:
            self.close()

    def close(self) -> None:
        """Clear the bar; nothing when there is none."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
