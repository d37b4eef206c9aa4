"""Run outputs on disk: ``trajectory.npz``, ``network.npz`` and ``summary.json``.

Every file is written under a temporary name in the output directory and
renamed into place only once all of them are complete, so a run that fails or
is interrupted leaves no half-written file behind.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

import numpy as np

from agentsim import bounds
from agentsim.engines.base import Result
from agentsim.errors import OutputError
from agentsim.metrics import MEASURES
from agentsim.scenario import Scenario

__all__ = ["network_arrays", "summary", "trajectory_arrays", "write_outputs"]


def trajectory_arrays(result: Result) -> dict[str, np.ndarray]:
    """``x`` (recorded, N, dim); ``iteration`` and ``t`` (s) of its rows; ``cluster``; ``leaders``.

    Without ``[time] record_every`` the rows are every iteration ``0..iterations``.
    """
    net = result.model.network
    return {
        "x": result.x,
        "iteration": result.recorded,
        "t": result.t,
        "cluster": net.cluster,
        "leaders": net.leaders,
    }


def network_arrays(result: Result) -> dict[str, np.ndarray]:
    """``W`` (N, N) follower weights, leader rows zero; ``V`` (P, r, r); ``V_at`` (iterations,)."""
    net = result.model.network
    return {
        "W": net.weight_matrix().toarray(),
        "V": net.leader_weights,
        "V_at": net.schedule.at,
    }


def _seconds(k: int | None, dt: float) -> float | None:
    return None if k is None else k * dt


def summary(result: Result, scenario: Scenario, version: str) -> dict:
    """Everything needed to know what ran and what it measured, as JSON-ready data."""
    model = result.model
    times = result.times()
    final = result.measures.final()
    return {
        "agentsim": version,
        "engine": result.engine,
        "source": scenario.source,
        "seed": scenario.seed,
        "scenario": scenario.to_dict(),
        "agents": model.network.n_agents,
        "clusters": model.network.n_clusters,
        "dim": model.dim,
        "dt_seconds": model.dt,
        "iterations": model.iterations,
        "delays_iterations": {
            "clusters": list(model.cluster_delay),
            "leaders": model.leader_delay,
            "cluster_self": list(model.cluster_self_delay),
            "leader_self": model.leader_self_delay,
        },
        "tolerance": model.tolerance,
        "measures": {
            name: {
                "final": final[name],
                "time_to_tolerance_iterations": times[name],
                "time_to_tolerance_seconds": _seconds(times[name], model.dt),
            }
            for name in MEASURES
        },
        "messages": result.messages or None,
        "assumption_violations": list(model.violations),
        "theory": bounds.summary(model, result.x, result.measures.values, result.recorded),
        "wall_seconds": result.wall_seconds,
    }


def _npz(arrays: dict[str, np.ndarray]) -> Callable[[IO[bytes]], None]:
    return lambda f: np.savez(f, **arrays)


def _json(data: dict) -> Callable[[IO[bytes]], None]:
    return lambda f: f.write((json.dumps(data, indent=2, allow_nan=False) + "\n").encode())


def _umask() -> int:
    current = os.umask(0)
    os.umask(current)
    return current


def write_files(directory: str | os.PathLike, writers: dict[str, Callable[[IO[bytes]], None]]):
    """Write ``{name: writer}`` into ``directory``, all or nothing.

    Each writer gets a binary file object.  The files appear under their
    names only after every writer has finished; on any error the temporary
    files are removed and :class:`~agentsim.errors.OutputError` is raised.
    """
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output directory {str(directory)!r}: {exc}") from exc
    mode = 0o666 & ~_umask()
    staged: list[tuple[str, Path]] = []
    try:
        for name, write in writers.items():
            fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{name}.", suffix=".part")
            staged.append((tmp, directory / name))
            os.chmod(tmp, mode)
            with os.fdopen(fd, "wb") as f:
                write(f)
                f.flush()
                os.fsync(f.fileno())
        for tmp, final in staged:
            os.replace(tmp, final)
    except OSError as exc:
        raise OutputError(f"cannot write outputs in {str(directory)!r}: {exc}") from exc
    finally:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)
    return [final for _, final in staged]


def write_outputs(
    directory: str | os.PathLike, result: Result, scenario: Scenario, version: str
) -> list[Path]:
    """Write ``trajectory.npz``, ``network.npz`` and ``summary.json`` into ``directory``."""
    return write_files(
        directory,
        {
            "trajectory.npz": _npz(trajectory_arrays(result)),
            "network.npz": _npz(network_arrays(result)),
            "summary.json": _json(summary(result, scenario, version)),
        },
    )
