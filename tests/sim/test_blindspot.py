"""Blind spots in real libsumo runs of the campus: what CAV#1's own LiDAR, the RSU and the
HDV drivers see, cross-checked against the building geometry, and how much earlier
cooperative perception shows CAV#1 the pedestrian of the ``crossing`` scenario."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from v2i2v.perception import IGNORE_IDS_PARAM, SIGHT_TOLERANCE_M, hidden_foes, mount_pose, sight_points
from v2i2v.sim.cosim import CoSimulation, RunConfig
from v2i2v.sim.demand import CAV_TYPE
from v2i2v.twin.local import PerceptionConfig

SCENARIO_STEPS = 460  # 23 s: the pedestrian has crossed CAV#1's lane by then


def first(ids, prefix: str) -> str | None:
    return next((i for i in ids if i.startswith(prefix)), None)


def sees(buildings: list[Polygon], sensor_xy, users, row: int, range_m: float) -> bool:
    """Geometry alone: a sight line from the sensor to one of the road user's sight points that
    cuts no building (each shrunk by the sight tolerance), with its footprint in range."""
    shrunk = [b.buffer(-SIGHT_TOLERANCE_M, join_style="mitre") for b in buildings]
    pts = sight_points(users.subset([row]))[0]
    footprint = Polygon(pts[1:5])
    if footprint.distance(shapely.Point(sensor_xy)) > range_m:
        return False
    return any(not any(LineString([sensor_xy, tuple(p)]).intersects(b) for b in shrunk) for p in pts)


@pytest.fixture(scope="module")
def crossing_runs():
    """The crossing scenario under both onboard baselines: per controller, the twin's first-seen
    times, when CAV#1's view first held the pedestrian, and visibility cross-checks."""
    out = {}
    for controller in ("autoware", "coop-perception"):
        cosim = CoSimulation(RunConfig(site="campus", controller=controller, scenario="crossing", passages=2,
                                       seed=0))
        cosim.start(target=2)
        twin, site = cosim.twin, cosim.site
        buildings = [Polygon(b.polygon) for b in site.config.buildings]
        rsu_xy = tuple(site.config.rsu.position)
        in_view_at = None
        checks = []  # (sensor, target, perception says seen, geometry says seen)
        try:
            for _ in range(SCENARIO_STEPS):
                users = cosim.users
                cav1, cav2, ped = (first(users.ids, p) for p in ("cav1.r1", "cav2.r1", "ped1.r1"))
                if cav1 and cav2:
                    rows = users.index()
                    views = twin.perception.sense(users, cav_ids=[cav1])
                    cav_xy = tuple(mount_pose(users, [rows[cav1]], twin.config.onboard)[0][0])
                    for target in (cav2, ped):
                        if target is None:
                            continue
                        j = rows[target]
                        checks.append(("cav1", target, bool(views.cav[0][j]),
                                       sees(buildings, cav_xy, users, j, twin.config.onboard.range_m)))
                        checks.append(("rsu", target, bool(views.rsu[j]),
                                       sees(buildings, rsu_xy, users, j, twin.rsu_cfg.range_m)))
                cosim.step()
                if cav1 and ped and in_view_at is None:
                    view = twin.onboard_view(cav1, with_rsu=cosim.onboard.rsu_fused)
                    if ped in view.ids:
                        in_view_at = cosim.users.time_s
        finally:
            cosim.close()
        out[controller] = dict(rsu=dict(twin.rsu_first_seen), onboard=dict(twin.onboard_first_seen),
                               in_view_at=in_view_at, checks=checks)
    return out


def test_the_rsu_sees_the_pedestrian_before_cav1s_own_lidar_does(crossing_runs):
    run = crossing_runs["autoware"]
    rsu, onboard = run["rsu"]["ped1.r1"], run["onboard"][("cav1.r1", "ped1.r1")]
    assert rsu < onboard - 5.0  # the north-east building hides the pedestrian from CAV#1 for seconds


def test_cav1_sees_the_pedestrian_only_once_past_the_building_corner(crossing_runs):
    run = crossing_runs["autoware"]
    ped_checks = [(seen, geom) for sensor, target, seen, geom in run["checks"]
                  if sensor == "cav1" and target == "ped1.r1"]
    seen = [s for s, _ in ped_checks]
    assert not seen[0] and seen[-1]  # hidden at first, seen in the end
    assert all(s == g for s, g in ped_checks)  # and exactly when the geometry says so


def test_cooperative_perception_shows_cav1_the_pedestrian_earlier(crossing_runs):
    own = crossing_runs["autoware"]["in_view_at"]
    coop = crossing_runs["coop-perception"]["in_view_at"]
    assert own is not None and coop is not None
    assert coop < own - 5.0


def test_a_vehicle_behind_a_building_is_not_detected_and_one_in_the_open_is(crossing_runs):
    checks = crossing_runs["autoware"]["checks"]
    on_cav2 = [(sensor, seen, geom) for sensor, target, seen, geom in checks if target == "cav2.r1"]
    assert all(seen == geom for _, seen, geom in on_cav2)  # Perception agrees with the geometry at every tick
    assert any(s == "cav1" and not seen for s, seen, _ in on_cav2)  # CAV#2 behind the north-west building
    assert any(s == "cav1" and seen for s, seen, _ in on_cav2)  # and in the open
    assert all(seen for s, seen, _ in on_cav2 if s == "rsu")  # the RSU on its corner sees the whole west arm


def test_hdv_ignore_list_holds_exactly_the_hidden_foes():
    cosim = CoSimulation(RunConfig(site="campus", controller="autoware", passages=10**6, seed=1,
                                   perception=PerceptionConfig(interval_s=0.05)))  # a perception tick every step
    cosim.start()
    api = cosim.sim.api
    compared = nonempty = 0
    try:
        for _ in range(300):
            cosim.step()
            users = cosim.users  # sensed at the end of the step: its ignore lists hold for the next one
            rows = users.index()
            hdvs = [v for v, t in cosim.demand.alive.items() if t != CAV_TYPE and v in rows]
            cavs = [users.ids[i] for i in np.flatnonzero(users.is_cav)]
            if not hdvs:
                continue
            views = cosim.twin.perception.sense(users, cav_ids=cavs, hdv_ids=hdvs)
            expected = hidden_foes([rows[h] for h in hdvs], users, views.hdv)
            alive = set(api.vehicle.getIDList())
            for h in hdvs:
                if h not in alive:
                    continue
                got = sorted(api.vehicle.getParameter(h, IGNORE_IDS_PARAM).split())
                assert got == expected[h], (users.time_s, h)
                compared += 1
                nonempty += bool(got)
    finally:
        cosim.close()
    assert compared > 100 and nonempty > 10


@pytest.fixture(scope="module")
def crossing_passages():
    """The passage rows of one whole crossing repetition under each onboard baseline."""
    return {c: CoSimulation(RunConfig(site="campus", controller=c, scenario="crossing", passages=2,
                                      seed=0)).run().passages
            for c in ("autoware", "coop-perception")}


def test_cav1_stops_for_the_hidden_pedestrian_and_waits_less_when_the_rsu_shares_it(crossing_passages):
    own, coop = (next(r for r in crossing_passages[c] if r["vehicle_id"].startswith("cav1"))
                 for c in ("autoware", "coop-perception"))
    assert own["collisions"] == 0 and coop["collisions"] == 0
    assert own["stop_time_s"] > 0.0  # on its own view CAV#1 learns of ped1 too late to roll on
    assert 0.0 < own["ped_stop_distance_m"] < 10.0  # and the stop is for ped1, just before it
    assert coop["stop_time_s"] < own["stop_time_s"]  # told early, it slows down in time instead
    assert coop["zone_time_s"] < own["zone_time_s"]


def test_passage_rows_carry_first_seen_times_of_the_critical_foe(crossing_passages):
    rows = crossing_passages["coop-perception"]
    assert len(rows) == 2
    for row in rows:
        rsu, own = row["first_seen_rsu_s"], row["first_seen_onboard_s"]
        assert isinstance(rsu, float) and isinstance(own, float)
        if math.isfinite(row["min_ttc_s"]):  # a foe on a collision course: the twin saw it
            assert math.isfinite(rsu) and row["depart_s"] - 5.0 <= rsu <= row["arrive_s"]
