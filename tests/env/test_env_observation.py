"""Each feature of the centralized observation on hand-built views of tokushima with known values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from env_scenes import LANE_Y, STOP_LINE_X, U, on_w_in, pedestrian, view_of

from v2i2v.env.observation import (
    CAV_ONLY,
    COLUMN,
    FEATURES,
    N_FEATURES,
    ObservationConfig,
    feature_table,
    leader_ttc,
    observe,
    paper_ttc,
)
from v2i2v.env.paths import SiteGeometry
from v2i2v.sites.site import load_site
from v2i2v.world import Kind

LANE_LEN = 193.75  # w_in_1 [m]
ROUTE_LEN = 400.0  # w_in_1 + :T_4_0 + e_out_1 [m]


@pytest.fixture(scope="module")
def site():
    return load_site("tokushima")


@pytest.fixture(scope="module")
def geometry(site):
    return SiteGeometry(site)


def raw_of(obs, vid):
    return obs.raw[obs.row(vid)]


def scene(site, geometry, users, controlled=("cav.a",), config=ObservationConfig(), with_lanes=True, route="w_e"):
    view = view_of(users, with_lanes=with_lanes)
    routes = {v: site.route(route) for v in controlled}
    return observe(view, controlled, routes, geometry, config)


def approaching(extra=()):
    """cav.a: front 12 m before the crosswalk at 8 m/s; a leader 10 m ahead at 6 m/s (closing at 2 m/s);
    a pedestrian standing on the north sidewalk; an HDV 24.5 m behind; one far away."""
    ego = on_w_in("cav.a", LANE_LEN - 12.0, 8.0)
    leader = on_w_in("hdv.lead", LANE_LEN - 12.0 + 10.0 + 4.5, 6.0, cav=False)
    ped = pedestrian("ped.1", ego.x + 8.5, LANE_Y + 2.5)
    behind = on_w_in("hdv.behind", LANE_LEN - 12.0 - 24.5, 8.0, cav=False)
    far = on_w_in("hdv.far", 20.0, 10.0, cav=False)
    return [far, behind, ped, leader, ego, *extra]


def test_feature_table_is_complete():
    names = [f.name for f in FEATURES]
    assert len(names) == len(set(names)) == N_FEATURES
    assert all(f.scale > 0 and f.unit for f in FEATURES)
    table = feature_table()
    assert all(f"`{n}`" in table for n in names)


def test_ego_kinematics(site, geometry):
    obs = scene(site, geometry, approaching())
    r = raw_of(obs, "cav.a")
    assert r[COLUMN["is_controlled_cav"]] == 1.0
    assert r[COLUMN["speed"]] == pytest.approx(8.0)
    ego_x = -200.0 + LANE_LEN - 12.0 - 2.25
    assert r[COLUMN["x"]] == pytest.approx(ego_x - 0.0)  # RSU frame: the mast at (0, 6.5)
    assert r[COLUMN["y"]] == pytest.approx(LANE_Y - 6.5)
    assert r[COLUMN["cos_heading"]] == pytest.approx(1.0) and r[COLUMN["sin_heading"]] == pytest.approx(0.0)
    assert r[COLUMN["dist_conflict"]] == pytest.approx(12.0, abs=1e-6)
    assert r[COLUMN["in_intersection"]] == 0.0
    # the pedestrian (8.5 m ahead, 2.5 m left, standing) has the smallest d/|dv|
    d = math.hypot(8.5, 2.5)
    assert r[COLUMN["critical_ttc"]] == pytest.approx(d / 8.0)
    assert r[COLUMN["critical_dx"]] == pytest.approx(8.5) and r[COLUMN["critical_dy"]] == pytest.approx(2.5)
    tok = obs.tokens[obs.row("cav.a")]
    assert tok[COLUMN["dist_conflict"]] == pytest.approx(12.0 / 50.0)
    assert tok[COLUMN["speed"]] == pytest.approx(8.0 / 20.0)


def test_interactions(site, geometry):
    obs = scene(site, geometry, approaching())
    r = raw_of(obs, "cav.a")
    assert r[COLUMN["ttc_leader"]] == pytest.approx(5.0)  # 10 m gap closing at 2 m/s
    assert r[COLUMN["n_neighbours"]] == 2  # the leader (14.5 m) and the pedestrian; not the HDV 24.5 m behind
    # nearest by footprint gap: the pedestrian, corner to corner 6.0 m ahead and 1.35 m aside
    assert r[COLUMN["min_gap"]] == pytest.approx(math.hypot(6.0, 2.5 - 0.9 - 0.25))
    assert r[COLUMN["rel_speed_nearest"]] == pytest.approx(-8.0)
    assert r[COLUMN["speed_limit"]] == pytest.approx(13.89)


def test_nobody_near_saturates(site, geometry):
    obs = scene(site, geometry, [on_w_in("cav.a", 100.0, 10.0)], config=ObservationConfig(range_m=500.0))
    r, tok = raw_of(obs, "cav.a"), obs.tokens[0]
    for name in ("ttc_leader", "min_gap", "critical_ttc"):
        assert math.isinf(r[COLUMN[name]]) and tok[COLUMN[name]] == 1.0
    assert r[COLUMN["n_neighbours"]] == 0 and r[COLUMN["rel_speed_nearest"]] == 0.0


def test_road_and_navigation(site, geometry):
    obs = scene(site, geometry, approaching())
    r = raw_of(obs, "cav.a")
    assert r[COLUMN["heading_error"]] == pytest.approx(0.0, abs=1e-9)  # straight lane, on its centre line
    assert r[COLUMN["lateral_offset"]] == pytest.approx(0.0, abs=1e-9)
    assert r[COLUMN["curvature"]] == pytest.approx(0.0, abs=1e-9)
    assert r[COLUMN["dist_to_destination"]] == pytest.approx(ROUTE_LEN - (LANE_LEN - 12.0))
    assert r[COLUMN["right_of_way"]] == 1.0  # the main road yields to no vehicle
    assert r[COLUMN["stop_margin"]] == pytest.approx(12.0 - 8.0**2 / (2 * site.config.cav.decel_mps2))


def test_heading_error_and_offset_off_centre(site, geometry):
    ego = on_w_in("cav.a", 150.0, 8.0)
    ego = U(ego.id, ego.x, LANE_Y + 0.5, 0.1, 8.0, Kind.CAR, True, lane="w_in_1", lane_pos=150.0)
    r = raw_of(scene(site, geometry, [ego]), "cav.a")
    assert r[COLUMN["lateral_offset"]] == pytest.approx(0.5)
    # waypoint 5 m ahead on the centre line: bearing atan2(-0.5, 5)
    assert r[COLUMN["heading_error"]] == pytest.approx(math.atan2(-0.5, 5.0) - 0.1)


def test_minor_road_has_no_right_of_way(site, geometry):
    # s_in_1: x = -1.38, from y = -150 northbound to the stop line at y = -7
    ego = U("cav.a", -1.38, -7.0 - 20.0 - 2.25, math.pi / 2, 5.0, Kind.CAR, True, lane="s_in_1", lane_pos=123.0)
    r = raw_of(scene(site, geometry, [ego], route="s_w"), "cav.a")
    assert r[COLUMN["right_of_way"]] == 0.0
    assert r[COLUMN["dist_conflict"]] == pytest.approx(20.0, abs=1e-6)
    assert r[COLUMN["speed_limit"]] == pytest.approx(8.33)
    assert r[COLUMN["heading_error"]] == pytest.approx(0.0, abs=1e-9)


def test_in_intersection_and_turn_curvature(site, geometry):
    # w_s turns right (across the oncoming lane) on :T_5_0; 1 m in, the front is inside a conflict area
    lane = site.net.getLane(":T_5_0")
    x, y = lane.getShape()[0]
    ego = U("cav.a", x - 1.0, y, 0.0, 4.0, Kind.CAR, True, lane=":T_5_0", lane_pos=1.25)
    r = raw_of(scene(site, geometry, [ego], route="w_s"), "cav.a")
    assert r[COLUMN["in_intersection"]] == 1.0
    assert r[COLUMN["dist_conflict"]] == 0.0
    assert r[COLUMN["curvature"]] < -0.05  # a right turn is clockwise
    assert r[COLUMN["stop_margin"]] == pytest.approx(-(4.0**2) / (2 * site.config.cav.decel_mps2))


def test_view_without_lanes_is_map_matched(site, geometry):
    users = approaching()
    with_lanes = raw_of(scene(site, geometry, users), "cav.a")
    matched = raw_of(scene(site, geometry, users, with_lanes=False), "cav.a")
    np.testing.assert_allclose(matched, with_lanes, atol=1e-6)


def test_order_mask_and_padding(site, geometry):
    extra = [on_w_in("cav.b", 150.0, 8.0), on_w_in("cav.c", 175.0, 8.0, cav=True)]
    config = ObservationConfig(max_entities=8)
    obs = scene(site, geometry, approaching(extra), controlled=("cav.c", "cav.a"), config=config)
    # controlled by id; then the others by distance to the RSU (0, 6.5); hdv.far is beyond the 65 m range
    assert obs.ids[:2] == ("cav.a", "cav.c") and obs.n_controlled == 2
    rest = obs.ids[2:]
    assert set(rest) == {"hdv.lead", "ped.1", "hdv.behind", "cav.b"}
    assert rest[0] == "hdv.lead" and rest[-1] == "cav.b"
    assert obs.mask.tolist() == [True] * 6 + [False] * 2
    assert obs.tokens.shape == (8, N_FEATURES) and obs.tokens.dtype == np.float32
    assert not obs.tokens[6:].any()
    assert np.all(np.abs(obs.tokens) <= 1.0)
    # class one-hot
    row = obs.row
    assert obs.tokens[row("cav.b"), COLUMN["is_cav"]] == 1.0
    assert obs.tokens[row("ped.1"), COLUMN["is_pedestrian"]] == 1.0
    assert obs.tokens[row("hdv.lead"), COLUMN["is_hdv"]] == 1.0
    assert np.all(obs.tokens[:6, :5].sum(axis=1) == 1.0)
    # what the RSU knows of the others; their CAV-only slots are zero
    for vid in rest:
        assert not obs.tokens[row(vid), CAV_ONLY].any()
    ped = obs.raw[row("ped.1")]
    assert ped[COLUMN["length"]] == 0.5 and ped[COLUMN["speed"]] == 0.0
    # same input in another order: same observation
    shuffled = scene(site, geometry, approaching(extra)[::-1], controlled=("cav.a", "cav.c"), config=config)
    assert shuffled.ids == obs.ids
    np.testing.assert_array_equal(shuffled.tokens, obs.tokens)


def test_truncation_keeps_the_nearest(site, geometry):
    obs = scene(site, geometry, approaching(), config=ObservationConfig(max_entities=3))
    assert obs.ids == ("cav.a", "hdv.lead", "ped.1") and obs.mask.all()


def test_ttc_helpers():
    assert leader_ttc(10.0, 2.0) == pytest.approx(5.0)
    assert math.isinf(leader_ttc(10.0, -1.0))
    assert paper_ttc(10.0, 0.0, 0.1) == pytest.approx(100.0)
    assert paper_ttc(6.0, 3.0, 0.1) == pytest.approx(2.0)
