"""Path-aware TTC, encounter types, one event per encounter and the RSU scope, on hand-built paths."""

import math

import numpy as np
import pytest

from test_metrics_passage import DT, snapshot
from v2i2v.metrics import MetricsConfig, PassageTracker
from v2i2v.metrics.geometry import pair_ttc_and_gap
from v2i2v.metrics.paths import polyline_path, straight_path
from v2i2v.metrics.projection import _sampled_ttc, braking_contact, encounter_type, path_ttc, project
from v2i2v.metrics.summary import summarize
from v2i2v.sim.cosim import CoSimulation, RunConfig
from v2i2v.world import Kind, footprints


class FixedPaths:
    """A path provider with given paths (None: straight on), as RoutePaths answers for a running net."""

    crosswalks = ()

    def __init__(self, paths):
        self.paths = paths

    def path(self, uid, is_person, lane, heading):
        return self.paths.get(uid)

    def retain(self, ids):
        pass


def left_turn(radius=10.0, approach=10.0, points=30):
    """From (0, 0) east for ``approach`` m, a quarter circle left of ``radius``, then north."""
    th = np.linspace(0.0, math.pi / 2, points)
    arc = np.column_stack([approach + radius * np.sin(th), radius - radius * np.cos(th)])
    end = arc[-1]
    return np.vstack([[0.0, 0.0], arc, end + [0.0, 100.0]])


def tracked(users_by_step, paths, **kw):
    scope = kw.pop("scope_radius_m", None)
    tr = PassageTracker(MetricsConfig(**kw), [], (0.0, 0.0), 25.0, DT, scope_radius_m=scope, paths=FixedPaths(paths))
    for uid in {u[0] for step in users_by_step for u in step if u[0].startswith("cav")}:
        tr.start(uid, 0.0)
    events = []
    for k, users in enumerate(users_by_step):
        events += tr.update(snapshot(k * DT, users))
    return {vid: tr.finish(vid, len(users_by_step) * DT) for vid in tr.open_ids}, events


def test_a_turning_car_follows_its_turn():
    # the CAV's front at (0, 0), 16 m/s, turning left; a car stands straight ahead, rear at x = 22 (translation:
    # TTC 22/16 = 1.375 s, a conflict), and one on the road it turns into, rear at y = 18
    path = polyline_path(left_turn(), lanes=("in", ":j", "north"))
    ahead = ("hdv0", 24.0, 0.0, 0.0, 0.0)
    beyond = ("hdv1", 20.0, 20.0, math.pi / 2, 0.0)
    cav = ("cav0", -2.0, 0.0, 0.0, 16.0, Kind.CAR, True, "in")
    straight_m, _ = tracked([[cav, ahead]], {})
    assert straight_m["cav0"].conflicts == 1 and straight_m["cav0"].min_ttc_s == pytest.approx(22 / 16)
    m, events = tracked([[cav, ahead]], {"cav0": path})
    assert m["cav0"].conflicts == 0 and m["cav0"].min_ttc_s == math.inf and events == []
    m, _ = tracked([[cav, beyond]], {"cav0": path})
    # the front reaches the standing car's rear 8 m past the turn's end (its whole box is then northbound)
    turn_end = path.s[len(left_turn()) - 1]  # the arc's last point (index shifted by the far start point)
    assert m["cav0"].min_ttc_s == pytest.approx((turn_end + 8.0) / 16.0, abs=1e-3)


def test_sampled_ttc_matches_the_exact_translation_case():
    # straight paths: the sampled search with bisection against the exact separating-axis sweep
    cases = [  # (x, y, heading, speed) of a and b
        ((0, 0, 0, 15), (20, 0, 0, 10)),  # following
        ((0, 0, 0, 10), (15, -12, math.pi / 2, 8)),  # crossing
        ((0, 0, 0, 10), (30, 0.5, math.pi, 10)),  # head-on, slightly offset
        ((0, 0, 0, 10), (30, 3.5, math.pi, 10)),  # passing on the next lane: never
    ]
    for a, b in cases:
        xy = np.array([a[:2], b[:2]], dtype=float)
        heading, speed = np.array([a[2], b[2]], float), np.array([a[3], b[3]], float)
        length, width = np.array([4.0, 4.0]), np.array([2.0, 2.0])
        paths = [straight_path(xy[i], heading[i]) for i in range(2)]
        proj = project(paths, length / 2, speed, length, width, xy, heading, 10.0)
        fp = footprints(xy, heading, length, width)
        vel = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
        exact = pair_ttc_and_gap(fp[[0]], vel[[0]], fp[[1]], vel[[1]], 10.0, with_gap=False)[0][0]
        assert path_ttc(proj, np.array([0]), np.array([1]), 10.0)[0] == pytest.approx(exact)
        sampled = _sampled_ttc(proj, np.array([0]), np.array([1]), 10.0, 0.1, 8)[0]
        if math.isinf(exact):
            assert math.isinf(sampled)
        else:
            assert sampled == pytest.approx(exact, abs=0.1 / 2**8 + 1e-9)


def _two(paths, xy, heading, speed=(10.0, 10.0)):
    xy, heading = np.array(xy, float), np.array(heading, float)
    length, width = np.array([4.0, 4.0]), np.array([2.0, 2.0])
    s0 = [p.front_s(0.0, 4.0, False) if p.follow else 2.0 for p in paths]
    return project(paths, np.array(s0), np.array(speed, float), length, width, xy, heading, 10.0)


def test_encounter_types():
    east = np.array([[0.0, 0.0], [100.0, 0.0]])
    # same path, one behind the other: rear-end
    p = _two([polyline_path(east, lanes=("a", ":j", "b")), polyline_path(east + [10, 0], lanes=("a", ":j", "b"))],
             [(-2, 0), (8, 0)], [0, 0])
    assert encounter_type(p, 0, 1, "vehicle", 1.0) == "rear_end"
    # different lanes now, a common lane ahead: merging
    p = _two([polyline_path(east, lanes=("a", ":j1", "c")), polyline_path(east + [0, 3], lanes=("b", ":j2", "c"))],
             [(-2, 0), (-2, 3)], [0, 0])
    assert encounter_type(p, 0, 1, "vehicle", 1.0) == "merging"
    # no lane in common, perpendicular at contact: crossing
    north = np.array([[10.0, -20.0], [10.0, 80.0]])
    p = _two([polyline_path(east, lanes=("a", ":j1", "c")), polyline_path(north, lanes=("b", ":j2", "d"))],
             [(-2, 0), (10, -22)], [0, math.pi / 2])
    assert encounter_type(p, 0, 1, "vehicle", 1.0) == "crossing"
    assert encounter_type(p, 0, 1, "pedestrian", 1.0) == "pedestrian"
    assert encounter_type(p, 0, 1, "cyclist", 1.0) == "cyclist"
    # without lanes: by geometry (behind in line: rear-end; beside: merging)
    p = _two([straight_path(np.array([0.0, 0.0]), 0.0), straight_path(np.array([8.0, 0.0]), 0.0)], [(0, 0), (8, 0)], [0, 0])
    assert encounter_type(p, 0, 1, "vehicle", 0.5) == "rear_end"
    p = _two([straight_path(np.array([0.0, 0.0]), 0.0), straight_path(np.array([3.0, 1.5]), 0.0)], [(0, 0), (3, 1.5)], [0, 0])
    assert encounter_type(p, 0, 1, "vehicle", 0.0) == "merging"


def test_a_cav_cav_conflict_is_one_event():
    # cav0 15 m/s closes on cav1 10 m/s, gap 6 m: TTC 1.2 s, for both passages
    steps = [[("cav0", 0.0 + 15 * DT * k, 0, 0, 15), ("cav1", 10.0 + 10 * DT * k, 0, 0, 10)] for k in range(5)]
    m, events = tracked(steps, {})
    assert [e.kind for e in events] == ["conflict"]
    assert (events[0].vehicle_id, events[0].other_id, events[0].conflict_type) == ("cav0", "cav1", "rear_end")
    assert m["cav0"].conflicts == m["cav1"].conflicts == 1
    assert (m["cav0"].conflicts_rear_end, m["cav1"].conflicts_rear_end) == (1, 0)
    import pandas as pd

    summary = summarize(pd.DataFrame([{**vars(x), "travel_time_s": 1.0} for x in m.values()]))
    assert summary["conflict_rate"] == pytest.approx(0.5)  # one event over two passages
    assert summary["conflicts_by_type"]["rear_end"] == 1


def test_scope_and_trip_counts():
    # the same following conflict 100 m from the RSU: outside a 65 m scope, inside the whole trip
    steps = [[("cav0", 100.0, 0, 0, 15), ("hdv0", 110.0, 0, 0, 10)]]
    m, events = tracked(steps, {}, scope_radius_m=65.0)
    assert (m["cav0"].conflicts, m["cav0"].conflicts_trip, m["cav0"].conflicts_rear_end) == (0, 1, 0)
    assert len(events) == 1 and events[0].in_scope is False
    assert m["cav0"].min_ttc_s == math.inf and math.isnan(m["cav0"].drac_max)
    m, events = tracked(steps, {}, scope_radius_m=150.0)
    assert (m["cav0"].conflicts, m["cav0"].conflicts_trip, m["cav0"].conflicts_rear_end) == (1, 1, 1)
    assert m["cav0"].min_ttc_s == pytest.approx(1.2) and events[0].in_scope is True


def test_an_encounter_ends_when_the_pair_leaves_range():
    close, far = ("hdv0", 10.0, 0, 0, 10), ("hdv0", 80.0, 0, 0, 10)
    calm = ("hdv0", 30.0, 0, 0, 15)  # in range, pulling away: TTC inf
    cav = ("cav0", 0.0, 0, 0, 15)
    # below the threshold, above it (still in range), below again: one encounter, one event
    _, events = tracked([[cav, close], [cav, calm], [cav, close]], {})
    assert len(events) == 1
    # below, out of range, below again: two encounters
    m, events = tracked([[cav, close], [cav, far], [cav, close]], {})
    assert len(events) == 2 and m["cav0"].conflicts == 2


def test_braking_contact_follows_the_deceleration_under_way():
    # a follower 10 m/s, 12.5 m of footprint gap behind a standing car: it meets it at constant speed (TTC 1.25 s);
    # braking at 5 m/s^2 it stops in 10 m, short of it; at 3 m/s^2 it needs 16.7 m and still meets it
    xy, heading = np.array([[0.0, 0.0], [16.5, 0.0]]), np.zeros(2)
    length, width = np.array([4.0, 4.0]), np.array([2.0, 2.0])
    paths = [straight_path(xy[i], 0.0) for i in range(2)]
    for decel, meets in ((0.0, True), (-5.0, False), (-3.0, True)):
        proj = project(paths, length / 2, np.array([10.0, 0.0]), length, width, xy, heading, 10.0,
                       accel=np.array([decel, 0.0]))
        assert path_ttc(proj, np.array([0]), np.array([1]), 10.0)[0] == pytest.approx(1.25)  # constant speed
        assert braking_contact(proj, np.array([0]), np.array([1]), 10.0)[0] == meets


def test_a_crossing_pair_braking_short_of_contact_is_no_conflict():
    # cav0 eastbound 10 m/s; hdv0 northbound 8 m/s crossing its way: a crossing conflict at constant speed;
    # with cav0 braking hard enough to stop before hdv0's way, not a conflict (braking_gate), unless the gate is off
    import dataclasses

    users = [("cav0", 0.0, 0.0, 0.0, 10.0), ("hdv0", 14.0, -11.0, math.pi / 2, 8.0)]

    def run(decel, **kw):
        tr = PassageTracker(MetricsConfig(**kw), [], (0.0, 0.0), 25.0, DT, paths=FixedPaths({}))
        tr.start("cav0", 0.0)
        snap = dataclasses.replace(snapshot(0.0, users), accel=np.array([decel, 0.0]))
        return tr.update(snap)

    assert [e.conflict_type for e in run(0.0)] == ["crossing"]
    assert run(-9.0) == []  # stops in 5.6 m, its front 8 m short of hdv0's way
    assert [e.conflict_type for e in run(-9.0, braking_gate=False)] == ["crossing"]


# -- vehicle paths from the net (RoutePaths) against SUMO's own placement ---------------------
# A path runs back over the lanes a vehicle came by, so a car whose front has just left a turn has its
# rear on the turn, where SUMO places it; a path that went straight back along the new lane put such a
# car's footprint up to 0.9 m and 24 degrees off SUMO's (tokushima), and its TTC with a car passing close
# to its real rear was 0 (four false crossing conflicts in 200 tokushima passages under autoware, none
# in SUMO's SSM device).

JUST_PAST_M = 3.0  # a car's front this far into a lane after a junction has its rear on the junction [m]


def test_footprint_now_is_sumos_for_cars_just_past_a_junction():
    """tokushima, 120 s: every car whose front is in the first 3 m after the junction (no sideways
    offset, moving) is projected where SUMO places it: centre within 0.15 m, heading within 1 degree."""
    cosim = CoSimulation(RunConfig(site="tokushima", controller="rule", passages=10**6, seed=0))
    cosim.start()
    centre_err, heading_err = [], []
    try:
        for _ in range(2400):
            cosim.step()
            users = cosim.users
            rows = [r for r in np.flatnonzero((users.kind == Kind.CAR) & (users.lane_pos < JUST_PAST_M)
                                              & (users.speed > 0.5)).tolist()
                    if users.lane[r] and not users.lane[r].startswith(":") and cosim.sim.route_index(users.ids[r]) > 0]
            if not rows:
                continue
            rows = np.array(rows)
            proj, _ = cosim.tracker._projection(users, rows)
            keep = np.abs(proj.offset) < 0.05  # a sideways offset is placed apart (see v2i2v.metrics.projection)
            centre_err += np.hypot(*(proj.centre0 - users.xy[rows]).T)[keep].tolist()
            dh = np.degrees(proj.heading0 - users.heading[rows])
            heading_err += np.abs((dh + 180.0) % 360.0 - 180.0)[keep].tolist()
    finally:
        cosim.close()
    assert len(centre_err) > 100, "cars should leave the junction in 120 s"
    assert max(centre_err) < 0.15 and max(heading_err) < 1.0, (max(centre_err), max(heading_err))
