"""PassageTracker on hand-built road-user snapshots with known answers."""

import math

import numpy as np
import pytest
from shapely.geometry import box

from v2i2v.config import ConfigError, from_dict
from v2i2v.metrics import MetricsConfig, PassageTracker, cumulative_conflict_rate
from v2i2v.sim.simulation import Collision
from v2i2v.world import Kind, RoadUsers

DT = 0.05


def snapshot(t, users):
    """RoadUsers from (id, x, y, heading, speed[, kind, is_cav, lane, length, width]) tuples."""
    rows = []
    for u in users:
        uid, x, y, h, v, *rest = u
        kind, cav, lane, length, width = (rest + [Kind.CAR, uid.startswith("cav"), "", 4.0, 2.0][len(rest):])
        rows.append((uid, x, y, h, v, kind, cav, lane, length, width))
    if not rows:
        return RoadUsers.empty(t)
    ids, x, y, h, v, kind, cav, lane, length, width = zip(*rows)
    n = len(ids)
    return RoadUsers(
        time_s=t, ids=tuple(ids), kind=np.array(kind, dtype=int), is_cav=np.array(cav, dtype=bool),
        xy=np.column_stack([x, y]).astype(float), heading=np.array(h, dtype=float),
        speed=np.array(v, dtype=float), accel=np.zeros(n), length=np.array(length, dtype=float),
        width=np.array(width, dtype=float), lane=tuple(lane), lane_pos=np.zeros(n),
    )


def tracker(areas=(), zone=(0.0, 0.0), radius=25.0, **cfg):
    return PassageTracker(MetricsConfig(**cfg), list(areas), zone, radius, DT)


def test_following_pair_ttc_drac_and_single_conflict():
    # follower 15 m/s, leader 10 m/s; centre gap d -> footprint gap d - 4, TTC (d - 4) / 5
    tr = tracker()
    tr.start("cav0", 0.0)
    events = []
    for k in range(40):
        t = k * DT
        d = 20.0 - 5.0 * t
        events += tr.update(snapshot(t, [("cav0", 0.0, 0.0, 0.0, 15.0), ("hdv0", d, 0.0, 0.0, 10.0)]))
    m = tr.finish("cav0", 40 * DT)
    gaps = 16.0 - 5.0 * DT * np.arange(40)
    assert m.min_ttc_s == pytest.approx(gaps[-1] / 5.0)
    assert m.drac_max == pytest.approx(25.0 / (2 * gaps[-1]))
    assert m.drac_mean == pytest.approx(np.mean(25.0 / (2 * gaps)))
    # TTC < 1.5 s from gap < 7.5 m on, but it is one conflict, reported once
    assert m.conflicts == 1
    assert [e.kind for e in events] == ["conflict"]
    assert events[0].other_id == "hdv0" and events[0].ttc_s < 1.5
    assert m.collisions == 0 and m.ended_by == "arrived"
    assert m.travel_time_s == pytest.approx(2.0)


def test_drac_is_the_max_over_closing_foes_then_averaged_over_steps():
    tr = tracker()
    tr.start("cav0", 0.0)
    # step 1: two closing foes (gaps 16 and 6, closing 5 and 2) and one pulling away; step 2: none closing
    tr.update(snapshot(0.0, [("cav0", 0, 0, 0, 15), ("a", 20, 0, 0, 10), ("b", -10, 0, 0, 17), ("c", 30, 0, 0, 20)]))
    tr.update(snapshot(DT, [("cav0", 0, 0, 0, 15), ("c", 30, 0, 0, 20)]))
    # step 3: a single closing foe, gap 16, closing 5
    tr.update(snapshot(2 * DT, [("cav0", 0, 0, 0, 15), ("a", 20, 0, 0, 10)]))
    m = tr.finish("cav0", 3 * DT)
    step1 = max(25 / 32, 4 / 12)
    assert m.drac_max == pytest.approx(step1)
    assert m.drac_mean == pytest.approx((step1 + 25 / 32) / 2)


def test_drac_ignores_pairs_not_on_a_collision_course():
    # an oncoming car on the next lane closes in on the CAV but never overlaps it
    users = [("cav0", 0, 0, 0, 10), ("hdv0", 30, 3.5, math.pi, 10)]
    tr = tracker()
    tr.start("cav0", 0.0)
    tr.update(snapshot(0.0, users))
    assert math.isnan(tr.finish("cav0", DT).drac_max)
    tr = tracker(drac_collision_course=False)
    tr.start("cav0", 0.0)
    tr.update(snapshot(0.0, users))
    assert tr.finish("cav0", DT).drac_max > 0


def test_range_limits_the_foes():
    tr = tracker(range_m=50.0)
    tr.start("cav0", 0.0)
    tr.update(snapshot(0.0, [("cav0", 0, 0, 0, 30), ("hdv0", 60, 0, 0, 0)]))  # TTC 56/30 s but 60 m away
    m = tr.finish("cav0", DT)
    assert m.min_ttc_s == math.inf and math.isnan(m.drac_max)


def test_zone_and_stop_time():
    tr = tracker(zone=(100.0, 0.0), radius=25.0)
    tr.start("cav0", 0.0)
    xs = [60, 70, 80, 90, 100, 110, 120, 130]  # centre within 25 m of x=100 at 80..120: 5 steps
    speeds = [10, 10, 0.05, 0.0, 0.2, 10, 0.0, 10]  # 3 steps below 0.1 m/s
    for k, (x, v) in enumerate(zip(xs, speeds)):
        tr.update(snapshot(k * DT, [("cav0", x, 0, 0, v)]))
    m = tr.finish("cav0", 8 * DT)
    assert m.zone_time_s == pytest.approx(5 * DT)
    assert m.stop_time_s == pytest.approx(3 * DT)


def test_ped_stop_distance_first_stop_for_a_pedestrian():
    ped = Kind.PEDESTRIAN
    tr = tracker()
    tr.start("cav0", 0.0)
    # moving, then a stop with nobody ahead (a pedestrian beside and one behind): not a stop for a pedestrian
    tr.update(snapshot(0.0, [("cav0", 0, 0, 0, 5)]))
    tr.update(snapshot(DT, [("cav0", 0, 0, 0, 0), ("p0", 0, 6, 0, 1, ped, False, "", 0.5, 0.5),
                            ("p1", -10, 0, 0, 1, ped, False, "", 0.5, 0.5)]))
    # moves again, then stops with a pedestrian 7 m past the front bumper (x = 2), 1 m off the centre line
    tr.update(snapshot(2 * DT, [("cav0", 0, 0, 0, 2)]))
    tr.update(snapshot(3 * DT, [("cav0", 0, 0, 0, 0.0), ("p0", 9.0, 1.0, 0, 0, ped, False, "", 0.5, 0.5),
                                ("p1", 25.0, -2.0, 0, 0, ped, False, "", 0.5, 0.5)]))
    # a later, closer stop does not overwrite the first one
    tr.update(snapshot(4 * DT, [("cav0", 0, 0, 0, 2)]))
    tr.update(snapshot(5 * DT, [("cav0", 0, 0, 0, 0.0), ("p0", 3.0, 0.0, 0, 0, ped, False, "", 0.5, 0.5)]))
    m = tr.finish("cav0", 6 * DT)
    # pedestrian footprint x in [8.75, 9.25], y in [0.75, 1.25]; bumper x = 2, y in [-1, 1]
    assert m.ped_stop_distance_m == pytest.approx(6.75)


def test_pet_crossing_and_same_lane_follower():
    # a square conflict area x, y in [-1, 1]; the CAV eastbound leaves it, a northbound car enters later
    area = box(-1, -1, 1, 1)
    tr = tracker(areas=[area])
    tr.start("cav0", 0.0)
    v_cav, v_b, v_f = 10.0, 8.0, 10.0
    for k in range(80):
        t = k * DT
        x_cav = -10.0 + v_cav * t  # 4 m long: leaves when its rear passes x = 1, at t = 1.3 s
        y_b = -20.0 + v_b * t  # enters when its front reaches y = -1, at t = 17/8 = 2.125 s
        x_f = -20.0 + v_f * t  # same lane behind the CAV: enters at 1.7 s, 0.4 s after it left, but follows it
        tr.update(snapshot(t, [("cav0", x_cav, 0, 0, v_cav, Kind.CAR, True, "WE"),
                               ("hdv0", 0, y_b, math.pi / 2, v_b, Kind.CAR, False, "SN"),
                               ("hdv1", x_f, 0, 0, v_f, Kind.CAR, False, "WE")]))
    m = tr.finish("cav0", 80 * DT)
    assert m.min_pet_s == pytest.approx(2.125 - 1.3, abs=1e-9)


def test_pet_window():
    area = box(-1, -1, 1, 1)
    tr = tracker(areas=[area], pet_window_s=0.5)
    tr.start("cav0", 0.0)
    for k in range(80):
        t = k * DT
        tr.update(snapshot(t, [("cav0", -10.0 + 10.0 * t, 0, 0, 10.0, Kind.CAR, True, "WE"),
                               ("hdv0", 0, -20.0 + 8.0 * t, math.pi / 2, 8.0, Kind.CAR, False, "SN")]))
    assert math.isnan(tr.finish("cav0", 4.0).min_pet_s)


def test_collision_counts_once_and_as_conflict():
    tr = tracker()
    tr.start("cav0", 0.0)
    tr.start("cav1", 0.0)
    users = snapshot(1.0, [("cav0", 0, 0, 0, 10), ("cav1", 30, 30, 0, 10)])
    c = Collision(time_s=1.0, collider="hdv0", victim="cav0", kind="junction", lane=":C_0_0", lane_pos_m=2.0)
    events = tr.update(users, [c])
    events += tr.update(snapshot(1.05, [("cav1", 30, 30, 0, 10)]), [c])  # reported again: still one
    assert sorted(e.kind for e in events) == ["collision", "conflict"]
    assert all(e.vehicle_id == "cav0" and e.other_id == "hdv0" for e in events)
    m0 = tr.finish("cav0", 1.05)
    assert (m0.collisions, m0.conflicts, m0.min_ttc_s, m0.ended_by) == (1, 1, 0.0, "collision")
    m1 = tr.finish("cav1", 1.05, ended_by="arrived")
    assert (m1.collisions, m1.conflicts, m1.ended_by) == (0, 0, "arrived")


def test_fallbacks_and_api_errors():
    tr = tracker()
    tr.start("cav0", 2.0)
    tr.add_fallback("cav0")
    tr.add_fallback("cav0")
    with pytest.raises(ValueError):
        tr.start("cav0", 3.0)
    with pytest.raises(ValueError):
        tr.finish("cav0", 3.0, ended_by="teleported")
    m = tr.finish("cav0", 5.0)
    assert m.fallbacks == 2 and m.travel_time_s == pytest.approx(3.0)
    assert math.isnan(m.min_pet_s) and math.isnan(m.drac_mean) and m.min_ttc_s == math.inf
    assert math.isnan(m.ped_stop_distance_m)
    with pytest.raises(KeyError):
        tr.finish("cav0", 6.0)
    tr.start("cav1", 6.0)
    assert tr.finish("cav1", 7.0, ended_by="timeout").ended_by == "timeout"
    assert tr.open_ids == ()
    assert m.namespaced()["safety/fallbacks"] == 2
    assert m.namespaced()["traffic/travel_time_s"] == pytest.approx(3.0)


def test_cumulative_conflict_rate():
    np.testing.assert_allclose(cumulative_conflict_rate([0, 2, 1, 0]), [0.0, 1.0, 1.0, 0.75])
    assert cumulative_conflict_rate([]).shape == (0,)


def test_config_from_yaml_data():
    assert from_dict(MetricsConfig, {"ttc_conflict_s": 2.0}).ttc_conflict_s == 2.0
    with pytest.raises(ConfigError):
        from_dict(MetricsConfig, {"ttc_conflict": 2.0})
    with pytest.raises(ValueError):
        MetricsConfig(range_m=0)



