"""Tests of agentsim.io.rerun.blueprint: the default layout of a recording."""

from __future__ import annotations

from rerun_helpers import read, record, scenario


def test_default_blueprint_opens_on_leaders_clusters_measures_and_graph(tmp_path):
    scn = scenario(tmp_path)
    record(tmp_path / "b.rrd", scn)
    views = {}
    for parts in read(tmp_path / "b.rrd", store="blueprint").values():
        static = parts["static"]
        if "ViewBlueprint:space_origin" in static:
            (origin,) = static["ViewBlueprint:space_origin"]
            views[origin] = static["ViewBlueprint:class_identifier"][0]
    want = {"/states/leaders": "TimeSeries", "/measures_log10": "TimeSeries", "/network": "Graph"}
    want |= {f"/states/cluster_{a}": "TimeSeries" for a in range(3)}
    want |= {"/measures": "TimeSeries", "/measures_log10/clusters": "TimeSeries"}
    want |= {"/theory": "TextDocument", "/theory/bounds": "TextLog", "/events": "TextLog"}
    assert want.items() <= views.items()
