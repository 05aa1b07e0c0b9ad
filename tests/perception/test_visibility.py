"""Line of sight: buildings, range, field of view, large vehicles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon, box

from v2i2v.perception import Perception, SensorConfig, onboard_lidar, rsu_lidar, visibility
from v2i2v.world import Kind

BUILDING = box(10.0, -5.0, 20.0, 5.0)  # a 10 m x 10 m block east of the sensor at the origin
ORIGIN = np.zeros((1, 2))


def test_vehicle_behind_building_is_hidden_and_one_in_the_open_is_seen(make_users):
    users = make_users([("behind", Kind.CAR, 30.0, 0.0, 0.0), ("open", Kind.CAR, 0.0, 30.0, 0.0)])
    vis = visibility(ORIGIN, users, [BUILDING], rsu_lidar())
    assert vis.shape == (1, 2)
    assert vis[0].tolist() == [False, True]
    assert visibility(ORIGIN, users, [], rsu_lidar())[0].all()


def test_range_is_to_the_nearest_footprint_point(make_users):
    # Centre 60 m away, nearest footprint point (the near long side) 59.1 m away.
    users = make_users([("far", Kind.CAR, 0.0, 60.0, 0.0)])
    assert not visibility(ORIGIN, users, [], rsu_lidar(range_m=59.0))[0, 0]
    assert visibility(ORIGIN, users, [], rsu_lidar(range_m=59.2))[0, 0]


def test_field_of_view_limits_what_is_seen(make_users):
    users = make_users([
        ("ahead", Kind.CAR, 30.0, 5.0, 0.0),
        ("left", Kind.CAR, 0.0, 30.0, 0.0),
        ("behind", Kind.CAR, -30.0, 0.0, 0.0),
    ])
    cfg = SensorConfig(fov_deg=90.0)
    assert visibility(ORIGIN, users, [], cfg)[0].tolist() == [True, False, False]
    # Boresight turned to north: now only "left" is in the field of view.
    assert visibility(ORIGIN, users, [], cfg, sensor_heading=math.pi / 2)[0].tolist() == [False, True, False]
    # A mounted sensor follows its vehicle's heading (+ the offset).
    mounted = make_users([("ego", Kind.CAR, 0.0, 0.0, math.pi), *[
        (v, Kind.CAR, x, y, 0.0) for v, x, y in [("ahead", 30.0, 5.0), ("behind", -30.0, 0.0)]
    ]])
    vis = visibility(ORIGIN, mounted, [], cfg, self_rows=[0])
    assert vis[0].tolist() == [False, False, True]
    vis = visibility(ORIGIN, mounted, [], SensorConfig(fov_deg=90.0, heading_offset_deg=180.0), self_rows=[0])
    assert vis[0].tolist() == [False, True, False]


def test_a_footprint_partly_in_the_field_of_view_is_seen(make_users):
    # A bus across the boresight edge: centre at 60 deg, its front end inside the 90 deg cone.
    users = make_users([("bus", Kind.BUS, 10.0, 17.3, -math.pi / 4)])
    assert visibility(ORIGIN, users, [], SensorConfig(fov_deg=90.0))[0, 0]


def test_bus_hides_a_pedestrian_when_vehicle_occlusion_is_on(make_users):
    users = make_users([
        ("bus", Kind.BUS, 10.0, 0.0, math.pi / 2),  # a 12 m wall across the line of sight
        ("ped", Kind.PEDESTRIAN, 20.0, 0.0, 0.0),
    ])
    on = visibility(ORIGIN, users, [], rsu_lidar(vehicle_occlusion=True))[0]
    off = visibility(ORIGIN, users, [], rsu_lidar(vehicle_occlusion=False))[0]
    assert on.tolist() == [True, False]
    assert off.tolist() == [True, True]
    # The threshold decides: a 12 m vehicle does not count when only >13 m ones occlude.
    assert visibility(ORIGIN, users, [], rsu_lidar(occluder_min_length_m=13.0))[0].tolist() == [True, True]


def test_car_does_not_occlude(make_users):
    users = make_users([("car", Kind.CAR, 10.0, 0.0, math.pi / 2), ("ped", Kind.PEDESTRIAN, 20.0, 0.0, 0.0)])
    assert visibility(ORIGIN, users, [], rsu_lidar())[0].tolist() == [True, True]


def test_sensor_ignores_its_own_vehicle(make_users):
    # Sensor on a bus: the bus neither reports itself nor blocks its own sight.
    users = make_users([("bus", Kind.BUS, 0.0, 0.0, math.pi / 2, True), ("ped", Kind.PEDESTRIAN, 20.0, 0.0, 0.0)])
    vis = visibility(ORIGIN, users, [], onboard_lidar(), self_rows=[0])
    assert vis[0].tolist() == [False, True]


def test_one_corner_peeking_past_the_building_is_enough(make_users):
    # Sight over the building's near top corner (10, 5) needs slope > 0.5: the car's
    # rear-left corner (27.75, 14.9) has it, its centre (30, 14) does not.
    users = make_users([
        ("car", Kind.CAR, 30.0, 14.0, 0.0),
        ("centre_only", Kind.PEDESTRIAN, 30.0, 14.0, 0.0, 0.0, 0.0),  # a point at the car's centre
    ])
    vis = visibility(ORIGIN, users, [BUILDING], rsu_lidar())[0]
    assert vis.tolist() == [True, False]


def test_sight_line_grazing_a_wall_is_not_blocked(make_users):
    # A point target straight along the building's top wall: touching is not blocking.
    users = make_users([("dot", Kind.PEDESTRIAN, 30.0, 5.0, 0.0, 0.0, 0.0)])
    sensor = np.array([[0.0, 5.0]])
    assert visibility(sensor, users, [BUILDING], rsu_lidar())[0, 0]
    assert not visibility(sensor + [0.0, -0.1], users, [BUILDING], rsu_lidar())[0, 0]


def test_non_convex_building(make_users):
    # An L-shaped building: the notch does not block, the wing does.
    ell = Polygon([(10, -10), (20, -10), (20, 10), (15, 10), (15, -5), (10, -5)])
    users = make_users([
        ("in_notch_view", Kind.PEDESTRIAN, 12.0, 5.0, 0.0),
        ("behind_wing", Kind.PEDESTRIAN, 30.0, 0.0, 0.0),
    ])
    assert visibility(ORIGIN, users, [ell], rsu_lidar())[0].tolist() == [True, False]


def test_perception_sense_batches_rsu_cavs_and_drivers(make_users):
    users = make_users([
        ("cav1", Kind.CAR, -10.0, 0.0, math.pi / 2, True),
        ("cav2", Kind.CAR, 40.0, 0.0, math.pi, True),
        ("hdv1", Kind.CAR, 30.0, 30.0, 0.0),
        ("ped", Kind.PEDESTRIAN, 30.0, -2.0, 0.0),
    ])
    perception = Perception([BUILDING], rsu_xy=(0.0, 0.0))
    views = perception.sense(users, cav_ids=["cav1", "cav2"], hdv_ids=["hdv1"])
    assert views.rsu.shape == (4,) and views.cav.shape == (2, 4) and views.hdv.shape == (1, 4)
    assert views.rsu.tolist() == visibility(ORIGIN, users, [BUILDING], perception.rsu)[0].tolist()
    assert views.rsu.tolist() == [True, False, True, False]
    assert views.of_cav("cav2").tolist() == [False, False, True, True]  # east of the block, sees the pedestrian
    cav1_alone = perception.visibility(users.xy[[0]], users, perception.onboard, self_rows=[0])[0]
    assert views.of_cav("cav1").tolist() == cav1_alone.tolist()
    assert not views.of_hdv("hdv1")[2]  # never sees itself


def test_empty_inputs(make_users):
    users = make_users([])
    assert visibility(ORIGIN, users, [BUILDING], rsu_lidar()).shape == (1, 0)
    views = Perception([BUILDING], rsu_xy=(0.0, 0.0)).sense(users)
    assert views.rsu.shape == (0,) and views.cav.shape == (0, 0)
    assert Perception([]).sense(make_users([("a", Kind.CAR, 0.0, 0.0, 0.0)])).rsu.tolist() == [False]


def test_config_validation():
    with pytest.raises(ValueError):
        SensorConfig(fov_deg=0.0)
    with pytest.raises(ValueError):
        SensorConfig(range_m=-1.0)
    with pytest.raises(ValueError):
        SensorConfig(pos_noise_std_m=-0.1)
    assert onboard_lidar().layers == 32 and rsu_lidar().layers == 64
    assert onboard_lidar().range_m == rsu_lidar().range_m == 200.0
    assert onboard_lidar(pos_noise_std_m=0.2).pos_noise_std_m == 0.2


def _brute_force(sensor_xy, users, buildings, cfg, self_rows):
    """Reference: one shapely call per sight segment, straight from the documented rule."""
    from shapely.geometry import LineString

    from v2i2v.perception import SIGHT_TOLERANCE_M, footprint_distance, sight_points
    from v2i2v.world import footprints

    walls = [b.buffer(-SIGHT_TOLERANCE_M, join_style="mitre") for b in buildings]
    corners = footprints(users.xy, users.heading, users.length - 0.02, users.width - 0.02)
    points, dist = sight_points(users), footprint_distance(sensor_xy, users)
    vis = np.zeros((len(sensor_xy), len(users)), dtype=bool)
    for s, origin in enumerate(sensor_xy):
        occluders = [
            (o, Polygon(corners[o])) for o in range(len(users))
            if cfg.vehicle_occlusion and not users.is_vru[o] and users.length[o] > cfg.occluder_min_length_m
            and o != self_rows[s]
        ]
        for t in range(len(users)):
            if t == self_rows[s] or dist[s, t] > cfg.range_m:
                continue
            for p in points[t]:
                line = LineString([origin, p])
                if any(line.intersects(w) for w in walls):
                    continue
                if any(line.intersects(poly) for o, poly in occluders if o != t):
                    continue
                vis[s, t] = True
                break
    return vis


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_batched_visibility_matches_a_per_segment_reference(make_users, seed):
    rng = np.random.default_rng(seed)
    kinds = [Kind.CAR, Kind.CAR, Kind.BUS, Kind.PEDESTRIAN, Kind.BICYCLE]
    users = make_users([
        (f"u{i}", kinds[rng.integers(len(kinds))], *rng.uniform(-50, 50, 2), rng.uniform(-math.pi, math.pi))
        for i in range(25)
    ])
    buildings = [box(5, 5, 30, 30), box(-30, -30, -5, -8), Polygon([(-30, 10), (-10, 10), (-20, 30)])]
    self_rows = np.array([-1, 0, 1, 2, 3])
    sensors = np.concatenate([[[0.0, 0.0]], users.xy[self_rows[1:]]])
    cfg = rsu_lidar(range_m=60.0)
    got = visibility(sensors, users, buildings, cfg, self_rows=self_rows)
    np.testing.assert_array_equal(got, _brute_force(sensors, users, buildings, cfg, self_rows))
    assert 0 < got.sum() < got.size - len(self_rows)


def test_numpy_segment_test_agrees_with_shapely_on_every_pair():
    # The separating-axis test decides most (segment, obstacle) pairs and leaves the rest to shapely:
    # the answer must be shapely's everywhere, also for segments that touch, graze or end on an edge.
    import shapely

    from v2i2v.perception.sensors import _Obstacles, _shrink
    from v2i2v.world import footprints

    rng = np.random.default_rng(7)
    ell = Polygon([(10, -10), (20, -10), (20, 10), (15, 10), (15, -5), (10, -5)])
    buildings = _shrink([BUILDING, ell, Polygon([(-30, 10), (-10, 10), (-20, 30)])])
    corners = footprints(np.array([[0.0, -20.0], [5.0, 20.0]]), np.array([0.3, 0.0]),
                         np.array([12.0, 6.0]), np.array([2.5, 0.0]))  # a bus, and a zero-width box
    obstacles = buildings.concat(_Obstacles.boxes(corners, buildings.geom.shape[1]))
    vertices = shapely.get_coordinates(obstacles.polys)
    a = rng.uniform(-40, 40, (400, 2))
    b = rng.uniform(-40, 40, (400, 2))
    b[:100] = vertices[rng.integers(len(vertices), size=100)]  # ending on a corner
    a[100:150] = vertices[rng.integers(len(vertices), size=50)]
    b[100:150] = a[100:150] + [5.0, 0.0]  # starting on a corner, along an axis
    b[150:170] = a[150:170]  # zero length
    obstacle = np.sort(rng.integers(len(obstacles), size=len(a)))
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    expected = shapely.intersects(obstacles.polys[obstacle], lines)
    np.testing.assert_array_equal(obstacles.hit(a, b, obstacle), expected)
    assert 0 < expected.sum() < len(expected)
