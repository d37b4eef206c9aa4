"""``agentsim plot DIR``: a static figure of a run, a sweep or a comparison.

:mod:`agentsim.cli` registers it with :func:`add_parser` and dispatches to
:data:`COMMANDS`.  The drawing is :mod:`agentsim.plot`; matplotlib is imported
only when the command runs, and its absence is a one-line error saying how to
install the ``plot`` extra (exit status 2, as every error a user can cause).
"""

from __future__ import annotations

import argparse

from agentsim import plot
from agentsim.errors import UsageError, toml_value

__all__ = ["COMMANDS", "add_parser", "parse_clusters"]


def parse_clusters(text: str | None) -> tuple[int, ...] | None:
    """``--clusters 0,2`` as ``(0, 2)``; None when not given.

    >>> parse_clusters("0, 2"), parse_clusters(None)
    ((0, 2), None)
    """
    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    if not parts or not all(p.lstrip("-").isdigit() for p in parts):
        raise UsageError(
            f"--clusters {toml_value(text)}: not a comma-separated list of cluster indices; "
            "give e.g. --clusters 0,2 (clusters count from 0)"
        )
    return tuple(int(p) for p in parts)


def _plot(args: argparse.Namespace) -> int:
    written = plot.plot(
        args.dir,
        args.out,
        measures=args.measures or None,
        clusters=parse_clusters(args.clusters),
        followers=args.followers,
        title=args.title,
    )
    print(f"wrote      {written}")
    return 0


def add_parser(sub) -> None:
    """Add ``plot`` to the CLI's subparsers ``sub``."""
    p = sub.add_parser(
        "plot",
        help="draw a run, a sweep or a comparison as a figure (png, svg, pdf)",
        description="Draw an output directory as a figure. A run's directory (agentsim run "
        "--out): the agents' states against time, coloured by cluster with the leaders thick, "
        "and the measures on a log axis with the tolerance and the paper's bounds where they "
        "apply. A sweep's (agentsim sweep --out): each run's time to tolerance against the "
        "varied key, the replicates' spread and the least-squares line. A comparison (a "
        "directory whose subdirectories are runs, one per variant): the variants side by "
        'side. Needs matplotlib: pip install -e ".[plot]".',
    )
    p.add_argument(
        "dir",
        metavar="DIR",
        help="an output directory of agentsim run or agentsim sweep, or a directory of runs",
    )
    p.add_argument(
        "--out",
        metavar="FILE",
        help="the figure to write; its suffix picks the format: .png, .svg or .pdf "
        "(default: DIR.png, beside DIR); written all or nothing",
    )
    p.add_argument(
        "--measure",
        dest="measures",
        action="append",
        default=[],
        metavar="M",
        help="a measure to show: intra, leaders or global (repeatable; default: all three "
        "for a run or comparison, the scenario's [sweep] measure or intra for a sweep)",
    )
    p.add_argument(
        "--clusters",
        metavar="A,B,...",
        help="the clusters whose agents are drawn, counting from 0, e.g. 0,2 "
        "(default: all; a run or comparison only)",
    )
    p.add_argument(
        "--followers",
        type=int,
        metavar="N",
        help="draw at most N followers per cluster, evenly spaced, for large networks "
        "(default: all; a run or comparison only)",
    )
    p.add_argument(
        "--title", metavar="TEXT", help="the figure's title (default: the scenario and its setting)"
    )


COMMANDS = {"plot": _plot}
