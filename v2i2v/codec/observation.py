"""The centralized observation o_c of the RSU's local digital twin: one entity token per
perceived road user, padded to a maximum, with a mask (DESIGN.md, "Observation, action,
reward"; paper section III).

Everything is computed from the RSU's view (a :class:`~v2i2v.world.RoadUsers`), the
routes the CAVs share over V2I and the site's geometry, never from SUMO directly, so
the same code runs on ground truth now and on fused detections later.

Token layout (:data:`FEATURES`, one row per feature, ``F = len(FEATURES)`` columns):

- every token: the road user's class as a one-hot (CAV under RSU control, other CAV,
  HDV, pedestrian, cyclist), its position in the RSU's local frame (origin at the
  mast, axes along the net's x/east and y/north), velocity, heading, speed,
  acceleration and size;
- a controlled CAV's token also holds the paper's three feature groups (ego
  kinematics, interactions, road geometry and navigation); these slots are 0 in
  every other token.

Each raw value is divided by its :attr:`FeatureSpec.scale` and clipped to [-1, 1];
a missing quantity (no conflict area left, no leader, nobody near) is +inf raw and
so saturates at +1. Tokens are ordered: controlled CAVs by id, then the others by
distance to the RSU, then id; rows past the last road user are zero with mask False.

Two TTCs, on purpose:

- ``critical_*`` (most critical neighbour) and the reward use the paper's
  TTC_ij = d_ij / max(|v_i - v_j|, eps): d_ij the centre distance [m], |v_i - v_j| the
  norm of the relative velocity [m/s] (:func:`paper_ttc`);
- ``ttc_leader`` is the closing-speed TTC to the leader: bumper-to-bumper gap over
  the closing speed if closing, else +inf (:func:`leader_ttc`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from v2i2v.controllers.kinematics import stopping_distance
from v2i2v.codec.geometry import PathGeometry, SiteGeometry, right_of_way, wrap_angle
from v2i2v.metrics.geometry import pairwise_gap
from v2i2v.sites.site import Route
from v2i2v.world import Kind, RoadUsers, footprints


@dataclass(frozen=True)
class FeatureSpec:
    """One column of an entity token."""

    name: str  # feature name
    unit: str  # unit of the raw value
    scale: float  # the token holds clip(raw / scale, -1, 1)
    group: str  # "common" (every token), or a controlled CAV's "ego", "interaction", "road"
    doc: str  # what it is


FEATURES: tuple[FeatureSpec, ...] = (
    FeatureSpec("is_controlled_cav", "-", 1.0, "common", "class one-hot: a CAV under RSU control"),
    FeatureSpec("is_cav", "-", 1.0, "common", "class one-hot: a CAV not under RSU control"),
    FeatureSpec("is_hdv", "-", 1.0, "common", "class one-hot: a human-driven car or bus"),
    FeatureSpec("is_pedestrian", "-", 1.0, "common", "class one-hot: a pedestrian"),
    FeatureSpec("is_cyclist", "-", 1.0, "common", "class one-hot: a cyclist"),
    FeatureSpec("x", "m", 75.0, "common", "centre x in the RSU frame (east of the mast)"),
    FeatureSpec("y", "m", 75.0, "common", "centre y in the RSU frame (north of the mast)"),
    FeatureSpec("vx", "m/s", 20.0, "common", "velocity, x component"),
    FeatureSpec("vy", "m/s", 20.0, "common", "velocity, y component"),
    FeatureSpec("cos_heading", "-", 1.0, "common", "cosine of the heading (0 = east, CCW)"),
    FeatureSpec("sin_heading", "-", 1.0, "common", "sine of the heading"),
    FeatureSpec("speed", "m/s", 20.0, "common", "longitudinal speed"),
    FeatureSpec("accel", "m/s^2", 5.0, "common", "longitudinal acceleration"),
    FeatureSpec("length", "m", 10.0, "common", "footprint length"),
    FeatureSpec("width", "m", 5.0, "common", "footprint width"),
    FeatureSpec("dist_conflict", "m", 50.0, "ego",
                "front bumper to the next conflict area on the path (0 inside it; +inf none left)"),
    FeatureSpec("in_intersection", "-", 1.0, "ego", "1 while any part of the CAV is on a junction movement"),
    FeatureSpec("critical_dx", "m", 20.0, "ego",
                "most critical neighbour (min paper TTC within the neighbour radius), ahead of the CAV"),
    FeatureSpec("critical_dy", "m", 20.0, "ego", "most critical neighbour, to the CAV's left"),
    FeatureSpec("critical_ttc", "s", 10.0, "ego",
                "paper TTC d / max(‖Δv‖, eps) to the most critical neighbour (+inf none)"),
    FeatureSpec("rel_speed_nearest", "m/s", 20.0, "interaction",
                "nearest road user's velocity minus the CAV's, along the CAV's heading"),
    FeatureSpec("min_gap", "m", 20.0, "interaction",
                "smallest footprint gap to a road user within the neighbour radius (+inf none)"),
    FeatureSpec("ttc_leader", "s", 10.0, "interaction",
                "closing-speed TTC to the leader: gap / closing speed if closing, else +inf"),
    FeatureSpec("speed_limit", "m/s", 20.0, "interaction", "speed limit of the current lane"),
    FeatureSpec("n_neighbours", "-", 10.0, "interaction", "road users within the neighbour radius"),
    FeatureSpec("heading_error", "rad", np.pi, "road",
                "bearing of the next waypoint on the route's centreline minus the heading"),
    FeatureSpec("lateral_offset", "m", 4.0, "road", "offset from the route's lane centreline, left positive"),
    FeatureSpec("dist_to_destination", "m", 300.0, "road", "front bumper to the end of the route"),
    FeatureSpec("curvature", "1/m", 0.2, "road", "mean centreline curvature ahead, left positive"),
    FeatureSpec("right_of_way", "-", 1.0, "road",
                "1 if the next junction movement yields to no vehicle movement (signal: major green)"),
    FeatureSpec("stop_margin", "m", 50.0, "road",
                "dist_conflict minus the stopping distance at comfortable deceleration (+inf none)"),
)
"""The token layout, in column order."""

N_FEATURES = len(FEATURES)
COLUMN = {f.name: i for i, f in enumerate(FEATURES)}
"""Feature name -> column."""

SCALES = np.array([f.scale for f in FEATURES])
CAV_ONLY = np.array([f.group != "common" for f in FEATURES])
"""(F,) bool, the columns only a controlled CAV's token fills."""


def feature_table() -> str:
    """The feature table as Markdown (the README prints it)."""
    rows = ["| # | feature | unit | scale | group | meaning |", "|---|---|---|---|---|---|"]
    for i, f in enumerate(FEATURES):
        scale = "π" if f.scale == np.pi else f"{f.scale:g}"
        rows.append(f"| {i} | `{f.name}` | {f.unit} | {scale} | {f.group} | {f.doc} |")
    return "\n".join(rows)


@dataclass(frozen=True)
class ObservationConfig:
    """How the centralized observation is built."""

    max_entities: int = 32  # tokens per observation, padding included [-]
    range_m: float | None = None  # users farther from the RSU are left out (default: radius + observe ring) [m]
    neighbour_radius_m: float = 20.0  # neighbours, nearest road user and critical neighbour within this [m]
    leader_range_m: float = 50.0  # how far ahead the leader is searched [m]
    leader_lateral_m: float = 1.5  # a leader's centre lies within this of the CAV's centre line [m]
    waypoint_lookahead_m: float = 5.0  # next waypoint this far along the centreline from the CAV's centre [m]
    curvature_window_m: float = 10.0  # curvature averaged over this stretch ahead [m]
    ttc_eps_mps: float = 0.1  # eps of the paper TTC's relative speed [m/s]
    comfort_decel_mps2: float | None = None  # decel of the stopping margin (default: the site's CAV's) [m/s^2]

    def __post_init__(self) -> None:
        if self.max_entities < 1:
            raise ValueError(f"max_entities must be at least 1, got {self.max_entities}")
        for name in ("neighbour_radius_m", "leader_range_m", "leader_lateral_m", "ttc_eps_mps"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")


@dataclass(frozen=True)
class Observation:
    """One centralized observation."""

    tokens: np.ndarray  # (max_entities, F) float32, scaled and clipped features
    mask: np.ndarray  # (max_entities,) bool, True for a real road user, False for padding
    ids: tuple[str, ...]  # road user of each real row, in row order
    n_controlled: int  # rows 0 .. n_controlled-1 are the controlled CAVs (by id)
    raw: np.ndarray  # (max_entities, F) float64, the features before scaling (+inf where missing)

    def row(self, vid: str) -> int | None:
        """Row of road user ``vid``; None if it is not in the observation."""
        try:
            return self.ids.index(vid)
        except ValueError:
            return None


def paper_ttc(distance: np.ndarray, rel_speed: np.ndarray, eps: float) -> np.ndarray:
    """The paper's TTC_ij = d_ij / max(|v_i - v_j|, eps) [s]: centre distance ``distance`` [m]
    over the norm of the relative velocity ``rel_speed`` [m/s]."""
    return np.asarray(distance, dtype=float) / np.maximum(np.asarray(rel_speed, dtype=float), eps)


def leader_ttc(gap: float, closing_speed: float, eps: float = 1e-6) -> float:
    """Closing-speed TTC [s]: ``gap`` [m] over ``closing_speed`` [m/s] if closing, else +inf."""
    return max(gap, 0.0) / closing_speed if closing_speed > eps else np.inf


def _class_column(view: RoadUsers, rows: np.ndarray, controlled: np.ndarray) -> np.ndarray:
    kind = view.kind[rows]
    col = np.full(len(rows), COLUMN["is_hdv"])
    col[view.is_cav[rows]] = COLUMN["is_cav"]
    col[controlled] = COLUMN["is_controlled_cav"]
    col[kind == Kind.PEDESTRIAN] = COLUMN["is_pedestrian"]
    col[kind == Kind.BICYCLE] = COLUMN["is_cyclist"]
    return col


def observe(
    view: RoadUsers,
    controlled: Sequence[str],
    routes: Mapping[str, Route],
    geometry: SiteGeometry,
    config: ObservationConfig = ObservationConfig(),
    signals: Mapping[str, str] | None = None,
) -> Observation:
    """The centralized observation of ``view`` with the ``controlled`` CAVs' tokens filled
    from their ``routes`` (shared over V2I) and the site ``geometry``; ``signals`` holds the
    junction's traffic-light states (tls id -> state string) where it has any."""
    rsu = geometry.site.config.rsu
    centre = np.asarray(rsu.position, dtype=float)
    reach = config.range_m if config.range_m is not None else rsu.service_radius_m + rsu.observe_ring_m
    index = view.index()
    ctrl = sorted(v for v in set(controlled) if v in index)
    ctrl_rows = [index[v] for v in ctrl]
    dist = np.linalg.norm(view.xy - centre, axis=1) if len(view) else np.zeros(0)
    taken = set(ctrl)
    others = [i for i in np.flatnonzero(dist <= reach) if view.ids[i] not in taken]
    others.sort(key=lambda i: (dist[i], view.ids[i]))
    rows = np.array((ctrl_rows + others)[: config.max_entities], dtype=int)
    n_ctrl = min(len(ctrl_rows), config.max_entities)

    E, F = config.max_entities, N_FEATURES
    raw = np.zeros((E, F))
    n = len(rows)
    if n:
        is_ctrl = np.arange(n) < n_ctrl
        raw[np.arange(n), _class_column(view, rows, is_ctrl)] = 1.0
        vel = view.velocity[rows]
        raw[:n, COLUMN["x"]] = view.xy[rows, 0] - centre[0]
        raw[:n, COLUMN["y"]] = view.xy[rows, 1] - centre[1]
        raw[:n, COLUMN["vx"]] = vel[:, 0]
        raw[:n, COLUMN["vy"]] = vel[:, 1]
        raw[:n, COLUMN["cos_heading"]] = np.cos(view.heading[rows])
        raw[:n, COLUMN["sin_heading"]] = np.sin(view.heading[rows])
        raw[:n, COLUMN["speed"]] = view.speed[rows]
        raw[:n, COLUMN["accel"]] = view.accel[rows]
        raw[:n, COLUMN["length"]] = view.length[rows]
        raw[:n, COLUMN["width"]] = view.width[rows]
        decel = config.comfort_decel_mps2 or geometry.site.config.cav.decel_mps2
        scene = _Scene(view, vel=view.velocity, fp=footprints(view.xy, view.heading, view.length, view.width))
        for k in range(n_ctrl):
            vid = view.ids[rows[k]]
            if vid in routes:
                _cav_features(raw[k], rows[k], scene, routes[vid], geometry, config, decel, signals or {})
    tokens = np.clip(raw / SCALES, -1.0, 1.0).astype(np.float32)
    mask = np.zeros(E, dtype=bool)
    mask[:n] = True
    return Observation(tokens, mask, tuple(view.ids[i] for i in rows), n_ctrl, raw)


@dataclass(frozen=True)
class _Scene:
    """The view with the per-user arrays every CAV's features need, computed once."""

    view: RoadUsers
    vel: np.ndarray  # (n, 2) velocity [m/s]
    fp: np.ndarray  # (n, 4, 2) footprint corners [m]


def _locate(path: PathGeometry, view: RoadUsers, i: int) -> tuple[float, float]:
    """(front bumper's path distance [m], lateral offset of the centre [m]) of road user ``i``."""
    half = view.length[i] / 2.0
    lane = view.lane[i] if view.lane else ""
    s_front = path.lane_s(lane, float(view.lane_pos[i])) if lane else None
    if s_front is None:
        s_centre, offset = path.project(view.xy[i])
        return s_centre + half, offset
    return s_front, path.lateral_offset(view.xy[i], s_front - half)


def distance_to_destination(users: RoadUsers, vid: str, route: Route, geometry: SiteGeometry) -> float | None:
    """Front bumper of ``vid`` to the end of its ``route`` along the lanes [m]; None if not in ``users``."""
    i = users.index().get(vid)
    if i is None:
        return None
    path = geometry.path(route, users.lane[i] if users.lane else None)
    if path is None:
        return None
    return max(path.length_m - _locate(path, users, i)[0], 0.0)


def _cav_features(out: np.ndarray, i: int, scene: _Scene, route: Route, geometry: SiteGeometry,
                  config: ObservationConfig, decel: float, signals: Mapping[str, str]) -> None:
    """Fill the ego, interaction and road columns of controlled CAV ``i``'s raw token ``out``."""
    C = COLUMN
    view = scene.view
    path = geometry.path(route, view.lane[i] if view.lane else None)
    if path is None:
        return
    xy, h, v, length = view.xy[i], float(view.heading[i]), float(view.speed[i]), float(view.length[i])
    fwd = np.array([np.cos(h), np.sin(h)])
    left = np.array([-fwd[1], fwd[0]])

    # road geometry and navigation
    s_front, offset = _locate(path, view, i)
    s_centre, s_rear = s_front - length / 2.0, s_front - length
    waypoint = path.point(s_centre + config.waypoint_lookahead_m)
    to_wp = waypoint - xy
    bearing = np.arctan2(to_wp[1], to_wp[0]) if np.hypot(*to_wp) > 1e-3 else path.tangent_heading(s_centre)
    out[C["heading_error"]] = wrap_angle(bearing - h)
    out[C["lateral_offset"]] = offset
    out[C["dist_to_destination"]] = max(path.length_m - s_front, 0.0)
    out[C["curvature"]] = path.curvature(s_centre, config.curvature_window_m)
    out[C["right_of_way"]] = float(right_of_way(path.next_movement(s_rear), signals))
    area = path.next_conflict(s_front, s_rear)
    d_conflict = max(area[0] - s_front, 0.0) if area is not None else np.inf
    out[C["dist_conflict"]] = d_conflict
    out[C["stop_margin"]] = d_conflict - stopping_distance(v, decel)
    out[C["in_intersection"]] = float(any(p.s_entry < s_front and s_rear < p.s_exit for p in path.movements))
    out[C["speed_limit"]] = path.speed_limit(s_front)

    # interactions with every other road user the RSU sees
    others = np.delete(np.arange(len(view)), i)
    out[C["critical_ttc"]] = out[C["min_gap"]] = out[C["ttc_leader"]] = np.inf
    if not len(others):
        return
    rel = view.xy[others] - xy  # (m, 2)
    dist = np.linalg.norm(rel, axis=1)
    rel_v = scene.vel[others] - scene.vel[i]  # (m, 2)
    ahead, lateral = rel @ fwd, rel @ left

    near = dist <= config.neighbour_radius_m
    out[C["n_neighbours"]] = float(near.sum())
    if near.any():
        cand = np.flatnonzero(near)
        ttc = paper_ttc(dist[cand], np.linalg.norm(rel_v[cand], axis=1), config.ttc_eps_mps)
        k = cand[np.argmin(ttc)]
        out[C["critical_dx"]], out[C["critical_dy"]] = ahead[k], lateral[k]
        out[C["critical_ttc"]] = ttc.min()
        gaps = pairwise_gap(scene.fp[[i]], scene.fp[others[cand]])[0]
        k = cand[np.argmin(gaps)]
        out[C["min_gap"]] = gaps.min()
        out[C["rel_speed_nearest"]] = rel_v[k] @ fwd

    in_lane = (ahead > 0) & (ahead <= config.leader_range_m) & (np.abs(lateral) <= config.leader_lateral_m)
    if in_lane.any():
        k = np.flatnonzero(in_lane)[np.argmin(ahead[in_lane])]
        gap = ahead[k] - (length + view.length[others[k]]) / 2.0
        out[C["ttc_leader"]] = leader_ttc(gap, -(rel_v[k] @ fwd))
