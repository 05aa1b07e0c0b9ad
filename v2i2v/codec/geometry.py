"""Route geometry the RSU's twin reads its CAV features from: the lane centreline
polyline of a CAV's path, where it meets conflict areas, and who has the right of way.

The lanes of a path and its conflict areas come from
:mod:`v2i2v.sites.conflicts` (one definition of conflict areas for the whole
project); this module adds the centreline as a numpy polyline (points,
tangents, projection, curvature) and the right-of-way reading of each
junction movement. Distances are geometric, in metres along the lanes' shapes
from the start of the vehicle's current lane.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from v2i2v.sites.conflicts import LanePath, conflict_map
from v2i2v.sites.site import Route, Site

_EPS = 1e-9


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class PathMovement:
    """The movement (one connection through a junction) a path takes, with its right of way."""

    s_entry: float  # path distance of the stop line (start of the first internal lane) [m]
    s_exit: float  # path distance where the movement's internal lanes end [m]
    junction: str  # junction id
    first_lane: str  # first internal lane of the movement
    tls: str  # id of the traffic light controlling it ("" if unsignalised)
    tl_index: int  # its index in the traffic light's state string (-1 if unsignalised)
    has_priority: bool  # no vehicle movement of this junction may go before it (static request matrix)


@dataclass(frozen=True)
class PathGeometry:
    """A :class:`~v2i2v.sites.conflicts.LanePath` with its centreline as a polyline."""

    lanes: LanePath
    xy: np.ndarray  # (k, 2) polyline vertices [m]
    s: np.ndarray  # (k,) arc length at each vertex [m]
    heading: np.ndarray  # (k - 1,) heading of each segment [rad]
    movements: tuple[PathMovement, ...]  # junction movements in driving order

    @property
    def length_m(self) -> float:
        return float(self.s[-1])

    def lane_s(self, lane: str, lane_pos: float) -> float | None:
        """Path distance [m] of SUMO lane position ``lane_pos`` on ``lane``; None if off the path."""
        return self.lanes.lane_s(lane, lane_pos)

    def _segment(self, s: float) -> int:
        return int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.heading) - 1))

    def point(self, s: float) -> np.ndarray:
        """(2,) centreline point at path distance ``s`` (clamped to the path) [m]."""
        s = float(np.clip(s, 0.0, self.length_m))
        i = self._segment(s)
        seg = self.s[i + 1] - self.s[i]
        t = (s - self.s[i]) / seg if seg > _EPS else 0.0
        return self.xy[i] + t * (self.xy[i + 1] - self.xy[i])

    def tangent_heading(self, s: float) -> float:
        """Heading of the centreline at ``s`` [rad]."""
        return float(self.heading[self._segment(float(np.clip(s, 0.0, self.length_m)))])

    def curvature(self, s: float, window_m: float) -> float:
        """Mean signed curvature over [s, s + window] [1/m]; positive turning left (CCW)."""
        end = min(s + window_m, self.length_m)
        if end - s < _EPS:
            return 0.0
        return float(wrap_angle(self.tangent_heading(end) - self.tangent_heading(s))) / (end - s)

    def project(self, xy: np.ndarray) -> tuple[float, float]:
        """(path distance [m], signed lateral offset [m], left positive) of the nearest centreline point."""
        a, b = self.xy[:-1], self.xy[1:]
        d = b - a
        dd = np.maximum(np.einsum("kd,kd->k", d, d), _EPS)
        t = np.clip(np.einsum("kd,kd->k", xy - a, d) / dd, 0.0, 1.0)
        foot = a + t[:, None] * d
        dist = np.linalg.norm(xy - foot, axis=1)
        i = int(np.argmin(dist))
        cross = d[i, 0] * (xy[1] - a[i, 1]) - d[i, 1] * (xy[0] - a[i, 0])
        return float(self.s[i] + t[i] * np.sqrt(dd[i])), float(np.copysign(dist[i], cross))

    def lateral_offset(self, xy: np.ndarray, s: float) -> float:
        """Signed lateral offset [m] (left positive) of ``xy`` from the centreline point at ``s``."""
        h = self.tangent_heading(s)
        rel = np.asarray(xy, dtype=float) - self.point(s)
        return float(np.cos(h) * rel[1] - np.sin(h) * rel[0])

    def speed_limit(self, s: float) -> float:
        """Speed limit [m/s] of the lane at path distance ``s``."""
        starts = self.lanes.starts
        i = int(np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(starts) - 1))
        return float(self.lanes.speeds[i])

    def lane_at(self, s: float) -> str:
        """Id of the lane at path distance ``s``."""
        starts = self.lanes.starts
        i = int(np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(starts) - 1))
        return self.lanes.lanes[i]

    def next_conflict(self, s_front: float, s_rear: float) -> tuple[float, float] | None:
        """(s_in, s_out) [m] of the first conflict area the vehicle has not cleared (its rear
        not yet past the area's end); None if none is left."""
        left = np.flatnonzero(self.lanes.area_out > s_rear)
        if not len(left):
            return None
        k = left[np.argmin(self.lanes.area_in[left])]
        return float(self.lanes.area_in[k]), float(self.lanes.area_out[k])

    def next_movement(self, s_rear: float) -> PathMovement | None:
        """The first junction movement the vehicle's rear has not left."""
        for p in self.movements:
            if p.s_exit > s_rear:
                return p
        return None


class SiteGeometry:
    """Path geometry of every CAV route of one site, built lazily and cached per lane."""

    def __init__(self, site: Site) -> None:
        self.site = site
        self.net = site.net
        self.conflicts = conflict_map(site)
        self._paths: dict[tuple[str, str], PathGeometry | None] = {}
        self._by_lanes: dict[tuple[str, ...], PathGeometry] = {}
        self._vehicle_links: dict[str, list] = {}

    def start_lane(self, route: Route) -> str:
        """The lane a vehicle of ``route`` would start on: the first edge's vehicle lane that
        connects to the route's second edge (the median-most one if several)."""
        edge = self.net.getEdge(route.edges[0])
        lanes = [lane for lane in edge.getLanes() if lane.allows("passenger")] or list(edge.getLanes())
        if len(route.edges) > 1:
            onward = [lane for lane in lanes if any(c.getTo().getID() == route.edges[1] for c in lane.getOutgoing())]
            lanes = onward or lanes
        return lanes[-1].getID()

    def path(self, route: Route, lane: str | None) -> PathGeometry | None:
        """Geometry of ``route`` from ``lane`` (the CAV's current lane) on; from the route's start
        if the lane is unknown or not on the route."""
        key = (route.id, lane or "")
        if key not in self._paths:
            self._paths[key] = self._build(route, lane)
        return self._paths[key]

    def _build(self, route: Route, lane: str | None) -> PathGeometry | None:
        lane_path = self.conflicts.path(route.edges, lane) if lane and self._on_route(route, lane) else None
        if lane_path is None:
            lane_path = self.conflicts.path(route.edges, self.start_lane(route))
        if lane_path is None:
            return None
        if lane_path.lanes not in self._by_lanes:
            self._by_lanes[lane_path.lanes] = self._geometry(lane_path)
        return self._by_lanes[lane_path.lanes]

    def _on_route(self, route: Route, lane: str) -> bool:
        hit = self.conflicts.movement_of(lane)
        if hit is not None:
            lane = hit[0].to_lane
        return lane.rpartition("_")[0] in route.edges

    def _geometry(self, lane_path: LanePath) -> PathGeometry:
        points: list[np.ndarray] = []
        for lane_id in lane_path.lanes:
            shape = np.asarray(self.net.getLane(lane_id).getShape(), dtype=float)[:, :2]
            points.append(shape)
        xy = np.concatenate(points)
        keep = np.r_[True, np.linalg.norm(np.diff(xy, axis=0), axis=1) > 1e-6]
        xy = xy[keep]
        if len(xy) < 2:
            xy = np.vstack([xy, xy + [1e-3, 0.0]])
        seg = np.diff(xy, axis=0)
        s = np.r_[0.0, np.cumsum(np.linalg.norm(seg, axis=1))]
        heading = np.arctan2(seg[:, 1], seg[:, 0])
        return PathGeometry(lane_path, xy, s, heading, self._movements(lane_path))

    def _movements(self, lane_path: LanePath) -> tuple[PathMovement, ...]:
        out = []
        for s_entry, first_lane in lane_path.entries:
            hit = self.conflicts.movement_of(first_lane)
            if hit is None:
                continue
            mv = hit[0]
            length = sum(self.conflicts.shape_length(lane) for lane in mv.lanes)
            node = self.net.getNode(mv.junction)
            conn = self._connection(node, mv.link_index)
            tls = conn.getTLSID() if conn is not None else ""
            out.append(PathMovement(
                s_entry=float(s_entry), s_exit=float(s_entry + length), junction=mv.junction,
                first_lane=first_lane, tls=tls or "",
                tl_index=int(conn.getTLLinkIndex()) if tls else -1,
                has_priority=self._has_priority(node, conn),
            ))
        return tuple(out)

    def _links(self, node) -> list:
        """The vehicle connections (with a link index) of a junction."""
        if node.getID() not in self._vehicle_links:
            self._vehicle_links[node.getID()] = [
                c for c in node.getConnections()
                if c.getJunctionIndex() is not None and int(c.getJunctionIndex()) >= 0
                and c.getViaLaneID() and c.getFrom().getFunction() == ""
            ]
        return self._vehicle_links[node.getID()]

    def _connection(self, node, link_index: int):
        for c in self._links(node):
            if int(c.getJunctionIndex()) == link_index:
                return c
        return None

    def _has_priority(self, node, conn) -> bool:
        # Pedestrians on a zebra always go first; the flag reads the vehicle foes only.
        if conn is None:
            return False
        return not any(node.forbids(foe, conn) for foe in self._links(node) if foe is not conn)


def right_of_way(movement: PathMovement | None, signals: Mapping[str, str]) -> bool:
    """Whether the vehicle's next junction movement has priority now: for a signalised movement a
    major green ('G'), else the static request matrix; True when no junction is left."""
    if movement is None:
        return True
    if movement.tls:
        state = signals.get(movement.tls)
        if state is not None and 0 <= movement.tl_index < len(state):
            return state[movement.tl_index] == "G"
    return movement.has_priority
