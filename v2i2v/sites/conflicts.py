"""Conflict areas of a site's junctions, and where a vehicle's path meets them.

A *movement* is one connection through a junction: a vehicle connection with
its chain of internal lanes (``:J_5_0`` then, after an internal junction,
``:J_13_0``), or a pedestrian crossing. Its *footprint* is the chain's
centreline buffered by half the lane width. Two movements conflict where SUMO
says their links are foes, where they lead into the same lane (merging), or
where a vehicle movement leaves or enters an edge a crossing crosses; their
*conflict area* is the intersection of the two footprints.

Where along a path an area lies (its *span*) is measured with narrower bands, a
vehicle's width plus a margin (:data:`VEHICLE_HALF_WIDTH_M`) around each
centreline: lane-wide footprints of two lanes that meet at a shallow angle
overlap far upstream of where two vehicles on them could touch, and SUMO's
waiting position inside a junction (before an internal junction) lies in that
stretch. An area whose bands do not overlap is on no path.

Distances along a path are geometric, in metres along the lanes' shapes; a
SUMO lane position converts with the lane's shape-to-length ratio
(:meth:`LanePath.front_s`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from v2i2v.sites.site import Site

ConflictKind = Literal["crossing", "merging", "pedestrian"]

MIN_AREA_M2 = 0.1
"""Footprint overlaps smaller than this [m^2] are touching edges, not conflicts."""

VEHICLE_HALF_WIDTH_M = 1.15
"""Half-width of the band a vehicle sweeps along a centreline, for spans [m] (1.8 m car, 0.25 m margin a side)."""


@dataclass(frozen=True)
class ConflictArea:
    """Where two movements' footprints overlap."""

    id: str  # unique id: the two movements' first lanes, joined by "|"
    lanes: tuple[str, str]  # first internal lane of each movement (vehicle first; the crossing lane second)
    polygon: Polygon  # the overlap in net coordinates [m]
    kind: ConflictKind  # crossing paths, merging into one lane, or a pedestrian crossing
    junction: str = ""  # id of the junction


@dataclass(frozen=True)
class Movement:
    """One connection through a junction (or a pedestrian crossing)."""

    junction: str  # junction id
    link_index: int  # SUMO's link index in the junction's request matrix
    from_lane: str  # lane before the junction (a walking area for a crossing)
    to_lane: str  # lane after the junction (a walking area for a crossing)
    lanes: tuple[str, ...]  # internal lanes in driving order (the crossing lane for a crossing)
    line: LineString  # centreline through the junction [m]
    footprint: Polygon  # centreline buffered by half the lane width [m]
    band: Polygon  # what a vehicle on it sweeps (the footprint for a crossing) [m]
    is_crossing: bool  # a pedestrian crossing
    crossed_edges: frozenset[str] = frozenset()  # edges a crossing crosses
    direction: str = ""  # SUMO's link direction: s(traight), l(eft), r(ight), t(urn), L / R (partly)

    @property
    def id(self) -> str:
        return self.lanes[0]


@dataclass(frozen=True)
class Crossing:
    """A pedestrian crossing as a straight strip, for quick point tests."""

    lane: str  # crossing lane id
    start: np.ndarray  # (2,) first point of the centreline [m]
    direction: np.ndarray  # (2,) unit vector along the centreline [-]
    length_m: float  # centreline length [m]
    width_m: float  # strip width [m]
    areas: tuple[tuple[int, float, float], ...]  # (area index, s_in, s_out) along the centreline [m]


@dataclass(frozen=True)
class LanePath:
    """A vehicle's lanes from the start of its current lane on, with the conflict areas on them."""

    lanes: tuple[str, ...]  # lane ids in driving order, the current lane first
    starts: tuple[float, ...]  # distance of each lane's start from the path start [m]
    scales: tuple[float, ...]  # each lane's shape length over its SUMO length [-]
    speeds: tuple[float, ...]  # each lane's speed limit [m/s]
    length_m: float  # total length [m]
    areas: tuple[tuple[int, float, float], ...]  # (area index, s_in, s_out) from the path start, by s_in [m]
    entries: tuple[tuple[float, str], ...]  # (stop-line distance [m], first internal lane) of each movement
    area_index: np.ndarray  # (m,) int, ``areas``' area indices, as an array
    area_in: np.ndarray  # (m,) ``areas``' s_in [m]
    area_out: np.ndarray  # (m,) ``areas``' s_out [m]
    first_in: float  # smallest s_in, inf without areas [m]
    last_out: float  # largest s_out, -inf without areas [m]
    turn: str = ""  # link direction of the first movement on the path ("" without one)

    def front_s(self, lane_pos: float) -> float:
        """Path distance [m] of a point ``lane_pos`` [m, SUMO lane position] along the first lane."""
        return lane_pos * self.scales[0]

    def lane_s(self, lane: str, lane_pos: float) -> float | None:
        """Path distance [m] of ``lane_pos`` on ``lane``; None if the lane is not on the path."""
        try:
            i = self.lanes.index(lane)
        except ValueError:
            return None
        return self.starts[i] + lane_pos * self.scales[i]


def _shape_line(points: Sequence[Sequence[float]]) -> LineString | None:
    pts = [tuple(p[:2]) for p in points]
    dedup = [pts[0]] if pts else []
    for p in pts[1:]:
        if np.hypot(p[0] - dedup[-1][0], p[1] - dedup[-1][1]) > 1e-6:
            dedup.append(p)
    return LineString(dedup) if len(dedup) >= 2 else None


def _pieces(geom, min_area: float) -> list[Polygon]:
    """The polygons of ``geom`` of at least ``min_area`` [m^2]."""
    return [g for g in getattr(geom, "geoms", [geom]) if isinstance(g, Polygon) and g.area >= min_area]


def _span(line: LineString, poly) -> tuple[float, float]:
    """[s_in, s_out] of ``poly`` projected on ``line`` [m]."""
    coords = np.concatenate([np.asarray(g.exterior.coords) for g in getattr(poly, "geoms", [poly])])
    s = shapely.line_locate_point(line, shapely.points(coords))
    return float(s.min()), float(s.max())


class ConflictMap:
    """Movements, conflict areas and cached vehicle paths of one net."""

    def __init__(self, net) -> None:
        self.net = net
        self.movements: dict[str, Movement] = {}  # first lane -> movement
        self._chain_pos: dict[str, tuple[Movement, int, float]] = {}  # lane -> (movement, index, offset [m])
        self._lane_len: dict[str, float] = {}  # shape length [m]
        self._lines: dict[str, LineString | None] = {}
        self._neighbours: dict[str, tuple[str, ...]] = {}
        self._build_movements()
        self.areas: list[ConflictArea] = []
        self.by_lane: dict[str, list[ConflictArea]] = {}
        self._spans: dict[str, list[tuple[int, float, float]]] = {m: [] for m in self.movements}
        self._swept: dict[int, Polygon] = {}  # area index -> the part two vehicles' bands share
        # movement -> (sibling from the same lane, how far along the sibling the two still share road [m])
        self.siblings: dict[str, list[tuple[str, float]]] = {m: [] for m in self.movements}
        self._build_areas()
        self.crossings: list[Crossing] = self._build_crossings()
        self._paths: dict[tuple[tuple[str, ...], str], LanePath | None] = {}
        self._lane_paths: dict[str, list[LanePath]] = {}
        self._lane_changes: dict[tuple[str, ...], tuple[str, int, float] | None] = {}

    # -- construction ------------------------------------------------------------------------

    def _lane(self, lane_id: str):
        edge_id, _, index = lane_id.rpartition("_")
        if not edge_id or not self.net.hasEdge(edge_id):
            return None
        edge = self.net.getEdge(edge_id)
        try:
            return edge.getLane(int(index))
        except (ValueError, IndexError):
            return None

    def shape_length(self, lane_id: str) -> float:
        if lane_id not in self._lane_len:
            line = _shape_line(self._lane(lane_id).getShape())
            self._lane_len[lane_id] = line.length if line is not None else 0.0
        return self._lane_len[lane_id]

    def _build_movements(self) -> None:
        for node in self.net.getNodes():
            if not node.getInternal():
                continue
            for conn in node.getConnections():
                index = conn.getJunctionIndex()
                if index is None or int(index) < 0:
                    continue
                from_lane, to_lane = conn.getFromLane(), conn.getToLane()
                from_fn, to_fn = from_lane.getEdge().getFunction(), to_lane.getEdge().getFunction()
                if to_fn == "crossing":
                    lanes = [to_lane]
                    after = to_lane.getOutgoing()[0].getToLane() if to_lane.getOutgoing() else to_lane
                    crossed = frozenset(getattr(e, "getID", lambda e=e: e)()
                                        for e in to_lane.getEdge().getCrossingEdges())
                elif from_fn == "" and conn.getViaLaneID():
                    lanes = [self.net.getLane(conn.getViaLaneID())]
                    while True:
                        out = lanes[-1].getOutgoing()
                        if not out or not out[0].getViaLaneID():
                            break
                        lanes.append(self.net.getLane(out[0].getViaLaneID()))
                    after, crossed = to_lane, frozenset()
                else:
                    continue
                points: list = []
                for lane in lanes:
                    points.extend(lane.getShape())
                line = _shape_line(points)
                if line is None:
                    continue
                width = max(lane.getWidth() for lane in lanes)
                mv = Movement(
                    junction=node.getID(), link_index=int(index), from_lane=from_lane.getID(),
                    to_lane=after.getID(), lanes=tuple(lane.getID() for lane in lanes), line=line,
                    footprint=line.buffer(width / 2.0, cap_style="flat"),
                    band=line.buffer(width / 2.0 if to_fn == "crossing" else VEHICLE_HALF_WIDTH_M, cap_style="flat"),
                    is_crossing=to_fn == "crossing",
                    crossed_edges=crossed,
                    direction=conn.getDirection(),
                )
                self.movements[mv.id] = mv
                offset = 0.0
                for k, lane_id in enumerate(mv.lanes):
                    self._chain_pos[lane_id] = (mv, k, offset)
                    offset += self.shape_length(lane_id)

    def _build_areas(self) -> None:
        by_junction: dict[str, list[Movement]] = {}
        for mv in self.movements.values():
            by_junction.setdefault(mv.junction, []).append(mv)
        for junction, mvs in by_junction.items():
            node = self.net.getNode(junction)
            for i, first in enumerate(mvs):
                for second in mvs[i + 1:]:
                    if not (first.is_crossing or second.is_crossing) and first.from_lane == second.from_lane:
                        self._add_siblings(first, second)
                    kind = self._pair_kind(node, first, second)
                    if kind is None:
                        continue
                    a, b = (second, first) if first.is_crossing else (first, second)  # vehicle first
                    pieces = _pieces(a.footprint.intersection(b.footprint), MIN_AREA_M2)
                    swept = a.band.intersection(b.band)
                    for n, piece in enumerate(pieces):
                        suffix = f"#{n}" if len(pieces) > 1 else ""
                        k = len(self.areas)
                        self.areas.append(ConflictArea(
                            id=f"{a.id}|{b.id}{suffix}", lanes=(a.id, b.id), polygon=piece, kind=kind,
                            junction=junction,
                        ))
                        for lane in a.lanes + b.lanes:
                            self.by_lane.setdefault(lane, []).append(self.areas[k])
                        core = _pieces(swept.intersection(piece), 1e-3)
                        if core:
                            self._swept[k] = shapely.union_all(core)
                            for mv in (a, b):
                                self._spans[mv.id].append((k, *_span(mv.line, self._swept[k])))

    def _add_siblings(self, a: Movement, b: Movement) -> None:
        """Movements that leave one lane share road until they diverge: not a conflict
        area, but a vehicle on one is still ahead of a vehicle on the other there."""
        shared = _pieces(a.band.intersection(b.band), MIN_AREA_M2)
        if shared:
            both = shapely.union_all(shared)
            self.siblings[a.id].append((b.id, _span(b.line, both)[1]))
            self.siblings[b.id].append((a.id, _span(a.line, both)[1]))

    @staticmethod
    def _pair_kind(node, a: Movement, b: Movement) -> ConflictKind | None:
        if a.is_crossing and b.is_crossing:
            return None
        try:
            foes = node.areFoes(a.link_index, b.link_index) or node.areFoes(b.link_index, a.link_index)
        except (KeyError, IndexError):
            foes = False
        if a.is_crossing or b.is_crossing:
            cross, veh = (a, b) if a.is_crossing else (b, a)
            edges = {veh.from_lane.rpartition("_")[0], veh.to_lane.rpartition("_")[0]}
            return "pedestrian" if foes or edges & cross.crossed_edges else None
        if a.from_lane == b.from_lane:
            return None
        if a.to_lane == b.to_lane:
            return "merging"
        return "crossing" if foes else None

    def _build_crossings(self) -> list[Crossing]:
        out = []
        for mv in self.movements.values():
            if not mv.is_crossing:
                continue
            lane = self._lane(mv.id)
            coords = np.asarray(mv.line.coords)
            start, end = coords[0], coords[-1]
            length = float(np.hypot(*(end - start)))
            if length < 1e-6:
                continue
            direction = (end - start) / length
            chord = LineString([start, end])
            spans = tuple((k, *_span(chord, self._swept[k])) for k, _, _ in self._spans[mv.id])
            out.append(Crossing(mv.id, start, direction, length, lane.getWidth(), spans))
        return out

    # -- paths -------------------------------------------------------------------------------

    def lane_line(self, lane_id: str) -> LineString | None:
        """A lane's centreline, cached."""
        if lane_id not in self._lines:
            lane = self._lane(lane_id)
            self._lines[lane_id] = _shape_line(lane.getShape()) if lane is not None else None
        return self._lines[lane_id]

    def neighbours(self, lane_id: str) -> tuple[str, ...]:
        """The other lanes of a normal lane's edge that vehicles may use."""
        if lane_id not in self._neighbours:
            lane = self._lane(lane_id)
            out: tuple[str, ...] = ()
            if lane is not None and lane.getEdge().getFunction() == "":
                out = tuple(x.getID() for x in lane.getEdge().getLanes()
                            if x.getID() != lane_id and x.allows("passenger"))
            self._neighbours[lane_id] = out
        return self._neighbours[lane_id]

    def lane_scale(self, lane_id: str) -> float:
        """Shape length over SUMO length of a lane [-] (lane positions -> path distances)."""
        lane = self._lane(lane_id)
        return self.shape_length(lane_id) / lane.getLength() if lane is not None and lane.getLength() > 0 else 1.0

    def lane_change_of(self, path: LanePath) -> tuple[str, int, float] | None:
        """(target lane, direction: +1 towards the higher lane index, path distance where the current
        lane ends [m]) when the path's next movement leaves from another lane of the current edge
        (an acceleration lane that ends, say); None if the path needs no lane change."""
        key = path.lanes[:2]
        if key not in self._lane_changes:
            need = None
            hit = self.movement_of(path.lanes[1]) if len(path.lanes) > 1 and path.lanes[0][0] != ":" else None
            if hit is not None and hit[0].from_lane != path.lanes[0]:
                edge, _, idx = path.lanes[0].rpartition("_")
                t_edge, _, t_idx = hit[0].from_lane.rpartition("_")
                if t_edge == edge:
                    need = (hit[0].from_lane, 1 if int(t_idx) > int(idx) else -1, path.starts[1])
            self._lane_changes[key] = need
        return self._lane_changes[key]

    def movement_of(self, lane_id: str) -> tuple[Movement, int, float] | None:
        """(movement, index in its chain, offset of the lane's start from the movement's start [m])."""
        return self._chain_pos.get(lane_id)

    def route_lanes(self, route_edges: Sequence[str], lane_id: str) -> list[str]:
        """Lanes a vehicle on ``lane_id`` takes along ``route_edges``: its current lane, then
        internal and normal lanes in order. Where the current lane has no connection to the
        next edge, the nearest lane of the same edge that has one stands in for it."""
        edges = list(route_edges)
        hit = self._chain_pos.get(lane_id)
        if hit is not None:
            mv, k, _ = hit
            lanes = list(mv.lanes[k:]) + [mv.to_lane]
            cur = self._lane(mv.to_lane)
        else:
            cur = self._lane(lane_id)
            if cur is None:
                return []
            lanes = [lane_id]
        edge = cur.getEdge().getID()
        if edge not in edges:
            return lanes
        for i in range(edges.index(edge) + 1, len(edges)):
            nxt = edges[i]
            conns = [c for c in cur.getOutgoing() if c.getTo().getID() == nxt]
            if not conns:
                candidates = [
                    (abs(lane.getIndex() - cur.getIndex()), lane.getIndex(), lane)
                    for lane in cur.getEdge().getLanes()
                    if any(c.getTo().getID() == nxt for c in lane.getOutgoing())
                ]
                if not candidates:
                    break
                cur_alt = min(candidates, key=lambda c: c[:2])[2]
                conns = [c for c in cur_alt.getOutgoing() if c.getTo().getID() == nxt]
            if len(conns) > 1 and i + 1 < len(edges):
                onward = [c for c in conns
                          if any(o.getTo().getID() == edges[i + 1] for o in c.getToLane().getOutgoing())]
                conns = onward or conns
            conn = conns[0]
            via = conn.getViaLaneID()
            if via and via in self._chain_pos:
                lanes.extend(self._chain_pos[via][0].lanes)
            elif via:
                lanes.append(via)
            lanes.append(conn.getToLane().getID())
            cur = conn.getToLane()
        return lanes

    def _make_path(self, lanes: Sequence[str]) -> LanePath:
        starts, scales, speeds = [], [], []
        s = 0.0
        areas: dict[int, tuple[float, float]] = {}
        entries = []
        seen: set[str] = set()
        turn = ""
        for lane_id in lanes:
            lane = self._lane(lane_id)
            geom = self.shape_length(lane_id)
            starts.append(s)
            scales.append(geom / lane.getLength() if lane.getLength() > 0 else 1.0)
            speeds.append(lane.getSpeed())
            hit = self._chain_pos.get(lane_id)
            if hit is not None and hit[0].id not in seen:
                mv, k, offset = hit
                seen.add(mv.id)
                turn = turn or mv.direction
                mv_start = s - offset
                if k == 0:
                    entries.append((mv_start, mv.id))
                for area, s_in, s_out in self._spans[mv.id]:
                    areas[area] = (s_in + mv_start, s_out + mv_start)
            s += geom
        ordered = tuple(sorted(((k, a, b) for k, (a, b) in areas.items()), key=lambda t: t[1]))
        return LanePath(
            tuple(lanes), tuple(starts), tuple(scales), tuple(speeds), s, ordered, tuple(entries),
            area_index=np.array([k for k, _, _ in ordered], dtype=int),
            area_in=np.array([a for _, a, _ in ordered], dtype=float),
            area_out=np.array([b for _, _, b in ordered], dtype=float),
            first_in=min((a for _, a, _ in ordered), default=np.inf),
            last_out=max((b for _, _, b in ordered), default=-np.inf),
            turn=turn,
        )

    def path(self, route_edges: Sequence[str], lane_id: str) -> LanePath | None:
        """The cached :class:`LanePath` of a vehicle on ``lane_id`` following ``route_edges``."""
        key = (tuple(route_edges), lane_id)
        if key not in self._paths:
            lanes = self.route_lanes(route_edges, lane_id)
            self._paths[key] = self._make_path(lanes) if lanes else None
        return self._paths[key]

    def lane_paths(self, lane_id: str) -> list[LanePath]:
        """Every path a vehicle of unknown route may take from ``lane_id`` through the next
        junction: one per connection of a normal lane, the rest of the chain on an internal lane."""
        if lane_id not in self._lane_paths:
            hit = self._chain_pos.get(lane_id)
            lane = self._lane(lane_id)
            if lane is None:
                paths = []
            elif hit is not None:
                mv, k, _ = hit
                paths = [self._make_path(list(mv.lanes[k:]) + [mv.to_lane])]
            else:
                paths = []
                for conn in lane.getOutgoing():
                    via = conn.getViaLaneID()
                    if via in self._chain_pos:
                        mv = self._chain_pos[via][0]
                        paths.append(self._make_path([lane_id, *mv.lanes, mv.to_lane]))
                paths = paths or [self._make_path([lane_id])]
            self._lane_paths[lane_id] = paths
        return self._lane_paths[lane_id]


_MAPS: dict[tuple[str, int], ConflictMap] = {}


def conflict_map(site: Site) -> ConflictMap:
    """The :class:`ConflictMap` of a site's net, built once per net file (and version of it)."""
    path = Path(site.net_file).resolve()
    key = (str(path), os.stat(path).st_mtime_ns)
    if key not in _MAPS:
        _MAPS[key] = ConflictMap(site.net)
    return _MAPS[key]


def conflict_areas(site: Site) -> list[ConflictArea]:
    """Every conflict area of every junction of the site."""
    return conflict_map(site).areas


def areas_by_lane(site: Site) -> dict[str, list[ConflictArea]]:
    """Internal (or crossing) lane id -> the conflict areas on its movement."""
    return conflict_map(site).by_lane


def route_lanes(site: Site, route_edges: Sequence[str], lane_id: str) -> list[str]:
    """Lane ids a vehicle on ``lane_id`` takes along ``route_edges``, its current lane first."""
    return conflict_map(site).route_lanes(route_edges, lane_id)


def route_internal_lanes(site: Site, route_edges: Sequence[str], lane_id: str) -> list[str]:
    """The internal lanes among :func:`route_lanes`, in driving order."""
    return [lane for lane in route_lanes(site, route_edges, lane_id) if lane.startswith(":")]


def path_to_conflicts(site: Site, route_edges: Sequence[str], lane_id: str,
                      lane_pos: float) -> list[tuple[ConflictArea, float, float]]:
    """(area, s_enter [m], s_exit [m]) for each conflict area on the vehicle's path, in the
    order it meets them: distances along the path from its front at ``lane_pos`` on
    ``lane_id`` (negative once the front has passed)."""
    m = conflict_map(site)
    path = m.path(route_edges, lane_id)
    if path is None:
        return []
    s0 = path.front_s(lane_pos)
    return [(m.areas[k], s_in - s0, s_out - s0) for k, s_in, s_out in path.areas]
