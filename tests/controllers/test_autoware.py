"""The onboard planner (``autoware``, ``coop-perception``) on hand-built snapshots of the
bundled sites: car-following, pedestrians it sees and does not see, gap acceptance and
right of way, signals, stop signs, lane changes; cars standing turned in the junction,
by their footprints, and the deadlock rule, in scenes driven by the planner (also on a
45-degree crossroads built here)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sumolib.geomhelper as geom

from v2i2v.controllers import make_controller
from v2i2v.controllers.autoware import (
    AutowareController, AutowareParams, CoopPerceptionController, OnboardPlanner, _idm,
)
from v2i2v.controllers.kinematics import idm_accel
from v2i2v.sim.simulation import sumo_binary
from v2i2v.sites.site import RSUConfig, Route, Site, SiteConfig, load_site
from v2i2v.world import Kind, RoadUsers

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "layouts"))
from generate_layouts import write_layout  # noqa: E402

DT = 0.05
CROSSWALK_NORTH = (1.38, 4.75)  # campus: the north crosswalk's centreline over the southbound lane n_in_1
STOP_LINE = 93.25  # campus: every approach lane's length; its stop line and near crosswalk start there [m]


@pytest.fixture(scope="module")
def campus() -> Site:
    return load_site("campus")


@pytest.fixture(scope="module")
def acute(tmp_path_factory) -> Site:
    """A crossroads whose minor road (arms n and s) crosses the main road (w-e) at 45 degrees, one lane
    and a sidewalk each way, crosswalks on every arm, left-hand traffic, centre at (0, 0)."""
    folder = tmp_path_factory.mktemp("acute")
    nodes = {"C": (0, 0), "E": (200, 0), "W": (-200, 0), "N": (106.07, 106.07), "S": (-106.07, -106.07)}
    (folder / "x.nod.xml").write_text("<nodes>" + "".join(
        f'<node id="{n}" x="{x}" y="{y}" type="priority"/>' for n, (x, y) in nodes.items()) + "</nodes>")
    arms = [("e", "E", 2), ("w", "W", 2), ("n", "N", 1), ("s", "S", 1)]
    (folder / "x.edg.xml").write_text("<edges>" + "".join(
        f'<edge id="{a}_in" from="{n}" to="C" numLanes="1" speed="13.89" priority="{p}" sidewalkWidth="2"/>'
        f'<edge id="{a}_out" from="C" to="{n}" numLanes="1" speed="13.89" priority="{p}" sidewalkWidth="2"/>'
        for a, n, p in arms) + "</edges>")
    subprocess.run([str(sumo_binary("netconvert")), "--lefthand", "-n", "x.nod.xml", "-e", "x.edg.xml",
                    "--crossings.guess", "--no-turnarounds", "-o", "x.net.xml", "--no-warnings"],
                   cwd=folder, check=True, capture_output=True)
    routes = [Route(f"{a}_{b}", [f"{a}_in", f"{b}_out"], "straight") for a, b in ("we", "ns")]
    return Site(folder, SiteConfig(name="acute", layout="45-degree crossroads", net="x.net.xml",
                                   rsu=RSUConfig(position=(0.0, 6.5)), routes=routes))


def vehicle(site: Site, vid: str, lane: str, pos: float, speed: float, cav: bool = False) -> dict:
    """A car with its front at lane position ``pos`` [m] on ``lane``."""
    shape = site.net.getLane(lane).getShape()
    x, y = geom.positionAtShapeOffset(shape, pos)
    heading = _heading(shape, pos)
    return dict(id=vid, kind=Kind.CAR, x=x - 2.25 * math.cos(heading), y=y - 2.25 * math.sin(heading),
                heading=heading, speed=speed, length=4.5, width=1.8, lane=lane, pos=pos, cav=cav)


def _heading(shape, pos: float) -> float:
    """Heading [rad] of the shape's segment at offset ``pos``."""
    done = 0.0
    for (x0, y0), (x1, y1) in zip(shape, shape[1:]):
        seg = math.hypot(x1 - x0, y1 - y0)
        if done + seg >= pos or (x1, y1) == tuple(shape[-1]):
            return math.atan2(y1 - y0, x1 - x0)
        done += seg
    return 0.0


def pedestrian(pid: str, xy: tuple[float, float], heading: float = 0.0, speed: float = 0.0,
               lane: str = ":C_c2_0") -> dict:
    return dict(id=pid, kind=Kind.PEDESTRIAN, x=xy[0], y=xy[1], heading=heading, speed=speed, length=0.5,
                width=0.5, lane=lane, pos=0.0, cav=False)


def users(rows: list[dict], time_s: float = 10.0) -> RoadUsers:
    col = lambda key, dtype=float: np.array([r[key] for r in rows], dtype=dtype)  # noqa: E731
    return RoadUsers(
        time_s=time_s, ids=tuple(r["id"] for r in rows), kind=col("kind", int), is_cav=col("cav", bool),
        xy=np.array([(r["x"], r["y"]) for r in rows], dtype=float).reshape(len(rows), 2),
        heading=col("heading"), speed=col("speed"), accel=np.zeros(len(rows)), length=col("length"),
        width=col("width"), lane=tuple(r["lane"] for r in rows), lane_pos=col("pos"),
    )


def drive(planner: OnboardPlanner, site: Site, route: str, lane: str, pos: float, speed: float,
          others: list[dict], seen: bool = True, seconds: float = 8.0) -> tuple[float, float]:
    """Move the ego along its (straight) lane under the planner's commands, the others standing still;
    returns (largest lane position the front reached [m], final speed [m/s])."""
    v, x = speed, pos
    cmd = None
    for k in range(round(seconds / DT)):
        ego = vehicle(site, "ego", lane, min(x, site.net.getLane(lane).getLength()), v, cav=True)
        truth = users([ego, *others], time_s=k * DT)
        if k % 2 == 0:
            cmd = planner.plan("ego", truth, users(others if seen else [], time_s=k * DT), site.route(route))
        v = max(0.0, v + cmd.accel_mps2 * DT)
        x += v * DT
    return x, v


def planner_for(site: Site, signal_state=None) -> OnboardPlanner:
    return OnboardPlanner(site, DT, AutowareParams(), signal_state=signal_state)


def test_scalar_idm_is_the_kinematics_idm():
    p = planner_for(load_site("campus")).idm
    cases = [(5.0, 5.56, 15.5, 2.0), (0.0, 13.9, 3.0, 0.0), (12.0, 13.9, math.inf, 0.0), (8.0, 8.3, 0.5, 8.0)]
    for v, v0, gap, dv in cases:
        assert _idm(v, v0, gap, dv, p) == pytest.approx(idm_accel(v, v0, gap, dv, p), rel=1e-9, abs=1e-9)


def test_follows_a_perceived_leader_with_idm(campus):
    planner = planner_for(campus)
    ego = vehicle(campus, "ego", "n_in_1", 40.0, 5.0, cav=True)
    lead = vehicle(campus, "lead", "n_in_1", 60.0, 3.0)
    cmd = planner.plan("ego", users([ego, lead]), users([lead]), campus.route("n_s"))
    v0 = campus.net.getLane("n_in_1").getSpeed()
    assert cmd.accel_mps2 == pytest.approx(idm_accel(5.0, v0, 60.0 - 4.5 - 40.0, 5.0 - 3.0, planner.idm), abs=1e-6)
    assert cmd.lane_change == 0
    # The same leader, not perceived: free-road IDM.
    free = planner.plan("ego", users([ego, lead]), users([]), campus.route("n_s"))
    assert free.accel_mps2 == pytest.approx(idm_accel(5.0, v0, math.inf, 0.0, planner.idm), abs=1e-6)


def test_a_car_changing_into_its_lane_is_a_leader(campus):
    """A perceived car whose footprint already overlaps the path ahead is followed, whatever its lane label."""
    planner = planner_for(campus)
    ego = vehicle(campus, "ego", "w_in_1", 40.0, 5.0, cav=True)
    other = vehicle(campus, "other", ":C_9_0", 0.5, 2.0)  # just into the left turn that leaves the same lane
    cmd = planner.plan("ego", users([ego, other]), users([other]), campus.route("w_e"))
    assert cmd.accel_mps2 < idm_accel(5.0, 5.56, math.inf, 0.0, planner.idm) - 0.01


def test_leaves_a_car_changing_into_its_lane_room_to_finish(campus):
    """Standing 2.5 m behind a car that is half into its lane, it holds still (it keeps IDM's 2 m
    plus the merge room: SUMO's drivers want their follower's minGap behind them to finish the
    change); without the merge room it would creep up to 2 m."""
    other = vehicle(campus, "other", ":C_9_0", 0.5, 0.0)  # standing, just into the turn off the same lane
    ego = vehicle(campus, "ego", "w_in_1", STOP_LINE + 0.5 - 4.5 - 2.5, 0.0, cav=True)  # 2.5 m bumper gap
    with_room = planner_for(campus).plan("ego", users([ego, other]), users([other]), campus.route("w_e"))
    without = OnboardPlanner(campus, DT, AutowareParams(merge_room_m=0.0)).plan(
        "ego", users([ego, other]), users([other]), campus.route("w_e"))
    assert with_room.accel_mps2 <= 0.0 < without.accel_mps2


def test_stops_for_a_perceived_pedestrian_on_its_crosswalk(campus):
    planner = planner_for(campus)
    ped = pedestrian("ped", CROSSWALK_NORTH)
    reached, speed = drive(planner, campus, "n_s", "n_in_1", 75.0, 5.0, [ped], seconds=12.0)
    assert speed < 0.05
    buffer = planner.params.ped_stop_buffer_m
    assert STOP_LINE - buffer - 0.5 < reached < STOP_LINE  # stopped just before the crosswalk


def test_a_walking_pedestrian_about_to_step_on_stops_it_too(campus):
    planner = planner_for(campus)
    # 1 m short of the crosswalk's east end, walking west onto it.
    ped = pedestrian("ped", (3.75, 4.75), heading=math.pi, speed=1.2, lane=":C_w2_0")
    ego = vehicle(campus, "ego", "n_in_1", 80.0, 5.0, cav=True)
    cmd = planner.plan("ego", users([ego, ped]), users([ped]), campus.route("n_s"))
    assert cmd.accel_mps2 < -1.0


@pytest.mark.parametrize("front, clears", [(96.5, False), (98.5, True)])
def test_a_slow_car_with_its_front_past_the_crosswalk_clears_it(campus, front, clears):
    """Slow on the north crosswalk (93.25-97.25 m along n_s) as a pedestrian walks onto it: with its front
    still on it, it stops to let them pass; with only its rear on it the walker would meet its side, so it
    drives on and clears it (standing there, SUMO's walkers walk into it: the cross45 collisions)."""
    planner = planner_for(campus)
    ped = pedestrian("ped", (3.75, 4.75), heading=math.pi, speed=1.2, lane=":C_w2_0")
    ego = on_path(campus, planner, "ego", "n_s", "n_in_1", front, speed=0.5)
    cmd = planner.plan("ego", users([ego, ped]), users([ped]), campus.route("n_s"))
    assert (cmd.accel_mps2 > 0.0) == clears


def test_does_not_stop_for_a_pedestrian_it_cannot_see(campus):
    planner = planner_for(campus)
    ped = pedestrian("ped", CROSSWALK_NORTH)
    reached, speed = drive(planner, campus, "n_s", "n_in_1", 75.0, 5.0, [ped], seen=False, seconds=4.0)
    assert reached > STOP_LINE and speed > 4.0  # drove onto the crosswalk at speed: the baseline's blind spot


def test_waits_for_a_perceived_crossing_vehicle_under_the_critical_gap(campus):
    """The side road yields: a main-road car arriving sooner than the critical gap stops it at the
    line; one far enough away lets it go."""
    route = campus.route("n_s")
    ego = vehicle(campus, "ego", "n_in_1", 86.0, 5.0, cav=True)
    near = vehicle(campus, "foe", "w_in_1", 80.0, 5.5)  # about 3 s from the conflict area
    far = vehicle(campus, "foe", "w_in_1", 15.0, 5.5)  # about 14 s away: longer than 6.5 s after the ego
    waits = planner_for(campus).plan("ego", users([ego, near]), users([near]), route)
    goes = planner_for(campus).plan("ego", users([ego, far]), users([far]), route)
    assert waits.accel_mps2 < -2.0
    assert goes.accel_mps2 > 0.0
    reached, speed = drive(planner_for(campus), campus, "n_s", "n_in_1", 80.0, 5.0, [dict(near, speed=5.5)])
    assert speed < 0.05 and reached < STOP_LINE  # stood at the line (the foe, frozen here, keeps the gap short)


def test_the_major_road_does_not_yield_unless_the_foe_is_committed(campus):
    route = campus.route("w_e")
    ego = vehicle(campus, "ego", "w_in_1", 84.0, 5.5, cav=True)
    minor = vehicle(campus, "foe", "n_in_1", 80.0, 5.0)  # 13 m from its line: it can still stop
    inside = vehicle(campus, "foe", ":C_7_0", 1.0, 5.0)  # already in the junction
    free = idm_accel(5.5, 5.56, math.inf, 0.0, planner_for(campus).idm)
    has_way = planner_for(campus).plan("ego", users([ego, minor]), users([minor]), route)
    gives_way = planner_for(campus).plan("ego", users([ego, inside]), users([inside]), route)
    assert has_way.accel_mps2 == pytest.approx(free, abs=1e-6)
    assert gives_way.accel_mps2 < -1.0


def test_stops_on_red_and_goes_on_green():
    site = load_site("fukuoka")
    for state, stops in (("r", True), ("G", False)):
        planner = planner_for(site, signal_state=lambda lane, s=state: s)
        reached, speed = drive(planner, site, "w_e", "w_in_2", 160.0, 10.0, [], seconds=10.0)
        line = site.net.getLane("w_in_2").getLength()
        if stops:
            assert speed < 0.05 and line - 1.5 < reached < line
        else:
            assert reached > line


def test_stands_at_a_stop_sign_before_going():
    site = load_site("tokushima")
    planner = planner_for(site)
    lane = "s_in_1"
    pos = site.net.getLane(lane).getLength() - planner.params.stop_margin_m - 0.2
    route = site.route("s_w")
    standing = [planner.plan("ego", users([vehicle(site, "ego", lane, pos, 0.0, cav=True)], time_s=t),
                             users([], time_s=t), route).accel_mps2 for t in np.arange(0.0, 1.6, 0.1)]
    assert max(standing[:9]) < 0.3  # holds (creeps at most the last 0.2 m) for the stop duration
    assert standing[-1] > 1.0  # then goes


def test_changes_lanes_off_the_acceleration_lane_into_a_safe_gap_only():
    site = load_site("hyogo")
    route = site.route("ramp")
    ego = vehicle(site, "ego", "accel_1", 10.0, 10.0, cav=True)
    assert planner_for(site).plan("ego", users([ego]), users([]), route).lane_change == +1
    beside = vehicle(site, "car", "accel_2", 12.0, 10.0)
    cmd = planner_for(site).plan("ego", users([ego, beside]), users([beside]), route)
    assert cmd.lane_change == 0
    hidden = planner_for(site).plan("ego", users([ego, beside]), users([]), route)
    assert hidden.lane_change == +1  # a car it does not perceive is no reason to wait
    # Without a gap it stops before the lane ends rather than run out of it.
    end = site.net.getLane("accel_1").getLength()
    close = vehicle(site, "ego", "accel_1", end - 20.0, 12.0, cav=True)
    beside = vehicle(site, "car", "accel_2", end - 18.0, 12.0)
    assert planner_for(site).plan("ego", users([close, beside]), users([beside]), route).accel_mps2 < -2.0


def test_controllers_are_registered_as_onboard_baselines():
    auto, coop = make_controller("autoware"), make_controller("coop-perception")
    assert isinstance(auto, AutowareController) and isinstance(coop, CoopPerceptionController)
    for ctrl in (auto, coop):
        assert ctrl.takes_over is False and ctrl.onboard_everywhere is True
        assert ctrl.act(RoadUsers.empty(), []) == {}
    assert auto.with_rsu_detections is False and coop.with_rsu_detections is True


def test_onboard_driven_runs_are_reproducible():
    """Two real runs with one seed give the same passages (the planner keeps no state keyed by
    object ids that could be reused)."""
    import pandas as pd

    from v2i2v.sim.cosim import CoSimulation, RunConfig

    a, b = (CoSimulation(RunConfig(site="campus", controller="autoware", passages=2, seed=5)).run() for _ in range(2))
    pd.testing.assert_frame_equal(pd.DataFrame(a.passages), pd.DataFrame(b.passages))


def test_does_not_enter_a_junction_it_could_not_clear(campus):
    """A leader standing just past the junction would leave it on the crosswalks: it waits at the line."""
    exit_lane = "s_out_1"
    stuck = vehicle(campus, "stuck", exit_lane, 4.0, 0.0)
    reached, speed = drive(planner_for(campus), campus, "n_s", "n_in_1", 80.0, 5.0, [stuck], seconds=10.0)
    assert speed < 0.05 and reached < STOP_LINE
    room = vehicle(campus, "far", exit_lane, 40.0, 0.0)  # standing far enough past the junction
    reached, _ = drive(planner_for(campus), campus, "n_s", "n_in_1", 80.0, 5.0, [room], seconds=10.0)
    assert reached > STOP_LINE + 5.0


# -- a car waiting turned in the junction, and deadlocks ---------------------------------------


def on_path(site: Site, planner: OnboardPlanner, vid: str, route: str, lane: str, s: float, speed: float = 0.0,
            cav: bool = True) -> dict:
    """A car with its front ``s`` [m] along the path of ``route`` from the start of ``lane``, set as SUMO
    sets a car: its centre midway between its front and its rear on the path, heading from rear to front."""
    path = planner.map.path(site.route(route).edges, lane)

    def point(d: float) -> tuple[float, float]:
        if d < 0.0:  # behind the path's start: along its first lane's first segment
            (x0, y0), (x1, y1) = site.net.getLane(path.lanes[0]).getShape()[:2]
            u = math.hypot(x1 - x0, y1 - y0)
            return x0 + (x1 - x0) * d / u, y0 + (y1 - y0) * d / u
        j = max(k for k, start in enumerate(path.starts) if start <= d + 1e-9)
        return geom.positionAtShapeOffset(site.net.getLane(path.lanes[j]).getShape(), d - path.starts[j])

    j = max(k for k, start in enumerate(path.starts) if start <= s + 1e-9)
    (fx, fy), (bx, by) = point(s), point(s - 4.5)
    return dict(id=vid, kind=Kind.CAR, x=(fx + bx) / 2, y=(fy + by) / 2, heading=math.atan2(fy - by, fx - bx),
                speed=speed, length=4.5, width=1.8, lane=path.lanes[j], pos=(s - path.starts[j]) / path.scales[j],
                cav=cav)


def drive_together(site: Site, planner: OnboardPlanner, cavs: dict[str, tuple[str, str, float]],
                   others: list[dict], seconds: float) -> tuple[dict[str, np.ndarray], float]:
    """Drive CAVs (id -> (route, lane, path distance of the front [m])) from standstill along their
    routes under one shared planner, each seeing all the others, the ``others`` frozen; returns each
    CAV's path distance at every step and the least distance between any two footprints [m]."""
    import shapely

    from v2i2v.world import footprints

    s = {vid: c[2] for vid, c in cavs.items()}
    v = dict.fromkeys(cavs, 0.0)
    trace: dict[str, list[float]] = {vid: [] for vid in cavs}
    accel: dict[str, float] = {}
    closest = math.inf
    for k in range(round(seconds / DT)):
        rows = [on_path(site, planner, vid, cavs[vid][0], cavs[vid][1], s[vid], v[vid]) for vid in cavs] + others
        everyone = users(rows, time_s=k * DT)
        boxes = shapely.polygons(footprints(everyone.xy, everyone.heading, everyone.length, everyone.width))
        for a in range(len(rows)):
            for b in range(a + 1, len(rows)):
                closest = min(closest, float(shapely.distance(boxes[a], boxes[b])))
        if k % 2 == 0:
            for vid in cavs:
                view = users([r for r in rows if r["id"] != vid], time_s=k * DT)
                accel[vid] = planner.plan(vid, everyone, view, site.route(cavs[vid][0])).accel_mps2
        for vid in cavs:
            v_new = max(0.0, v[vid] + accel[vid] * DT)
            s[vid] += (v[vid] + v_new) / 2.0 * DT
            v[vid] = v_new
            trace[vid].append(s[vid])
    return {vid: np.array(t) for vid, t in trace.items()}, closest


@pytest.mark.parametrize("turner_pos, brakes", [(7.2, True), (12.0, False)])
def test_a_turning_car_waiting_in_the_junction_with_its_rear_in_the_corridor_is_a_leader(turner_pos, brakes):
    """Fukuoka, from the south: a car turning right (to the east) stands at its waiting point inside
    the junction, turned ~40 degrees off the straight path it left. Its centre is beside the ego's
    corridor but its rear corner is in it; further round the turn it is clear. (The test of the
    footprint-corner fix backed out in 22c8609, back with the deadlock rule.)"""
    site = load_site("fukuoka")
    planner = planner_for(site)
    ego = vehicle(site, "ego", ":C_1_0", 1.2, 6.0, cav=True)  # straight on, just into the junction
    turner = vehicle(site, "turner", ":C_17_0", turner_pos, 0.0)
    cmd = planner.plan("ego", users([ego, turner]), users([turner]), site.route("s_n"))
    free = idm_accel(6.0, site.net.getLane(":C_1_0").getSpeed(), math.inf, 0.0, planner.idm)
    assert (cmd.accel_mps2 < 0.0) == brakes
    if not brakes:
        assert cmd.accel_mps2 == pytest.approx(free, abs=1e-6)


def test_stops_behind_a_car_waiting_turned_in_the_junction(campus):
    """A car turning left off the same lane stands 7 m into the junction (waiting for a pedestrian, say),
    turned, its rear in the through lane: the CAV going straight on stops behind its footprint. Without
    the footprint check (``footprint_obstacles=False``: only cars aligned with its path are leaders) it
    drives into it."""
    for params, clear in ((AutowareParams(), True), (AutowareParams(footprint_obstacles=False), False)):
        planner = OnboardPlanner(campus, DT, params)
        turner = on_path(campus, planner, "turner", "w_n", "w_in_1", STOP_LINE + 7.0, cav=False)
        trace, closest = drive_together(campus, planner, {"ego": ("w_e", "w_in_1", 75.0)}, [turner], 10.0)
        if clear:
            assert closest > 1.0 and trace["ego"][-1] < STOP_LINE
        else:
            assert closest < 0.05


# Campus (one lane each way, the main road west-east): pairs of CAVs standing in the junction with each
# one's footprint within the other's corridor (its width plus overlap_margin_m a side), so that
# neither drives on; (their (route, lane, path distance of the front [m])), who goes first.
MUTUAL = {
    # the main road's through car has the right of way over the right-turner (who crosses it) and has
    # room at deadlock_margin_m: it goes first
    "right of way": ({"turner": ("w_s", "w_in_1", 97.25), "through": ("e_w", "e_in_1", 102.25)}, "through"),
    # two right-turners from the main road, each with room: the one with the right of way goes first
    "both could": ({"west": ("w_s", "w_in_1", 99.75), "east": ("e_n", "e_in_1", 99.75)}, "west"),
    # the main road's car has the right of way but no room: the side-road car goes first
    "only one can": ({"main": ("w_e", "w_in_1", 100.25), "side": ("n_s", "n_in_1", 97.75)}, "side"),
}


@pytest.mark.parametrize("case", MUTUAL)
def test_two_cavs_in_each_others_way_are_broken_out_by_the_deadlock_rule(campus, case):
    """Without the rule both stand for good; with it the one it should goes first, then the other,
    their footprints never touching."""
    cavs, first = MUTUAL[case]
    stuck, _ = drive_together(campus, OnboardPlanner(campus, DT, AutowareParams(break_deadlocks=False)), cavs, [],
                              12.0)
    assert all(t[-1] - t[0] < 0.1 for t in stuck.values())
    trace, closest = drive_together(campus, planner_for(campus), cavs, [], 12.0)
    assert all(t[-1] - t[0] > 20.0 for t in trace.values())  # both through the junction
    starts = {vid: int(np.argmax(t > t[0] + 0.5)) for vid, t in trace.items()}
    assert starts[first] == min(starts.values()) and len(set(starts.values())) == 2
    assert closest > 0.05


def test_a_cav_goes_first_past_a_car_that_yields_to_it(campus):
    """A side-road car (an HDV, frozen: a SUMO driver waiting for the CAV it yields to) stands in the
    junction with its nose in the corridor of the main road's CAV: the CAV, with the right of way and
    room at deadlock_margin_m, goes first (after ``deadlock_wait_s``); without the rule it stands."""
    planner = planner_for(campus)
    side = on_path(campus, planner, "side", "n_s", "n_in_1", 100.25, cav=False)
    cav = {"cav": ("e_w", "e_in_1", 97.75)}
    trace, closest = drive_together(campus, planner, cav, [side], 12.0)
    assert trace["cav"][-1] > 130.0 and closest > 0.05
    start = int(np.argmax(trace["cav"] > 97.75 + 0.1)) * DT
    assert start >= planner.params.deadlock_wait_s
    stuck, _ = drive_together(campus, OnboardPlanner(campus, DT, AutowareParams(break_deadlocks=False)), cav, [side],
                              12.0)
    assert stuck["cav"][-1] - 97.75 < 0.1


def test_cavs_in_each_others_way_in_an_acute_crossing_are_broken_out(acute):
    """Where the roads cross at 45 degrees the two through movements meet along a long, slanted stretch:
    the main road's car and the side road's, both well into it, each stand with the nose in the other's
    corridor. The main road's car has the right of way but no room past the other's nose: the side
    road's car goes first, then the main road's; without the rule both stand."""
    cavs = {"main": ("w_e", "w_in_1", 201.45), "side": ("n_s", "n_in_1", 147.45)}
    stuck, _ = drive_together(acute, OnboardPlanner(acute, DT, AutowareParams(break_deadlocks=False)), cavs, [], 12.0)
    assert all(t[-1] - t[0] < 0.1 for t in stuck.values())
    trace, closest = drive_together(acute, planner_for(acute), cavs, [], 12.0)
    assert all(t[-1] - t[0] > 20.0 for t in trace.values())
    starts = {vid: int(np.argmax(t > t[0] + 0.5)) for vid, t in trace.items()}
    assert starts["side"] < starts["main"] and closest > 0.05


def test_moves_in_ahead_of_a_standing_follower_once_it_has_waited():
    """Hyogo: the CAV stands at its waiting point on the acceleration lane; in the main lane a car stands
    half a metre behind its rear (a SUMO driver leaving it room, or a queue). A standing car does not
    close in: after ``deadlock_wait_s`` the CAV starts its change ahead of it. Without the rule
    (MOBIL's criterion alone: the follower "would brake" at a 0.5 m gap) each waits for the other."""
    site = load_site("hyogo")
    route = site.route("ramp")
    end = site.net.getLane("accel_1").getLength()
    pos = end - AutowareParams().lc_end_margin_m - 0.2
    ego = vehicle(site, "ego", "accel_1", pos, 0.0, cav=True)
    follower = vehicle(site, "car", "accel_2", pos - 4.5 - 0.5, 0.0)
    for flag, changes in ((True, True), (False, False)):
        planner = OnboardPlanner(site, DT, AutowareParams(break_deadlocks=flag))
        cmds = [planner.plan("ego", users([ego, follower], t), users([follower], t), route)
                for t in np.arange(0.0, 3.0, 0.1)]
        assert all(c.lane_change == 0 for c in cmds[:15])  # it waits deadlock_wait_s first
        assert (cmds[-1].lane_change == +1 and cmds[-1].accel_mps2 > 0.0) == changes


def _knot(site: Site, planner: OnboardPlanner, seconds: float) -> tuple[np.ndarray, float, list]:
    """Hyogo, the end of the acceleration lane, as a perturbed hyogo run gridlocked there: an HDV stands
    with its front at the end of accel_1, 1.4 m over towards the main road's kerb lane accel_2 and
    turned 8 degrees into it, waiting for room there; beside it the CAV (route main) stands on accel_2,
    its front 3.6 m behind the HDV's, the HDV's front corner 0.05 m clear of the CAV's side. The CAV is
    driven under the planner's commands: along its path by its acceleration, and sideways towards the
    commanded offset as SUMO's sublane model moves an onboard-driven car (no faster than 0.3 times its
    speed, not at all standing). Returns the CAV's path distance at every step, the least distance
    between the two footprints [m] and the commands."""
    import shapely

    from v2i2v.world import footprints

    (x0, y0), (x1, y1) = site.net.getLane("accel_1").getShape()[:2]
    along = np.array([x1 - x0, y1 - y0]) / math.hypot(x1 - x0, y1 - y0)
    higher = np.array([along[1], -along[0]])  # towards accel_2 and accel_3 (lane index up), left-hand net
    assert site.net.getLane("accel_2").getShape()[0][1] < y0  # (accel_2 lies that way)
    front = np.array(site.net.getLane("accel_1").getShape()[-1]) + 1.4 * higher
    turn = math.radians(8.0)
    heading = math.atan2(along[1], along[0]) - turn  # nose towards accel_2
    centre = front - 2.25 * np.array([math.cos(heading), math.sin(heading)])
    hdv = dict(id="hdv", kind=Kind.CAR, x=centre[0], y=centre[1], heading=heading, speed=0.0, length=4.5,
               width=1.8, lane="accel_1", pos=site.net.getLane("accel_1").getLength(), cav=False)
    s, v, lat, cmd = 56.4, 0.0, 0.0, None
    trace, cmds, closest = [], [], math.inf
    for k in range(round(seconds / DT)):
        ego = on_path(site, planner, "ego", "main", "accel_2", s, v)
        ego["x"], ego["y"] = ego["x"] + lat * higher[0], ego["y"] + lat * higher[1]
        everyone = users([ego, hdv], time_s=k * DT)
        boxes = shapely.polygons(footprints(everyone.xy, everyone.heading, everyone.length, everyone.width))
        closest = min(closest, float(shapely.distance(boxes[0], boxes[1])))
        if k % 2 == 0:
            cmd = planner.plan("ego", everyone, users([hdv], time_s=k * DT), site.route("main"))
            cmds.append(cmd)
        target = cmd.offset_m if cmd.offset_m is not None else 0.0
        lat += float(np.clip(target - lat, -0.3 * v * DT, 0.3 * v * DT))
        v_new = max(0.0, v + cmd.accel_mps2 * DT)
        s += (v + v_new) / 2.0 * DT
        v = v_new
        trace.append(s)
    return np.array(trace), closest, cmds


def test_moves_sideways_past_a_driver_half_way_into_its_lane():
    """The HDV waits for the room the CAV stands in, the CAV for the HDV's nose in its corridor: a wait
    cycle (the HDV beside it on a neighbouring lane waits for it) whose only CAV has no room past the
    nose at ``deadlock_margin_m``. After ``deadlock_wait_s`` it asks for a move sideways away from the
    HDV (towards the higher lane index), creeps while it moves over, and passes, the footprints never
    closer than where it stood; without the move (``nudge_max_m=0``) it stands for good."""
    site = load_site("hyogo")
    trace, closest, cmds = _knot(site, OnboardPlanner(site, DT, AutowareParams(nudge_max_m=0.0)), 10.0)
    assert trace[-1] - trace[0] < 0.5 and all(c.offset_m is None for c in cmds)
    trace, closest, cmds = _knot(site, planner_for(site), 10.0)
    offsets = [c.offset_m for c in cmds if c.offset_m is not None]
    assert offsets and 0.0 < offsets[0] < 0.3  # away from the HDV, no further than it needs
    first = next(k for k, c in enumerate(cmds) if c.offset_m is not None) * 2 * DT
    assert first >= AutowareParams().deadlock_wait_s - 1e-9
    assert trace[-1] > 56.4 + 4.5 + 3.6  # its rear past the HDV's front
    assert closest > 0.045  # never closer than where it stood (0.05 m, corner to side)
    assert cmds[-1].offset_m is None  # past it: back to the centre of its lane


def _generated(name: str, tmp_path_factory) -> Site:
    """Generated layout ``name`` (tests/layouts/generate_layouts.py), written into a tmp folder."""
    return write_layout(name, tmp_path_factory.mktemp(name))


def _accel_with(site: Site, ego: dict, route: str, others: list[dict]) -> float:
    """The ego's commanded acceleration among ``others`` (seen by it), from a fresh planner."""
    return planner_for(site).plan("ego", users([ego, *others]), users(others), site.route(route)).accel_mps2


@pytest.fixture(scope="module")
def cross45(tmp_path_factory) -> Site:
    """The generated 45-degree crossroads: the minor road (n-s) crosses the main road (w-e) along a
    long, slanted junction; one lane each way, left-hand."""
    return _generated("cross45", tmp_path_factory)


@pytest.fixture(scope="module")
def cross60(tmp_path_factory) -> Site:
    """The generated 60-degree crossroads."""
    return _generated("cross60", tmp_path_factory)


def test_an_area_it_is_in_does_not_hide_the_merge_ahead(cross45):
    """cross45, coop-perception, seed 0, t = 4512 s: the minor road's through CAV (n_s) is 14.5 m into
    the junction at 3.5 m/s, its body in the areas where it crosses the main road's lanes, 4.8 m
    short of the merge onto s_out; the main road's right-turner (w_s, a CAV with the right of way)
    is 1.2 m short of the same merge at 1.9 m/s. Alone, the turner makes it stop before the merge.
    A car coming on the main road (w_e) threatens an area the CAV is already in, which it can only
    clear: that area became the first blocked area, the CAV went on ("inside: go on", as it did for
    a first blocked area past its point of no return) past the merge it had to stop for, and the two
    CAVs collided in it."""
    site = cross45
    planner = planner_for(site)
    ego = on_path(site, planner, "ego", "n_s", ":C_4_0", 14.5, 3.5)
    turner = on_path(site, planner, "turner", "w_s", ":C_8_0", 12.2, 1.9)
    coming = on_path(site, planner, "coming", "w_e", "w_in_1", site.net.getLane("w_in_1").getLength() - 20.0,
                     10.0, cav=False)

    free, alone, both = (_accel_with(site, ego, "n_s", others) for others in ([], [turner], [turner, coming]))
    assert alone < -1.0 < free  # it stops for the turner before the merge
    assert both <= alone + 1e-9  # and the car coming for an area it is in does not release it


def test_in_the_junction_the_cav_with_the_right_of_way_goes_first_through_the_merge(cross45):
    """The same pair standing in the junction (as after the two stopped for each other): the main
    road's right-turner has the right of way over the minor road's through car at the merge onto
    s_out. Each is in the junction, so each counted the other as committed and stopped for it; once
    both stood, both went again. The through CAV, which can still stop before the merge, is left to
    stop for the turner: the turner reaches s_out first, the footprints well apart."""
    site = cross45
    cavs = {"through": ("n_s", ":C_4_0", 14.5), "turner": ("w_s", ":C_8_0", 12.2)}
    planner = planner_for(site)
    trace, closest = drive_together(site, planner, cavs, [], 12.0)
    exits = {vid: int(np.argmax(trace[vid] > site.net.getLane(cavs[vid][1]).getLength() + 0.5)) for vid in cavs}
    assert all(trace[vid][-1] > site.net.getLane(cavs[vid][1]).getLength() + 10.0 for vid in cavs)  # both out
    assert exits["turner"] < exits["through"]
    assert closest > 1.5


def test_an_area_past_its_point_of_no_return_does_not_hide_the_merge_ahead(cross60):
    """cross60, autoware, seed 0, t = 4490.6 s: the minor road's through CAV (s_n) has just crossed its
    stop line at 8.1 m/s (it had taken a gap on a constant-speed prediction of the right-turner,
    which was pulling away from a standstill); the main road's right-turner (e_n, a CAV with the
    right of way, in the junction at 2.7 m/s) comes to their merge onto n_out, 13 m ahead of the
    through CAV, which can still stop before it. A main-road car coming from the west, which can
    still stop, blocks the crossings just ahead that the CAV can no longer stop before: those it
    goes on through, but it must still stop before the merge (it went on, and they collided)."""
    site = cross60
    planner = planner_for(site)
    ego = on_path(site, planner, "ego", "s_n", ":C_10_0", 0.9, 8.1)
    turner = on_path(site, planner, "turner", "e_n", ":C_2_0", 7.2, 2.7)
    coming = on_path(site, planner, "coming", "w_e", "w_in_1", site.net.getLane("w_in_1").getLength() - 30.0,
                     8.0, cav=False)

    free, alone, coming_only, both = (_accel_with(site, ego, "s_n", others)
                                      for others in ([], [turner], [coming], [turner, coming]))
    assert alone < -1.0 < free  # it stops for the turner before the merge
    assert coming_only == pytest.approx(free)  # past the point of no return for the car that can stop: on
    assert both <= alone + 1e-9  # and that car does not release it from the turner


def test_inside_one_conflict_area_it_still_waits_before_the_next(cross60):
    """cross60, as its coop-perception run gridlocked at t = 1720 s: the minor road's right-turner (s_e:
    across the main road's westbound lane, then almost head-on past the opposite through movement n_s
    along a long, slanted area) stands with its front 1 cm into the area it shares with the westbound
    stream, whose car (frozen, coming into the junction) it waits for; half a metre ahead begins the
    area it shares with n_s, where the opposite CAV, with the right of way, drives through. Being in the
    first area must not let it into the second: it waits at its edge till the other has passed, then
    goes. (Before, the blocked area it was in hid the later ones: it drove in, and the two stood nose to
    nose 1.8 m apart, neither with room past the other, for good, as in the run.)"""
    planner = planner_for(cross60)
    turner = planner.map.path(cross60.route("s_e").edges, ":C_11_0")
    shared = {planner.map.areas[k].lanes: s_in for k, s_in, _ in turner.areas}
    westbound, opposite = shared[(":C_1_0", ":C_11_0")], shared[(":C_4_0", ":C_11_0")]
    assert 0.0 < opposite - westbound < 1.0  # the second area begins just past the first
    main_car = vehicle(cross60, "main", ":C_1_0", 1.0, 3.0)  # westbound, just into the junction
    # the through CAV's front is past its own area with the westbound car's lane (10.18 m along n_s)
    cavs = {"turner": ("s_e", ":C_11_0", westbound + 0.01), "through": ("n_s", ":C_4_0", 10.5)}
    trace, closest = drive_together(cross60, planner, cavs, [main_car], 20.0)
    through = planner.map.path(cross60.route("n_s").edges, ":C_4_0")
    out = next(s_out for k, _, s_out in through.areas if planner.map.areas[k].lanes == (":C_4_0", ":C_11_0"))
    assert trace["through"][-1] > 30.0  # the through CAV has left the junction
    inside = trace["through"] - 4.5 < out  # while its rear is in the area they share
    assert (trace["turner"][inside] < opposite).all()  # the turner stays out of it
    assert trace["turner"][-1] > 25.0 and closest > 0.3  # then goes through behind it


def test_having_waited_it_does_not_stop_on_the_crosswalk_just_past_its_line(cross60):
    """cross60, coop-perception, seed 0, t = 177.1 s: the minor road's right-turner (s_e, cav.53) had stood
    14 s at its stop line (for cav.75, coming into the junction across its path), so its critical gap
    (7.1 s) had dropped to the follow-up (3.5 s). That CAV gone, it went on the follow-up ahead of the
    westbound stream (bike.72, cav.76, hdv.73); the very next decision, 1 cm past its line, its wait was
    forgotten, the same stream failed the critical gap again, and it stopped before the westbound
    lane's area: 5.8 m past its line, its rear 2.8 m onto the crosswalk there (0-4.1 m past the line),
    where it stood from 183 s on and a walker (ped.26) walked into it at 197.7 s. Having gone on the
    follow-up, it keeps to it through the junction: here (the stream's first car 8 s off) it crosses
    ahead of the stream."""
    site = cross60
    planner = planner_for(site)
    line = site.net.getLane("s_in_1").getLength()  # the stop line, along s_e's path from s_in_1's start
    crosswalk_out = line + 4.1
    waiting = vehicle(site, "waiting", ":C_8_0", 11.0, 0.0)  # in the junction, in the right-turner's way
    s, v, t = line - 0.01, 0.0, 0.0  # its front at its stop line, as SUMO had it
    accel = 0.0
    for k in range(round(11.0 / DT)):  # it stands at its line for the car in its way
        t = k * DT
        ego = on_path(site, planner, "ego", "s_e", "s_in_1", s, v)
        if k % 2 == 0:
            accel = planner.plan("ego", users([ego, waiting], t), users([waiting], t), site.route("s_e")).accel_mps2
        v_new = max(0.0, v + accel * DT)
        s += (v + v_new) / 2.0 * DT
        v = v_new
    assert line - 0.02 < s < line and v < 0.01
    # gone; the westbound stream's first car 8 s from the area it shares with the turn (its 7.1 s critical
    # gap is not met, the follow-up is)
    foe_pos = 195.83 - 8.0 * 13.89
    trace, speeds = [], []
    for k in range(round(7.0 / DT)):
        t += DT
        ego = on_path(site, planner, "ego", "s_e", "s_in_1", s, v)
        foe = vehicle(site, "foe", "e_in_1", foe_pos, 13.89)
        if k % 2 == 0:
            accel = planner.plan("ego", users([ego, foe], t), users([foe], t), site.route("s_e")).accel_mps2
        v_new = max(0.0, v + accel * DT)
        s += (v + v_new) / 2.0 * DT
        v = v_new
        foe_pos += 13.89 * DT
        trace.append(s)
        speeds.append(v)
    trace, speeds = np.array(trace), np.array(speeds)
    on_crosswalk = (trace > line + 1.0) & (trace - 4.5 < crosswalk_out)  # a metre on from its start
    assert on_crosswalk.any() and speeds[on_crosswalk].min() > 1.0  # not standing (or crawling) on it
    assert trace[-1] - 4.5 > line + 14.5  # through the westbound lane's area before the stream comes


def test_long_stood_it_creeps_in_but_not_ahead_of_a_foe_in_the_junction(cross60):
    """cross60, coop-perception, seed 0, re-run with the follow-up fix above, t = 157.5 s: the minor
    road's right-turner (n_w, cav.50) had stood 20 s at its stop line, so it crept in (``deadlock_s``:
    nobody was in the areas), though a main-road car turning right (e_n, hdv.70) was already in the
    junction, coming for the area they share; it hit the CAV at 162.8 s (the planner before the fix took
    the same decision there). Long stood, it creeps in past a gap it does not accept, but not ahead of
    a foe that cannot give way any more."""
    site = cross60
    line = site.net.getLane("n_in_1").getLength()
    coming = vehicle(site, "coming", "e_in_1", site.net.getLane("e_in_1").getLength() - 50.0, 10.0)  # frozen
    turner = vehicle(site, "turner", ":C_2_0", 1.2, 3.4)  # a main-road right-turner in the junction
    accels = {}
    for case, late in (("far", []), ("turner", [turner])):
        planner = planner_for(site)
        ego = on_path(site, planner, "ego", "n_w", "n_in_1", line - 0.01, 0.0)
        for k in range(round(20.5 / DT / 2)):  # it stands 20.5 s for the car that keeps coming
            t = 2 * k * DT
            others = [coming] + (late if k == round(20.5 / DT / 2) - 1 else [])
            accels[case] = planner.plan("ego", users([ego, *others], t), users(others, t),
                                        site.route("n_w")).accel_mps2
            if k < round(20.0 / DT / 2) - 1:
                assert accels[case] <= 1e-6
    assert accels["far"] > 0.3  # it creeps in: nobody in the areas, the car far off can still stop
    assert accels["turner"] <= 0.0  # not ahead of the turner in the junction
