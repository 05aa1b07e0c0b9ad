"""The paths road users will follow, for the path-aware TTC (DESIGN.md, "Metrics").

A :class:`Path` is a polyline in travel order with arc lengths, extended far
along its first and last segments so that a position before its start or past
its end is extrapolated straight. Its arc length 0 is the start of the road
user's current lane (or, for a straight path, an arbitrary point behind it).

:class:`RoutePaths` builds them from ground truth (the metrics are the
experimenter's view, not the twin's):

- a vehicle (car, bus, bicycle) follows its route: its current lane, then the
  connections to the next route edges, through their junction-internal lanes
  (``via`` lanes, chained), so a turning car follows its turn. Where its lane
  has no connection to the next route edge (it has a lane change to make), the
  path ends with that lane (then straight on): where and when the lane change
  happens is the driver's choice, so it is not predicted; once the vehicle is
  on the new lane, that lane's path takes over. (SUMO's SSM device does the
  same: vehicles on adjacent lanes are not in conflict until one changes lane.)
  Behind the current lane the path runs back over the lanes the vehicle came
  by (its route's edges before it, through the junction's internal lanes),
  so a car whose front has just left a turn still has its rear on the turn,
  as SUMO places it (its further lanes), not on a straight line back along
  the new lane;
- a person follows its current lane (sidewalk or crossing) in the direction it
  walks, then straight on; on a walking area (no line to follow) straight
  along its heading.

Each path is built once per (road user, lane) and cached. Crosswalks a vehicle
path runs over are listed with the arc length where the path enters them (for
the pedestrian-yielding measure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString

_FAR_M = 1.0e4  # the straight extension beyond a path's ends [m]
_STRAIGHT_TOL = 1e-6  # |sin| of the angle between segments still counted as one straight line


@dataclass(frozen=True)
class Crosswalk:
    """A pedestrian crossing of the net."""

    lane_id: str  # its (only) lane, ":<junction>_c<k>_0"
    polygon: shapely.Polygon  # the lane's area (shape buffered by half its width, flat ends)


@dataclass(frozen=True)
class Path:
    """A road user's path ahead, in travel order."""

    xy: np.ndarray  # (k, 2) points, first and last far out along the end segments [m]
    s: np.ndarray  # (k,) arc length of each point, 0 at the start of the current lane [m]
    lanes: tuple[str, ...] = ()  # lanes it runs over, current first (internal lanes included)
    behind: tuple[str, ...] = ()  # lanes behind the current one that the path runs back over, nearest first
    reverse: bool = False  # a person walking against its lane's direction: arc length runs backwards
    crosswalks: tuple[tuple[str, float], ...] = ()  # (crosswalk lane, arc length where the path enters it)
    lane_geom_factor: float = 1.0  # shape length / SUMO length of the current lane (positions are scaled)
    lane_length_m: float = 0.0  # SUMO length of the current lane [m]
    follow: bool = True  # False for a straight line along the heading (no lane to follow)
    # (k,) int, the straight run of the segment that starts at each point (the last point: its segment's):
    # consecutive segments in one direction share a run, so a stretch of the path is straight when its
    # two ends lie on one run
    runs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int), repr=False)

    def front_s(self, lane_pos_m: float, length_m: float, is_person: bool) -> float:
        """Arc length of the front of a road user at SUMO lane position ``lane_pos_m``.

        SUMO places vehicles by their front bumper and persons by their centre.
        """
        s = lane_pos_m * self.lane_geom_factor
        if self.reverse:
            s = self.lane_length_m * self.lane_geom_factor - s
        return s + (length_m / 2.0 if is_person else 0.0)


def polyline_path(points: np.ndarray, **fields: Any) -> Path:
    """A :class:`Path` through ``points`` (k >= 2, repeats dropped), extended far at both ends."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
    pts = pts[keep]
    if len(pts) < 2:
        raise ValueError("a path needs two distinct points")
    d0 = (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
    d1 = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
    xy = np.concatenate([pts[:1] - _FAR_M * d0, pts, pts[-1:] + _FAR_M * d1])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]) - _FAR_M
    return Path(xy=xy, s=s, runs=_straight_runs(xy), **fields)


def _straight_runs(xy: np.ndarray) -> np.ndarray:
    """(k,) run of each point's segment: a new run starts where a segment turns from its run's first."""
    seg = np.diff(xy, axis=0)
    unit = seg / np.linalg.norm(seg, axis=1, keepdims=True)
    runs = np.zeros(len(xy), dtype=int)
    ref, run = unit[0], 0
    for i, d in enumerate(unit):  # a few dozen segments, once per path
        if abs(d[0] * ref[1] - d[1] * ref[0]) > _STRAIGHT_TOL or d @ ref < 0:
            ref, run = d, run + 1
        runs[i] = run
    runs[-1] = runs[-2]
    return runs


def straight_path(xy: np.ndarray, heading: float) -> Path:
    """A straight line through ``xy`` along ``heading``, arc length 0 at ``xy`` (translation only)."""
    h = np.array([math.cos(heading), math.sin(heading)])
    xy = np.asarray(xy, dtype=float).reshape(2)
    # polyline_path(np.stack([xy, xy + h])) built directly (one per unknown path and step)
    return Path(xy=xy + np.array([-_FAR_M, 0.0, 1.0, 1.0 + _FAR_M])[:, None] * h,
                s=np.array([-_FAR_M, 0.0, 1.0, 1.0 + _FAR_M]), runs=np.zeros(4, dtype=int), follow=False)


class RoutePaths:
    """Ground-truth paths of the road users of a running simulation (see the module docstring).

    ``net`` is the site's sumolib net (internal lanes and crossings
    included); ``sim`` the :class:`~v2i2v.sim.simulation.Simulation` (started
    by the time paths are asked for), asked for a vehicle's route
    (``route_edges``, ``route_index``) when it enters a lane; ``length_m`` how far ahead a vehicle path
    reaches, ``behind_m`` how far behind the start of its current lane (at least the longest vehicle).
    """

    def __init__(self, net: Any, sim: Any, length_m: float = 250.0, behind_m: float = 25.0) -> None:
        self.net = net
        self.sim = sim
        self.length_m = float(length_m)
        self.behind_m = float(behind_m)
        self._cache: dict[str, tuple[tuple[str, bool], Path | None]] = {}
        # built paths by what they are built from (a person's: its lane and direction; a vehicle's: its
        # lane and the route edges before and after it), shared by the road users that have the same: they
        # are the same path, and building one (shapely's crosswalk test) costs more than a step's metrics
        self._built: dict[tuple[Any, ...], Path | None] = {}
        self._direction: dict[str, tuple[float, float]] = {}  # lane -> its shape's end minus its start
        self.crosswalks = tuple(
            Crosswalk(lane.getID(), LineString(lane.getShape()).buffer(lane.getWidth() / 2.0, cap_style="flat"))
            for edge in net.getEdges(withInternal=True) if edge.getFunction() == "crossing"
            for lane in edge.getLanes()
        )
        self._crosswalk_polys = np.array([c.polygon for c in self.crosswalks], dtype=object)
        shapely.prepare(self._crosswalk_polys)

    def path(self, uid: str, is_person: bool, lane_id: str, heading: float) -> Path | None:
        """The path of road user ``uid`` now on ``lane_id`` (for a person, the lane id
        SUMO reports for it), or None where none can be built (the caller goes straight)."""
        reverse = False
        if is_person and lane_id:
            reverse = self._walks_backwards(lane_id, heading)
        key = (lane_id, reverse)
        hit = self._cache.get(uid)
        if hit is not None and hit[0] == key:
            return hit[1]
        try:
            path = self._person_path(lane_id, reverse) if is_person else self._vehicle_path(uid, lane_id)
        except (KeyError, ValueError):
            path = None  # a lane the net does not hold (or a degenerate one): straight on
        self._cache[uid] = (key, path)
        return path

    def paths_of(self, uids: list[str], is_person: list[bool], lane_ids: list[str],
                 headings: list[float]) -> list[Path | None]:
        """:meth:`path` of each road user (None where its lane is ""), a vehicle's cached one
        looked up here directly (the common case, once per road user and step)."""
        cache, out = self._cache, []
        for uid, person, lane, heading in zip(uids, is_person, lane_ids, headings):
            if not lane:
                out.append(None)
                continue
            if not person:
                hit = cache.get(uid)
                if hit is not None and hit[0][0] == lane and not hit[0][1]:  # key (lane, False), as path() has it
                    out.append(hit[1])
                    continue
            out.append(self.path(uid, person, lane, heading))
        return out

    def retain(self, ids: set[str] | frozenset[str]) -> None:
        """Forget the paths of road users not in ``ids`` (those that left)."""
        for uid in [u for u in self._cache if u not in ids]:
            del self._cache[uid]

    # -- building ------------------------------------------------------------------------------

    def _lane(self, lane_id: str) -> Any:
        try:
            return self.net.getLane(lane_id)
        except (KeyError, ValueError, IndexError) as exc:  # sumolib's errors for a lane it does not hold
            raise KeyError(lane_id) from exc

    def _walks_backwards(self, lane_id: str, heading: float) -> bool:
        if lane_id.startswith(":") and "_w" in lane_id:
            return False  # a walking area has no direction
        d = self._direction.get(lane_id)
        if d is None:
            shape = np.asarray(self._lane(lane_id).getShape(), dtype=float)
            d = self._direction[lane_id] = tuple((shape[-1] - shape[0]).tolist())
        return bool(d[0] * math.cos(heading) + d[1] * math.sin(heading) < 0)

    def _person_path(self, lane_id: str, reverse: bool) -> Path | None:
        key = ("person", lane_id, reverse)
        if key not in self._built:
            self._built[key] = self._build_person_path(lane_id, reverse)
        return self._built[key]

    def _build_person_path(self, lane_id: str, reverse: bool) -> Path | None:
        lane = self._lane(lane_id)
        if lane.getEdge().getFunction() == "walkingarea":
            return None
        shape = np.asarray(lane.getShape(), dtype=float)
        factor = _geom_factor(lane)
        if reverse:
            shape = shape[::-1]
        return polyline_path(shape, lanes=(lane_id,), reverse=reverse, lane_geom_factor=factor,
                             lane_length_m=lane.getLength())

    def _vehicle_path(self, vid: str, lane_id: str) -> Path:
        route = self.sim.route_edges(vid)
        index = self.sim.route_index(vid)
        ahead = tuple(route[index + 1:]) if index >= 0 else ()
        # the route edges behind the current lane, nearest first (on an internal lane SUMO's route
        # index is still the edge it came from)
        came = route[:index + 1] if lane_id.startswith(":") else route[:index]
        behind = tuple(reversed(came)) if index >= 0 else ()
        key = ("vehicle", lane_id, ahead, behind)
        path = self._built.get(key)
        if path is None:
            path = self._built[key] = self._build_vehicle_path(lane_id, list(ahead), behind)
        return path

    def _build_vehicle_path(self, lane_id: str, ahead: list[str], behind: tuple[str, ...] = ()) -> Path:
        lane = self._lane(lane_id)
        lanes, shapes, total = [lane_id], [np.asarray(lane.getShape(), dtype=float)], _shape_length(lane.getShape())
        current = lane
        while total < self.length_m:
            nxt = self._next_lane(current, ahead)
            if nxt is None or nxt.getID() in lanes:
                break
            current = nxt
            if current.getEdge().getFunction() != "internal" and ahead and current.getEdge().getID() == ahead[0]:
                ahead.pop(0)
            lanes.append(current.getID())
            shapes.append(np.asarray(current.getShape(), dtype=float))
            total += _shape_length(current.getShape())
        path = polyline_path(np.concatenate(shapes), lanes=tuple(lanes), lane_geom_factor=_geom_factor(lane),
                             lane_length_m=lane.getLength())
        path = _with_crosswalks(path, self)
        back = self._lanes_behind(lane, behind)
        if not back:
            return path
        # the same path ahead (its crosswalks too, all ahead of the current lane's start), with the lanes
        # behind put in front of it; arc length 0 stays at the current lane's start
        back_shapes = [np.asarray(b.getShape(), dtype=float) for b in reversed(back)]
        full = polyline_path(np.concatenate(back_shapes + shapes), lanes=path.lanes,
                             behind=tuple(b.getID() for b in back), crosswalks=path.crosswalks,
                             lane_geom_factor=path.lane_geom_factor, lane_length_m=path.lane_length_m)
        start = _shape_length(np.concatenate(back_shapes + [shapes[0][:1]]))  # to the current lane's first point
        return replace(full, s=full.s - start)

    def _lanes_behind(self, lane: Any, behind: tuple[str, ...]) -> list[Any]:
        """The lanes a vehicle on ``lane`` came by, nearest first, back over the route edges ``behind``
        (nearest first) until they cover ``behind_m``; [] where none is known (the first route edge)."""
        out: list[Any] = []
        edges, need, current = list(behind), self.behind_m, lane
        while need > 0 and edges:
            internal = current.getEdge().getFunction() == "internal"
            came = [c for c in current.getIncoming(onlyDirect=not internal) if _origin_edge(c) == edges[0]]
            if not came:
                break
            current = came[0]
            if current.getEdge().getFunction() != "internal":
                edges.pop(0)
            out.append(current)
            need -= _shape_length(current.getShape())
        return out

    def _next_lane(self, lane: Any, ahead: list[str]) -> Any | None:
        """The lane after ``lane`` on the way to the route edges ``ahead``."""
        if lane.getEdge().getFunction() == "internal":
            out = [c for c in lane.getOutgoing() if not ahead or c.getToLane().getEdge().getID() in (ahead[0],)
                   or c.getToLane().getEdge().getFunction() == "internal"]
            out = out or lane.getOutgoing()
            return out[0].getToLane() if out else None
        if not ahead:
            return None
        target = ahead[0]
        conns = [c for c in lane.getOutgoing() if c.getTo().getID() == target]
        if not conns:  # a lane change still to make: where and when is the driver's choice, not predicted
            return None
        via = conns[0].getViaLaneID()
        return self._lane(via) if via else conns[0].getToLane()


def _with_crosswalks(path: Path, paths: RoutePaths) -> Path:
    """``path`` with the crosswalks its real part (not the far extensions) runs over."""
    if not len(paths.crosswalks):
        return path
    line = LineString(path.xy[1:-1])
    hits = shapely.intersects(paths._crosswalk_polys, line).nonzero()[0]
    found = []
    for k in hits.tolist():
        inter = line.intersection(paths.crosswalks[k].polygon)
        coords = shapely.get_coordinates(inter)
        if len(coords):
            entry = min(line.project(shapely.Point(c)) for c in coords)
            found.append((paths.crosswalks[k].lane_id, float(entry + path.s[1])))
    if not found:
        return path
    return replace(path, crosswalks=tuple(sorted(found, key=lambda c: c[1])))


def _origin_edge(lane: Any) -> str | None:
    """The normal edge a lane is reached from: its own for a normal lane; for an internal lane, the edge of
    the lane its connection starts at (back over a chain of internal lanes); None if it has none."""
    for _ in range(8):  # a chain of internal lanes is a few long
        if lane.getEdge().getFunction() != "internal":
            return lane.getEdge().getID()
        came = lane.getIncoming()
        if not came:
            return None
        lane = came[0]
    return None


def _shape_length(shape: Any) -> float:
    pts = np.asarray(shape, dtype=float)
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def _geom_factor(lane: Any) -> float:
    length = lane.getLength()
    return _shape_length(lane.getShape()) / length if length > 0 else 1.0
