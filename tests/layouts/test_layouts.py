"""The generated layouts (crossroads at 45°, 60° and 75°, a Y-junction, a T-junction with a two-lane
minor approach, a roundabout): each builds with netconvert --lefthand and validates as a site, and
every CAV controller drives a short run on each with no gridlock and no CAV–CAV collision.

The long version, 100 passages per layout and controller: ``make layouts`` (benchmarks/layouts.py).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import pytest
from shapely.geometry import LineString, Polygon

from generate_layouts import LAYOUTS, write_layout
from v2i2v.sim.cosim import CoSimulation, RunConfig
from v2i2v.sites.site import load_site

CAV_CONTROLLERS = ("rsu-fcfs", "autoware", "coop-perception")
PASSAGES = 6
# the site's 6 CAVs but 4 HDVs, not 14: the six passages (the CAVs that all start at once and
# meet at the junction) take half the simulated time, so the 18 runs fit in about a minute
DEMAND = {"cavs": 6, "hdvs": 4}
GRIDLOCK_S = 120.0  # no passage for this long with CAVs in the net: gridlock [s] (a free trip takes about 40 s)
MAX_SIM_S = 400.0  # a run still short of its passages by then is stuck [s]


@pytest.fixture(scope="module")
def sites(tmp_path_factory):
    root = tmp_path_factory.mktemp("layouts")
    return {name: write_layout(name, root) for name in LAYOUTS}


@pytest.mark.parametrize("name", LAYOUTS)
def test_layout_builds_left_hand_and_validates(sites, name):
    site = load_site(sites[name].folder)  # validates: routes on the net, buildings off lanes and crosswalks
    layout = LAYOUTS[name]
    root = ET.parse(site.net_file).getroot()
    assert root.get("lefthand") == "true"
    corners = {"cross45": 4, "cross60": 4, "cross75": 4, "yjunction": 3, "tjunction2": 2, "roundabout": 4}
    assert len(site.config.buildings) == corners[name]
    arms = len(layout.arms)
    assert len(site.config.routes) == arms * (arms - 1)
    crossings = [e for e in site.net.getEdges(withInternal=True) if e.getFunction() == "crossing"]
    assert len(crossings) == arms
    assert all(site.net.hasEdge(f"{a.id}_in") and site.net.hasEdge(f"{a.id}_out") for a in layout.arms)


@pytest.mark.parametrize("name", LAYOUTS)
def test_corner_buildings_hide_each_arm_from_the_next(sites, name):
    """The sight line between two neighbouring arms, 40 m out on each, runs through a building."""
    arms = sorted(LAYOUTS[name].arms, key=lambda a: a.angle_deg % 360.0)
    houses = [Polygon(b.polygon) for b in sites[name].config.buildings]
    for a, b in zip(arms, arms[1:] + arms[:1]):
        if (b.angle_deg - a.angle_deg) % 360.0 >= 179.0:
            continue  # a straight road's far side: no corner
        sight = LineString([40.0 * a.unit, 40.0 * b.unit])
        assert any(sight.intersects(h) for h in houses), (a.id, b.id)


@pytest.mark.parametrize("angle", [45, 60, 75])
def test_crossroads_minor_road_meets_the_main_road_at_its_angle(sites, angle):
    net = sites[f"cross{angle}"].net
    def heading(edge: str) -> float:
        (x0, y0), (x1, y1) = (p[:2] for p in net.getEdge(edge).getLanes()[1].getShape()[-2:])
        return math.degrees(math.atan2(y1 - y0, x1 - x0))
    between = (heading("s_in") - heading("w_in")) % 180.0
    assert between == pytest.approx(angle, abs=0.5)


def test_two_lane_minor_approach_has_one_lane_per_turn(sites):
    site = sites["tjunction2"]
    s_in = site.net.getEdge("s_in")
    assert s_in.getLaneNumber() == 3  # sidewalk, left-turn lane, right-turn lane
    targets = {lane.getIndex(): {c.getTo().getID() for c in lane.getOutgoing()} for lane in s_in.getLanes()[1:]}
    assert targets == {1: {"w_out"}, 2: {"e_out"}}


@pytest.mark.parametrize("name", [n for n in LAYOUTS if LAYOUTS[n].ring is None])
def test_route_maneuvers_agree_with_sumo(sites, name):
    """A left route takes SUMO's left (or partly left) link, a right one its right link; a straight
    one may bend (the Y-junction's main road, which SUMO calls partly right)."""
    site = sites[name]
    expect = {"left": "lL", "right": "rR", "straight": "sLR"}
    for r in site.config.routes:
        a, b = (site.net.getEdge(e) for e in r.edges[:2])
        dirs = {c.getDirection() for c in a.getConnections(b)}
        assert dirs and dirs <= set(expect[r.maneuver]), (r.id, r.maneuver, dirs)


@pytest.mark.parametrize("controller", CAV_CONTROLLERS)
@pytest.mark.parametrize("name", LAYOUTS)
def test_short_run_has_no_gridlock_and_no_cav_cav_collision(sites, name, controller):
    config = RunConfig(site=str(sites[name].folder), controller=controller, passages=PASSAGES, seed=0,
                       gridlock_s=GRIDLOCK_S, max_sim_time_s=MAX_SIM_S)
    result = CoSimulation(config, demand_options=DEMAND).run()
    summary = result.summary
    assert summary["ended_by"] == "passages", (
        f"{name} / {controller}: ended by {summary['ended_by']} after {len(result.passages)} passages: "
        f"{summary.get('gridlock') or summary.get('stopped_by')}")
    cav_cav = [(e["time_s"], e["vehicle_id"], e["other_id"], e["x"], e["y"]) for e in result.events
               if e["kind"] == "collision" and str(e["other_id"]).startswith("cav.")]
    assert not cav_cav, f"{name} / {controller}: CAV–CAV collisions (time, ids, x, y): {cav_cav}"
