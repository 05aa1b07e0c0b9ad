"""Occluded sight: which road users a LiDAR (or a driver's eyes) can see.

SUMO has no notion of sight, so it is built here in 2-D. A road user is seen
by a sensor when

- the nearest point of its footprint is within the sensor's range,
- and at least one of its *sight points* (footprint centre, 4 corners and
  4 edge midpoints) lies inside the sensor's field of view with a clear line
  of sight: the segment from the sensor to that point does not cut into a
  building footprint, nor (with ``vehicle_occlusion``) into the footprint of
  a vehicle longer than ``occluder_min_length_m`` other than the target
  itself and the vehicle carrying the sensor.

So a car whose one corner peeks past a building corner is seen, as a LiDAR
that gets returns from part of an object detects it.

"Cuts into" means crossing an obstacle's interior by more than
:data:`SIGHT_TOLERANCE_M`: obstacles are shrunk by that much before the test,
so a sight line that grazes a building's wall or corner is not blocked. A
sensor inside a building sees nothing (every sight line starts inside it);
site geometry should not allow it.

Only vehicles (not pedestrians or cyclists) occlude, and only those longer
than the threshold: a bus hides a pedestrian, a car does not.

All sight segments of a call are tested at once, against every obstacle (the
buildings, shrunk once per :class:`Perception`, plus the large vehicles of the
tick), with numpy: a bounding-box test, then a separating-axis test of each
segment against the obstacle's convex hull, which decides a pair when it is
clear of the hull, or (for a convex obstacle) deep inside it, by more than
:data:`_SAT_MARGIN_M`. The few pairs it cannot decide (a non-convex building
whose hull the segment enters, or a segment within the margin of touching)
go to shapely's exact ``intersects``, so the answer is shapely's for every
pair. A pair whose centre segment meets no obstacle's bounding box is seen
by its centre; only the other pairs have all their sight points tested; the
result is the same as testing every point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

from v2i2v.world import RoadUsers, footprints, unit_vectors

SIGHT_TOLERANCE_M = 0.01
"""A sight line must cut this deep into an obstacle to be blocked [m]."""

PAPER_PERCEPTION_LATENCY_S = 0.0288
"""The paper's measured perception latency [s]."""

_SAT_MARGIN_M = 1e-6
"""A segment and a hull the separating-axis test finds apart, or overlapping, by less than
this are left to shapely [m]: far above the rounding of the projections for net
coordinates up to ~1e6 m, so every decision numpy takes is exact."""


@dataclass(frozen=True)
class SensorConfig:
    """A range sensor's geometry, noise and latency.

    A sensor is either mounted on a road user (onboard LiDAR, a driver's eyes;
    its pose follows the vehicle) or fixed (the RSU's LiDAR at the mast).
    """

    name: str = "lidar"  # label for logs and figures
    range_m: float = 200.0  # maximum detection range, to the nearest footprint point [m]
    fov_deg: float = 360.0  # horizontal field of view, centred on the boresight [deg]
    heading_offset_deg: float = 0.0  # boresight from the mount's heading (fixed sensor: from east) [deg, CCW]
    mount_forward_m: float = 0.0  # sensor position ahead of the mount's footprint centre [m]
    pos_noise_std_m: float = 0.0  # std of the Gaussian noise on each position axis [m]
    speed_noise_std_mps: float = 0.0  # std of the Gaussian noise on the speed [m/s]
    heading_noise_std_rad: float = 0.0  # std of the Gaussian noise on the heading [rad]
    latency_s: float = PAPER_PERCEPTION_LATENCY_S  # sensing-to-output latency, rounded to whole steps [s]
    vehicle_occlusion: bool = True  # large vehicles block sight too (a bus hides a pedestrian)
    occluder_min_length_m: float = 6.0  # vehicles longer than this block sight [m]
    layers: int = 32  # LiDAR vertical channels (informational; sight is 2-D) [-]

    def __post_init__(self) -> None:
        if self.range_m <= 0:
            raise ValueError(f"range_m must be positive, got {self.range_m}")
        if not 0 < self.fov_deg <= 360:
            raise ValueError(f"fov_deg must be in (0, 360], got {self.fov_deg}")
        for key in ("pos_noise_std_m", "speed_noise_std_mps", "heading_noise_std_rad", "latency_s"):
            if getattr(self, key) < 0:
                raise ValueError(f"{key} must be >= 0, got {getattr(self, key)}")
        if self.occluder_min_length_m < 0:
            raise ValueError(f"occluder_min_length_m must be >= 0, got {self.occluder_min_length_m}")

    @property
    def has_noise(self) -> bool:
        return bool(self.pos_noise_std_m or self.speed_noise_std_mps or self.heading_noise_std_rad)


def onboard_lidar(**overrides) -> SensorConfig:
    """A CAV's roof LiDAR (32-layer class): 200 m, 360°, at the vehicle's footprint centre."""
    return replace(SensorConfig(name="onboard_lidar", range_m=200.0, fov_deg=360.0, layers=32), **overrides)


def rsu_lidar(**overrides) -> SensorConfig:
    """The RSU's mast LiDAR (64-layer class): 200 m, 360°, at the site's RSU position."""
    return replace(SensorConfig(name="rsu_lidar", range_m=200.0, fov_deg=360.0, layers=64), **overrides)


def driver_eyes(**overrides) -> SensorConfig:
    """An HDV driver's sight, for junction blindness: 150 m all round (head turns and mirrors),
    from 1 m ahead of the footprint centre, no noise and no latency (SUMO models the
    driver's reaction time)."""
    base = SensorConfig(name="driver", range_m=150.0, fov_deg=360.0, mount_forward_m=1.0, latency_s=0.0, layers=0)
    return replace(base, **overrides)


def latency_steps(latency_s: float, step_s: float) -> int:
    """Latency as a whole number of simulation steps, rounded half up to the nearest step.

    A latency of 28.8 ms at a 0.05 s step is 0.576 steps and becomes 1 step;
    exactly half a step rounds up, so a latency is never dropped to zero unless
    it is under half a step.
    """
    if step_s <= 0:
        raise ValueError(f"step_s must be positive, got {step_s}")
    if latency_s < 0:
        raise ValueError(f"latency_s must be >= 0, got {latency_s}")
    return int(math.floor(latency_s / step_s + 0.5 + 1e-9))


def effective_latency_s(latency_s: float, step_s: float) -> float:
    """The latency actually applied: :func:`latency_steps` steps of ``step_s`` [s]."""
    return latency_steps(latency_s, step_s) * step_s


def sight_points(users: RoadUsers) -> np.ndarray:
    """(n, 9, 2) points a sensor may see a road user by: centre, 4 corners, 4 edge midpoints."""
    corners = footprints(users.xy, users.heading, users.length, users.width)  # (n, 4, 2)
    mids = 0.5 * (corners + corners[:, [1, 2, 3, 0]])  # (n, 4, 2)
    return np.concatenate([np.asarray(users.xy, dtype=float)[:, None, :], corners, mids], axis=1)


def footprint_distance(sensor_xy: np.ndarray, users: RoadUsers) -> np.ndarray:
    """(m, n) distance from each sensor to the nearest point of each footprint [m] (0 inside)."""
    d = np.asarray(sensor_xy, dtype=float)[:, None, :] - users.xy[None, :, :]  # (m, n, 2)
    c, s = np.cos(users.heading), np.sin(users.heading)
    lon = d[..., 0] * c + d[..., 1] * s  # (m, n) along the heading
    lat = -d[..., 0] * s + d[..., 1] * c  # (m, n) to the left
    dx = np.maximum(np.abs(lon) - users.length / 2, 0.0)
    dy = np.maximum(np.abs(lat) - users.width / 2, 0.0)
    return np.hypot(dx, dy)


def mount_pose(users: RoadUsers, rows: Sequence[int], cfg: SensorConfig) -> tuple[np.ndarray, np.ndarray]:
    """Position (k, 2) [m] and boresight (k,) [rad] of a sensor mounted on the road users at ``rows``."""
    rows = np.asarray(rows, dtype=int)
    heading = users.heading[rows]
    ahead = unit_vectors(heading) * cfg.mount_forward_m
    return users.xy[rows] + ahead, heading + math.radians(cfg.heading_offset_deg)


@dataclass(frozen=True)
class _Obstacles:
    """Sight obstacles: shapely polygons, and their convex hulls as arrays for numpy.

    Hulls are held component-first, (K, o) with the obstacles along the last
    axis: vertices in order, padded to a common count K by repeating the last
    one, and the unit normals of their edges, padded by repeating the first;
    repeats change no projection's extent.
    """

    polys: np.ndarray  # (o,) the exact obstacles, prepared
    # (8, K, o): hull vertex x, y [m]; edge normal x, y; the hull's extent on its own normals, min and max,
    # widened by the margin (beyond: apart) and narrowed by it (within: overlapping; +inf for a
    # non-convex obstacle, where overlapping the hull proves nothing) [m]
    geom: np.ndarray
    bounds: np.ndarray  # (4, o) xmin, ymin, xmax, ymax [m]

    def __len__(self) -> int:
        return len(self.polys)

    @staticmethod
    def of(polys: np.ndarray, rings: Sequence[np.ndarray], convex: np.ndarray, size: int = 4) -> "_Obstacles":
        """From the polygons, their hulls' vertex rings ((k_i, 2), unclosed) and which are convex."""
        size = max([size, *(len(r) for r in rings)])
        verts = np.zeros((len(rings), size, 2))
        axes = np.zeros((len(rings), size, 2))
        for i, ring in enumerate(rings):
            edges = np.roll(ring, -1, axis=0) - ring
            normals = np.stack([-edges[:, 1], edges[:, 0]], axis=-1)
            length = np.hypot(normals[:, 0], normals[:, 1])
            normals = normals[length > 0] / length[length > 0, None]
            verts[i, :len(ring)], verts[i, len(ring):] = ring, ring[-1]
            if len(normals):
                axes[i, :len(normals)], axes[i, len(normals):] = normals, normals[0]
        return _Obstacles._from_arrays(polys, verts.transpose(2, 1, 0), axes.transpose(2, 1, 0), convex)

    @staticmethod
    def boxes(corners: np.ndarray, size: int = 4) -> "_Obstacles":
        """Rectangles from their (o, 4, 2) corners, hulls padded to ``size`` vertices.

        A degenerate box's zero-length edges give NaN normals, which never
        decide a pair: those go to shapely.
        """
        verts = corners.transpose(2, 1, 0)  # (2, 4, o)
        edges = verts[:, [1, 2, 3, 0]] - verts
        normals = np.stack([-edges[1], edges[0]])  # (2, 4, o)
        with np.errstate(divide="ignore", invalid="ignore"):
            normals = normals / np.hypot(normals[0], normals[1])
        pad = size - 4
        verts = np.concatenate([verts, np.repeat(verts[:, 3:4], pad, axis=1)], axis=1)
        normals = np.concatenate([normals, np.repeat(normals[:, 0:1], pad, axis=1)], axis=1)
        return _Obstacles._from_arrays(shapely.polygons(corners), verts, normals, np.ones(len(corners), dtype=bool))

    @staticmethod
    def _from_arrays(polys: np.ndarray, verts: np.ndarray, axes: np.ndarray, convex) -> "_Obstacles":
        """From (2, K, o) hull vertices and (2, K, o) unit edge normals."""
        on = verts[0][None] * axes[0][:, None] + verts[1][None] * axes[1][:, None]  # (axis, vertex, o)
        lo, hi = on.min(axis=1), on.max(axis=1)  # (K, o)
        lo_in = np.where(np.asarray(convex, dtype=bool), lo + _SAT_MARGIN_M, np.inf)
        geom = np.stack([verts[0], verts[1], axes[0], axes[1], lo - _SAT_MARGIN_M, hi + _SAT_MARGIN_M,
                         lo_in, hi - _SAT_MARGIN_M])
        bounds = np.concatenate([verts.min(axis=1), verts.max(axis=1)])  # (4, o)
        return _Obstacles(polys, geom, bounds)

    def concat(self, other: "_Obstacles") -> "_Obstacles":
        """Both sets, self's first (the hulls must have the same padded size)."""
        return _Obstacles(np.concatenate([self.polys, other.polys]), np.concatenate([self.geom, other.geom], axis=2),
                          np.concatenate([self.bounds, other.bounds], axis=1))

    def hit(self, a: np.ndarray, b: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
        """(k,) bool, segment a[i] -> b[i] ((k, 2) each) intersects (touching counts) obstacle[i].

        ``obstacle`` must be sorted (each obstacle's segments together).
        """
        margin = _SAT_MARGIN_M
        count = np.bincount(obstacle, minlength=len(self))
        vx, vy, ax, ay, lo_out, hi_out, lo_in, hi_in = self.geom.repeat(count, axis=2)  # (K, k) each
        a0, a1, b0, b1 = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
        # on the hull's edge normals
        on_a, on_b = ax * a0 + ay * a1, ax * b0 + ay * b1  # (K, k)
        s_lo, s_hi = np.minimum(on_a, on_b), np.maximum(on_a, on_b)
        apart = np.logical_or.reduce((s_hi < lo_out) | (s_lo > hi_out), axis=0)
        inside = np.logical_and.reduce((s_hi > lo_in) & (s_lo < hi_in), axis=0)
        # on the segment's normal, where the segment projects to one value (NaN for a zero-length
        # segment, which then decides nothing)
        dx, dy = b0 - a0, b1 - a1
        length = np.hypot(dx, dy)
        with np.errstate(divide="ignore", invalid="ignore"):
            nx, ny = -dy / length, dx / length
        c = nx * a0 + ny * a1  # (k,)
        on_v = vx * nx + vy * ny  # (K, k)
        v_lo, v_hi = np.minimum.reduce(on_v, axis=0), np.maximum.reduce(on_v, axis=0)
        apart |= (c < v_lo - margin) | (c > v_hi + margin)
        inside &= (c > v_lo + margin) & (c < v_hi - margin)
        hit = inside & ~apart
        unsure = (~(apart | inside)).nonzero()[0]
        if len(unsure):
            lines = shapely.linestrings(np.stack([a[unsure], b[unsure]], axis=1))  # (u, 2, 2)
            hit[unsure] = shapely.intersects(self.polys[obstacle[unsure]], lines)
        return hit


def _shrink(polys: Sequence[Polygon]) -> _Obstacles:
    shrunk = shapely.buffer(np.asarray(list(polys), dtype=object), -SIGHT_TOLERANCE_M, join_style="mitre")
    shrunk = shrunk[~shapely.is_empty(shrunk)] if len(shrunk) else np.zeros(0, dtype=object)
    shapely.prepare(shrunk)
    hulls = shapely.convex_hull(shrunk)
    rings = [shapely.get_coordinates(h)[:-1] if shapely.get_type_id(h) == 3 else shapely.get_coordinates(h)
             for h in hulls]
    convex = [shapely.get_type_id(p) == 3 and shapely.get_num_interior_rings(p) == 0 and shapely.equals(p, h)
              for p, h in zip(shrunk, hulls)]
    return _Obstacles.of(shrunk, rings, np.array(convex, dtype=bool))


def _visible(
    sensor_xy: np.ndarray,  # (m, 2) [m]
    boresight: np.ndarray,  # (m,) [rad]
    range_m: np.ndarray,  # (m,) [m]
    half_fov: np.ndarray,  # (m,) [rad]
    occluder_min: np.ndarray,  # (m,) occluder length threshold, inf = no vehicle occlusion [m]
    self_rows: np.ndarray,  # (m,) row of the carrying road user, -1 for a fixed sensor
    users: RoadUsers,
    buildings: _Obstacles,  # shrunk building polygons
) -> np.ndarray:
    m, n = len(sensor_xy), len(users)
    visible = np.zeros((m, n), dtype=bool)
    if m == 0 or n == 0:
        return visible

    in_range = footprint_distance(sensor_xy, users) <= range_m[:, None]  # (m, n)
    mounted = (self_rows >= 0).nonzero()[0]
    in_range[mounted, self_rows[mounted]] = False
    points = sight_points(users)  # (n, P, 2)
    n_points = points.shape[1]
    if np.any(half_fov < math.pi):
        rel = points[None] - sensor_xy[:, None, None, :]  # (m, n, P, 2)
        off = np.arctan2(rel[..., 1], rel[..., 0]) - boresight[:, None, None]
        off = (off + math.pi) % (2 * math.pi) - math.pi
        in_fov = (np.abs(off) <= half_fov[:, None, None]) | (half_fov[:, None, None] >= math.pi)
        in_fov |= ~rel.any(axis=-1)  # a point at the sensor itself
        todo = in_range[:, :, None] & in_fov  # (m, n, P)
    else:
        todo = None  # every sight point of a pair in range is in view

    # Large vehicles block sight; shrunk like the buildings so grazing does not count.
    occ_rows = (~users.is_vru & (users.length > occluder_min.min())).nonzero()[0]
    obstacles = buildings
    if len(occ_rows):
        eps = 2 * SIGHT_TOLERANCE_M
        corners = footprints(
            users.xy[occ_rows], users.heading[occ_rows],
            np.maximum(users.length[occ_rows] - eps, 0.0), np.maximum(users.width[occ_rows] - eps, 0.0),
        )
        obstacles = buildings.concat(_Obstacles.boxes(corners, buildings.geom.shape[1]))
    n_buildings = len(buildings)

    def near(si: np.ndarray, ti: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(o, k) bool, obstacle o may block segment k (sensor si -> a point of user ti, a -> b)."""
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        box = obstacles.bounds[:, :, None]  # (4, o, 1)
        out = (lo[:, 0] <= box[2]) & (hi[:, 0] >= box[0]) & (lo[:, 1] <= box[3]) & (hi[:, 1] >= box[1])
        if len(occ_rows):
            # a vehicle blocks only other targets' sight lines, not its own carrier's, if long enough
            occ = occ_rows[:, None]
            out[n_buildings:] &= (occ != ti) & (occ != self_rows[si]) & (users.length[occ] > occluder_min[si])
        return out

    def clear(si: np.ndarray, ti: np.ndarray, pj: np.ndarray) -> np.ndarray:
        """(k,) whether the segment sensor si -> point pj of user ti is unobstructed."""
        blocked = np.zeros(len(si), dtype=bool)
        if len(si) == 0 or len(obstacles) == 0:
            return ~blocked
        a, b = sensor_xy[si], points[ti, pj]  # (k, 2) each
        obst, line = near(si, ti, a, b).nonzero()  # sorted by obstacle
        blocked[line[obstacles.hit(a[line], b[line], obst)]] = True
        return ~blocked

    # A pair whose centre's sight line meets no obstacle's bounding box is seen by its centre; the
    # others have all their sight points tested at once.
    si, ti = (in_range if todo is None else todo[:, :, 0]).nonzero()
    risky = np.zeros(len(si), dtype=bool)
    if len(obstacles) and len(si):
        risky = np.logical_or.reduce(near(si, ti, sensor_xy[si], points[ti, 0]), axis=0)
    visible[si[~risky], ti[~risky]] = True
    if todo is None:
        si, ti = (in_range & ~visible).nonzero()
        si, ti, pj = si.repeat(n_points), ti.repeat(n_points), np.arange(len(si) * n_points) % n_points
    else:
        si, ti, pj = (todo & ~visible[:, :, None]).nonzero()
    ok = clear(si, ti, pj)
    visible[si[ok], ti[ok]] = True
    return visible


def _sensor_arrays(cfgs: Sequence[SensorConfig]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    range_m = np.array([c.range_m for c in cfgs], dtype=float)
    half_fov = np.radians([c.fov_deg / 2 for c in cfgs]).astype(float)
    occ_min = np.array([c.occluder_min_length_m if c.vehicle_occlusion else np.inf for c in cfgs], dtype=float)
    return range_m, half_fov, occ_min


def _visibility(
    sensor_xy, users: RoadUsers, buildings: _Obstacles, cfg: SensorConfig, self_rows=None, sensor_heading=None,
) -> np.ndarray:
    sensor_xy = np.asarray(sensor_xy, dtype=float).reshape(-1, 2)
    m = len(sensor_xy)
    self_rows = np.full(m, -1, dtype=int) if self_rows is None else np.asarray(self_rows, dtype=int).reshape(m)
    if sensor_heading is None:
        sensor_heading = np.zeros(m)
        mounted = self_rows >= 0
        sensor_heading[mounted] = users.heading[self_rows[mounted]]
        sensor_heading += math.radians(cfg.heading_offset_deg)
    boresight = np.broadcast_to(np.asarray(sensor_heading, dtype=float), (m,))
    range_m, half_fov, occ_min = _sensor_arrays([cfg] * m)
    return _visible(sensor_xy, boresight, range_m, half_fov, occ_min, self_rows, users, buildings)


def visibility(
    sensor_xy: np.ndarray,
    users: RoadUsers,
    buildings: Sequence[Polygon],
    cfg: SensorConfig,
    self_rows: Sequence[int] | None = None,
    sensor_heading: np.ndarray | float | None = None,
) -> np.ndarray:
    """(m, n) bool: which of ``users`` each of the m sensors at ``sensor_xy`` (m, 2) [m] sees.

    ``self_rows`` (m,) gives the row in ``users`` of the road user carrying each
    sensor (-1 for a fixed sensor): a sensor does not report, nor is occluded
    by, its own vehicle. ``sensor_heading`` (m,) [rad] is the boresight for a
    limited field of view; by default the carrier's heading (0 = east for a
    fixed sensor) plus ``cfg.heading_offset_deg``. Builds the obstacle set on
    every call: per-step callers should hold a :class:`Perception`.
    """
    return _visibility(sensor_xy, users, _shrink(buildings), cfg, self_rows, sensor_heading)


@dataclass(frozen=True)
class Views:
    """What every sensor sees at one tick; each row is over ``users``' rows."""

    time_s: float  # simulation time of the sensed snapshot [s]
    rsu: np.ndarray  # (n,) bool, seen by the RSU's LiDAR
    cav_ids: tuple[str, ...]  # CAVs carrying an onboard LiDAR
    cav: np.ndarray  # (k, n) bool, seen by each CAV's onboard LiDAR
    hdv_ids: tuple[str, ...] = ()  # HDVs whose driver's sight was computed
    hdv: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))  # (h, n) bool, seen by HDV drivers

    def of_cav(self, cav_id: str) -> np.ndarray:
        """(n,) bool, what the CAV ``cav_id`` sees."""
        return self.cav[self.cav_ids.index(cav_id)]

    def of_hdv(self, hdv_id: str) -> np.ndarray:
        """(n,) bool, what the driver of HDV ``hdv_id`` sees."""
        return self.hdv[self.hdv_ids.index(hdv_id)]


class Perception:
    """A site's sight model: the building obstacles, prepared once, and the sensors' configs.

    ``sense`` computes the RSU's, the CAVs' and (optionally) the HDV drivers'
    views in one batched call per tick.
    """

    def __init__(
        self,
        buildings: Sequence[Polygon],
        rsu_xy: tuple[float, float] | None = None,
        rsu: SensorConfig | None = None,
        onboard: SensorConfig | None = None,
        driver: SensorConfig | None = None,
    ) -> None:
        self.buildings = list(buildings)
        self.rsu_xy = None if rsu_xy is None else np.asarray(rsu_xy, dtype=float).reshape(2)
        self.rsu = rsu or rsu_lidar()
        self.onboard = onboard or onboard_lidar()
        self.driver = driver or driver_eyes()
        self._obstacles = _shrink(self.buildings)  # shrunk and prepared once, reused every tick

    @classmethod
    def from_site(cls, site, onboard: SensorConfig | None = None, driver: SensorConfig | None = None,
                  rsu: SensorConfig | None = None) -> "Perception":
        """The sight model of a :class:`~v2i2v.sites.site.Site`; the RSU LiDAR's range comes from the site."""
        cfg = site.config
        rsu = rsu or rsu_lidar(range_m=cfg.rsu.lidar_range_m)
        return cls([Polygon(b.polygon) for b in cfg.buildings], cfg.rsu.position, rsu, onboard, driver)

    def visibility(self, sensor_xy: np.ndarray, users: RoadUsers, cfg: SensorConfig,
                   self_rows: Sequence[int] | None = None,
                   sensor_heading: np.ndarray | float | None = None) -> np.ndarray:
        """As :func:`visibility`, against this site's buildings."""
        return _visibility(sensor_xy, users, self._obstacles, cfg, self_rows, sensor_heading)

    def sense(self, users: RoadUsers, cav_ids: Sequence[str] = (), hdv_ids: Sequence[str] = ()) -> Views:
        """The views of the RSU (if placed), of each CAV in ``cav_ids`` and each HDV driver in ``hdv_ids``."""
        index = users.index()
        cav_rows = np.array([index[v] for v in cav_ids], dtype=int)
        hdv_rows = np.array([index[v] for v in hdv_ids], dtype=int)
        xy, heading, rows, cfgs = [], [], [], []
        if self.rsu_xy is not None:
            xy.append(self.rsu_xy[None])
            heading.append(np.array([math.radians(self.rsu.heading_offset_deg)]))
            rows.append(np.array([-1]))
            cfgs.append(self.rsu)
        for mount_rows, cfg in ((cav_rows, self.onboard), (hdv_rows, self.driver)):
            p, h = mount_pose(users, mount_rows, cfg)
            xy.append(p)
            heading.append(h)
            rows.append(mount_rows)
            cfgs += [cfg] * len(mount_rows)
        range_m, half_fov, occ_min = _sensor_arrays(cfgs)
        vis = _visible(np.concatenate(xy), np.concatenate(heading), range_m, half_fov, occ_min,
                       np.concatenate(rows).astype(int), users, self._obstacles)
        n, k = len(users), len(cav_rows)
        if self.rsu_xy is not None:
            rsu_view, vis = vis[0], vis[1:]
        else:
            rsu_view = np.zeros(n, dtype=bool)
        return Views(users.time_s, rsu_view, tuple(cav_ids), vis[:k], tuple(hdv_ids), vis[k:])
