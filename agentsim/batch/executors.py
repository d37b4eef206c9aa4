"""Where a sweep's runs execute: an ``--executor`` spec, opened as an Executor.

:func:`agentsim.batch.sweep.execute` takes any :class:`concurrent.futures.Executor`;
this module turns the command line's choice into one, and closes it afterwards:

- ``local`` (the default): :func:`local_executor`, ``--jobs`` processes on this
  machine, or the calling process itself for one job or one run.
- ``dask://HOST:PORT``: the scheduler of an existing Dask distributed cluster
  (``dask scheduler`` listens on port 8786 by default, which a missing ``PORT``
  means).  :func:`dask_executor` connects a ``distributed.Client`` to it and
  returns its ``get_executor()``, the same seam.  It needs the optional
  ``distributed`` package (``pip install -e ".[distributed]"``), imported only
  then.

What is shipped is the module-level :func:`agentsim.batch.sweep.run_one` with plain
data, so a worker needs agentsim installed, not this process's state.  A
sweep's results do not depend on where its runs went (the runner sorts them by
run index), provided every worker runs the same code: before anything is
submitted, :func:`dask_executor` asks each worker for the versions of agentsim
and the numerical packages (:func:`environment`) and refuses workers that
differ from this process.  Workers that join later are not checked.

A Dask worker runs several tasks at once in threads, while a run records its
assumption warnings through the process-wide :mod:`warnings` state, which
threads would mix up (one run's warnings landing in another's, or lost).  So
each run on a Dask worker holds that worker process's lock (:func:`exclusive`):
runs in one worker process go one at a time.  Runs are CPU-bound Python, which
threads would not speed up anyway; start workers with ``--nthreads 1`` and as
many processes (``--nworkers``) as cores.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import AbstractContextManager, contextmanager, nullcontext
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from typing import Any, Literal
from urllib.parse import urlsplit

from agentsim.batch.sweep import SerialExecutor
from agentsim.errors import ExecutorError, did_you_mean

__all__ = [
    "CONNECT_TIMEOUT",
    "DEFAULT_PORT",
    "EXTRA",
    "ExclusiveExecutor",
    "ExecutorSpec",
    "dask_executor",
    "environment",
    "exclusive",
    "local_executor",
    "open_executor",
    "parse_executor",
]

#: Port of a Dask scheduler when ``dask://HOST`` gives none (``dask scheduler``'s default).
DEFAULT_PORT = 8786

#: Seconds to wait for a scheduler to answer, and then for its first worker.
CONNECT_TIMEOUT = 10.0

#: How to install what ``dask://`` needs.
EXTRA = 'pip install -e ".[distributed]"'

#: Packages whose versions a worker must share with this process (their numbers are the runs').
PACKAGES = ("agentsim", "numpy", "scipy", "networkx", "simpy")

_EXPECTED = "expected local or dask://HOST:PORT"


@dataclass(frozen=True, slots=True)
class ExecutorSpec:
    """A parsed ``--executor``: ``kind`` is ``"local"`` or ``"dask"``.

    ``address`` is the scheduler's ``tcp://HOST:PORT`` for ``"dask"``, else None.
    """

    kind: Literal["local", "dask"]
    address: str | None = None

    def __str__(self) -> str:
        return "local" if self.address is None else f"dask://{self.address[len('tcp://') :]}"


def _hint(scheme: str, sep: str, rest: str) -> str:
    """A did-you-mean for a misspelt ``local`` or ``dask://`` (``tcp://`` is Dask's own)."""
    if not sep:
        return did_you_mean(scheme, ["local"])
    if scheme == "tcp" or did_you_mean(scheme, ["dask"]):
        return f" (did you mean dask://{rest}?)"
    return ""


def parse_executor(text: str | None) -> ExecutorSpec:
    """Parse an ``--executor`` spec: ``local`` (also None), or ``dask://HOST[:PORT]``.

    >>> parse_executor("dask://10.0.0.5:8786").address
    'tcp://10.0.0.5:8786'
    >>> parse_executor("dask://[::1]").address, str(parse_executor(None))
    ('tcp://[::1]:8786', 'local')

    Raises
    ------
    ExecutorError
        Any other scheme, no host, a port that is not 1-65535, or a path,
        query or user name after the address.
    """
    if text is None or text == "local":
        return ExecutorSpec("local")
    scheme, sep, rest = text.partition("://")
    if not sep or scheme != "dask":
        raise ExecutorError(f"--executor {text!r}: {_EXPECTED}{_hint(scheme, sep, rest)}")
    parts = urlsplit(text)
    try:
        port = parts.port
    except ValueError:
        raise ExecutorError(f"--executor {text!r}: the port must be 1-65535") from None
    if not parts.hostname:
        raise ExecutorError(f"--executor {text!r}: no host; {_EXPECTED}")
    if parts.path or parts.query or parts.fragment or parts.username or parts.password:
        raise ExecutorError(f"--executor {text!r}: nothing may follow HOST:PORT; {_EXPECTED}")
    if port == 0:
        raise ExecutorError(f"--executor {text!r}: the port must be 1-65535")
    host = f"[{parts.hostname}]" if ":" in parts.hostname else parts.hostname
    return ExecutorSpec("dask", f"tcp://{host}:{port or DEFAULT_PORT}")


def local_executor(jobs: int, runs: int) -> AbstractContextManager[Executor]:
    """The calling process for one job (or one run), else a pool of ``min(jobs, runs)``."""
    workers = min(jobs, runs)
    if workers <= 1:
        return nullcontext(SerialExecutor())
    return ProcessPoolExecutor(max_workers=workers)


_RUN_LOCK = threading.Lock()


def exclusive(fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)`` holding this process's run lock: one call at a time per process."""
    with _RUN_LOCK:
        return fn(*args, **kwargs)


class ExclusiveExecutor(Executor):
    """Submits every call to ``inner`` through :func:`exclusive`, and shuts ``inner`` down."""

    def __init__(self, inner: Executor):
        self.inner = inner

    def submit(self, fn, /, *args, **kwargs) -> Future:
        return self.inner.submit(exclusive, fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self.inner.shutdown(wait=wait)


def environment() -> dict[str, str]:
    """Versions of :data:`PACKAGES` in this process (``"missing"`` when not installed).

    Run on each Dask worker, by reference, so a worker without agentsim fails to
    unpickle it, which :func:`dask_executor` reports.
    """
    import agentsim

    found = {"agentsim": agentsim.__version__}
    for name in PACKAGES[1:]:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "missing"
    return found


def _check_workers(client: Any, address: str) -> None:
    try:
        theirs = client.run(environment)
    except Exception as exc:
        raise ExecutorError(
            f"the workers of {address} cannot run agentsim ({type(exc).__name__}: {exc}); "
            "install the same agentsim on every worker"
        ) from None
    ours = environment()
    for worker, found in sorted(theirs.items()):
        for name, mine in ours.items():
            if found.get(name) != mine:
                raise ExecutorError(
                    f"worker {worker} of {address} has {name} {found.get(name)}, this "
                    f"process {mine}: its runs could differ from local ones; install the "
                    "same versions on every worker"
                )


@contextmanager
def dask_executor(address: str, timeout: float = CONNECT_TIMEOUT) -> Iterator[Executor]:
    """An executor on the Dask cluster whose scheduler is ``address`` (``tcp://HOST:PORT``).

    Connects, waits up to ``timeout`` seconds for a scheduler and then for a
    worker, checks the workers' :func:`environment`, and yields the client's
    ``get_executor()`` behind :class:`ExclusiveExecutor`.  On leaving, cancels
    what is still pending and closes the client; the cluster stays up.

    Raises
    ------
    ExecutorError
        ``distributed`` is not installed, no scheduler answered, it has no
        worker, or a worker cannot run agentsim or has other versions.
    """
    try:
        from distributed import Client
    except ImportError:
        raise ExecutorError(
            f"--executor dask://... needs the distributed package: {EXTRA}"
        ) from None
    try:
        client = Client(address, timeout=timeout, set_as_default=False)
    except OSError:
        raise ExecutorError(
            f"no Dask scheduler answered at {address} within {timeout:g} s "
            f"(start one with: dask scheduler)"
        ) from None
    except Exception as exc:  # something else listens there (its reply fails to decode)
        raise ExecutorError(
            f"{address} did not answer as a Dask scheduler ({type(exc).__name__}: {exc})"
        ) from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            raise ExecutorError(
                f"the Dask scheduler at {address} has no worker after {timeout:g} s "
                f"(start some with: dask worker {address} --nthreads 1)"
            ) from None
        _check_workers(client, address)
        executor = ExclusiveExecutor(client.get_executor())
        try:
            yield executor
        finally:
            executor.shutdown(wait=False)
    finally:
        client.close()


def open_executor(
    spec: ExecutorSpec | str | None,
    jobs: int,
    runs: int,
    timeout: float | None = None,
) -> AbstractContextManager[Executor]:
    """The executor ``spec`` names, for ``runs`` runs, as a context manager that closes it.

    ``jobs`` (processes) applies to ``local`` only; ``timeout`` (seconds, default
    :data:`CONNECT_TIMEOUT`) to ``dask`` only.
    """
    if not isinstance(spec, ExecutorSpec):
        spec = parse_executor(spec)
    if spec.address is None:
        return local_executor(jobs, runs)
    return dask_executor(spec.address, CONNECT_TIMEOUT if timeout is None else timeout)
