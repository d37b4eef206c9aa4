"""Where a recording goes: an ``.rrd`` file, a spawned viewer, a running viewer, or several.

:func:`open_recording` sets the sinks of a new :class:`rerun.RecordingStream`;
:func:`close_recording` flushes it and moves the ``.rrd`` into place only when
the run succeeded; :func:`recording_session` is the two around a ``with`` block.
Every problem is an :class:`~agentsim.errors.OutputError` (one line on the
command line), never a Rerun traceback.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import sys
import tempfile
import weakref
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlsplit

import rerun as rr

from agentsim.errors import OutputError

__all__ = [
    "DEFAULT_URL",
    "SPAWN_PORT",
    "close_recording",
    "open_recording",
    "recording_session",
]

DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where ``--connect`` streams by default: a viewer's gRPC proxy on this machine."""

SPAWN_PORT = 9876
"""Port of the viewer ``--spawn`` starts (or reuses)."""

_TIMEOUT = 60.0  # seconds to wait for buffered data to reach the sinks at the end
_PENDING: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # recording -> (tmp, final)


def _check_url(url: str) -> str:
    """Return ``url`` if it is a Rerun gRPC URL with something listening; else OutputError."""
    parts = urlsplit(url)
    if parts.scheme not in ("rerun", "rerun+http", "rerun+https") or parts.path != "/proxy":
        raise OutputError(
            f"--connect {url!r}: not a Rerun viewer URL (expected "
            f"rerun+http://HOST:PORT/proxy, e.g. {DEFAULT_URL})"
        )
    try:
        port = parts.port or (80 if parts.scheme == "rerun+http" else 443)
        with socket.create_connection((parts.hostname or "127.0.0.1", port), timeout=2.0):
            pass
    except (OSError, ValueError) as exc:
        raise OutputError(f"no Rerun viewer is listening at {url}: {exc}") from exc
    return url


def _stage(final: Path) -> Path:
    """Create the temporary file the recording is written to, beside ``final``."""
    if final.is_dir():
        raise OutputError(f"cannot write recording {str(final)!r}: it is a directory")
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=final.parent, prefix=f".{final.name}.", suffix=".part")
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
    except OSError as exc:
        raise OutputError(f"cannot write recording {str(final)!r}: {exc}") from exc
    return Path(tmp)


def _viewer_executable() -> str | None:
    """The ``rerun`` viewer: on PATH, or beside this Python (an unactivated venv)."""
    beside = Path(sys.executable).parent / "rerun"
    return shutil.which("rerun") or (str(beside) if beside.exists() else None)


def open_recording(
    application_id: str,
    *,
    rrd: str | os.PathLike | None = None,
    spawn: bool = False,
    connect: str | None = None,
    spawn_port: int = SPAWN_PORT,
) -> rr.RecordingStream:
    """A new recording stream (its own recording id) sending to every sink asked for.

    Parameters
    ----------
    application_id : str
        Rerun's application id (recordings of one application share blueprints).
    rrd : path, optional
        Save to this ``.rrd`` file.  The data goes to a temporary file beside
        it, which :func:`close_recording` renames into place, so a failed or
        interrupted run never leaves a half-written file under this name.
    spawn : bool
        Start a Rerun viewer on ``spawn_port`` (or use one already there) and
        stream to it live.
    connect : str, optional
        Stream to the viewer already running at this URL, e.g. :data:`DEFAULT_URL`.

    The sinks combine (``rrd`` and ``spawn`` shows live and saves): they are
    set together with :meth:`rerun.RecordingStream.set_sinks`.  Every
    problem (unwritable path, no viewer at the URL, viewer not starting)
    raises :class:`~agentsim.errors.OutputError`.
    """
    if rrd is None and not spawn and connect is None:
        raise ValueError("open_recording needs at least one of rrd, spawn, connect")
    recording = rr.RecordingStream(application_id)
    urls = []
    if connect is not None:
        urls.append(_check_url(connect))
    if spawn:
        url = f"rerun+http://127.0.0.1:{spawn_port}/proxy"
        try:
            rr.spawn(
                port=spawn_port,
                connect=False,
                executable_path=_viewer_executable(),
                recording=recording,
            )
        except RuntimeError as exc:
            raise OutputError(f"cannot spawn a Rerun viewer: {exc}".splitlines()[0]) from exc
        try:
            _check_url(url)
        except OutputError as exc:
            raise OutputError(
                f"the spawned Rerun viewer did not start (no display?): {exc}"
            ) from exc
        if url not in urls:
            urls.append(url)
    sinks = [rr.GrpcSink(url) for url in urls]
    if rrd is not None:
        final = Path(rrd)
        tmp = _stage(final)
        _PENDING[recording] = (tmp, final)
        sinks.append(rr.FileSink(tmp))
    try:
        recording.set_sinks(*sinks)
    except Exception as exc:
        if recording in _PENDING:
            _PENDING.pop(recording)[0].unlink(missing_ok=True)
        raise OutputError(f"cannot open the Rerun sinks {sinks}: {exc}") from exc
    return recording


def close_recording(recording: rr.RecordingStream, *, keep: bool = True) -> Path | None:
    """Flush and disconnect ``recording``; put its ``.rrd`` in place, or remove it.

    Returns the final path of the ``.rrd`` when one was kept, else None.
    """
    staged = _PENDING.pop(recording, None)
    problem = None
    try:
        recording.flush(timeout_sec=_TIMEOUT)
    except RuntimeError as exc:  # a viewer that went away: the file is still complete
        problem = exc
    recording.disconnect()
    if staged is None:
        return None
    tmp, final = staged
    if not keep:
        tmp.unlink(missing_ok=True)
        return None
    try:
        if tmp.stat().st_size == 0:
            raise OSError(f"nothing was written ({problem or 'no data'})")
        os.replace(tmp, final)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write recording {str(final)!r}: {exc}") from exc
    return final


@contextlib.contextmanager
def recording_session(application_id: str, **sinks) -> Iterator[rr.RecordingStream]:
    """:func:`open_recording` for a ``with`` block: kept if the block succeeds, removed if not.

    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     with recording_session("doc", rrd=pathlib.Path(d) / "r.rrd") as rec:
    ...         rec.log("x", rr.TextLog("hello"), static=True)
    ...     sorted(p.name for p in pathlib.Path(d).iterdir())
    ['r.rrd']
    """
    recording = open_recording(application_id, **sinks)
    try:
        yield recording
    except BaseException:
        close_recording(recording, keep=False)
        raise
    close_recording(recording)
