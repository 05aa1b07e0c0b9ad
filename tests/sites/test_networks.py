"""The four bundled sites: reproducible nets, site.yaml contents, and short real libsumo runs.

Everything here runs the pinned netconvert and libsumo; nothing is mocked.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from pathlib import Path

import pytest
from shapely.geometry import LineString, Point, Polygon

from v2i2v.sim.simulation import sumo_binary, sumo_home
from v2i2v.sites.build import build_net, netconvert_binary, site_netccfg, strip_generated_header
from v2i2v.sites.site import NETWORKS_DIR, Site, load_site

SITES = ["hyogo", "fukuoka", "tokushima", "campus"]
STEP_S = 0.05

# the manoeuvres each layout offers at its junction
MANEUVERS = {
    "hyogo": {"straight"},
    "fukuoka": {"left", "straight", "right"},
    "tokushima": {"left", "straight", "right"},
    "campus": {"left", "straight", "right"},
}
DIRECTION = {"l": "left", "L": "left", "s": "straight", "r": "right", "R": "right"}


@pytest.fixture(scope="module")
def sites() -> dict[str, Site]:
    return {name: load_site(name) for name in SITES}


@contextmanager
def sumo(net: Path, *options: str):
    """A libsumo simulation of ``net`` at the project's step length; always closed."""
    import libsumo

    libsumo.start([str(sumo_binary("sumo")), "-n", str(net), "--step-length", str(STEP_S), "--no-step-log",
                   "--collision.check-junctions", "--collision.action", "warn", *options])
    try:
        libsumo.vehicletype.copy("DEFAULT_VEHTYPE", "car")
        libsumo.vehicletype.copy("DEFAULT_BIKETYPE", "bike")
        libsumo.vehicletype.copy("DEFAULT_PEDTYPE", "ped")
        yield libsumo
    finally:
        libsumo.close()


def run_until_empty(api, limit_s: float) -> dict:
    """Step until nobody is left or ``limit_s`` passes; record what happened.

    Returns arrival times, teleports, collisions and, per road user, the
    sequence of lanes (vehicles) or edges (persons) it was on.
    """
    arrived: dict[str, float] = {}
    teleports: list[str] = []
    collisions: list[tuple[str, str]] = []
    track: dict[str, list[str]] = {}

    def visit(uid: str, where: str) -> None:
        seq = track.setdefault(uid, [])
        if not seq or seq[-1] != where:
            seq.append(where)

    while api.simulation.getMinExpectedNumber() > 0 and api.simulation.getTime() < limit_s:
        api.simulationStep()
        now = api.simulation.getTime()
        for vid in api.simulation.getArrivedIDList():
            arrived[vid] = now
        for pid in api.simulation.getArrivedPersonIDList():
            arrived[pid] = now
        teleports += api.simulation.getStartingTeleportIDList()
        collisions += [(c.collider, c.victim) for c in api.simulation.getCollisions()]
        for vid in api.vehicle.getIDList():
            visit(vid, api.vehicle.getLaneID(vid))
        for pid in api.person.getIDList():
            visit(pid, api.person.getRoadID(pid))
    return {"arrived": arrived, "teleports": teleports, "collisions": collisions, "track": track,
            "left": list(api.vehicle.getIDList()) + list(api.person.getIDList())}


def add_walk(api, pid: str, from_edge: str, to_edge: str, depart: float) -> list[str]:
    """A pedestrian on the walk, routed the way the demand generator routes it."""
    stages = api.simulation.findIntermodalRoute(from_edge, to_edge, modes="")
    edges = [e for s in stages for e in s.edges]
    assert edges, f"no walking route from {from_edge} to {to_edge}"
    api.person.add(pid, edges[0], 0.0, depart=depart, typeID="ped")
    api.person.appendWalkingStage(pid, edges, -1)
    return edges


# --- the build --------------------------------------------------------------------


@pytest.mark.parametrize("name", SITES)
def test_rebuild_is_identical_to_committed_net(name, tmp_path):
    site_dir = NETWORKS_DIR / name
    committed = (site_dir / f"{name}.net.xml").read_text()
    rebuilt = build_net(site_dir, tmp_path / f"{name}.net.xml").read_text()
    assert "<!-- generated on" in rebuilt
    assert "<!-- generated on" not in strip_generated_header(rebuilt)
    assert strip_generated_header(rebuilt) == strip_generated_header(committed)


@pytest.mark.parametrize("name", SITES)
def test_netccfg_is_relative_and_sets_the_required_options(name):
    site_dir = NETWORKS_DIR / name
    config = ET.parse(site_netccfg(site_dir)).getroot()
    options = {el.tag: el.get("value") for section in config for el in section}
    assert options["lefthand"] == "true"
    assert options["no-turnarounds"] == "true"
    assert options["walkingareas"] == "true"
    assert options["offset.disable-normalization"] == "true"
    assert options["output-file"] == f"{name}.net.xml"
    for key in ("node-files", "edge-files", "connection-files", "tllogic-files"):
        if key in options:
            assert not Path(options[key]).is_absolute()
            assert (site_dir / options[key]).is_file(), options[key]
    assert netconvert_binary().is_relative_to(sumo_home())


@pytest.mark.parametrize("name", SITES)
def test_net_is_lefthand(name):
    _, root = next(ET.iterparse(NETWORKS_DIR / name / f"{name}.net.xml", events=("start",)))
    assert root.tag == "net"
    assert root.get("lefthand") == "true"
    assert root.get("walkingareas") == "true"


def test_strip_generated_header_keeps_the_rest():
    text = ('<?xml version="1.0" encoding="UTF-8"?>\n\n<!-- generated on 2026-01-01 by netconvert\n'
            '<netconvertConfiguration><input/></netconvertConfiguration>\n-->\n\n<net version="1.20">\n'
            '<!-- a later comment -->\n</net>\n')
    stripped = strip_generated_header(text)
    assert stripped == ('<?xml version="1.0" encoding="UTF-8"?>\n\n<net version="1.20">\n'
                        '<!-- a later comment -->\n</net>\n')
    assert strip_generated_header(stripped) == stripped


# --- the sites --------------------------------------------------------------------


@pytest.mark.parametrize("name", SITES)
def test_site_has_the_required_parts(sites, name):
    site = sites[name]
    cfg = site.config
    assert cfg.name == name
    assert cfg.rsu.service_radius_m == 25.0
    assert cfg.speed_limits_kmh
    assert {r.maneuver for r in cfg.routes} == MANEUVERS[name]
    assert any(r.bike for r in cfg.routes)
    assert all(r.cav and r.hdv for r in cfg.routes)
    assert cfg.walks
    assert (cfg.demand.cavs, cfg.demand.hdvs) == ((2, 6) if name == "campus" else (6, 14))
    steps = cfg.hdv.reaction_time_s / STEP_S
    assert 0.5 <= cfg.hdv.reaction_time_s <= 1.0 and abs(steps - round(steps)) < 1e-9
    assert cfg.hdv.sigma == pytest.approx(0.5)
    assert cfg.hdv.impatience > 0


@pytest.mark.parametrize("name", SITES)
def test_route_maneuvers_match_the_net(sites, name):
    net = sites[name].net
    for route in sites[name].config.routes:
        dirs = []
        for a, b in zip(route.edges, route.edges[1:]):
            conns = net.getEdge(a).getConnections(net.getEdge(b))
            dirs += [DIRECTION[c.getDirection()] for c in conns]
        turns = {d for d in dirs if d != "straight"}
        assert turns <= {route.maneuver}, (route.id, dirs)
        if route.maneuver != "straight":
            assert route.maneuver in turns, (route.id, dirs)


@pytest.mark.parametrize("name", SITES)
def test_walks_start_and_end_at_the_fringe(sites, name):
    net = sites[name].net
    for walk in sites[name].config.walks:
        assert net.getEdge(walk.from_edge).getFromNode().getType() == "dead_end", walk
        assert net.getEdge(walk.to_edge).getToNode().getType() == "dead_end", walk


def _lane_footprints(site: Site):
    for edge in site.net.getEdges(withInternal=True):
        for lane in edge.getLanes():
            shape = lane.getShape()
            if edge.getFunction() == "walkingarea":
                yield lane, Polygon(shape)
            elif len(shape) >= 2:
                yield lane, LineString(shape).buffer(lane.getWidth() / 2, cap_style=2)


@pytest.mark.parametrize("name", SITES)
def test_buildings_and_rsu_stay_off_the_roads_and_sidewalks(sites, name):
    site = sites[name]
    buildings = [Polygon(b.polygon) for b in site.config.buildings]
    rsu = Point(site.config.rsu.position)
    for lane, footprint in _lane_footprints(site):
        for b, poly in zip(site.config.buildings, buildings):
            assert not poly.intersects(footprint), (b.name, lane.getID())
        assert not footprint.contains(rsu), lane.getID()
    assert not any(poly.contains(rsu) for poly in buildings)
    junction = site.net.getNode("C" if name in ("fukuoka", "campus") else "T" if name == "tokushima" else "M")
    assert math.dist(junction.getCoord(), site.config.rsu.position) < 20.0


@pytest.mark.parametrize("name", SITES)
def test_sidewalks_are_for_pedestrians_only_and_roads_for_vehicles_and_bikes(sites, name):
    for edge in sites[name].net.getEdges(withInternal=True):
        lanes = edge.getLanes()
        if edge.getFunction() in ("crossing", "walkingarea"):
            assert all(l.allows("pedestrian") and not l.allows("passenger") for l in lanes)
            continue
        if edge.getFunction() == "":
            sidewalk, road = lanes[0], lanes[1:]
            assert sidewalk.allows("pedestrian")
            assert not sidewalk.allows("passenger") and not sidewalk.allows("bicycle"), sidewalk.getID()
        else:
            road = lanes
        for lane in road:
            assert lane.allows("passenger") and lane.allows("bicycle"), lane.getID()
            assert not lane.allows("pedestrian"), lane.getID()


def test_campus_lanes_are_narrow(sites):
    net = sites["campus"].net
    for edge in net.getEdges(withInternal=False):
        road = edge.getLanes()[1:]
        assert len(road) == 1
        assert road[0].getWidth() == pytest.approx(2.75), road[0].getID()
        assert edge.getSpeed() == pytest.approx(20 / 3.6, abs=0.01)
    # one lane each way: a 5.5 m carriageway
    assert sum(l.getWidth() for e in ("w_in", "w_out") for l in net.getEdge(e).getLanes()[1:]) <= 5.5
    assert len(net.getNode("C").getIncoming()) and net.getNode("C").getType() == "priority"
    crossings = [e for e in net.getEdges(withInternal=True) if e.getFunction() == "crossing"]
    assert len(crossings) == 4


def test_campus_side_road_yields(sites):
    net = sites["campus"].net
    node = net.getNode("C")
    main = net.getEdge("w_in").getConnections(net.getEdge("e_out"))[0]
    side = net.getEdge("n_in").getConnections(net.getEdge("s_out"))[0]
    # the side road's link must yield to the main road's, not the other way round
    assert node.forbids(main, side)
    assert not node.forbids(side, main)


def test_tokushima_minor_road_must_stop(sites):
    net = sites["tokushima"].net
    assert net.getNode("T").getType() == "priority_stop"
    assert net.getEdge("s_in").getPriority() < net.getEdge("w_in").getPriority()


def test_hyogo_acceleration_lane_is_60_m_and_ends(sites):
    net = sites["hyogo"].net
    accel = net.getEdge("accel")
    sidewalk, acc_lane, kerb, median = accel.getLanes()
    assert acc_lane.getLength() == pytest.approx(60.0, abs=0.01)
    assert [c.getToLane().getID() for c in acc_lane.getOutgoing()] == []  # it ends
    assert [c.getToLane().getID() for c in kerb.getOutgoing()] == ["main_out_1"]
    assert [c.getToLane().getID() for c in median.getOutgoing()] == ["main_out_2"]
    assert len(net.getEdge("main_out").getLanes()) == 3  # sidewalk + 2
    ramp_targets = {c.getToLane().getID() for l in net.getEdge("ramp_in").getLanes()[1:] for c in l.getOutgoing()}
    main_targets = {c.getToLane().getID() for l in net.getEdge("main_in").getLanes()[1:] for c in l.getOutgoing()}
    assert ramp_targets == {"accel_1"}
    assert main_targets == {"accel_2", "accel_3"}
    assert net.getEdge("main_in").getSpeed() == pytest.approx(60 / 3.6, abs=0.01)
    assert net.getEdge("ramp_in").getSpeed() == pytest.approx(40 / 3.6, abs=0.01)
    # both carriageways of the main road exist
    assert len(net.getEdge("opp").getLanes()) == 3


def test_fukuoka_lane_drop_three_into_two(sites):
    net = sites["fukuoka"].net
    for approach, merge, out in (("w_in", "e_merge", "e_out"), ("e_in", "w_merge", "w_out")):
        lanes = net.getEdge(merge).getLanes()
        assert len(lanes) == 4 and len(net.getEdge(out).getLanes()) == 3
        assert lanes[1].getLength() <= 50.0  # the drop is within 50 m of the intersection
        assert lanes[1].getOutgoing() == []
        assert [c.getToLane().getIndex() for c in lanes[2].getOutgoing()] == [1]
        assert [c.getToLane().getIndex() for c in lanes[3].getOutgoing()] == [2]
        through = {c.getFromLane().getIndex() for c in net.getEdge(approach).getConnections(net.getEdge(merge))}
        assert through == {1, 2, 3}


def test_fukuoka_signal_plan(sites):
    net = sites["fukuoka"].net_file
    import sumolib

    tls = sumolib.net.readNet(str(net), withPrograms=True).getTLS("C")
    (program,) = tls.getPrograms().values()
    phases = [(float(p.duration), p.state) for p in program.getPhases()]
    assert sum(d for d, _ in phases) == pytest.approx(90.0)
    n_links = max(c[2] for c in tls.getConnections()) + 1 + 4  # 12 vehicle signals, 4 crosswalks
    assert all(len(s) == n_links for _, s in phases)
    stages = 0
    for i, (duration, state) in enumerate(phases):
        if "y" in state:
            stages += 1
            assert duration == pytest.approx(3.0)
            next_duration, next_state = phases[(i + 1) % len(phases)]
            assert set(next_state) == {"r"} and next_duration == pytest.approx(2.0)
            assert "G" in phases[i - 1][1] or "g" in phases[i - 1][1]
    assert stages == 3
    assert sum(1 for _, s in phases if set(s) == {"r"}) == stages
    for index in range(n_links):
        assert any(s[index] in "Gg" for _, s in phases), f"signal {index} never green"


# --- short real runs --------------------------------------------------------------


@pytest.mark.parametrize("name", SITES)
def test_every_route_and_walk_completes(sites, name):
    site = sites[name]
    crossings = {e.getID() for e in site.net.getEdges(withInternal=True) if e.getFunction() == "crossing"}
    with sumo(site.net_file) as api:
        expected = []
        for i, route in enumerate(site.config.routes):
            api.route.add(route.id, route.edges)
            api.vehicle.add(f"car.{route.id}", route.id, typeID="car", depart=f"{3.0 * i}",
                            departLane="best", departSpeed="max")
            expected.append(f"car.{route.id}")
            if route.bike:
                api.vehicle.add(f"bike.{route.id}", route.id, typeID="bike", depart=f"{3.0 * i + 1.5}",
                                departLane="best", departSpeed="max")
                expected.append(f"bike.{route.id}")
        for i, walk in enumerate(site.config.walks):
            add_walk(api, f"ped.{i}", walk.from_edge, walk.to_edge, depart=2.0 * i)
            expected.append(f"ped.{i}")
        result = run_until_empty(api, limit_s=600.0)
    assert sorted(result["arrived"]) == sorted(expected), result["left"]
    assert result["teleports"] == []
    assert result["collisions"] == []
    for route in site.config.routes:
        lanes = [l for l in result["track"][f"car.{route.id}"] if not l.startswith(":")]
        assert list(dict.fromkeys(l.rsplit("_", 1)[0] for l in lanes)) == route.edges
    used = {e for i in range(len(site.config.walks)) for e in result["track"][f"ped.{i}"] if e in crossings}
    assert used == crossings, f"crosswalks no walk uses: {sorted(crossings - used)}"


def test_hyogo_ramp_vehicles_merge_into_main_traffic(sites):
    site = sites["hyogo"]
    with sumo(site.net_file) as api:
        api.route.add("main", site.route("main").edges)
        api.route.add("ramp", site.route("ramp").edges)
        for i in range(8):  # a steady stream in the kerb-side lane the ramp merges into
            api.vehicle.add(f"main.{i}", "main", typeID="car", depart=f"{2.5 * i}", departLane="1",
                            departSpeed="max")
        for i in range(4):
            api.vehicle.add(f"ramp.{i}", "ramp", typeID="car", depart=f"{8.0 + 4.0 * i}", departLane="1",
                            departSpeed="max")
        result = run_until_empty(api, limit_s=200.0)
    assert len(result["arrived"]) == 12, result["left"]
    assert result["teleports"] == [] and result["collisions"] == []
    # The ramp's connection through M (:M_0_0) leads only onto the acceleration lane accel_1,
    # which has no successor: reaching accel_2 means the vehicle changed lanes within it.
    tracks = [result["track"][f"ramp.{i}"] for i in range(4)]
    for lanes in tracks:
        assert lanes[:2] == ["ramp_in_1", ":M_0_0"], lanes
        assert "accel_2" in lanes and lanes[-1].startswith("main_out_"), lanes
    # most find no gap right away and run along the acceleration lane first
    assert sum("accel_1" in lanes for lanes in tracks) >= 2


def test_fukuoka_vehicles_in_the_dropped_lane_merge(sites):
    site = sites["fukuoka"]
    with sumo(site.net_file) as api:
        for merge, out in (("e_merge", "e_out"), ("w_merge", "w_out")):
            api.route.add(f"drop.{merge}", [merge, out])
            for i in range(4):
                api.vehicle.add(f"{merge}.kerb.{i}", f"drop.{merge}", typeID="car", depart=f"{2.0 * i}",
                                departLane="1", departSpeed="max")
                api.vehicle.add(f"{merge}.mid.{i}", f"drop.{merge}", typeID="car", depart=f"{2.0 * i}",
                                departLane="2", departSpeed="max")
        result = run_until_empty(api, limit_s=120.0)
    assert len(result["arrived"]) == 16, result["left"]
    assert result["teleports"] == [] and result["collisions"] == []
    for merge in ("e_merge", "w_merge"):
        for i in range(4):
            lanes = result["track"][f"{merge}.kerb.{i}"]
            assert lanes[0] == f"{merge}_1" and f"{merge}_2" in lanes, lanes


def _free_drive(site: Site, route_id: str, depart_speed: float, reached) -> float:
    """Time after departure at which a lone vehicle on the route first satisfies ``reached(x, y)``."""
    with sumo(site.net_file) as api:
        # a CAV drives at the limit without driver imperfection
        api.vehicletype.setSpeedFactor("car", 1.0)
        api.vehicletype.setSpeedDeviation("car", 0.0)
        api.vehicletype.setImperfection("car", 0.0)
        api.route.add(route_id, site.route(route_id).edges)
        api.vehicle.add("v", route_id, typeID="car", depart="0", departLane="best",
                        departSpeed=f"{depart_speed:g}")
        while api.simulation.getMinExpectedNumber() > 0:
            api.simulationStep()
            if "v" in api.vehicle.getIDList() and reached(*api.vehicle.getPosition("v")):
                return api.simulation.getTime()
    raise AssertionError(f"{route_id} never reached the point")


@pytest.mark.parametrize("scenario", ["crossing", "merging"])
def test_campus_scenario_runs_and_is_timed_to_conflict(sites, scenario):
    site = sites["campus"]
    sc = site.config.scenarios[scenario]
    vehicles = {v.id: v for v in sc.vehicles}
    assert set(vehicles) == {"cav1", "cav2"} and [p.id for p in sc.pedestrians] == ["ped1"]
    assert all(v.depart_jitter_s > 0 for v in sc.vehicles) and sc.pedestrians[0].depart_jitter_s > 0
    cav1, cav2, ped = vehicles["cav1"], vehicles["cav2"], sc.pedestrians[0]
    assert site.route(cav1.route).edges[0] == "n_in"
    assert site.route(cav2.route).edges[0] == ("w_in" if scenario == "crossing" else "e_in")
    assert site.route(cav1.route).maneuver == ("straight" if scenario == "crossing" else "right")

    # the two CAVs reach their conflict point together if nobody yields
    if scenario == "crossing":
        meet1 = _free_drive(site, cav1.route, cav1.depart_speed_mps, lambda x, y: y <= 1.38)
        meet2 = _free_drive(site, cav2.route, cav2.depart_speed_mps, lambda x, y: x >= 1.38)
    else:  # both enter the westbound lane w_out
        meet1 = _free_drive(site, cav1.route, cav1.depart_speed_mps, lambda x, y: x <= -6.75)
        meet2 = _free_drive(site, cav2.route, cav2.depart_speed_mps, lambda x, y: x <= -6.75)
    assert abs((cav1.depart_s + meet1) - (cav2.depart_s + meet2)) <= 1.0
    at_crosswalk = cav1.depart_s + _free_drive(site, cav1.route, cav1.depart_speed_mps, lambda x, y: y <= 6.75)

    # the scripted walk works as the demand generator adds it, over the crosswalk cav1 drives over,
    # and reaches cav1's lane (x <= 2.75 on the north crosswalk) between cav1's earliest arrival
    # there and shortly after cav2 has passed the point cav1 yields to it at: just when cav1 is
    # free to go
    with sumo(site.net_file) as api:
        api.person.add(ped.id, ped.edges[0], ped.depart_pos_m, depart=ped.depart_s, typeID="ped")
        api.person.appendWalkingStage(ped.id, ped.edges, -1, speed=ped.speed_mps)
        in_lane = None
        while api.simulation.getMinExpectedNumber() > 0:
            api.simulationStep()
            if in_lane is None and ped.id in api.person.getIDList():
                x, _ = api.person.getPosition(ped.id)
                if api.person.getRoadID(ped.id) == ":C_c2" and x <= 2.75:
                    in_lane = api.simulation.getTime()
    assert in_lane is not None, "ped1 never stepped onto the north crosswalk in front of cav1"
    cav1_free = cav2.depart_s + meet2 if scenario == "crossing" else at_crosswalk
    assert at_crosswalk - 2.0 <= in_lane <= cav1_free + 1.5, (in_lane, at_crosswalk, cav1_free)

    # the whole scenario under SUMO's own rules: everyone gets through, nobody collides, the side
    # road yields to the main road, and ped1 stays hidden from cav1 behind the north-east building
    # until cav1 is within 12 m of the crosswalk
    buildings = [Polygon(b.polygon) for b in site.config.buildings]
    conflict = (lambda x, y: y <= 1.38, lambda x, y: x >= 1.38) if scenario == "crossing" else \
        (lambda x, y: x <= -6.75, lambda x, y: x <= -6.75)
    at_conflict: dict[str, float] = {}
    sightings = []  # (cav1's distance to the crosswalk, line of sight blocked) while ped1 is on e_out
    with sumo(site.net_file) as api:
        for v in sc.vehicles:
            api.route.add(v.route, site.route(v.route).edges)
            api.vehicle.add(v.id, v.route, typeID="car", depart=f"{v.depart_s}", departLane="best",
                            departSpeed=f"{v.depart_speed_mps:g}")
        api.person.add(ped.id, ped.edges[0], ped.depart_pos_m, depart=ped.depart_s, typeID="ped")
        api.person.appendWalkingStage(ped.id, ped.edges, -1, speed=ped.speed_mps)
        arrived = []
        while api.simulation.getMinExpectedNumber() > 0 and api.simulation.getTime() < sc.duration_s:
            api.simulationStep()
            arrived += list(api.simulation.getArrivedIDList()) + list(api.simulation.getArrivedPersonIDList())
            assert not api.simulation.getCollisions() and not api.simulation.getStartingTeleportIDList()
            present = api.vehicle.getIDList()
            for vid, reached in zip(("cav1", "cav2"), conflict):
                if vid in present and vid not in at_conflict and reached(*api.vehicle.getPosition(vid)):
                    at_conflict[vid] = api.simulation.getTime()
            if "cav1" in present and ped.id in api.person.getIDList() and api.person.getRoadID(ped.id) == "e_out":
                cx, cy = api.vehicle.getPosition("cav1")
                sight = LineString([(cx, cy), api.person.getPosition(ped.id)])
                sightings.append((cy - 6.75, any(sight.intersects(b) for b in buildings)))
    assert sorted(arrived) == ["cav1", "cav2", "ped1"]
    assert at_conflict["cav2"] < at_conflict["cav1"]
    far = [blocked for dist, blocked in sightings if dist > 12.0]
    assert far and all(far), [s for s in sightings if not s[1]]
