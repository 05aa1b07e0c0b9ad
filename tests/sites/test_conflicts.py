"""Conflict areas of a junction and where a vehicle's path meets them."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import sumolib
from shapely.geometry import Point

from v2i2v.sites.conflicts import (
    VEHICLE_HALF_WIDTH_M, ConflictMap, areas_by_lane, conflict_areas, conflict_map, path_to_conflicts,
    route_internal_lanes, route_lanes,
)
from v2i2v.sites.site import RSUConfig, Route, Site, SiteConfig, bundled_sites, load_site
from v2i2v.sim.simulation import sumo_binary

NODES = """<nodes>
 <node id="C" x="0" y="0" type="priority"/>
 <node id="N" x="0" y="100" type="priority"/>
 <node id="S" x="0" y="-100" type="priority"/>
 <node id="E" x="100" y="0" type="priority"/>
 <node id="W" x="-100" y="0" type="priority"/>
</nodes>"""
EDGES = "<edges>" + "".join(
    f'<edge id="{a}{b}" from="{a}" to="{b}" numLanes="1" speed="13.89" priority="{p}" sidewalkWidth="2"/>'
    for a, b, p in [("N", "C", 1), ("C", "N", 1), ("S", "C", 1), ("C", "S", 1),
                    ("E", "C", 2), ("C", "E", 2), ("W", "C", 2), ("C", "W", 2)]
) + "</edges>"

# Left-hand traffic: "left" is the tight turn that crosses no oncoming traffic.
ROUTES = {
    "sn": ["SC", "CN"], "we": ["WC", "CE"], "ns": ["NC", "CS"], "sw": ["SC", "CW"], "ne": ["NC", "CE"],
    "wn": ["WC", "CN"], "en": ["EC", "CN"],
}


def build_cross_site(folder: Path) -> Site:
    """A 4-arm priority crossroads (one lane and a sidewalk per direction, crosswalks on
    every arm), built with netconvert --lefthand."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "x.nod.xml").write_text(NODES)
    (folder / "x.edg.xml").write_text(EDGES)
    subprocess.run(
        [str(sumo_binary("netconvert")), "--lefthand", "-n", "x.nod.xml", "-e", "x.edg.xml",
         "--crossings.guess", "--no-turnarounds", "-o", "x.net.xml", "--no-warnings"],
        cwd=folder, check=True, capture_output=True,
    )
    routes = [Route(r, edges, "straight") for r, edges in ROUTES.items()]
    config = SiteConfig(name="cross", layout="4-arm test crossroads", net="x.net.xml",
                        rsu=RSUConfig(position=(100.0, 100.0)), routes=routes)
    return Site(folder=folder, config=config)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Site:
    return build_cross_site(tmp_path_factory.mktemp("cross"))


def _movement_lane(site: Site, route: str) -> str:
    return route_internal_lanes(site, ROUTES[route], ROUTES[route][0] + "_1")[0]


def _area(site: Site, route_a: str, route_b: str):
    a, b = _movement_lane(site, route_a), _movement_lane(site, route_b)
    return [x for x in conflict_areas(site) if set(x.lanes) == {a, b}]


def test_crossing_and_merging_pairs_have_areas(site):
    (cross,) = _area(site, "sn", "we")
    assert cross.kind == "crossing"
    (merge,) = _area(site, "sn", "wn")  # both end on CN
    assert merge.kind == "merging"
    (turn,) = _area(site, "en", "ns")  # the wide turn crosses the oncoming straight
    assert turn.kind == "crossing"


def test_non_conflicting_pairs_have_none(site):
    assert _area(site, "sn", "ns") == []  # opposite straights
    assert _area(site, "sw", "ne") == []  # opposite tight (left) turns
    assert _area(site, "sn", "sw") == []  # same approach lane, diverging


def test_pedestrian_crossings_conflict_with_the_movements_over_them(site):
    net = site.net
    crossings = [e for e in net.getEdges() if e.getFunction() == "crossing"]
    assert len(crossings) == 4
    sn = _movement_lane(site, "sn")
    ped = [a for a in areas_by_lane(site)[sn] if a.kind == "pedestrian"]
    crossed = {net.getLane(a.lanes[1]).getEdge().getCrossingEdges()[0].getID() for a in ped}
    # S->N crosses the crosswalk over its own arm (SC/CS) and the one over CN/NC.
    assert len(ped) == 2
    assert {e for a in ped for e in
            (x.getID() for x in net.getLane(a.lanes[1]).getEdge().getCrossingEdges())} == {"SC", "CS", "CN", "NC"}
    assert crossed


def test_areas_are_valid_polygons_of_plausible_size(site):
    cm = conflict_map(site)
    areas = conflict_areas(site)
    assert len({a.id for a in areas}) == len(areas)
    for a in areas:
        assert a.polygon.is_valid
        assert 1.0 < a.polygon.area < 40.0, (a.id, a.polygon.area)
        for lane in a.lanes:
            assert cm.movements[lane].footprint.buffer(1e-6).contains(a.polygon)
    # Two straight 3.2 m lanes crossing at a right angle overlap in a 3.2 m square.
    (cross,) = _area(site, "sn", "we")
    assert cross.polygon.area == pytest.approx(3.2 * 3.2, rel=0.02)


def test_route_lanes_follow_the_via_chain(site):
    assert route_lanes(site, ["SC", "CN"], "SC_1") == ["SC_1", ":C_1_0", "CN_1"]
    wide = route_lanes(site, ["EC", "CN"], "EC_1")
    assert wide[0] == "EC_1" and wide[-1] == "CN_1" and len(wide) == 4  # split at the internal junction
    assert route_lanes(site, ["EC", "CN"], wide[2]) == wide[2:]
    assert route_lanes(site, ["EC", "CN"], "CN_1") == ["CN_1"]


def test_path_to_conflicts_matches_the_geometry(site):
    net = site.net
    found = path_to_conflicts(site, ["SC", "CN"], "SC_1", 50.0)
    assert found
    enters = [s_in for _, s_in, _ in found]
    assert enters == sorted(enters)
    assert all(s_out > s_in for _, s_in, s_out in found)
    lane_len = net.getLane("SC_1").getLength()
    stop_line = lane_len - 50.0
    assert all(stop_line - 1e-6 <= s_in < stop_line + 20.0 for s_in in enters)
    # Driving on the left, S->N first crosses the westbound lane, then the eastbound one:
    # 4 m of crosswalk and 3.2 m of lane into the straight connection. The span is where
    # two vehicle bands (2.3 m) meet, in the middle of the 3.2 m square.
    (cross,) = _area(site, "sn", "we")
    s_in, s_out = next((a, b) for area, a, b in found if area.id == cross.id)
    band = 2 * VEHICLE_HALF_WIDTH_M
    assert s_in == pytest.approx(stop_line + 7.2 + (3.2 - band) / 2, abs=0.05)
    assert s_out - s_in == pytest.approx(band, abs=0.05)
    # A metre past s_in the centreline is inside the area; a metre short of the area it is not.
    shape = net.getLane("SC_1").getShape() + net.getLane(":C_1_0").getShape()[1:]
    point = lambda s: Point(sumolib.geomhelper.positionAtShapeOffset(shape, 50.0 + s))  # noqa: E731
    assert cross.polygon.contains(point(s_in + 1.0))
    assert cross.polygon.distance(point(s_in - (3.2 - band) / 2 - 1.0)) > 0.9
    # Moving the front moves every distance by the same amount.
    later = path_to_conflicts(site, ["SC", "CN"], "SC_1", 60.0)
    assert np.allclose([a - b for (_, a, _), (_, b, _) in zip(found, later)], 10.0)


def test_conflict_map_is_cached_per_net(site):
    assert conflict_map(site) is conflict_map(site)
    assert isinstance(conflict_map(site), ConflictMap)


@pytest.mark.parametrize("name", ["hyogo", "fukuoka", "tokushima", "campus"])
def test_bundled_sites(name):
    assert name in bundled_sites()
    site = load_site(name)
    areas = conflict_areas(site)
    for a in areas:
        assert a.polygon.is_valid and 0.1 <= a.polygon.area < 60.0, (a.id, a.polygon.area)
    for route in site.config.routes:
        first = site.net.getEdge(route.edges[0])
        lanes = [lane.getID() for lane in first.getLanes() if lane.allows("passenger")]
        for lane in lanes:
            path = route_lanes(site, route.edges, lane)
            assert path[0] == lane and site.net.getLane(path[-1]).getEdge().getID() == route.edges[-1]
            found = path_to_conflicts(site, route.edges, lane, 0.0)
            enters = [s for _, s, _ in found]
            assert enters == sorted(enters) and all(s >= -1e-6 for s in enters)
    if name != "hyogo":  # hyogo's merge is a lane change on the acceleration lane, not a junction
        assert {a.kind for a in areas} >= {"crossing", "pedestrian"}
