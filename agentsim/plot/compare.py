"""A comparison's figure, as the paper's Fig. 7: the variants side by side.

One column per variant (its directory's name as the title, ``latency=2``):
the states above, the measures on a log axis below, as in
:mod:`agentsim.plot.run`; rows share their y axis, so the columns compare at a
glance.  matplotlib is imported only when drawing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from agentsim.analysis.metrics import MEASURES
from agentsim.plot.backend import new_figure
from agentsim.plot.load import CompareData, check_clusters, check_measures
from agentsim.plot.run import measure_limits, measures_panel, setting, states_panel

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["common_setting", "compare_figure"]


def common_setting(data: CompareData) -> str:
    """The parameters every variant shares, in :func:`~agentsim.plot.run.setting`'s words."""
    parts = [setting(v.summary).split(", ") for v in data.variants]
    first = parts[0]
    return ", ".join(p for p in first if all(p in other for other in parts[1:]))


def compare_figure(
    data: CompareData,
    measures: Sequence[str] = MEASURES,
    clusters: Sequence[int] | None = None,
    followers: int | None = None,
    title: str | None = None,
) -> Figure:
    """The variants of ``data`` side by side: states above, measures (log axis) below.

    Parameters
    ----------
    data : CompareData
        The comparison (:func:`agentsim.plot.load.load_compare`).
    measures, clusters, followers, title
        As for :func:`agentsim.plot.run.run_figure`; ``clusters`` must exist in every variant.

    Returns
    -------
    matplotlib.figure.Figure
        Axes ``2 v`` the states of variant ``v``, axes ``2 v + 1`` its measures.
    """
    measures = check_measures(list(measures))
    shown = [
        check_clusters(None if clusters is None else tuple(clusters), v.n_clusters, v.path)
        for v in data.variants
    ]
    n = len(data.variants)
    fig = new_figure(max(4.0 * n + 1.0, 7.0), 7.5)
    grid = fig.add_gridspec(2, n, height_ratios=(1.2, 1.0))
    limits = measure_limits(data.variants, measures)
    first_top = first_bottom = None
    for v, run in enumerate(data.variants):
        # made in this order so that figure.axes is states, measures, variant by variant
        top = fig.add_subplot(grid[0, v], sharey=first_top)
        bottom = fig.add_subplot(grid[1, v], sharex=top, sharey=first_bottom)
        first_top, first_bottom = first_top or top, first_bottom or bottom
        states_panel(top, run, shown[v], followers, legend=False)
        top.set_title(run.label)
        top.tick_params(labelbottom=False)
        measures_panel(bottom, run, measures, legend=False, limits=limits, note_width=60)
        bottom.set_xlabel("time (s)")
        if run.t.size > 1:
            bottom.set_xlim(float(run.t[0]), float(run.t[-1]))
        if v:
            top.set_ylabel("")
            bottom.set_ylabel("")
    entries: dict[str, Any] = {}
    for ax in fig.axes:  # one legend for all: each label once, from its first panel
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    note = "" if followers is None else f"; {followers} followers per cluster drawn, thin"
    fig.legend(
        list(entries.values()),
        list(entries),
        loc="outside lower center",
        ncols=min(4, len(entries)),
        fontsize="small",
        title=f"leaders thick{note}",
        title_fontsize="small",
    )
    name = data.variants[0].name
    default = f"{name}: {n} variant{'s' if n != 1 else ''}\n{common_setting(data)}"
    fig.suptitle(title if title is not None else default, fontsize="medium")
    return fig
