"""Rerun output: a live and recorded view of a run for the Rerun viewer (rerun-sdk 0.41).

This is the only module that imports ``rerun``; the command line imports it
only when asked for ``--rrd``, ``--spawn`` or ``--connect``.

:class:`RerunSink` streams a run into a :class:`rerun.RecordingStream` as the
engine reports it, buffering a few iterations and sending each entity's rows
as one column (``send_columns``), the way Rerun recommends for many series.
Every row carries two timelines: ``iteration`` (sequence) and ``sim_time``
(duration, seconds).  Under the sink's entity path ``prefix``:

=============================  ==============================================================
``scenario``                   the resolved scenario (static text document, JSON)
``states/leaders``             one series per leader, named ``agent <id> (cluster <a>)``
``states/cluster_<a>``         the leader of cluster ``a`` then its followers, ``agent <id>``
``measures/<m>``               ``intra``, ``leaders``, ``global`` and ``tolerance``
``measures/clusters``          per cluster: ``max_{i in a} ||x_i - x_l||``
``measures_log10/...``         ``log10`` of every measure (the viewer has no log axis in 0.41)
``network/clusters``           every agent as a node (colour = state), follower links ``G_a``
``network/leaders``            the leaders again, with the leader links ``G_C(k)``
``events``                     when each cluster, the leaders and the network agree
=============================  ==============================================================

States of ``dim > 1`` have one entity per component (``states/leaders/dim_0``,
...).  :func:`open_recording` configures where a stream goes (a file, a
spawned viewer, a running viewer, any combination); :func:`close_recording`
finishes it, moving the ``.rrd`` into place only when the run succeeded.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import socket
import sys
import tempfile
import time
import weakref
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import urlsplit

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from agentsim import __version__
from agentsim.errors import OutputError
from agentsim.metrics import MEASURES, time_to_tolerance
from agentsim.sinks import Sink

if TYPE_CHECKING:
    from agentsim.engines.base import Result
    from agentsim.model import Model
    from agentsim.scenario import Scenario

__all__ = [
    "DEFAULT_URL",
    "RerunSink",
    "blueprint_container",
    "close_recording",
    "default_blueprint",
    "open_recording",
    "recording_session",
]

DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where ``--connect`` streams by default: a viewer's gRPC proxy on this machine."""

SPAWN_PORT = 9876
FLUSH_SECONDS = 0.2
"""Longest wall time a live sink buffers before sending: Rerun's own batcher tick (200 ms)."""

LOG_FLOOR = 1e-16
"""``measures_log10`` shows ``log10(max(value, LOG_FLOOR))``; below rounding of O(1) states."""

_ROW_BUDGET = 1 << 20  # states buffered at most (8 MiB of float64) before a send
_TIMEOUT = 60.0  # seconds to wait for buffered data to reach the sinks at the end
_PALETTE = (0x1F77B4, 0xFF7F0E, 0x2CA02C, 0xD62728, 0x9467BD, 0x8C564B, 0xE377C2, 0x17BECF)
_MEASURE_COLOURS = {
    "intra": 0x1F77B4,
    "leaders": 0xFF7F0E,
    "global": 0x2CA02C,
    "tolerance": 0x7F7F7F,
}
# Viridis at 0, 1/4, 1/2, 3/4, 1, interpolated to 256 packed 0xRRGGBBAA node colours.
_RAMP = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], float)
_RGB = np.stack([np.interp(np.linspace(0, 4, 256), np.arange(5), c) for c in _RAMP.T], axis=1)
_RGB = np.rint(_RGB).astype(np.uint32)
_LUT = (_RGB[:, 0] << 24) | (_RGB[:, 1] << 16) | (_RGB[:, 2] << 8) | np.uint32(0xFF)
_PENDING: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # recording -> (tmp, final)


def _rgba(rgb: int, alpha: int = 0xFF) -> int:
    return (rgb << 8) | alpha


def _colours(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """Packed ``0xRRGGBBAA`` viridis colours of ``values`` on ``[low, high]`` (NaN: the middle)."""
    if not high > low:
        return np.full(values.shape, _LUT[128])
    u = np.nan_to_num((values - low) * (255.0 / (high - low)), nan=128.0, posinf=255.0, neginf=0.0)
    return _LUT[np.clip(u, 0.0, 255.0).astype(np.intp)]


def _log10(values: np.ndarray) -> np.ndarray:
    return np.log10(np.maximum(values, LOG_FLOOR))


def _entity(prefix: str) -> str:
    """``prefix`` split on ``/``, each part escaped: ``"a/x=2"`` -> ``"/a/x\\=2"`` ("" for none)."""
    parts = [p for p in prefix.split("/") if p]
    return "".join("/" + rr.escape_entity_path_part(p) for p in parts)


def _layout(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """Stable node positions ``(N, 2)`` and radii ``(N,)``, in graph-view units.

    Clusters sit on a circle; each leader at its cluster's centre; followers
    at their geometric-graph position when the graph has one, else on a ring.
    A follower's radius is a third of the typical gap between followers; a
    leader's is twice the largest.
    """
    net = model.network
    pos, radii = np.zeros((net.n_agents, 2)), np.zeros(net.n_agents)
    spread = [max(40.0, 3.0 * (size - 1)) for size in net.sizes]
    r = net.n_clusters
    circle = 0.0 if r == 1 else 1.3 * max(spread) / math.sin(math.pi / r)
    for a, g in enumerate(net.follower_graphs):
        angle = math.pi / 2 - 2 * math.pi * a / r
        centre = circle * np.array([math.cos(angle), math.sin(angle)])
        pos[net.leaders[a]] = centre
        n = g.number_of_nodes()
        given = [g.nodes[i].get("pos") for i in range(n)]
        if n and all(p is not None for p in given):
            local = (np.array(given, float) - 0.5) * 2.0 * spread[a]
            gap = 2.0 * spread[a] / math.sqrt(n)
        else:
            t = 2 * math.pi * np.arange(n) / max(n, 1)
            local = spread[a] * np.stack([np.cos(t), np.sin(t)], axis=1)
            gap = 2 * math.pi * spread[a] / max(n, 1)
        pos[net.followers(a)] = centre + local
        radii[net.followers(a)] = min(max(gap / 3.0, 3.0), 20.0)
    radii[net.leaders] = max(8.0, 2.0 * radii.max())
    pos[:, 1] *= -1.0  # the graph view's y axis points down
    return pos, radii


class RerunSink(Sink):
    """Streams a run into a Rerun recording: every agent's state, the measures, the network.

    Parameters
    ----------
    recording : rerun.RecordingStream
        Where to log; see :func:`open_recording`.
    prefix : str
        Entity path under which everything is logged (``"variants/tau_a=2"``),
        so that several runs can share one recording; ``""`` for the root.
    scenario : Scenario, optional
        Logged as a text document and a recording property, so that the
        recording says what produced it.
    live : bool
        True: send states as iterations complete (a long run is watchable
        while it runs).  False: ignore the per-iteration reports and send the
        finished trajectory in :meth:`finish`, one column per entity (the
        fast path for an engine that is done in moments, such as ``matrix``).
    blueprint : bool
        Send :func:`default_blueprint` at the start (turn off when combining
        several runs under one blueprint of your own).
    flush_seconds : float
        A live sink sends what it has buffered at least this often (wall-clock
        seconds), and whenever it holds about a million states.
    """

    def __init__(
        self,
        recording: rr.RecordingStream,
        prefix: str = "",
        scenario: Scenario | None = None,
        *,
        live: bool = True,
        blueprint: bool = True,
        flush_seconds: float = FLUSH_SECONDS,
    ):
        self.recording = recording
        self.prefix = prefix
        self.root = _entity(prefix)
        self.scenario = scenario
        self.live = live
        self.blueprint = blueprint
        self.flush_seconds = flush_seconds
        self.model: Model | None = None

    # -- the Sink interface -------------------------------------------------

    def start(self, model: Model) -> None:
        """Log the static parts (names, graph, scenario, blueprint) and prepare the buffer."""
        self.model = model
        net = model.network
        dim = model.dim
        self._leaders = net.leaders
        self._groups = [("leaders", net.leaders)] + [
            (f"cluster_{a}", np.arange(net.leaders[a], net.leaders[a] + size))
            for a, size in enumerate(net.sizes)
        ]
        low, high = model.initial[:, 0].min(), model.initial[:, 0].max()
        self._range = (float(low), float(high))
        rows = max(1, min(model.iterations + 1, _ROW_BUDGET // (net.n_agents * dim)))
        self._x = np.empty((rows, net.n_agents, dim))
        self._m = np.empty((rows, len(MEASURES)))
        self._n = 0
        self._k0 = 0
        self._last = time.monotonic()
        for group, ids in self._groups:
            for c in range(dim):
                self._static(self._state_path(group, c), self._series_lines(group, ids, c))
        names = {m: m for m in MEASURES} | {"tolerance": f"tolerance {model.tolerance:g}"}
        for base in ("measures", "measures_log10"):
            for m, name in names.items():
                colour = _rgba(_MEASURE_COLOURS[m])
                width = 1.0 if m == "tolerance" else 2.5
                lines = rr.SeriesLines(names=name, colors=colour, widths=width)
                self._static(f"{self.root}/{base}/{m}", lines)
            self._static(
                f"{self.root}/{base}/clusters",
                rr.SeriesLines(
                    names=[f"cluster {a}" for a in range(net.n_clusters)],
                    colors=np.array(
                        [_rgba(_PALETTE[a % len(_PALETTE)]) for a in range(net.n_clusters)],
                        dtype=np.uint32,
                    ),
                    widths=1.0,
                ),
            )
        self._log_network(model)
        if self.scenario is not None:
            self._log_scenario(self.scenario)
        if self.blueprint:
            self.recording.send_blueprint(default_blueprint(model, self.prefix))

    def iteration(self, k: int, x: np.ndarray, measures: dict[str, float]) -> None:
        """Buffer ``x(k)``; send the buffer when full, every ``flush_seconds``, and at the end."""
        if not self.live:
            return
        if self._n and k != self._k0 + self._n:
            self._flush()
            self._k0 = k
        elif not self._n:
            self._k0 = k
        self._x[self._n] = x
        self._m[self._n] = [measures[m] for m in MEASURES]
        self._n += 1
        now = time.monotonic()
        if (
            self._n == len(self._x)
            or now - self._last >= self.flush_seconds
            or k == self.model.iterations
        ):
            self._flush()
            self._last = now

    def finish(self, result: Result) -> None:
        """Send what is left (or, when not live, the whole trajectory), then the events.

        Whether a measure *stays* within tolerance to the end is known only
        once the run is over, so the agreement events are logged here, placed
        on both timelines at the iteration they name.
        """
        if self.live:
            self._flush()
        else:
            m = np.stack([result.measures.values[name] for name in MEASURES], axis=1)
            self._send(0, result.x, m)
        self._log_events(result)

    # -- extra series -------------------------------------------------------

    def log_series(self, path: str, values, name: str | Sequence[str]) -> None:
        """Log a whole scalar series beside the measures, on both timelines, in one send.

        ``values[k]`` belongs to iteration ``k`` (shape ``(K,)`` for one
        series, ``(K, m)`` for ``m`` series named by the ``m`` entries of
        ``name``).  The values go to ``measures/<path>`` and their ``log10``
        to ``measures_log10/<path>``, so that a bound on a measure (for
        example from :mod:`agentsim.theory`) is drawn on the same axes as the
        measured error it bounds.  Call it after :meth:`start`.
        """
        if self.model is None:
            raise RuntimeError("RerunSink.log_series needs the run's model: call start() first")
        values = np.asarray(values, dtype=float)
        names = [name] if isinstance(name, str) else list(name)
        index = self._index(np.arange(values.shape[0]))
        rel = _entity(path)
        for base, v in (("measures", values), ("measures_log10", _log10(values))):
            where = f"{self.root}/{base}{rel}"
            self._static(where, rr.SeriesLines(names=names))
            self._columns(where, index, rr.Scalars.columns(scalars=v))

    # -- internals ----------------------------------------------------------

    def _state_path(self, group: str, c: int) -> str:
        base = f"{self.root}/states/{group}"
        return base if self.model.dim == 1 else f"{base}/dim_{c}"

    def _series_lines(self, group: str, ids: np.ndarray, c: int) -> rr.SeriesLines:
        net = self.model.network
        cluster = net.cluster
        suffix = "" if self.model.dim == 1 else f" [{c}]"
        leaders = set(net.leaders.tolist())
        if group == "leaders":
            names = [f"agent {i} (cluster {cluster[i]}){suffix}" for i in ids]
        else:
            names = [f"agent {i}{' (leader)' if i in leaders else ''}{suffix}" for i in ids]
        colours = np.array(
            [
                _rgba(_PALETTE[cluster[i] % len(_PALETTE)], 0xFF if i in leaders else 0x90)
                for i in ids
            ],
            dtype=np.uint32,
        )
        widths = [2.5 if i in leaders else 1.0 for i in ids]
        return rr.SeriesLines(names=names, colors=colours, widths=widths)

    def _static(self, path: str, archetype) -> None:
        self.recording.log(path, archetype, static=True, strict=True)

    def _columns(self, path: str, index: list, columns) -> None:
        self.recording.send_columns(path, indexes=index, columns=columns, strict=True)

    def _index(self, ks: np.ndarray) -> list:
        ns = np.rint(ks * (self.model.dt * 1e9)).astype(np.int64).astype("timedelta64[ns]")
        return [
            rr.TimeColumn("iteration", sequence=ks),
            rr.TimeColumn("sim_time", duration=ns),
        ]

    def _flush(self) -> None:
        if self._n:
            self._send(self._k0, self._x[: self._n], self._m[: self._n])
            self._k0 += self._n
            self._n = 0

    def _cluster_intra(self, x: np.ndarray) -> np.ndarray:
        """``max_{i in a} ||x_i - x_l||`` per iteration and cluster, shape ``(T, r)``."""
        net = self.model.network
        d = np.sqrt(((x - x[:, net.leaders[net.cluster]]) ** 2).sum(axis=2))
        return np.maximum.reduceat(d, net.leaders, axis=1)

    def _send(self, k0: int, x: np.ndarray, m: np.ndarray) -> None:
        """Send iterations ``k0 .. k0 + len(x) - 1``: one column per entity."""
        model = self.model
        t = x.shape[0]
        ks = np.arange(k0, k0 + t)
        index = self._index(ks)
        for group, ids in self._groups:
            cols = ids if group == "leaders" else slice(int(ids[0]), int(ids[-1]) + 1)
            for c in range(model.dim):
                scalars = np.ascontiguousarray(x[:, cols, c])
                self._columns(
                    self._state_path(group, c), index, rr.Scalars.columns(scalars=scalars)
                )
        series = {name: m[:, j] for j, name in enumerate(MEASURES)}
        series["tolerance"] = np.full(t, model.tolerance)
        series["clusters"] = self._cluster_intra(x)
        for name, v in series.items():
            for base, w in (("measures", v), ("measures_log10", _log10(v))):
                self._columns(f"{self.root}/{base}/{name}", index, rr.Scalars.columns(scalars=w))
        colours = _colours(x[:, :, 0], *self._range)
        for entity, part in (("clusters", colours), ("leaders", colours[:, self._leaders])):
            column = rr.GraphNodes.columns(colors=part.ravel()).partition(np.full(t, part.shape[1]))
            self._columns(f"{self.root}/network/{entity}", index, column)
        self._log_leader_graphs(ks)

    def _log_leader_graphs(self, ks: np.ndarray) -> None:
        """Log ``G_C(k)`` at every ``k`` in ``ks`` where it switches (and at ``k = 0``)."""
        schedule = self.model.network.schedule
        ks = ks[ks < schedule.at.size]
        switch = ks[(ks == 0) | (schedule.at[ks] != schedule.at[np.maximum(ks - 1, 0)])]
        if switch.size == 0:
            return
        leaders = self._leaders
        edges, lengths = [], []
        for k in switch:
            pairs = [
                (str(leaders[a]), str(leaders[b]))
                for a, b in schedule.graphs[schedule.at[k]].edges()
            ]
            edges.extend(pairs)
            lengths.append(len(pairs))
        if not edges:
            return
        pairs = np.array(edges, dtype=str)
        both = np.stack([pairs, pairs[:, ::-1]], axis=1).reshape(-1, 2)  # a -> b, b -> a
        column = rr.GraphEdges.columns(edges=both).partition(2 * np.array(lengths))
        self._columns(f"{self.root}/network/leaders", self._index(switch), column)

    def _log_network(self, model: Model) -> None:
        net = model.network
        pos, radii = _layout(model)
        leaders = net.leaders
        ids = [str(i) for i in range(net.n_agents)]
        self._static(
            f"{self.root}/network/clusters",
            rr.GraphNodes(node_ids=ids, positions=pos, radii=radii, show_labels=False),
        )
        follower_edges = np.array(net.follower_edges(), dtype=str).reshape(-1, 2)
        if follower_edges.size:
            self._static(f"{self.root}/network/clusters", rr.GraphEdges(edges=follower_edges))
        self._static(
            f"{self.root}/network/leaders",
            rr.GraphNodes(
                node_ids=[str(i) for i in leaders],
                positions=pos[leaders],
                radii=radii[leaders],
                labels=[f"leader {i} (cluster {a})" for a, i in enumerate(leaders)],
                show_labels=False,
            ),
        )
        self._static(  # drawn as arrows both ways: told apart from the follower links
            f"{self.root}/network/leaders",
            rr.GraphEdges.from_fields(graph_type="directed"),
        )

    def _log_scenario(self, scenario: Scenario) -> None:
        resolved = json.dumps(scenario.to_dict(), indent=2)
        text = (
            f"# {scenario.name}\n\n{scenario.description}\n\n"
            f"Source `{scenario.source}`, seed {scenario.seed}, agentsim {__version__}.\n\n"
            f"```json\n{resolved}\n```\n"
        )
        self._static(
            f"{self.root}/scenario", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN)
        )
        self.recording.send_property(
            f"agentsim {self.prefix}".strip(),
            rr.AnyValues(scenario=resolved, source=str(scenario.source), version=__version__),
        )
        if not self.prefix:
            self.recording.send_recording_name(scenario.name)

    def _log_events(self, result: Result) -> None:
        model = self.model
        tol, last = model.tolerance, model.iterations
        rows = []
        per = self._cluster_intra(result.x)
        for a in range(model.network.n_clusters):
            who = f"cluster {a} (leader {model.network.leaders[a]})"
            rows.append((time_to_tolerance(per[:, a], tol), who, "followers within"))
        times = result.times()
        rows.append((times["leaders"], "the leaders", "all pairwise within"))
        rows.append((times["global"], "the network", "every pair of agents within"))
        events = []
        for k, who, what in rows:
            if k is None:
                text = f"{who} does not stay within {tol:g} by the end of the run"
                events.append((last, text, "WARN"))
            else:
                text = f"{who} agrees: {what} {tol:g} from iteration {k} ({k * model.dt:g} s) on"
                events.append((k, text, "INFO"))
        events.sort(key=lambda e: e[0])
        self._columns(
            f"{self.root}/events",
            self._index(np.array([e[0] for e in events])),
            rr.TextLog.columns(text=[e[1] for e in events], level=[e[2] for e in events]),
        )


def blueprint_container(model: Model, prefix: str = "") -> rrb.Container:
    """The default layout of one run under ``prefix``, as a container to combine with others.

    Left: the leaders (and, in a second tab, every agent) over time, above
    one plot per cluster.  Right: the measures on a log10 axis, the network
    graph, and the agreement events beside the scenario.
    """
    root = _entity(prefix)
    r = model.network.n_clusters
    everyone = rrb.TimeSeriesView(
        origin=f"{root}/states",
        contents=[f"{root}/states/cluster_{a}/**" for a in range(r)],
        name="every agent",
        plot_legend=rrb.PlotLegend(visible=False),
    )
    corner = rrb.PlotLegend(rrb.Corner2D.RightTop)
    leaders = rrb.TimeSeriesView(
        origin=f"{root}/states/leaders", name="leaders", plot_legend=corner
    )
    clusters = [
        rrb.TimeSeriesView(
            origin=f"{root}/states/cluster_{a}",
            name=f"cluster {a}",
            plot_legend=rrb.PlotLegend(visible=False),
        )
        for a in range(r)
    ]
    below = rrb.Vertical(*clusters) if r <= 3 else rrb.Grid(*clusters, grid_columns=2)
    right = rrb.Vertical(
        rrb.TimeSeriesView(
            origin=f"{root}/measures_log10", name="measures (log10)", plot_legend=corner
        ),
        rrb.GraphView(origin=f"{root}/network", name="network (colour = state)"),
        rrb.Tabs(
            rrb.TextLogView(origin=f"{root}/events", name="agreement"),
            rrb.TextDocumentView(origin=f"{root}/scenario", name="scenario"),
        ),
        row_shares=[3, 3, 1],
    )
    left = rrb.Vertical(rrb.Tabs(leaders, everyone), below, row_shares=[2, 3])
    return rrb.Horizontal(left, right, column_shares=[3, 2], name=prefix or None)


def default_blueprint(model: Model, prefix: str = "") -> rrb.Blueprint:
    """What a recording opens on: :func:`blueprint_container` on the ``iteration`` timeline."""
    return rrb.Blueprint(
        blueprint_container(model, prefix),
        rrb.TimePanel(timeline="iteration"),
    )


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
