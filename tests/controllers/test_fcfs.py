"""rsu-fcfs: reservation logic on hand-built snapshots, the kinematics it relies on,
and a short libsumo run where two CAVs on crossing paths would otherwise collide."""

from __future__ import annotations

import dataclasses
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sumolib

from v2i2v.controllers.base import ControlContext
from v2i2v.controllers.fcfs import FCFSConfig, FCFSController
from v2i2v.controllers.kinematics import (
    IDMParams, accel_to_arrive, accel_to_stop, arrival_speed, idm_accel, stopping_distance, travel_time,
)
from v2i2v.sim.simulation import Simulation, SimulationConfig, sumo_binary
from v2i2v.sites.conflicts import conflict_map
from v2i2v.sites.site import Building, RSUConfig, Route, Site, SiteConfig, load_site
from v2i2v.world import SIGNAL_LEFT, SIGNAL_RIGHT, Kind, RoadUsers

DT = 0.05
ROUTES = {"sn": ["SC", "CN"], "we": ["WC", "CE"], "ns": ["NC", "CS"], "en": ["EC", "CN"]}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Site:
    """A 4-arm priority crossroads, one lane and a sidewalk per direction, crosswalks on every
    arm, left-hand traffic; the centre node lies at (100, 100)."""
    folder = tmp_path_factory.mktemp("fcfs")
    nodes = {"C": (0, 0), "N": (0, 100), "S": (0, -100), "E": (100, 0), "W": (-100, 0)}
    (folder / "x.nod.xml").write_text("<nodes>" + "".join(
        f'<node id="{n}" x="{x}" y="{y}" type="priority"/>' for n, (x, y) in nodes.items()) + "</nodes>")
    (folder / "x.edg.xml").write_text("<edges>" + "".join(
        f'<edge id="{a}{b}" from="{a}" to="{b}" numLanes="1" speed="13.89" priority="{p}" sidewalkWidth="2"/>'
        for a, b, p in [("N", "C", 1), ("C", "N", 1), ("S", "C", 1), ("C", "S", 1),
                        ("E", "C", 2), ("C", "E", 2), ("W", "C", 2), ("C", "W", 2)]) + "</edges>")
    subprocess.run([str(sumo_binary("netconvert")), "--lefthand", "-n", "x.nod.xml", "-e", "x.edg.xml",
                    "--crossings.guess", "--no-turnarounds", "-o", "x.net.xml", "--no-warnings"],
                   cwd=folder, check=True, capture_output=True)
    routes = [Route(r, edges, "straight") for r, edges in ROUTES.items()]
    return Site(folder, SiteConfig(name="cross", layout="4-arm test crossroads", net="x.net.xml",
                                   rsu=RSUConfig(position=(100.0, 100.0)), routes=routes))


def controller(site: Site, config: FCFSConfig | None = None, signal_state=None) -> FCFSController:
    ctrl = FCFSController(config)
    ctrl.reset(ControlContext(site=site, step_length_s=DT, signal_override=signal_state,
                              cav_routes={r.id: r for r in site.config.routes}))
    return ctrl


def to_stop_line(site: Site, lane: str, metres: float) -> float:
    """Lane position ``metres`` before the end of ``lane``."""
    return site.net.getLane(lane).getLength() - metres


def snapshot(site: Site, rows: list[dict], time_s: float = 0.0) -> RoadUsers:
    """Rows of dict(id, lane, pos, speed[, kind, cav, length, xy, heading, signal]) -> RoadUsers;
    vehicle positions follow from the lane shape; signals are unknown unless a row has one."""
    net = site.net
    cols = {k: [] for k in ("ids", "kind", "cav", "xy", "heading", "speed", "length", "width", "lane", "pos")}
    for r in rows:
        kind = r.get("kind", Kind.CAR)
        length = r.get("length", 0.5 if kind == Kind.PEDESTRIAN else 4.5)
        if "xy" in r:
            xy, heading = r["xy"], r["heading"]
        else:
            shape = net.getLane(r["lane"]).getShape()
            front = np.array(sumolib.geomhelper.positionAtShapeOffset(shape, r["pos"]))
            ahead = np.array(sumolib.geomhelper.positionAtShapeOffset(shape, r["pos"] + 0.1))
            d = ahead - front
            heading = math.atan2(d[1], d[0])
            xy = front - length / 2 * np.array([math.cos(heading), math.sin(heading)])
        cols["ids"].append(r["id"])
        cols["kind"].append(int(kind))
        cols["cav"].append(r.get("cav", kind == Kind.CAR))
        cols["xy"].append(xy)
        cols["heading"].append(heading)
        cols["speed"].append(r["speed"])
        cols["length"].append(length)
        cols["width"].append(0.5 if kind == Kind.PEDESTRIAN else 1.8)
        cols["lane"].append(r.get("lane", ""))
        cols["pos"].append(r.get("pos", 0.0))
    n = len(rows)
    return RoadUsers(
        time_s=time_s, ids=tuple(cols["ids"]), kind=np.array(cols["kind"], dtype=int),
        is_cav=np.array(cols["cav"], dtype=bool), xy=np.array(cols["xy"], dtype=float).reshape(n, 2),
        heading=np.array(cols["heading"], dtype=float), speed=np.array(cols["speed"], dtype=float),
        accel=np.zeros(n), length=np.array(cols["length"], dtype=float), width=np.array(cols["width"], dtype=float),
        lane=tuple(cols["lane"]), lane_pos=np.array(cols["pos"], dtype=float),
        signals=np.array([r.get("signal", -1) for r in rows], dtype=int) if any("signal" in r for r in rows)
        else np.zeros(0, dtype=int),
    )


def drive(site: Site, ctrl: FCFSController, cavs: dict[str, dict], others, seconds: float):
    """Drive ``cavs`` (id -> dict(route, lane, pos, speed)) along their routes with the
    controller's commands, point-mass kinematics, ``others`` frozen (a list of rows) or
    scripted (a function of time returning the rows). Returns each CAV's trace of
    (time, path distance of the front, speed, accel)."""
    cm = conflict_map(site)
    state = {}
    for vid, c in cavs.items():
        path = cm.path(ROUTES[c["route"]], c["lane"])
        state[vid] = dict(path=path, s=path.front_s(c["pos"]), v=c["speed"])
    trace = {vid: [] for vid in cavs}
    t = 0.0
    while t < seconds:
        rows = []
        for vid, st in state.items():
            p = st["path"]
            j = max(k for k, start in enumerate(p.starts) if start <= st["s"] + 1e-9)
            rows.append(dict(id=vid, lane=p.lanes[j], pos=(st["s"] - p.starts[j]) / p.scales[j], speed=st["v"]))
        view = snapshot(site, rows + (others(t) if callable(others) else others), time_s=t)
        cmds = ctrl.act(view, list(cavs))
        for vid, st in state.items():
            a = cmds[vid].accel_mps2
            trace[vid].append((t, st["s"], st["v"], a))
            v_new = max(0.0, st["v"] + a * DT)
            st["s"] += (st["v"] + v_new) / 2 * DT
            st["v"] = v_new
        t += DT
    return {vid: np.array(rows) for vid, rows in trace.items()}


def shared_window(ctrl: FCFSController, a: str, b: str):
    ra = {area: (t0, t1) for area, t0, t1 in ctrl.reservations[a]}
    rb = {area: (t0, t1) for area, t0, t1 in ctrl.reservations[b]}
    common = sorted(set(ra) & set(rb))
    assert common, "the two paths share no conflict area"
    return [(ra[k], rb[k]) for k in common]


# -- reservations ------------------------------------------------------------------------------


def test_later_cav_is_slotted_after_the_first_plus_buffer(site):
    ctrl = controller(site)
    rows = [dict(id="a", lane="SC_1", pos=to_stop_line(site, "SC_1", 30.0), speed=10.0),
            dict(id="b", lane="WC_1", pos=to_stop_line(site, "WC_1", 30.0), speed=10.0)]
    ctrl.ctx.cav_routes = {"a": site.route("sn"), "b": site.route("we")}
    ctrl.act(snapshot(site, rows[:1], 0.0), ["a"])  # a comes under control first
    cmds = ctrl.act(snapshot(site, rows, 0.1), ["a", "b"])
    for (a_in, a_out), (b_in, b_out) in shared_window(ctrl, "a", "b"):
        assert b_in >= a_out + ctrl.config.buffer_s - 1e-6
    assert cmds["a"].accel_mps2 > 0.0  # the first goes on, towards the limit
    assert cmds["b"].accel_mps2 < 0.0  # the second is told to slow down for its slot
    assert ctrl.slots["b"] > ctrl.slots["a"] + ctrl.config.buffer_s


def test_two_cavs_driven_through_keep_their_slots(site):
    ctrl = controller(site)
    ctrl.ctx.cav_routes = {"a": site.route("sn"), "b": site.route("we")}
    cavs = {"a": dict(route="sn", lane="SC_1", pos=to_stop_line(site, "SC_1", 30.0), speed=10.0),
            "b": dict(route="we", lane="WC_1", pos=to_stop_line(site, "WC_1", 30.5), speed=10.0)}
    trace = drive(site, ctrl, cavs, [], 8.0)
    cm = conflict_map(site)
    (k, _, _), = [x for x in cm.path(ROUTES["sn"], "SC_1").areas
                  if x[0] in {y[0] for y in cm.path(ROUTES["we"], "WC_1").areas}
                  and cm.areas[x[0]].kind == "crossing"]
    span = {vid: next((a, b) for kk, a, b in cm.path(ROUTES[c["route"]], c["lane"]).areas if kk == k)
            for vid, c in cavs.items()}
    occupied = {}
    for vid, tr in trace.items():
        s_in, s_out = span[vid]
        inside = tr[(tr[:, 1] > s_in) & (tr[:, 1] - 4.5 < s_out), 0]
        occupied[vid] = (inside.min(), inside.max())
    first, second = sorted(occupied, key=lambda v: occupied[v][0])
    assert occupied[second][0] >= occupied[first][1] + 0.9  # 1 s buffer, one 0.05 s step of slack
    for tr in trace.values():
        assert tr[:, 3].min() >= -site.config.cav.emergency_decel_mps2 - 1e-9
        assert tr[:, 3].max() <= site.config.cav.accel_mps2 + 1e-9


def test_free_path_accelerates_toward_the_limit(site):
    ctrl = controller(site)
    ctrl.ctx.cav_routes = {"a": site.route("sn")}
    slow = ctrl.act(snapshot(site, [dict(id="a", lane="SC_1", pos=20.0, speed=5.0)]), ["a"])
    assert slow["a"].accel_mps2 == pytest.approx(site.config.cav.accel_mps2)
    at_limit = ctrl.act(snapshot(site, [dict(id="a", lane="SC_1", pos=20.0, speed=13.89)], 0.1), ["a"])
    assert abs(at_limit["a"].accel_mps2) < 0.05


def _crossing_over(site: Site, edge: str):
    return next(c for c in conflict_map(site).crossings
                if edge in {e.getID() for e in site.net.getLane(c.lane).getEdge().getCrossingEdges()})


def test_pedestrian_on_the_crosswalk_makes_the_cav_stop_before_it(site):
    ctrl = controller(site)
    ctrl.ctx.cav_routes = {"a": site.route("sn")}
    crossing = _crossing_over(site, "SC")
    middle = crossing.start + crossing.direction * crossing.length_m / 2
    ped = dict(id="p", kind=Kind.PEDESTRIAN, cav=False, lane=crossing.lane, pos=crossing.length_m / 2,
               speed=0.0, xy=middle, heading=0.0)
    cavs = {"a": dict(route="sn", lane="SC_1", pos=to_stop_line(site, "SC_1", 35.0), speed=10.0)}
    trace = drive(site, ctrl, cavs, [ped], 12.0)["a"]
    cm = conflict_map(site)
    s_ped = min(a for k, a, _ in cm.path(ROUTES["sn"], "SC_1").areas
                if cm.areas[k].lanes[1] == crossing.lane)
    assert trace[:, 1].max() < s_ped  # never reached the crosswalk
    assert trace[-1, 2] < 0.05  # and stands before it
    assert s_ped - trace[-1, 1] < 3.0  # close to it, not far upstream
    assert trace[:, 3].min() >= -site.config.cav.decel_mps2 - 1e-6  # seen 35 m ahead: comfortable braking


def test_walking_pedestrian_is_let_through(site):
    ctrl = controller(site)
    ctrl.ctx.cav_routes = {"a": site.route("sn")}
    crossing = _crossing_over(site, "SC")
    heading = math.atan2(crossing.direction[1], crossing.direction[0])
    ped = dict(id="p", kind=Kind.PEDESTRIAN, cav=False, lane=crossing.lane, pos=0.5, speed=1.2,
               xy=crossing.start + crossing.direction * 0.5, heading=heading)
    view = snapshot(site, [dict(id="a", lane="SC_1", pos=to_stop_line(site, "SC_1", 8.0), speed=8.0), ped])
    cmd = ctrl.act(view, ["a"])
    t_clear = (crossing.length_m - 0.5 + ctrl.config.ped_radius_m) / 1.2
    assert ctrl.slots["a"] >= t_clear - 1e-6  # waits until the pedestrian has crossed
    assert cmd["a"].accel_mps2 < 0.0


def act_for_cav_from_south(site: Site, *others: dict, config: FCFSConfig | None = None) -> tuple[FCFSController, dict]:
    """One decision for CAV "a", 30 m before the south stop line at 10 m/s going north, among ``others``."""
    ctrl = controller(site, config)
    ctrl.ctx.cav_routes = {"a": site.route("sn")}
    rows = [dict(id="a", lane="SC_1", pos=to_stop_line(site, "SC_1", 30.0), speed=10.0), *others]
    return ctrl, ctrl.act(snapshot(site, rows), ["a"])


def test_hdv_keeps_priority(site):
    ctrl, cmd = act_for_cav_from_south(
        site, dict(id="h", lane="WC_1", pos=to_stop_line(site, "WC_1", 32.0), speed=10.0, cav=False))
    assert cmd["a"].accel_mps2 < 0.0
    # The HDV may turn anywhere from its lane: the CAV waits for it at every shared area.
    h_arrival = travel_time(32.0 + 4.0, 10.0, 0.0, 13.89)
    assert ctrl.slots["a"] > h_arrival


@pytest.mark.parametrize("signal, metres, waits", [
    (None, 15.0, True),  # signal unknown: it may turn right across the CAV's path
    (0, 15.0, False),  # unlit near its stop line: straight on, clear of the CAV
    (SIGNAL_RIGHT, 15.0, True),  # signalling the right turn across the CAV's path
    (SIGNAL_LEFT, 15.0, False),  # the left turn (or straight on) stays clear of it
    (0, 40.0, True),  # unlit but still far: it may yet signal
])
def test_an_hdv_turn_signal_narrows_the_movements_it_may_make(site, signal, metres, waits):
    """Left-hand traffic: an HDV from the north turning right (to the west) crosses the path of a
    CAV from the south going north; going straight or turning left it does not. (The right turn
    yields to the CAV going straight by the junction's rules: right of way is left out here.)"""
    hdv = dict(id="h", lane="NC_1", pos=to_stop_line(site, "NC_1", metres), speed=min(metres / 2.0, 13.0), cav=False)
    if signal is not None:
        hdv["signal"] = signal
    ctrl, _ = act_for_cav_from_south(site, hdv, config=FCFSConfig(hdv_right_of_way=False))
    earliest = travel_time(30.0, 10.0, site.config.cav.accel_mps2, 13.89)
    assert (ctrl.slots["a"] > earliest + 0.5) == waits, (ctrl.slots["a"], earliest)


@pytest.mark.parametrize("metres, right_of_way, waits", [
    (20.0, True, False),  # far enough to stop for the CAV: it yields
    (20.0, False, True),  # the same HDV, every HDV keeping priority: the CAV waits
    (9.0, True, True),  # too close to stop comfortably (after its reaction time): it goes, the CAV waits
])
def test_an_hdv_that_must_yield_and_can_stop_does_not_hold_the_area(site, metres, right_of_way, waits):
    """The HDV comes from the minor road (south) at 8 m/s, the CAV on the major road (west to
    east): by the junction's response matrix every movement from the south yields to it."""
    ctrl = controller(site, FCFSConfig(hdv_right_of_way=right_of_way))
    ctrl.ctx.cav_routes = {"a": site.route("we")}
    rows = [dict(id="a", lane="WC_1", pos=to_stop_line(site, "WC_1", 20.0), speed=10.0),
            dict(id="h", lane="SC_1", pos=to_stop_line(site, "SC_1", metres), speed=8.0, cav=False)]
    cmd = ctrl.act(snapshot(site, rows), ["a"])
    earliest = travel_time(20.0, 10.0, site.config.cav.accel_mps2, 13.89)
    assert (ctrl.slots["a"] > earliest + 0.5) == waits, (ctrl.slots["a"], earliest)
    assert (cmd["a"].accel_mps2 < 0.0) == waits


def test_an_hdv_that_cannot_see_the_cav_keeps_priority(site):
    """A building in the south-west corner hides the CAV from the west from the HDV from the
    south (the twin hides it from SUMO's driver too): the HDV will not yield to what it cannot see."""
    corner = Building("corner", [(60.0, 60.0), (93.0, 60.0), (93.0, 93.0), (60.0, 93.0)])
    walled = dataclasses.replace(site, config=dataclasses.replace(site.config, buildings=[corner]))
    ctrl = controller(walled)
    ctrl.ctx.cav_routes = {"a": site.route("we")}
    rows = [dict(id="a", lane="WC_1", pos=to_stop_line(site, "WC_1", 20.0), speed=10.0),
            dict(id="h", lane="SC_1", pos=to_stop_line(site, "SC_1", 20.0), speed=8.0, cav=False)]
    ctrl.act(snapshot(site, rows), ["a"])
    assert ctrl.slots["a"] > travel_time(20.0, 10.0, site.config.cav.accel_mps2, 13.89) + 0.5


def test_an_hdv_on_a_minor_green_yields_and_on_a_major_green_keeps_priority(site):
    """At a signal, the response matrix applies to a minor green ("g") only: the CAV has a green,
    the HDV of the test above (20 m out, able to stop) a minor or a major one."""
    earliest = travel_time(20.0, 10.0, site.config.cav.accel_mps2, 13.89)
    for state, waits in [("g", False), ("G", True)]:
        ctrl = controller(site, signal_state=lambda lane, state=state: "G" if lane == ":C_10_0" else state)
        ctrl.ctx.cav_routes = {"a": site.route("we")}
        rows = [dict(id="a", lane="WC_1", pos=to_stop_line(site, "WC_1", 20.0), speed=10.0),
                dict(id="h", lane="SC_1", pos=to_stop_line(site, "SC_1", 20.0), speed=8.0, cav=False)]
        ctrl.act(snapshot(site, rows), ["a"])
        assert (ctrl.slots["a"] > earliest + 0.5) == waits, (state, ctrl.slots["a"], earliest)


def test_standing_hdv_before_the_junction_does_not_block(site):
    _, cmd = act_for_cav_from_south(
        site, dict(id="h", lane="WC_1", pos=to_stop_line(site, "WC_1", 1.0), speed=0.0, cav=False))
    assert cmd["a"].accel_mps2 > 0.0


def test_red_light_stops_the_cav_at_the_stop_line(site):
    ctrl = controller(site, signal_state=lambda lane: "r")
    ctrl.ctx.cav_routes = {"a": site.route("sn")}
    cavs = {"a": dict(route="sn", lane="SC_1", pos=to_stop_line(site, "SC_1", 40.0), speed=10.0)}
    trace = drive(site, ctrl, cavs, [], 15.0)["a"]
    stop_line = conflict_map(site).path(ROUTES["sn"], "SC_1").entries[0][0]
    assert trace[:, 1].max() < stop_line
    assert stop_line - trace[-1, 1] < 3.0 and trace[-1, 2] < 0.05


def on_path(site: Site, route: str, lane: str, s: float) -> tuple[str, float]:
    """(lane, lane position) of path distance ``s`` [m] along ``route`` from the start of ``lane``."""
    p = conflict_map(site).path(ROUTES[route], lane)
    j = max(k for k, start in enumerate(p.starts) if start <= s + 1e-9)
    return p.lanes[j], (s - p.starts[j]) / p.scales[j]


def occupancy_of(site: Site, trace: np.ndarray, route: str, lane: str, area: int, length: float = 4.5):
    """(first, last) time the CAV of ``trace`` has its body in ``area`` (None if never)."""
    s_in, s_out = next((a, b) for k, a, b in conflict_map(site).path(ROUTES[route], lane).areas if k == area)
    inside = trace[(trace[:, 1] > s_in) & (trace[:, 1] - length < s_out), 0]
    return (inside.min(), inside.max()) if len(inside) else None


def _freed_first_comer(site: Site, keep: bool):
    """CAV "a" came first but waits at its stop line for a pedestrian on its crosswalk; "b" takes
    the crossing area they share in the meantime and then stands in it, behind an HDV that stops
    just past the junction, until the HDV drives off at 13 s. The pedestrian leaves at 8 s.
    Returns (a's, b's) (first, last) times in that area."""
    ctrl = controller(site, FCFSConfig(keep_reservations=keep))
    ctrl.ctx.cav_routes = {"a": site.route("sn"), "b": site.route("we")}
    cm = conflict_map(site)
    crossing = _crossing_over(site, "SC")
    ped = dict(id="p", kind=Kind.PEDESTRIAN, cav=False, lane=crossing.lane, pos=crossing.length_m / 2, speed=0.0,
               xy=crossing.start + crossing.direction * crossing.length_m / 2, heading=0.0)
    a0 = dict(route="sn", lane="SC_1", pos=to_stop_line(site, "SC_1", 1.0), speed=0.0)
    b0 = dict(route="we", lane="WC_1", pos=to_stop_line(site, "WC_1", 40.0), speed=10.0)
    ctrl.act(snapshot(site, [dict(id="a", lane=a0["lane"], pos=a0["pos"], speed=0.0), ped], -0.1), ["a"])
    s_b = cm.path(ROUTES["we"], "WC_1").front_s(b0["pos"])

    def others(t: float) -> list[dict]:
        # the HDV 14 m ahead of "b" at 10 m/s brakes at 3 m/s^2 to stand with its front 110 m along
        # b's path (3 m past the junction), then drives off at 13 s
        s_stop, v0, decel = 110.0, 10.0, 3.0
        t_brake = (s_stop - v0 ** 2 / (2 * decel) - (s_b + 14.0)) / v0
        if t < t_brake:
            s, v = s_b + 14.0 + v0 * t, v0
        elif t < 13.0:
            v = max(0.0, v0 - decel * (t - t_brake))
            s = s_stop - v ** 2 / (2 * decel)
        else:
            s, v = s_stop + (t - 13.0) ** 2, 2.0 * (t - 13.0)
        lane, pos = on_path(site, "we", "WC_1", s)
        return [dict(id="h", lane=lane, pos=pos, speed=v, cav=False)] + ([ped] if t < 8.0 else [])

    trace = drive(site, ctrl, {"a": a0, "b": b0}, others, 20.0)
    shared = next(k for k, _, _ in cm.path(ROUTES["sn"], "SC_1").areas if cm.areas[k].id == ":C_1_0|:C_10_0")
    return (occupancy_of(site, trace["a"], "sn", "SC_1", shared), occupancy_of(site, trace["b"], "we", "WC_1", shared))


def test_a_kept_reservation_holds_when_the_first_come_cav_is_freed(site):
    occ_a, occ_b = _freed_first_comer(site, keep=True)
    assert occ_b is not None and occ_b[0] < 8.0  # "b" went first, while "a" waited
    assert occ_a is not None and occ_a[0] > occ_b[1] + 0.9, (occ_a, occ_b)  # "a" after "b" left, a buffer later
    # Rebuilding the plan every decision instead sends "a" into the area "b" stands in.
    occ_a, occ_b = _freed_first_comer(site, keep=False)
    assert occ_a is not None and occ_a[0] <= occ_b[1] and occ_b[0] <= occ_a[1], (occ_a, occ_b)


def _at_the_merge(site: Site, hdv_s: float, hdv_speed: float, config: FCFSConfig, times=(0.0,)) -> FCFSController:
    """CAV "a" (south to north) stands inside the junction 0.5 m before the area where its movement
    merges with the right turn from the east; an HDV on that turn has its front ``hdv_s`` [m] along
    the turn's path from the east arm. One decision at each of ``times``."""
    ctrl = controller(site, config)
    ctrl.ctx.cav_routes = {"a": site.route("sn")}
    cm = conflict_map(site)
    merge = next(k for k, a in enumerate(cm.areas) if a.id == ":C_5_0|:C_1_0")
    s_a = next(a for k, a, _ in cm.path(ROUTES["sn"], "SC_1").areas if k == merge) - 0.5
    a_lane, a_pos = on_path(site, "sn", "SC_1", s_a)
    h_lane, h_pos = on_path(site, "en", "EC_1", hdv_s)
    rows = [dict(id="a", lane=a_lane, pos=a_pos, speed=0.0),
            dict(id="h", lane=h_lane, pos=h_pos, speed=hdv_speed, cav=False)]
    for t in times:
        ctrl.act(snapshot(site, rows, t), ["a"])
    return ctrl


def _waits(ctrl: FCFSController, now: float = 0.0) -> bool:
    """Whether CAV "a", standing 0.5 m before its next area, has a slot later than it could be there."""
    return ctrl.slots["a"] - now > travel_time(0.5, 0.0, 2.6, 13.89) + 0.5


@pytest.mark.parametrize("hdv_s, follow_m, waits", [
    (97.5, 1.0, False),  # 2 m further from the merge's end than the CAV, at 1 m/s: it follows the CAV
    (97.5, math.inf, True),  # the same HDV, the rule off: the CAV waits for it
    (100.5, 1.0, True),  # nearer the merge's end than the CAV: it goes first
])
def test_a_vehicle_merging_behind_the_cav_does_not_hold_the_merge(site, hdv_s, follow_m, waits):
    ctrl = _at_the_merge(site, hdv_s, 1.0, FCFSConfig(merge_follow_m=follow_m, hdv_right_of_way=False))
    assert _waits(ctrl) == waits, ctrl.slots["a"]


def test_a_cav_standing_in_the_junction_stops_waiting_for_a_standing_hdv_off_its_way(site):
    """The HDV stands with its front just inside the merge area, its body still off the CAV's
    movement, and nearer the merge's end than the CAV: the two wait for each other. After
    ``deadlock_s`` standing the CAV goes; without the breaker it waits on."""
    times = [round(0.1 * i, 1) for i in range(36)]
    ctrl = _at_the_merge(site, 100.27, 0.0, FCFSConfig(hdv_right_of_way=False), times[:2])
    assert _waits(ctrl, times[1])
    ctrl = _at_the_merge(site, 100.27, 0.0, FCFSConfig(hdv_right_of_way=False), times)
    assert not _waits(ctrl, times[-1])
    ctrl = _at_the_merge(site, 100.27, 0.0, FCFSConfig(hdv_right_of_way=False, deadlock_s=math.inf), times)
    assert _waits(ctrl, times[-1])


@pytest.mark.parametrize("keep", [True, False])
def test_a_cav_past_its_last_area_entry_still_holds_the_area_it_stands_in(site, keep):
    """CAV "b" (east to north) stands in the merge with its front past the start of its last area;
    CAV "a" (south to north, come first, kept: inside the junction) stands before that merge. "b"
    is planned first and "a" waits; rebuilt plans put "a" first, blind to "b"."""
    ctrl = controller(site, FCFSConfig(keep_reservations=keep))
    ctrl.ctx.cav_routes = {"a": site.route("sn"), "b": site.route("en")}
    cm = conflict_map(site)
    merge = next(k for k, a in enumerate(cm.areas) if a.id == ":C_5_0|:C_1_0")
    a_lane, a_pos = on_path(site, "sn", "SC_1", next(a for k, a, _ in cm.path(ROUTES["sn"], "SC_1").areas
                                                      if k == merge) - 0.5)
    b_lane, b_pos = on_path(site, "en", "EC_1", max(a for _, a, _ in cm.path(ROUTES["en"], "EC_1").areas) + 0.5)
    rows = [dict(id="a", lane=a_lane, pos=a_pos, speed=0.0), dict(id="b", lane=b_lane, pos=b_pos, speed=0.0)]
    ctrl.act(snapshot(site, rows[:1], 0.0), ["a"])
    ctrl.act(snapshot(site, rows, 0.1), ["a", "b"])
    assert _waits(ctrl, 0.1) == keep, ctrl.slots["a"]


def test_reservations_are_released_when_a_cav_leaves_control(site):
    ctrl = controller(site)
    ctrl.ctx.cav_routes = {"a": site.route("sn"), "b": site.route("we")}
    rows = [dict(id="a", lane="SC_1", pos=to_stop_line(site, "SC_1", 20.0), speed=10.0),
            dict(id="b", lane="WC_1", pos=to_stop_line(site, "WC_1", 20.0), speed=10.0)]
    ctrl.act(snapshot(site, rows), ["a", "b"])
    assert set(ctrl.reservations) == {"a", "b"}
    ctrl.act(snapshot(site, rows, 0.1), ["b"])
    assert set(ctrl.reservations) == {"b"} and set(ctrl.arrival) == {"b"}





# -- kinematics --------------------------------------------------------------------------------


def _integrate_to(v, d, T, v_max=13.89, a_max=2.6, b=4.5, dt=DT, t_end=None):
    """Follow accel_to_arrive each step; return (time the point is reached, speed there)."""
    s, t = 0.0, 0.0
    while t < (t_end or T + 20.0):
        a = max(-9.0, accel_to_arrive(v, d - s, T - t, v_max, a_max, b, dt))
        v_new = max(0.0, v + a * dt)
        s_new = s + (v + v_new) / 2 * dt
        if s_new >= d:
            frac = (d - s) / max(s_new - s, 1e-9)
            return t + frac * dt, v + frac * (v_new - v)
        s, v, t = s_new, v_new, t + dt
    return math.inf, v


@pytest.mark.parametrize("v, d, T", [(10.0, 50.0, 4.5), (10.0, 50.0, 6.0), (10.0, 30.0, 6.0), (5.0, 20.0, 2.0),
                                     (0.0, 10.0, 6.0), (12.0, 20.0, 10.0)])
def test_accel_to_arrive_is_never_early_and_not_much_late(v, d, T):
    t_reach, v_reach = _integrate_to(v, d, T)
    t_early = travel_time(d, v, 2.6, 13.89)
    assert t_reach >= min(T, t_early) - 0.06
    assert t_reach <= max(T, t_early) + 0.35
    assert v_reach == pytest.approx(arrival_speed(v, d, T, 13.89, 2.6, 4.5), abs=0.5)


def test_accel_to_arrive_hurries_when_the_slot_is_already_due():
    assert accel_to_arrive(5.0, 50.0, 1.0, 13.89, 2.6, 4.5) == pytest.approx(2.6)
    assert accel_to_arrive(13.89, 50.0, 1.0, 13.89, 2.6, 4.5, dt=DT) == pytest.approx(0.0, abs=1e-9)


def test_travel_time_cases():
    assert travel_time(50.0, 10.0, 0.0, 20.0) == pytest.approx(5.0)
    # From rest at 2 m/s^2: 25 m in 5 s, reaching 10 m/s; then cruising.
    assert travel_time(25.0, 0.0, 2.0, 10.0) == pytest.approx(5.0)
    assert travel_time(35.0, 0.0, 2.0, 10.0) == pytest.approx(6.0)
    assert travel_time(10.0, 0.0, 0.0, 10.0) == math.inf
    assert travel_time(-1.0, 3.0, 1.0, 10.0) == 0.0
    vec = travel_time(np.array([25.0, 35.0]), np.zeros(2), 2.0, 10.0)
    assert np.allclose(vec, [5.0, 6.0])


def test_stopping_helpers():
    assert stopping_distance(10.0, 5.0) == pytest.approx(10.0)
    assert stopping_distance(10.0, 5.0, reaction_s=1.0) == pytest.approx(20.0)
    assert accel_to_stop(10.0, 20.0, 9.0) == pytest.approx(-2.5)
    assert accel_to_stop(10.0, 2.0, 9.0) == pytest.approx(-9.0)
    assert accel_to_stop(0.0, 5.0, 9.0) == 0.0


def test_idm_free_road_and_following():
    p = IDMParams(a_max=2.0, b_comf=3.0, min_gap_m=2.0, time_headway_s=1.0)
    assert idm_accel(0.0, 10.0, math.inf, 0.0, p) == pytest.approx(2.0)
    assert idm_accel(10.0, 10.0, math.inf, 0.0, p) == pytest.approx(0.0)
    # At the desired gap s* = s0 + vT behind an equally fast leader it brakes by a_max (plus the free term).
    assert idm_accel(5.0, 10.0, 7.0, 0.0, p) == pytest.approx(2.0 * (1 - 0.5 ** 4 - 1.0))
    assert idm_accel(5.0, 10.0, 2.0, 5.0, p) < -5.0  # closing fast on a near leader
    assert np.allclose(idm_accel(np.array([0.0, 10.0]), 10.0, np.array([np.inf, np.inf]), 0.0, p), [2.0, 0.0])


# -- a short real run ----------------------------------------------------------------------------


def _run_pair(site: Site, tmp_path: Path, use_controller: bool):
    rou = tmp_path / ("ctl.rou.xml" if use_controller else "keep.rou.xml")
    rou.write_text(
        '<routes><vType id="cav" length="4.5" width="1.8" accel="2.6" decel="4.5" emergencyDecel="9" '
        'maxSpeed="20" sigma="0"/>'
        '<route id="sn" edges="SC CN"/><route id="we" edges="WC CE"/>'
        '<vehicle id="a" type="cav" route="sn" depart="0" departSpeed="10" departPos="50"/>'
        '<vehicle id="b" type="cav" route="we" depart="0" departSpeed="10" departPos="50"/></routes>')
    ctrl = controller(site)
    ctrl.ctx.cav_routes = {"a": site.route("sn"), "b": site.route("we")}
    collisions, arrived = [], set()
    with Simulation(SimulationConfig(step_length_s=DT)) as sim:
        sim.start(site.net_file, [rou])
        api = sim.api
        sim.step()
        for vid in api.vehicle.getIDList():
            api.vehicle.setSpeedMode(vid, 32)
            api.vehicle.setLaneChangeMode(vid, 0)
        for _ in range(600):
            users = sim.road_users()
            live = [v for v in users.ids if v in ("a", "b")]
            if not live:
                break
            cmds = ctrl.act(users, live)
            for vid in live:
                api.vehicle.setAcceleration(vid, cmds[vid].accel_mps2 if use_controller else 0.0, DT)
            sim.step()
            collisions += sim.collisions()
            arrived |= set(api.simulation.getArrivedIDList())
    return collisions, arrived


def test_sumo_crossing_pair_collides_without_and_passes_with_the_controller(site, tmp_path):
    collisions, _ = _run_pair(site, tmp_path, use_controller=False)
    assert collisions, "the scenario should be a collision course at constant speed"
    collisions, arrived = _run_pair(site, tmp_path, use_controller=True)
    assert collisions == []
    assert arrived == {"a", "b"}


def test_a_signalised_crosswalk_reads_its_signal():
    """fukuoka's crosswalks are signalised: their links (walking area -> crossing, no internal lane)
    are keyed by the crossing lane, so a controller reads red and green on them."""
    site = load_site("fukuoka")
    crossings = [m.id for m in conflict_map(site).movements.values() if m.is_crossing]
    assert crossings
    seen = {c: set() for c in crossings}
    with Simulation(SimulationConfig(step_length_s=DT)) as sim:
        sim.start(site.net_file)
        ctx = ControlContext(site=site, step_length_s=DT, signal_links=sim.signal_links())
        for _ in range(int(90.0 / DT)):  # one signal cycle
            ctx.signals = sim.signal_states()
            for c in crossings:
                seen[c].add(ctx.signal_state(c))
            sim.step()
    for c, states in seen.items():
        assert "O" not in states, f"crosswalk {c} reads as unsignalised"
        assert "r" in states and states & {"g", "G"}, (c, states)


# -- lane changes --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ramp(tmp_path_factory) -> Site:
    """A one-lane road that widens to two lanes for 60 m; only lane 1 goes on."""
    folder = tmp_path_factory.mktemp("ramp")
    (folder / "r.nod.xml").write_text('<nodes><node id="A" x="0" y="0"/><node id="B" x="100" y="0"/>'
                                      '<node id="C" x="160" y="0"/><node id="D" x="260" y="0"/></nodes>')
    (folder / "r.edg.xml").write_text('<edges><edge id="in" from="A" to="B" numLanes="1" speed="13.89"/>'
                                      '<edge id="acc" from="B" to="C" numLanes="2" speed="13.89"/>'
                                      '<edge id="out" from="C" to="D" numLanes="1" speed="13.89"/></edges>')
    (folder / "r.con.xml").write_text('<connections><connection from="in" to="acc" fromLane="0" toLane="0"/>'
                                      '<connection from="acc" to="out" fromLane="1" toLane="0"/></connections>')
    subprocess.run([str(sumo_binary("netconvert")), "--lefthand", "-n", "r.nod.xml", "-e", "r.edg.xml",
                    "-x", "r.con.xml", "-o", "r.net.xml", "--no-warnings"], cwd=folder, check=True, capture_output=True)
    return Site(folder, SiteConfig(name="ramp", layout="lane drop", net="r.net.xml",
                                   rsu=RSUConfig(position=(130.0, 0.0)),
                                   routes=[Route("r", ["in", "acc", "out"], "straight")]))


def test_cav_changes_into_a_free_lane_and_waits_for_a_gap(ramp):
    ctrl = FCFSController()
    ctrl.reset(ControlContext(site=ramp, step_length_s=DT, cav_routes={"a": ramp.route("r")}))
    free = ctrl.act(snapshot(ramp, [dict(id="a", lane="acc_0", pos=20.0, speed=10.0)]), ["a"])  # 40 m before its end
    assert free["a"].lane_change == 1
    for pos, expect_braking in [(20.0, False), (50.0, True)]:
        ctrl = FCFSController()
        ctrl.reset(ControlContext(site=ramp, step_length_s=DT, cav_routes={"a": ramp.route("r")}))
        beside = dict(id="h", lane="acc_1", pos=pos + 1.0, speed=10.0, cav=False)
        blocked = ctrl.act(snapshot(ramp, [dict(id="a", lane="acc_0", pos=pos, speed=10.0), beside]), ["a"])
        assert blocked["a"].lane_change == 0
        # 10 m before the lane ends it brakes to stop at the end
        assert (blocked["a"].accel_mps2 < -1.0) == expect_braking


@pytest.mark.parametrize("rule", [True, False])
def test_a_vehicle_following_the_cav_into_the_junction_does_not_hold_its_areas(site, rule):
    """CAV "a" (south to north) has just entered the junction at 2 m/s; an HDV of unknown route
    follows 8 m behind it, still on the approach, at 8 m/s. Straight on, the HDV can only come to
    the areas ahead of "a" behind it, so "a" goes on; without the rule "a" yields to its own
    follower's predicted arrival (and the queue behind it crawls through its green)."""
    ctrl = controller(site, FCFSConfig(hdv_right_of_way=False, follow_through=rule))
    ctrl.ctx.cav_routes = {"a": site.route("sn")}
    path = conflict_map(site).path(ROUTES["sn"], "SC_1")
    stop_line = path.starts[1]
    a_lane, a_pos = on_path(site, "sn", "SC_1", stop_line + 4.5 + 0.3)  # the rear just past the stop line
    assert a_lane.startswith(":")
    rows = [dict(id="a", lane=a_lane, pos=a_pos, speed=2.0),
            dict(id="h", lane="SC_1", pos=stop_line - 3.5, speed=8.0, cav=False)]
    cmds = ctrl.act(snapshot(site, rows), ["a"])
    waits = cmds["a"].accel_mps2 < 0.0
    assert waits != rule, (cmds["a"], ctrl.slots.get("a"))


@pytest.mark.parametrize("abort", [True, False])
def test_a_lane_change_under_way_is_called_off_when_a_vehicle_comes_alongside(ramp, abort):
    """CAV "a" starts into a free target lane; the next decision an HDV has come up beside it there.
    With the rule it steers back to its own lane's centre; without it, it pushes on into the HDV."""
    ctrl = FCFSController(FCFSConfig(abort_lane_change=abort))
    ctrl.reset(ControlContext(site=ramp, step_length_s=DT, cav_routes={"a": ramp.route("r")}))
    start = ctrl.act(snapshot(ramp, [dict(id="a", lane="acc_0", pos=20.0, speed=10.0)]), ["a"])
    assert start["a"].lane_change == 1 and start["a"].lateral > 0.0
    beside = dict(id="h", lane="acc_1", pos=20.5, speed=11.0, cav=False)
    later = ctrl.act(snapshot(ramp, [dict(id="a", lane="acc_0", pos=21.0, speed=10.0), beside], 0.1), ["a"])
    assert (later["a"].lane_change == 0) == abort
    assert (later["a"].lateral <= 0.0) == abort
