"""``autoware`` and ``coop-perception``: each CAV drives itself from what it perceives.

:class:`OnboardPlanner` is what a CAV's onboard autonomy stack does alone, in the
manner of Autoware's behaviour planner: it sees only its detections (its own
LiDAR's, or those plus the RSU's broadcast for ``coop-perception``) and knows
only its own route. Each decision it takes the most restrictive of

- IDM car-following on the perceived leader on its path (its route's lanes ahead,
  internal lanes included, or any vehicle whose footprint lies in its corridor
  ahead: a car waiting turned in the junction, one crossing just in front), a
  virtual standing obstacle at each point it must stop at, and a gentle slowdown
  for a lower speed limit ahead;
- gap acceptance at every conflict area of its path against each perceived
  vehicle whose possible paths (all connections of its lane: the CAV does not
  know other routes) share it: arrival and exit predicted at constant speed, the
  CAV goes first only if the foe arrives at least the critical gap after it and
  after it has left, lets the foe pass first if the foe leaves before it arrives,
  and stops before the area otherwise. Priority follows the junction's right of
  way (SUMO's response matrix, and the signal): with priority it does not yield
  to a foe that can still stop for it, only to one already in the junction or
  too close and fast to stop (a CAV of the same planner whose movement yields to
  its own and that stops for it is left to stop, while it still can, wherever it
  is: else two CAVs in the junction each stop for the other, both go once both
  stand, and meet); it stops before the first such area it can still stop
  before: one it is in, or past the point of no return for, it goes on through,
  and beyond it only foes that cannot give way stop it;
- a stop for a pedestrian on, or within reach of and walking onto, a crosswalk of
  its path whose occupancy overlaps its own (it does not stop for one it cannot
  see: that is the point of the baseline);
- red lights (and yellow ones it can stop for comfortably) and full stops at stop
  signs (tokushima's minor road);
- mandatory lane changes where its lane has no connection onward (hyogo's
  acceleration lane, fukuoka's lane drop), made when the target lane's perceived
  gaps are safe (MOBIL's safety criterion; a standing follower does not close in,
  so once it has waited it moves in ahead of one), with a stop before the lane's
  end while they are not.

A deadlock rule breaks a cycle of standing vehicles that each wait for the next
(two CAVs each with its nose in the other's corridor; a CAV waiting for a car that
stands because it yields to the CAV): once every CAV of the cycle has stood
``deadlock_wait_s``, one that has room past the others goes first, creeping: the
one whose movement has the right of way over that of the member it waits for,
else the one waiting longest, else the smallest id. The planner serves every CAV,
so each CAV's wait (whom it stands for) is known to the others; a vehicle it does
not drive (an HDV) is taken to wait for a CAV whose movement it yields to.

SUMO's own checks are off for these CAVs (speed mode 32, lane-change mode 0), so
a foe the planner does not see is a foe it can hit.

Left-hand traffic: a left turn is the short turn into the near lane, a right turn
crosses the opposing traffic. The critical gaps below are the Highway Capacity
Manual's for right-hand traffic with left and right swapped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np
import shapely

from v2i2v.controllers.base import Command, Controller
from v2i2v.controllers.kinematics import IDMParams, stopping_distance, travel_time
from v2i2v.sites.conflicts import ConflictMap, LanePath, conflict_map
from v2i2v.sites.site import Route, Site
from v2i2v.world import Kind, RoadUsers, footprints

ONBOARD_SPEED_MODE = 32
"""SUMO speed mode of a CAV its onboard planner drives: every safety check off."""
ONBOARD_LANE_CHANGE_MODE = 0
"""SUMO lane-change mode of a CAV its onboard planner drives: no lane change of SUMO's own."""
ONBOARD_LATERAL_LIMITS = {
    "laneChangeModel.lcMaxSpeedLatStanding": "0",
    "laneChangeModel.lcMaxSpeedLatFactor": "0.3",
}
"""SUMO sublane parameters of such a CAV: it moves sideways no faster than 0.3 times its speed
(and not at all standing), as a car steers. Without them a commanded lateral move runs at the
full lateral speed whatever the speed, and a car that moved sideways at a crawl keeps the
steep angle SUMO gave it after it stops."""

_RED = frozenset("ru")
_YELLOW = frozenset("yY")
_STANDSTILL_MPS = 0.1  # slower than this the CAV is stopped [m/s]


def _idm(v: float, v0: float, gap: float, dv: float, p: IDMParams) -> float:
    """:func:`~v2i2v.controllers.kinematics.idm_accel` for plain floats (no numpy: the planner
    calls it a few times per CAV and decision, where numpy's overhead would dominate)."""
    free = 1.0 - (max(v, 0.0) / max(v0, 1e-9)) ** p.delta
    if gap == math.inf:
        return p.a_max * free
    s_star = p.min_gap_m + max(0.0, v * p.time_headway_s + v * dv / (2.0 * math.sqrt(p.a_max * p.b_comf)))
    return p.a_max * (free - (s_star / max(gap, 1e-3)) ** 2)


@dataclass(frozen=True)
class AutowareParams:
    """Settings of the onboard planner, with where each default comes from.

    IDM: Treiber, Hennecke & Helbing (2000), "Congested traffic states in empirical
    observations and microscopic simulations", Phys. Rev. E 62: s0 = 2 m, T = 1.6 s
    (1.5 s here), delta = 4; Treiber & Kesting, "Traffic Flow Dynamics" (2013),
    table 11.2 (city traffic: a = 1.0, b = 1.5; typical ranges a 0.8-2.5, b 1-3 m/s^2).

    Critical and follow-up headways: Highway Capacity Manual 2010, exhibit 19-10 (the same
    values in the 6th edition's chapter 20), two-way stop-controlled intersections, base
    values for passenger cars on a two-lane major road:
    major-road left turn 4.1 s / 2.2 s; minor-road right turn 6.2 / 3.3; minor-road
    through 6.5 / 4.0; minor-road left turn 7.1 / 3.5. In left-hand traffic the
    roles of left and right swap: a major-road *right* turn crosses the opposing
    stream (4.1 s), a minor-road *left* turn joins the near lane (6.2 s), a
    minor-road *right* turn crosses both streams (7.1 s).

    Stop margins and creep speed: Autoware Universe behaviour velocity planner defaults
    (autoware_launch, ``intersection.param.yaml``: creep velocity 1.388 m/s;
    ``stop_line.param.yaml``: stop margin 0.5 m, stop duration 1.0 s;
    ``crosswalk.param.yaml``: stop 1.0 m before the crosswalk at the least, pedestrians
    slower than 0.28 m/s are standing, crosswalk attention range 1 m (2 m here, as the
    RSU's FCFS manager)). Autoware's intersection module keeps 2-4 s before and 0-3 s
    after a foe's passage depending on priority; here the critical gap sets the margin
    ahead of a foe with priority and ``pass_margin_s`` (1 s, the post-encroachment time
    under which a crossing counts as a serious conflict) the rest.

    Lane changes: MOBIL's safety criterion, b_safe = 4 m/s^2 (Kesting, Treiber &
    Helbing 2007, "General lane-changing model MOBIL for car-following models",
    Transp. Res. Rec. 1999).
    """

    # car-following (IDM)
    max_accel_mps2: float = 1.5  # IDM maximum acceleration a (capped by the vehicle's) [m/s^2]
    comfort_decel_mps2: float = 2.5  # IDM comfortable deceleration b [m/s^2]
    time_headway_s: float = 1.5  # IDM desired time gap T [s]
    min_gap_m: float = 2.0  # IDM standstill gap s0 [m]
    accel_exponent: float = 4.0  # IDM free-road exponent delta [-]
    lookahead_m: float = 150.0  # leaders, stop lines and conflict areas further along the path are ignored [m]
    speed_limit_decel_mps2: float = 1.0  # braking for a lower speed limit ahead starts when it needs this much [m/s^2]
    # gap acceptance (HCM 2010 exhibit 19-10, left-hand traffic)
    critical_gap_major_turn_s: float = 4.1  # major-road right turn across the opposing stream [s]
    critical_gap_minor_near_turn_s: float = 6.2  # minor-road left turn into the near lane [s]
    critical_gap_minor_through_s: float = 6.5  # minor-road crossing of the major road [s]
    critical_gap_minor_far_turn_s: float = 7.1  # minor-road right turn across both streams [s]
    follow_up_major_turn_s: float = 2.2  # follow-up headway of the same movements, the impatient CAV's floor [s]
    follow_up_minor_near_turn_s: float = 3.3  # [s]
    follow_up_minor_through_s: float = 4.0  # [s]
    follow_up_minor_far_turn_s: float = 3.5  # [s]
    pass_margin_s: float = 1.0  # time between one road user leaving a conflict area and the other entering it [s]
    foe_standstill_mps: float = 0.5  # a foe slower than this outside the area waits: not predicted to come [m/s]
    foe_exit_speed_mps: float = 1.0  # slowest speed assumed for a foe inside an area to leave it [m/s]
    foe_commit_decel_mps2: float = 4.0  # a foe needing more than this to stop before its line is committed [m/s^2]
    max_plan_decel_mps2: float = 4.5  # hardest braking it plans for a vehicle conflict (else it goes on) [m/s^2]
    stop_margin_m: float = 0.5  # distance kept before a stop line or a conflict area [m]
    stop_sign_reach_m: float = 3.0  # a stop this close to a stop line counts as the stop sign's stop [m]
    stop_duration_s: float = 1.0  # how long the CAV stands at a stop sign before it may go [s]
    patience_s: float = 10.0  # after waiting this long at a conflict its critical gap drops to the follow-up [s]
    deadlock_s: float = 20.0  # after waiting this long with nobody in the conflict area it creeps in [s]
    creep_speed_mps: float = 1.388  # speed of that creep [m/s]
    stuck_speed_mps: float = 0.833  # a leader slower than this just past a junction is stuck [m/s]
    stuck_room_m: float = 5.0  # it enters a junction only with this much room behind a stuck leader past it [m]
    # pedestrians
    ped_reach_m: float = 2.0  # a pedestrian this close to a crosswalk and walking onto it is crossing [m]
    ped_radius_m: float = 0.5  # a pedestrian's extent along the crosswalk [m]
    ped_min_speed_mps: float = 0.5  # slowest walking speed assumed for a walking pedestrian [m/s]
    ped_standing_mps: float = 0.28  # slower than this a pedestrian on a crosswalk may go either way [m/s]
    ped_stop_buffer_m: float = 1.0  # distance kept before a crosswalk it stops for [m]
    ped_pass_margin_s: float = 1.5  # time kept between the CAV and a pedestrian at a crosswalk area [s]
    ped_hold_speed_mps: float = 2.0  # slower than this on a crosswalk it holds still for walking pedestrians [m/s]
    ped_horizon_s: float = 30.0  # a standing pedestrian holds its crosswalk this long ahead [s]
    # signals
    yellow_decel_mps2: float = 2.5  # at yellow it stops if it can with this deceleration or less [m/s^2]
    # lane changes (MOBIL safety)
    lc_safe_decel_mps2: float = 4.0  # neither the CAV nor its new follower may need to brake harder [m/s^2]
    lc_min_gap_m: float = 2.0  # bumper gaps to the new leader and follower at least [m]
    lc_end_margin_m: float = 12.0  # it waits this far before the end of a lane it must leave (room to roll) [m]
    lc_lookback_m: float = 80.0  # followers in the target lane are looked for this far back [m]
    lc_duration_s: float = 3.5  # a lane change takes this long (3.25 m at 1 m/s lateral, or 0.3 times the speed) [s]
    lc_standing_gap_m: float = 0.3  # bumper gap to a standing follower it moves in ahead of, having waited [m]
    # leaders off the path's lanes (a car half in its lane, one on a diverging internal lane)
    overlap_margin_m: float = 0.3  # lateral clearance it keeps to a vehicle beside its corridor [m]
    # extra standstill room left to a car changing into its lane ahead, so that it can finish the
    # change (SUMO's drivers want at least their follower's minGap behind them) [m]
    merge_room_m: float = 1.0
    aligned_rad: float = 0.785  # a vehicle heading within this of the path is a leader, not a crossing foe [rad]
    # vehicles off its path's lanes whose footprints lie in its corridor ahead (a car waiting turned in
    # the junction, one crossing just ahead) are obstacles it stops behind (False: only cars aligned
    # with its path are, by their centres)
    footprint_obstacles: bool = True
    footprint_speed_mps: float = 2.0  # ... if slower than this, or still in the corridor when it gets there [m/s]
    # deadlocks: a cycle of standing vehicles each waiting for the next (two CAVs each in the other's
    # way, a CAV waiting for a car that yields to it) is broken by one of them going first
    break_deadlocks: bool = True  # apply the rule (False: they stand until something else moves)
    deadlock_wait_s: float = 2.0  # it looks for a cycle once it has stood this long for vehicles [s]
    deadlock_members: int = 4  # longest cycle looked for [vehicles]
    deadlock_reach_m: float = 5.0  # a standing leader closer than this holds it (is waited for) [m]
    deadlock_margin_m: float = 0.1  # lateral clearance it keeps to the footprints of the cycle it breaks [m]
    # ... and where that leaves it no room (a driver beside it half-way into its lane, waiting for the
    # room it stands in), it first moves sideways in its own lane, away from them, this far at most,
    # until it has that clearance (0: it does not) [m]
    nudge_max_m: float = 0.7


@dataclass
class _Memory:
    """What one CAV's planner remembers between decisions."""

    stop_signs: dict[str, float] = field(default_factory=dict)  # stop-sign entry -> time it stood there [s]
    wait_since: float | None = None  # when it came to a stop for a vehicle conflict [s]
    lc_target: str | None = None  # the lane it is changing to
    lc_wait_since: float | None = None  # when it came to stand waiting to change lanes [s]
    breaking: frozenset[str] = frozenset()  # the vehicles of the wait cycle it goes first through
    # (offset from its lane's centre [m, + towards the higher lane index], its edge, path distance its
    # front reaches when it has passed them [m], the cycle's members) of a move sideways past a wait
    # cycle's footprints (SUMO moves a car sideways only while it rolls: it creeps meanwhile)
    nudge: tuple[float, str, float, frozenset[str]] | None = None
    # it went into the junction on the follow-up headway (it had waited ``patience_s``), and keeps to
    # it until it is past the path's conflict areas
    follow_up: bool = False

    def copy(self) -> "_Memory":
        """A copy to try a decision on."""
        return _Memory(dict(self.stop_signs), self.wait_since, self.lc_target, self.lc_wait_since, self.breaking,
                       self.nudge, self.follow_up)


_WAIT_FRESH_S = 0.5  # a recorded wait older than this is out of date (its CAV left or moved) [s]


@dataclass(frozen=True)
class _Wait:
    """A standing CAV's wait, as its planner recorded it for the others' deadlock checks."""

    on: frozenset[str]  # ids of the vehicles it stands for
    since: float  # when it came to stand for vehicles [s]
    at: float  # when it was recorded [s]
    movement: str  # the movement it is on or enters next ("" none)
    # whether it could go past the standing members of its wait cycle (``deadlock_margin_m`` from their
    # footprints) with nothing else holding it (None: not known yet)
    free: bool | None = None


@dataclass(frozen=True)
class _Shared:
    """A conflict area the ego's path shares with one possible path of a foe."""

    area: int
    ego_in: float  # along the ego's path [m]
    ego_out: float
    foe_in: float  # along the foe's path [m]
    foe_out: float
    ego_yields: bool  # the junction's right of way makes the ego's movement yield to the foe's
    foe_yields: bool  # ... the foe's movement yield to the ego's
    ego_movement: str  # first internal lane of the ego's movement
    foe_movement: str
    ego_entry: float  # stop line of the ego's movement along its path (-inf if it starts inside) [m]
    foe_entry: float  # the foe's [m]


@dataclass(frozen=True)
class _PedArea:
    """A crosswalk area on the ego's path."""

    area: int
    crossing: int  # index into ConflictMap.crossings
    ego_in: float  # [m]
    ego_out: float
    c_in: float  # along the crosswalk [m]
    c_out: float


@dataclass(frozen=True)
class _PathLine:
    """A path's centreline as segments, for projecting points on it."""

    a: np.ndarray  # (m, 2) segment starts [m]
    d: np.ndarray  # (m, 2) segment vectors [m]
    length: np.ndarray  # (m,) [m]
    s0: np.ndarray  # (m,) path distance of each segment's start [m]
    angle: np.ndarray  # (m,) heading of each segment [rad]
    # the same, component by component, for _project (fewer numpy calls on its small arrays)
    ax: np.ndarray  # (m,) a[:, 0]
    ay: np.ndarray  # (m,) a[:, 1]
    dx: np.ndarray  # (m,) d[:, 0]
    dy: np.ndarray  # (m,) d[:, 1]
    length2: np.ndarray  # (m,) length ** 2


@dataclass(frozen=True)
class _Scene:
    """A view's columns as Python lists (scalar math on them is cheaper than numpy on a few rows)."""

    speed: list[float]
    length: list[float]
    width: list[float]
    heading: list[float]
    x: list[float]
    y: list[float]
    lane: tuple[str, ...]
    occupancy: dict[str, list[tuple[float, int]]]  # lane -> (front's lane position [m], row) of each vehicle
    peds: list[int]  # rows of pedestrians
    ids: tuple[str, ...]
    row: dict[str, int]  # id -> row, the ego left out


@dataclass(frozen=True)
class _EgoPath:
    """Everything the planner derives from one (route, lane), computed once."""

    path: LanePath
    lanes: frozenset[str]
    entries: tuple[tuple[float, str, bool, float], ...]  # (stop line [m], first internal lane, stop sign, exit [m])
    ped_areas: tuple[_PedArea, ...]
    lane_change: tuple[str, int, float] | None  # (target lane, direction, end of the current lane [m])
    line: _PathLine
    edge: str  # edge of the first lane


@dataclass(frozen=True)
class _Ego:
    """The ego at one decision."""

    ego: _EgoPath
    s_f: float  # its front along the path [m]
    v: float  # [m/s]
    length: float  # [m]
    width: float  # [m]
    lane_pos: float  # its front's SUMO lane position [m]
    # the middle of its front bumper [m] (on its path, where the centre may lie behind the path's start)
    front_xy: tuple[float, float]
    vid: str  # its id


class OnboardPlanner:
    """One CAV's onboard autonomy stack; a single instance serves every CAV (memory is per id)."""

    def __init__(self, site: Site, step_length_s: float, params: AutowareParams | None = None,
                 signal_state: Callable[[str], str] | None = None) -> None:
        self.site = site
        self.params = p = params or AutowareParams()
        self.step_length_s = step_length_s
        self.signal_state = signal_state
        cav = site.config.cav
        self.idm = IDMParams(a_max=min(p.max_accel_mps2, cav.accel_mps2), b_comf=p.comfort_decel_mps2,
                             min_gap_m=p.min_gap_m, time_headway_s=p.time_headway_s, delta=p.accel_exponent)
        self.a_max = self.idm.a_max
        self.b_plan = min(p.max_plan_decel_mps2, cav.emergency_decel_mps2)
        self.b_emergency = cav.emergency_decel_mps2
        self.v_cap = cav.max_speed_mps
        self.map: ConflictMap = conflict_map(site)
        self._memory: dict[str, _Memory] = {}
        self._waits: dict[str, _Wait] = {}  # standing CAVs' waits for vehicles, by id
        # each CAV's latest plain decision: (ids of the vehicles it stops for, when) [s]
        self._stops_for: dict[str, tuple[frozenset[str], float]] = {}
        self._ego_paths: dict[tuple[str, str], _EgoPath | None] = {}
        self._foes: dict[tuple[int, str], tuple[tuple[LanePath, tuple[_Shared, ...]], ...]] = {}
        self._upstream: dict[str, tuple[tuple[str, float], ...]] = {}
        self._signals: dict[str, str] = {}
        self._signals_at = math.nan
        self._truth: RoadUsers | None = None  # the last snapshot a row was looked up in (held, not an id())
        self._truth_rows: dict[str, int] = {}
        self._crossing_of = {c.lane: i for i, c in enumerate(self.map.crossings)}
        self._crossing_geom = [(float(c.start[0]), float(c.start[1]), float(c.direction[0]), float(c.direction[1]),
                                c.length_m, c.width_m) for c in self.map.crossings]
        self._build_movement_rules()

    # -- static junction knowledge ------------------------------------------------------------

    def _build_movement_rules(self) -> None:
        """Right of way (SUMO's response matrix), stop signs and critical gaps per movement."""
        p = self.params
        self._conn: dict[str, object] = {}  # movement -> its sumolib connection
        self._stop_sign: set[str] = set()
        self._gap: dict[str, tuple[float, float]] = {}  # movement -> (critical gap, follow-up) [s]
        net = self.map.net
        for mv in self.map.movements.values():
            if mv.is_crossing:
                continue
            node = net.getNode(mv.junction)
            conn = next((c for c in node.getConnections() if c.getViaLaneID() == mv.id), None)
            if conn is not None:
                self._conn[mv.id] = conn
            state = conn.getState() if conn is not None else ""
            direction = conn.getDirection() if conn is not None else "s"
            if state == "s":
                self._stop_sign.add(mv.id)
            incoming = [e.getPriority() for e in node.getIncoming() if e.getFunction() == ""]
            major = net.getLane(mv.from_lane).getEdge().getPriority() >= max(incoming, default=0)
            if major:
                gap = (p.critical_gap_major_turn_s, p.follow_up_major_turn_s)
            elif direction in ("l", "L"):
                gap = (p.critical_gap_minor_near_turn_s, p.follow_up_minor_near_turn_s)
            elif direction == "s":
                gap = (p.critical_gap_minor_through_s, p.follow_up_minor_through_s)
            else:
                gap = (p.critical_gap_minor_far_turn_s, p.follow_up_minor_far_turn_s)
            self._gap[mv.id] = gap

    def _yields(self, ego_mv: str, foe_mv: str) -> bool:
        """Whether the junction's right of way (SUMO's response matrix) makes movement ``ego_mv``
        yield to ``foe_mv``."""
        ego, foe = self._conn.get(ego_mv), self._conn.get(foe_mv)
        if ego is None or foe is None:
            return False
        return bool(ego.getJunction().forbids(foe, ego))

    def _ego_path(self, route: Route, lane: str) -> _EgoPath | None:
        key = (route.id, lane)
        if key in self._ego_paths:
            return self._ego_paths[key]
        path = self.map.path(route.edges, lane)
        ego = None
        if path is not None:
            entries = tuple((s, mv, mv in self._stop_sign, s + self.map.movements[mv].line.length)
                            for s, mv in path.entries)
            peds = []
            for k, s_in, s_out in path.areas:
                area = self.map.areas[k]
                if area.kind != "pedestrian" or area.lanes[1] not in self._crossing_of:
                    continue
                ci = self._crossing_of[area.lanes[1]]
                span = next(((a, b) for kk, a, b in self.map.crossings[ci].areas if kk == k), None)
                if span is not None:
                    peds.append(_PedArea(k, ci, s_in, s_out, span[0], span[1]))
            ego = _EgoPath(path, frozenset(path.lanes), entries, tuple(peds), self.map.lane_change_of(path),
                           self._line_of(path), lane.rpartition("_")[0])
        self._ego_paths[key] = ego
        return ego

    def _line_of(self, path: LanePath) -> _PathLine:
        a, d, s0 = [], [], []
        for lane_id, start in zip(path.lanes, path.starts):
            pts = np.asarray([q[:2] for q in self.map.net.getLane(lane_id).getShape()], dtype=float)
            seg = np.diff(pts, axis=0)
            ln = np.hypot(seg[:, 0], seg[:, 1])
            keep = ln > 1e-6
            cum = np.concatenate([[0.0], np.cumsum(ln)])[:-1]
            a.append(pts[:-1][keep])
            d.append(seg[keep])
            s0.append(start + cum[keep])
        a_, d_ = np.concatenate(a), np.concatenate(d)
        length = np.hypot(d_[:, 0], d_[:, 1])
        return _PathLine(a_, d_, length, np.concatenate(s0), np.arctan2(d_[:, 1], d_[:, 0]),
                         np.ascontiguousarray(a_[:, 0]), np.ascontiguousarray(a_[:, 1]),
                         np.ascontiguousarray(d_[:, 0]), np.ascontiguousarray(d_[:, 1]), length ** 2)

    def _foe_paths(self, ego: LanePath, lane: str) -> tuple[tuple[LanePath, tuple[_Shared, ...]], ...]:
        """The possible paths of a vehicle on ``lane`` that share conflict areas with ``ego``, with those areas."""
        key = (id(ego), lane)  # ego is held by self._ego_paths, so its id is never reused
        hit = self._foes.get(key)
        if hit is None:
            hit = self._foes[key] = tuple((fp, sh) for fp in self.map.lane_paths(lane)
                                          if (sh := self._shared_areas(ego, fp)))
        return hit

    def _shared_areas(self, ego: LanePath, foe: LanePath) -> tuple[_Shared, ...]:
        foe_span = {k: (a, b) for k, a, b in foe.areas}
        ego_entries = {mv: s for s, mv in ego.entries}
        foe_entries = {mv: s for s, mv in foe.entries}
        ego_lanes, out = set(ego.lanes), []
        for k, e_in, e_out in ego.areas:
            area = self.map.areas[k]
            if k not in foe_span or area.kind == "pedestrian":
                continue
            a, b = area.lanes
            ego_mv, foe_mv = (a, b) if self._on(a, ego_lanes) else (b, a)
            if ego_mv == foe_mv:  # the same movement: car-following, not a conflict
                continue
            f_in, f_out = foe_span[k]
            out.append(_Shared(k, e_in, e_out, f_in, f_out, self._yields(ego_mv, foe_mv),
                               self._yields(foe_mv, ego_mv), ego_mv, foe_mv,
                               ego_entries.get(ego_mv, -math.inf), foe_entries.get(foe_mv, -math.inf)))
        return tuple(out)

    def _on(self, movement: str, lanes: set[str]) -> bool:
        mv = self.map.movements.get(movement)
        return mv is not None and any(lane in lanes for lane in mv.lanes)

    def _upstream_of(self, lane: str) -> tuple[tuple[str, float], ...]:
        """(lane, distance from its start to ``lane``'s start [m, SUMO lengths]) of the lanes leading into it."""
        if lane in self._upstream:
            return self._upstream[lane]
        net, out = self.map.net, []
        for mv in self.map.movements.values():
            if mv.is_crossing or mv.to_lane != lane:
                continue
            chain = [net.getLane(x).getLength() for x in mv.lanes]
            total, before = sum(chain), 0.0
            for lane_id, length in zip(mv.lanes, chain):
                out.append((lane_id, total - before))
                before += length
            out.append((mv.from_lane, total + net.getLane(mv.from_lane).getLength()))
        self._upstream[lane] = tuple(out)
        return self._upstream[lane]

    # -- per decision ---------------------------------------------------------------------------

    def forget(self, vid: str) -> None:
        """Drop a CAV's memory (it left the network, or someone else drives it now)."""
        self._memory.pop(vid, None)
        self._waits.pop(vid, None)
        self._stops_for.pop(vid, None)

    def _signal(self, lane: str, now: float) -> str:
        if self.signal_state is None:
            return "O"
        if now != self._signals_at:
            self._signals.clear()
            self._signals_at = now
        state = self._signals.get(lane)
        if state is None:
            state = self._signals[lane] = self.signal_state(lane)
        return state

    def _row(self, truth: RoadUsers, vid: str) -> int | None:
        if truth is not self._truth:
            self._truth, self._truth_rows = truth, truth.index()
        return self._truth_rows.get(vid)

    def plan(self, ego_id: str, truth: RoadUsers, view: RoadUsers, route: Route) -> Command:
        """The command of CAV ``ego_id``: its own state from ``truth``, every other road user from ``view``."""
        p, idm = self.params, self.idm
        now = float(truth.time_s)
        i = self._row(truth, ego_id)
        if i is None:
            return Command(-idm.b_comf)
        mem = self._memory.setdefault(ego_id, _Memory())
        v = float(truth.speed[i])
        length = float(truth.length[i])
        lane = truth.lane[i] if truth.lane else ""
        lane_pos = float(truth.lane_pos[i])
        ego = self._ego_path(route, lane) if lane else None
        scene = _scene(view, ego_id)
        if ego is None:  # off its route's lanes: follow its lane at a safe speed
            gap, v_lead = self._lane_leader(scene, lane, lane_pos)
            a = _idm(v, self.v_cap, gap, v - v_lead, idm)
            return Command(float(min(self.a_max, max(-self.b_emergency, a))))
        state = _Ego(ego, ego.path.front_s(lane_pos), v, length, float(truth.width[i]), lane_pos,
                     (float(truth.xy[i, 0] + math.cos(truth.heading[i]) * length / 2.0),
                      float(truth.xy[i, 1] + math.sin(truth.heading[i]) * length / 2.0)), ego_id)
        if mem.nudge is not None and (mem.nudge[1] != ego.edge or state.s_f >= mem.nudge[2]):
            mem.nudge = None  # past them (or off that edge): SUMO's stack centres it again
        if mem.nudge is not None:  # moving sideways past them, it keeps deadlock_margin_m to them and creeps
            passing = frozenset(x for x in mem.nudge[3] if x in scene.row)
            a, lc, _ = self._decide(state, scene, now, mem, relax=passing)
            return self._command(a, lc, mem)
        # Standing members of the wait cycle it is breaking: it goes on past them while they block it.
        breaking = frozenset(x for x in mem.breaking
                             if x in scene.row and scene.speed[scene.row[x]] < _STANDSTILL_MPS)
        if breaking:
            trial = mem.copy()
            a, lc, blockers = self._decide(state, scene, now, trial)
            if blockers & breaking:
                a, lc, _ = self._decide(state, scene, now, mem, relax=breaking)
                return self._command(a, lc, mem)
            self._memory[ego_id] = mem = trial  # they no longer hold it: the cycle is broken
        mem.breaking = frozenset()
        a, lc, blockers = self._decide(state, scene, now, mem)
        self._stops_for[ego_id] = (frozenset(blockers), now)
        if v >= _STANDSTILL_MPS or not blockers:
            self._waits.pop(ego_id, None)
            return self._command(a, lc, mem)
        # Standing for vehicles: recorded for the others' deadlock checks; in a cycle of waits, the
        # member that should goes first.
        old = self._waits.get(ego_id)
        wait = self._waits[ego_id] = _Wait(frozenset(blockers), old.since if old is not None else now, now,
                                           self._movement_ahead(ego, state.s_f, lane))
        if p.break_deadlocks and now - wait.since >= p.deadlock_wait_s - 1e-9:
            cycle = self._cycle(ego_id, state, scene, now)
            if cycle is not None:
                members = frozenset(x for x in cycle[1:] if x in blockers
                                    and scene.speed[scene.row[x]] < _STANDSTILL_MPS)
                _, _, held = self._decide(state, scene, now, mem.copy(), relax=members)
                self._waits[ego_id] = replace(wait, free=not held)  # nothing would hold it past them
                if self._mover(cycle, scene) == ego_id:
                    mem.breaking = members
                    a, lc, _ = self._decide(state, scene, now, mem, relax=members)
                elif held and mem.nudge is None and p.nudge_max_m > 0.0:
                    mem.nudge = self._nudge(state, scene, members, lane)
        return self._command(a, lc, mem)

    def _command(self, a: float, lc: int, mem: _Memory) -> Command:
        return Command(float(min(self.a_max, max(-self.b_emergency, a))), lc,
                       offset_m=mem.nudge[0] if mem.nudge is not None else None)

    def _nudge(self, st: _Ego, scene: _Scene, members: frozenset[str],
               lane: str) -> tuple[float, str, float, frozenset[str]] | None:
        """The move sideways (see :attr:`_Memory.nudge`) within its lane that clears, by
        ``deadlock_margin_m``, the footprints of the standing ``members`` of a wait cycle that reach
        into its corridor from a neighbouring lane of its edge (all from one side); None if there
        are none, or its lane leaves no room for the move."""
        p = self.params
        if not lane or lane[0] == ":":
            return None
        edge, _, index = lane.rpartition("_")
        rows = [scene.row[x] for x in sorted(members) if x in scene.row
                and scene.lane[scene.row[x]].rpartition("_")[0] == edge and scene.lane[scene.row[x]] != lane]
        sides = {int(scene.lane[r].rpartition("_")[2]) < int(index) for r in rows}
        if len(sides) != 1:
            return None
        direction = 1.0 if sides.pop() else -1.0  # away from them: + towards the higher lane index
        s_pts, lat, _ = _project(st.ego.line, np.vstack([_outlines(scene, rows), [st.front_xy]]))
        lat_ego, s_pts, lat = float(lat[-1]), s_pts[:-1], lat[:-1]
        alongside = (s_pts > st.s_f - st.length) & (s_pts < st.s_f + p.deadlock_reach_m)
        if not alongside.any():
            return None
        reach = float(np.abs(lat[alongside] - lat_ego).min())  # their nearest point to its centreline [m]
        need = st.width / 2.0 + p.deadlock_margin_m + 0.05 - reach  # 5 cm more, so the margin test passes
        room = max(0.0, (self.map.net.getLane(lane).getWidth() - st.width) / 2.0)
        if need <= 0.0 or need > min(room, p.nudge_max_m):
            return None
        return direction * need, edge, float(s_pts.max()) + st.length, members

    def _decide(self, st: _Ego, scene: _Scene, now: float, mem: _Memory,
                relax: frozenset[str] = frozenset()) -> tuple[float, int, set[str]]:
        """(acceleration [m/s^2], lane change, ids of the vehicles that hold it back) of one decision.

        ``relax``: standing vehicles of a wait cycle it breaks (it has the right of way among them):
        it does not wait for them at conflict areas, keeps only ``deadlock_margin_m`` to their
        footprints instead of ``overlap_margin_m``, and creeps."""
        p, idm = self.params, self.idm
        ego, s_f, v, length = st.ego, st.s_f, st.v, st.length
        path = ego.path
        v0 = min(self.v_cap, path.speeds[0])
        blockers: set[str] = set()
        a = _idm(v, v0, math.inf, 0.0, idm)
        a = min(a, self._speed_limits(path, s_f, v))
        gap, v_lead, r_lead = self._leader(ego, s_f, v, scene, st.front_xy, st.width, relax)
        if gap < math.inf:
            a = min(a, _idm(v, v0, gap, v - v_lead, idm))
            if v_lead < p.foe_standstill_mps and gap < p.deadlock_reach_m:
                blockers.add(scene.ids[r_lead])
        stops: list[float] = []  # distances from the front at which it must stand [m]
        if self._stop_lines(ego, s_f, v, length, (gap, v_lead), now, mem, stops) and r_lead >= 0:
            blockers.add(scene.ids[r_lead])  # a stuck leader past the junction
        lc = 0
        if ego.lane_change is not None:
            lc, a_lc = self._lane_change(ego, s_f, v, length, v0, scene, st.lane_pos, now, mem)
            a = min(a, a_lc)
        else:
            mem.lc_target = None
        a = min(a, self._pedestrians(ego, s_f, v, length, v0, scene, now, stops))
        a_conf, creep = self._conflicts(ego, s_f, v, length, v0, scene, now, mem, stops, relax, blockers, st.vid)
        a = min(a, a_conf)
        for d in stops:
            a = min(a, self._stop_accel(v, v0, d))
        if creep or relax:
            a = min(a, _idm(v, p.creep_speed_mps, math.inf, 0.0, idm))
        return a, lc, blockers

    # -- deadlocks ------------------------------------------------------------------------------

    def _movement_ahead(self, ego: _EgoPath, s_f: float, lane: str) -> str:
        """The movement it is on, or the next one its path enters ("" if none)."""
        hit = self.map.movement_of(lane)
        if hit is not None:
            return hit[0].id
        return next((mv for s_e, mv, _, _ in ego.entries if s_e > s_f), "")

    def _waits_for(self, x: str, ego_id: str, st: _Ego, scene: _Scene, now: float) -> frozenset[str]:
        """Whom vehicle ``x`` stands for: what its planner recorded (a CAV this planner drives), else,
        for a standing vehicle it does not drive (an HDV), the ego where the junction's right of way
        makes ``x``'s movement yield to the ego's and neither has left their shared area, or where
        ``x`` stands beside it on a neighbouring lane of the ego's edge, its rear behind the ego's
        front and its front ahead of the ego's rear (a driver half-way into the ego's lane, who
        waits for the room the ego stands in: at the end of hyogo's acceleration lane such a pair
        stood for good)."""
        w = self._waits.get(x)
        if w is not None:
            return w.on if now - w.at <= _WAIT_FRESH_S else frozenset()
        r = scene.row.get(x)
        if x in self._memory or r is None or scene.speed[r] >= _STANDSTILL_MPS:
            return frozenset()  # moving, or a CAV of its own that is not waiting for a vehicle
        lane = scene.lane[r]
        if lane in st.ego.lanes:
            return frozenset()  # ahead on its own lanes: a leader waits for others, not for the ego
        pos = next((q for q, rr in scene.occupancy.get(lane, ()) if rr == r), 0.0)
        if lane.rpartition("_")[0] == st.ego.edge and pos - scene.length[r] < st.lane_pos < pos + st.length:
            # beside it on a neighbouring lane (and in its way, or the ego would not wait for it):
            # a SUMO driver half-way into the ego's lane waits for the room the ego stands in
            return frozenset((ego_id,))
        for fp, shared in self._foe_paths(st.ego.path, lane):
            s_foe = fp.front_s(pos)
            for sh in shared:
                ego_in = sh.ego_out - st.s_f + st.length > 0.0  # its rear not past the area yet
                if sh.foe_yields and ego_in and sh.foe_out - s_foe + scene.length[r] > 0.0:
                    return frozenset((ego_id,))
        return frozenset()

    def _cycle(self, ego_id: str, st: _Ego, scene: _Scene, now: float) -> list[str] | None:
        """A cycle of waits through the ego, ego first (each member stands for the next, the last for
        the ego), of at most ``deadlock_members`` members; None if there is none."""
        limit = self.params.deadlock_members
        stack: list[list[str]] = [[ego_id]]
        while stack:
            chain = stack.pop()
            for x in sorted(self._waits_for(chain[-1], ego_id, st, scene, now)):
                if x == ego_id:
                    return chain
                if x not in chain and len(chain) < limit:
                    stack.append(chain + [x])
        return None

    def _mover(self, cycle: list[str], scene: _Scene) -> str | None:
        """Who of a wait cycle's CAVs moves first, once each has stood ``deadlock_wait_s``: of those
        that can (the others' footprints leave them room at ``deadlock_margin_m``), one whose
        movement has the right of way over that of the member it waits for, then the one waiting
        longest, then the smallest id (every CAV of the cycle finds the same one); None if none can."""
        cavs = [k for k, c in enumerate(cycle) if c in self._waits]
        if any(self._waits[cycle[k]].free is None for k in cavs):
            return None

        def key(k: int) -> tuple[bool, float, str]:
            c, nxt = cycle[k], cycle[(k + 1) % len(cycle)]
            mine, theirs = self._waits[c].movement, self._movement_of_id(nxt, scene)
            return (not self._yields(theirs, mine) or self._yields(mine, theirs), self._waits[c].since, c)
        able = [k for k in cavs if self._waits[cycle[k]].free]
        return cycle[min(able, key=key)] if able else None

    def _movement_of_id(self, x: str, scene: _Scene) -> str:
        """The movement vehicle ``x`` is on or enters next, as far as the ego knows ("" unknown)."""
        w = self._waits.get(x)
        if w is not None:
            return w.movement
        r = scene.row.get(x)
        hit = self.map.movement_of(scene.lane[r]) if r is not None else None
        return hit[0].id if hit is not None else ""

    def _speed_limits(self, path: LanePath, s_f: float, v: float) -> float:
        """Braking for a slower lane ahead, once it needs ``speed_limit_decel_mps2``."""
        a = math.inf
        p = self.params
        for start, speed in zip(path.starts[1:], path.speeds[1:]):
            d = start - s_f
            if d > p.lookahead_m:
                break
            if speed < v and d > 0.0:
                need = (speed * speed - v * v) / (2.0 * d)
                if need < -p.speed_limit_decel_mps2:
                    a = min(a, need)
        return a

    def _lane_leader(self, scene: _Scene, lane: str, lane_pos: float) -> tuple[float, float]:
        best, speed = math.inf, 0.0
        for pos, r in scene.occupancy.get(lane, ()):
            if pos > lane_pos and pos - scene.length[r] - lane_pos < best:
                best, speed = pos - scene.length[r] - lane_pos, scene.speed[r]
        return best, speed

    def _leader(self, ego: _EgoPath, s_f: float, ego_v: float, scene: _Scene, ego_front: tuple[float, float],
                ego_width: float, relax: frozenset[str] = frozenset()) -> tuple[float, float, int]:
        """(bumper gap [m], speed along the path [m/s], row) of the nearest perceived vehicle ahead on
        the path: on its lanes; or off them with a heading along the path and a footprint within
        ``overlap_margin_m`` of the ego's own corridor (a car changing into its lane, one on a
        diverging internal lane just ahead); or off them at any heading with its footprint in that
        corridor (a car waiting turned in the junction, one crossing just ahead; the gap is then to
        the nearest point of the footprint in the corridor), if it is slower than
        ``footprint_speed_mps`` or will not have cleared the corridor when the ego gets there.
        (inf, 0, -1) if none. The vehicles in ``relax`` get ``deadlock_margin_m`` instead."""
        path, p = ego.path, self.params
        best, speed, row = math.inf, 0.0, -1
        occupancy = scene.occupancy
        for j, lane in enumerate(path.lanes):
            base = path.starts[j] - s_f
            if base > p.lookahead_m or base > best:
                break
            for pos, r in occupancy.get(lane, ()):
                ahead = base + pos * path.scales[j]
                if ahead > 0.0 and ahead - scene.length[r] < best:
                    best, speed, row = ahead - scene.length[r], scene.speed[r], r
        # Off the path's lanes: vehicles beside it on its edge, or on internal lanes.
        rows = [r for lane, items in occupancy.items() if lane not in ego.lanes
                and (lane[0] == ":" or lane.rpartition("_")[0] == ego.edge) for _, r in items]
        if not rows:
            return best, speed, row
        line = ego.line
        xy = np.array([(scene.x[r], scene.y[r]) for r in rows] + [ego_front])  # (c + 1, 2), the ego last
        s_proj, lat, seg = _project(line, xy)
        lat_ego = float(lat[-1])
        bodies: list[tuple[int, float, float]] = []  # (row, heading off the path, lateral margin [m])
        for k, r in enumerate(rows):
            ahead = float(s_proj[k]) - s_f
            turn = (scene.heading[r] - float(line.angle[seg[k]]) + math.pi) % (2 * math.pi) - math.pi
            if ahead <= 0.0 and (abs(turn) <= p.aligned_rad or ahead < -scene.length[r] / 2.0):
                continue  # beside or behind it
            margin = p.deadlock_margin_m if relax and scene.ids[r] in relax else p.overlap_margin_m
            if (p.footprint_obstacles and ahead - scene.length[r] / 2.0 < p.lookahead_m
                    and abs(float(lat[k]) - lat_ego)
                    <= math.hypot(scene.length[r], scene.width[r]) / 2.0 + ego_width / 2.0 + margin):
                bodies.append((r, turn, margin))  # a corner of it may reach into the corridor
            if abs(turn) > p.aligned_rad:
                continue
            if abs(float(lat[k]) - lat_ego) > (scene.width[r] + ego_width) / 2.0 + margin:
                continue  # clear of its corridor: it can pass (a car squeezing at a lane's end lets it)
            gap = ahead - scene.length[r] / 2.0 - p.merge_room_m
            if gap < best:
                best, speed, row = gap, scene.speed[r] * math.cos(turn), r
        if bodies:
            gaps = self._footprint_gaps(line, [r for r, _, _ in bodies], scene, s_f, lat_ego, ego_width,
                                        np.array([m for _, _, m in bodies]))
            for (r, turn, margin), gap in zip(bodies, gaps.tolist()):
                if gap >= best:
                    continue
                v_r = scene.speed[r]
                if v_r >= p.footprint_speed_mps:
                    # Moving on: an obstacle only if it is still in the corridor when the ego gets there
                    # (it clears the corridor, crossing it square, in its length plus the corridor's width).
                    clears = (scene.length[r] + ego_width + 2.0 * margin) / v_r + p.pass_margin_s
                    if travel_time(gap, ego_v, self.a_max, self.v_cap) >= clears:
                        continue
                best, speed, row = gap, max(v_r * math.cos(turn), 0.0), r
        return best, speed, row

    def _footprint_gaps(self, line: _PathLine, rows: list[int], scene: _Scene, s_f: float, lat_ego: float,
                        ego_width: float, margin: np.ndarray) -> np.ndarray:
        """(k,) distance [m] from the ego's front to the nearest point of each vehicle's footprint in
        ``rows`` that lies in the ego's corridor ahead (its width plus ``margin`` (k,) [m] a side,
        around its own offset from the centreline); inf where none does.

        The nearest point of a footprint inside the corridor lies on the footprint's outline, so the
        outline is sampled (every 0.5 m at most) and each sample projected on the path."""
        k = len(rows)
        s, lat, _ = _project(line, _outlines(scene, rows))  # (k * 4 * q,)
        s, lat = s.reshape(k, -1), lat.reshape(k, -1)
        inside = (np.abs(lat - lat_ego) <= ego_width / 2.0 + margin[:, None]) & (s > s_f)
        return np.where(inside, s - s_f, np.inf).min(axis=1)

    def _stop_accel(self, v: float, v0: float, d: float) -> float:
        """IDM behind a standing obstacle placed so that the front stops ``d`` [m] ahead; the last
        metre at the constant deceleration that stops there (IDM only creeps up to the point)."""
        a = _idm(v, max(v0, 0.1), max(d, 0.0) + self.idm.min_gap_m, v, self.idm)
        if d < 1.0 and v > 0.0:
            a = min(a, -v * v / (2.0 * max(d, 0.05)))
        return a

    def _stop_lines(self, ego: _EgoPath, s_f: float, v: float, length: float, leader: tuple[float, float],
                    now: float, mem: _Memory, stops: list[float]) -> bool:
        """Stops at the next stop lines: red (or yellow it can stop for), a stop sign's full stop,
        and a stuck leader just past the junction that leaves it no room to clear it (then it
        returns True)."""
        p = self.params
        first = True
        for s_e, movement, stop_sign, s_exit in ego.entries:
            if s_e - s_f <= 0.0:
                continue
            d = s_e - s_f - p.stop_margin_m
            if d > p.lookahead_m:
                break
            gap, v_lead = leader
            if (first and v_lead < p.stuck_speed_mps and s_f + gap < s_exit + length + p.stuck_room_m
                    and stopping_distance(v, self.b_plan) < d + p.stop_margin_m):
                stops.append(d)  # it would be left standing in the junction
                return True
            first = False
            state = self._signal(movement, now)
            if state in _RED and stopping_distance(v, self.b_emergency) < d + p.stop_margin_m:
                stops.append(d)
                return False
            if state in _YELLOW and stopping_distance(v, p.yellow_decel_mps2) < d + p.stop_margin_m:
                stops.append(d)
                return False
            if stop_sign:
                since = mem.stop_signs.get(movement)
                if since is None and v < _STANDSTILL_MPS and d <= p.stop_sign_reach_m:
                    mem.stop_signs[movement] = since = now
                if since is None or now - since < p.stop_duration_s - 1e-9:
                    stops.append(d)
                    return False
        return False

    def _lane_change(self, ego: _EgoPath, s_f: float, v: float, length: float, v0: float, scene: _Scene,
                     lane_pos: float, now: float, mem: _Memory) -> tuple[int, float]:
        """(direction to change now or 0, acceleration bound) for the lane change the path needs.

        It starts only into gaps that stay safe through the manoeuvre (MOBIL's criterion for
        itself and its new follower, with the follower closing in for ``lc_duration_s``) and
        with room to finish before the lane ends; it calls a change under way off (back to
        the middle of its lane) when the new follower would have to brake harder than
        ``lc_safe_decel_mps2``. Until it changes it drives on, braking only when it must to
        stop before the lane's end. A standing follower is safe at ``lc_standing_gap_m`` once it
        has waited (below).
        """
        p, idm = self.params, self.idm
        target, direction, end_s = ego.lane_change
        lead_gap, lead_v, lag_gap, lag_v = math.inf, 0.0, math.inf, 0.0
        front, rear = lane_pos, lane_pos - length
        occupancy = scene.occupancy
        candidates = list(occupancy.get(target, ()))
        for up, dist in self._upstream_of(target):
            candidates += [(pos - dist, r) for pos, r in occupancy.get(up, ()) if pos - dist > -p.lc_lookback_m]
        for pos, r in candidates:
            l_r = scene.length[r]
            if pos - l_r / 2.0 >= front - length / 2.0:  # its centre ahead of the ego's: the new leader
                if pos - l_r - front < lead_gap:
                    lead_gap, lead_v = pos - l_r - front, scene.speed[r]
            elif rear - pos < lag_gap:
                lag_gap, lag_v = rear - pos, scene.speed[r]
        b_safe = p.lc_safe_decel_mps2
        a_lead = _idm(v, v0, lead_gap, v - lead_v, idm) if lead_gap < math.inf else math.inf

        # A follower standing in the target lane does not close in: once the ego has waited for the
        # change ``deadlock_wait_s`` (it is a queue, and the follower, a SUMO driver, may be leaving it
        # room: each would wait for the other) it moves in ahead of it with ``lc_standing_gap_m``.
        if v < _STANDSTILL_MPS and mem.lc_target is None:
            mem.lc_wait_since = now if mem.lc_wait_since is None else mem.lc_wait_since
        elif v >= _STANDSTILL_MPS:
            mem.lc_wait_since = None
        waited = (p.break_deadlocks and mem.lc_wait_since is not None
                  and now - mem.lc_wait_since >= p.deadlock_wait_s - 1e-9)

        def lag_safe(gap: float) -> bool:
            if lag_v < _STANDSTILL_MPS and (waited or (p.break_deadlocks and mem.lc_target == target)):
                return gap >= p.lc_standing_gap_m
            return gap == math.inf or (gap >= p.lc_min_gap_m
                                       and _idm(lag_v, max(lag_v, v0), gap, lag_v - v, idm) >= -b_safe)

        if mem.lc_target == target:  # under way
            if lag_safe(lag_gap) and lead_gap > 0.0:
                return direction, a_lead
            mem.lc_target = None  # call it off
        else:
            closing = max(0.0, lag_v - v) * p.lc_duration_s if lag_gap < math.inf else 0.0
            safe = lead_gap >= p.lc_min_gap_m and a_lead >= -b_safe and lag_safe(lag_gap - closing)
            to_end = end_s - s_f - p.lc_end_margin_m
            if safe and (v * p.lc_duration_s <= to_end or v < _STANDSTILL_MPS):
                mem.lc_target = target
                return direction, a_lead
        return 0, self._brake_for_end(v, end_s - s_f - p.lc_end_margin_m)

    def _brake_for_end(self, v: float, d: float) -> float:
        """Braking that stops at the waiting point ``d`` [m] ahead, applied only from the last moment
        a comfortable deceleration still can (a car waiting for a gap keeps its speed as long as it
        may); at the point, a full stop (keeping the room it needs to roll while it changes lanes)."""
        if d <= 0.3:
            return -self.b_emergency if v > 0.0 else 0.0
        if v * v / (2.0 * self.idm.b_comf) < d - 1.0:
            return math.inf
        return -v * v / (2.0 * d)

    # -- pedestrians ----------------------------------------------------------------------------

    def _pedestrians(self, ego: _EgoPath, s_f: float, v: float, length: float, v0: float, scene: _Scene,
                     now: float, stops: list[float]) -> float:
        """Stop before a crosswalk area whose perceived pedestrian occupancy overlaps the ego's."""
        p = self.params
        if not scene.peds or not ego.ped_areas:
            return math.inf
        r, reach = p.ped_radius_m, p.ped_reach_m
        for pa in ego.ped_areas:
            d_in, d_out = pa.ego_in - s_f, pa.ego_out - s_f + length
            on_it = d_in <= 0.0
            if d_out <= 0.0 or (on_it and (v >= p.ped_hold_speed_mps or pa.ego_out <= s_f)):
                # passed; on it at speed; or its front past it, so a walker can only meet its side:
                # standing there helps nobody, clearing it does
                continue
            if d_in > p.lookahead_m:
                break
            x0, y0, ux, uy, c_len, c_w = self._crossing_geom[pa.crossing]
            c_lane = self.map.crossings[pa.crossing].lane
            times = None
            blocked = False
            for j in scene.peds:
                rx, ry = scene.x[j] - x0, scene.y[j] - y0
                s = rx * ux + ry * uy
                lat = abs(rx * uy - ry * ux)
                if lat > c_w / 2 + reach or s < -reach or s > c_len + reach:
                    continue
                h = scene.heading[j]
                vs = scene.speed[j] * (math.cos(h) * ux + math.sin(h) * uy)
                on = scene.lane[j] == c_lane or (lat <= c_w / 2 and 0.0 <= s <= c_len)
                if on and (scene.speed[j] < p.ped_standing_mps or abs(vs) < 0.1):
                    if on_it:
                        continue  # standing by a car already on the crosswalk: it waits for the car
                    blocked = True  # standing on the crosswalk: may step either way
                    break
                if not on:
                    if not ((s < 0.0 and vs > 0.1) or (s > c_len and vs < -0.1)):
                        continue  # beside the crosswalk, not walking onto it
                    if self._signal(c_lane, now) in _RED:
                        continue
                vp = max(abs(vs), p.ped_min_speed_mps)
                if vs > 0:
                    if pa.c_out + r < s:
                        continue
                    t_a, t_b = max(0.0, pa.c_in - r - s) / vp, (pa.c_out + r - s) / vp
                else:
                    if pa.c_in - r > s:
                        continue
                    t_a, t_b = max(0.0, s - pa.c_out - r) / vp, (s - pa.c_in + r) / vp
                if times is None:
                    times = (travel_time(max(d_in, 0.0), v, self.a_max, v0), travel_time(d_out, v, self.a_max, v0))
                if times[1] + p.ped_pass_margin_s <= t_a or times[0] >= t_b + p.ped_pass_margin_s:
                    continue
                blocked = True
                break
            if not blocked:
                continue
            if on_it:
                return -min(self.b_plan, v / 0.2)  # slow on the crosswalk: let them pass
            d_stop = d_in - p.ped_stop_buffer_m
            if stopping_distance(v, self.b_emergency) > d_in:
                return -self.b_emergency  # too close to stop before it: brake as hard as it can
            if stopping_distance(v, self.b_plan) > max(d_stop, 0.0):
                return -v * v / (2.0 * max(d_in - 0.2, 0.1))  # an emergency stop just short of it
            stops.append(d_stop)
            return math.inf
        return math.inf

    # -- vehicle conflicts ----------------------------------------------------------------------

    def _conflicts(self, ego: _EgoPath, s_f: float, v: float, length: float, v0: float, scene: _Scene,
                   now: float, mem: _Memory, stops: list[float], relax: frozenset[str],
                   blockers: set[str], ego_id: str) -> tuple[float, bool]:
        """Gap acceptance at the path's conflict areas: adds the stop it needs to ``stops`` and the ids
        of the foes it waits for to ``blockers`` (none for ``relax``: the standing members of a wait
        cycle it breaks); returns (an emergency braking bound, whether it should creep in instead: it
        has waited ``deadlock_s`` with nobody in the area)."""
        p = self.params
        path = ego.path
        if not len(path.areas) or path.last_out - s_f + length <= 0.0 or path.first_in - s_f > p.lookahead_m:
            mem.wait_since = None
            mem.follow_up = False
            return math.inf, False
        waited = now - mem.wait_since if mem.wait_since is not None else 0.0
        impatient = waited >= p.patience_s or mem.follow_up
        ego_times: dict[int, tuple[float, float]] = {}
        # area -> [s_in along the path, its stop line, a committed foe, rows of the foes] of the areas it
        # must not enter now
        blocked: dict[int, list] = {}
        speeds, lengths = scene.speed, scene.length
        for lane, items in scene.occupancy.items():
            if lane in ego.lanes:
                continue
            foe_paths = self._foe_paths(path, lane)
            if not foe_paths:
                continue
            internal = lane[0] == ":"
            for pos, r in items:
                if relax and scene.ids[r] in relax:
                    continue
                v_f, l_f = speeds[r], lengths[r]
                for fp, shared in foe_paths:
                    s_foe = fp.front_s(pos)
                    for sh in shared:
                        d_e_in = sh.ego_in - s_f
                        d_e_out = sh.ego_out - s_f + length
                        d_f_in = sh.foe_in - s_foe
                        d_f_out = sh.foe_out - s_foe + l_f
                        if d_e_out <= 0.0 or d_e_in > p.lookahead_m or d_f_out <= 0.0:
                            continue
                        inside = d_f_in <= 0.0
                        if not inside and v_f < p.foe_standstill_mps:
                            continue  # waiting: not predicted to come
                        d_line = sh.foe_entry - s_foe
                        committed = (internal or inside or d_line <= 0.0
                                     or v_f * v_f > 2.0 * p.foe_commit_decel_mps2 * d_line)
                        if not committed and self._signal(sh.foe_movement, now) in _RED:
                            continue
                        yields = sh.ego_yields and self._signal(sh.ego_movement, now) != "G"
                        if not yields and not committed:
                            continue  # it has the right of way and the foe can still give it
                        if not yields and sh.foe_yields and not inside and self._stops_for_ego(r, ego_id, scene, now) \
                                and v_f * v_f <= 2.0 * p.foe_commit_decel_mps2 * (d_f_in - p.stop_margin_m):
                            # a CAV of this planner whose movement yields to the ego's, that stops for the
                            # ego and still can: the ego goes (else each of two such CAVs in the junction
                            # stops for the other, both go once both stand, and they meet)
                            continue
                        times = ego_times.get(sh.area)
                        if times is None:
                            t_in = travel_time(d_e_in, v, self.a_max, v0) if d_e_in > 0.0 else 0.0
                            times = ego_times[sh.area] = (t_in, travel_time(d_e_out, v, self.a_max, v0))
                        t_in, t_out = times
                        if inside:
                            t_f_in, t_f_out = 0.0, d_f_out / max(v_f, p.foe_exit_speed_mps)
                        else:
                            t_f_in, t_f_out = d_f_in / v_f, d_f_out / v_f
                        if t_in >= t_f_out + p.pass_margin_s:
                            continue  # the foe is gone before the ego arrives
                        lag = t_out + p.pass_margin_s
                        if yields and not committed:
                            gap, follow_up = self._gap.get(sh.ego_movement, (p.critical_gap_minor_through_s,
                                                                             p.follow_up_minor_through_s))
                            lag = max(lag, t_in + (follow_up if impatient else gap))
                        if t_f_in >= lag:
                            continue  # the ego is through before the foe comes
                        b = blocked.setdefault(sh.area, [sh.ego_in, sh.ego_entry, False, []])
                        b[2] = b[2] or committed
                        b[3].append(r)
        # It stops before the first of them (at the stop line if that is still ahead, else just before
        # the area). One it is in, or can no longer stop before, it goes on through, and then the
        # areas further along count only for foes that cannot give way (committed): a crossing it
        # clears must not hide the merge beyond it where a car in the junction comes.
        order = sorted(blocked.items(), key=lambda kv: kv[1][0])
        passing = False  # going on through a blocked area
        for k, (_, (blocked_at, blocked_entry, committed, _)) in enumerate(order):
            if passing and not committed:
                continue
            stop_s = blocked_entry if blocked_entry > s_f else blocked_at
            d_stop = stop_s - s_f - p.stop_margin_m
            if blocked_at - s_f > 0.0 and stopping_distance(v, self.b_plan) <= d_stop + p.stop_margin_m:
                break
            d_area = blocked_at - s_f - p.stop_margin_m
            if blocked_at - s_f > 0.0 and committed and stopping_distance(v, self.b_emergency) <= d_area:
                mem.wait_since = None
                return -v * v / (2.0 * max(d_area, 0.1)), False  # a foe already coming in: emergency stop
            passing = True  # inside it, or past the point of no return: it goes on through
        else:
            mem.wait_since = None
            # Gone on the follow-up headway (having waited), it keeps to it through the junction: else
            # the next decision, a metre on, judges the same gaps at the critical gap again and stops
            # it just past its stop line, its body on the crosswalk there (cross60: it stood there, and
            # a walker walked into it).
            mem.follow_up = impatient
            return math.inf, False  # none it can stop for (or none at all): go on
        blocked_areas = [area for area, b in order[k:] if b[2] or not passing]
        blocking = [r for area, b in order[k:] if b[2] or not passing for r in b[3]]  # the foes it waits for
        if v < _STANDSTILL_MPS:
            if mem.wait_since is None:
                mem.wait_since = now
        elif v > 2.0 * p.creep_speed_mps:
            mem.wait_since = None
        # Long stood with nobody in the areas, it creeps in; not while a foe that cannot give way (one in
        # the junction, or too close and fast to stop) comes for one of them (cross60: a CAV crept into
        # the path of a main-road car turning through the junction, and it hit it).
        if (waited >= p.deadlock_s and not any(b[2] for _, b in order[k:])
                and not self._occupied(blocked_areas, scene)):
            return math.inf, True
        stops.append(d_stop)
        blockers.update(scene.ids[r] for r in blocking)
        return math.inf, False

    def _stops_for_ego(self, r: int, ego_id: str, scene: _Scene, now: float) -> bool:
        """Whether the vehicle in row ``r`` is a CAV of this planner whose latest decision (fresh) stops
        for the ego."""
        rec = self._stops_for.get(scene.ids[r])
        return rec is not None and ego_id in rec[0] and now - rec[1] <= _WAIT_FRESH_S

    def _occupied(self, areas: list[int], scene: _Scene) -> bool:
        """Whether a perceived vehicle's footprint centre is within 1 m of one of ``areas``."""
        rows = [r for items in scene.occupancy.values() for _, r in items]
        if not rows:
            return False
        pts = shapely.points(np.array([(scene.x[r], scene.y[r]) for r in rows]))
        return any(bool(shapely.dwithin(self.map.areas[k].polygon, pts, 1.0).any()) for k in set(areas))


_OUTLINE_T = np.linspace(0.0, 1.0, 9, endpoint=False)  # where along each footprint side it is sampled [-]
_NEXT_CORNER = [1, 2, 3, 0]  # the corner each footprint side runs to


def _outlines(scene: _Scene, rows: list[int]) -> np.ndarray:
    """(k * 4 * q, 2) points along the outlines of the footprints of the vehicles in ``rows`` (every
    0.5 m at most)."""
    corners = footprints(np.array([(scene.x[r], scene.y[r]) for r in rows]),
                         np.array([scene.heading[r] for r in rows]), np.array([scene.length[r] for r in rows]),
                         np.array([scene.width[r] for r in rows]))  # (k, 4, 2)
    t = _OUTLINE_T[None, None, :, None]  # (1, 1, q, 1)
    # corners[:, _NEXT_CORNER] is np.roll(corners, -1, axis=1), cheaper
    outline = corners[:, :, None, :] + t * (corners[:, _NEXT_CORNER] - corners)[:, :, None, :]
    return outline.reshape(-1, 2)


def _project(line: _PathLine, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points ``xy`` (n, 2) on the path line: (path distance [m], signed lateral offset from the
    centreline, positive to its left [m], index of the nearest segment), each (n,)."""
    # component by component, (n, m) each: the same operations on the same values as on (n, m, 2)
    # stacks (the dot product as numpy's two-term sum computes it, 0 + x*dx + y*dy), in fewer calls
    xy = np.asarray(xy, dtype=float)
    rx, ry = xy[:, 0:1] - line.ax, xy[:, 1:2] - line.ay
    t = np.clip((0.0 + rx * line.dx + ry * line.dy) / line.length2, 0.0, 1.0)  # (n, m)
    ox, oy = rx - t * line.dx, ry - t * line.dy
    dist = np.hypot(ox, oy)
    seg = dist.argmin(axis=1)  # (n,)
    c = np.arange(len(xy))
    s = line.s0[seg] + t[c, seg] * line.length[seg]
    lat = np.sign(line.dx[seg] * oy[c, seg] - line.dy[seg] * ox[c, seg]) * dist[c, seg]
    return s, lat, seg


def _scene(view: RoadUsers, ego_id: str) -> _Scene:
    """The columns of ``view`` as lists, its vehicles by lane and its pedestrians (the ego left out)."""
    n = len(view)
    lanes = view.lane if view.lane else ("",) * n
    pos = view.lane_pos.tolist() if len(view.lane_pos) == n else [0.0] * n
    occupancy: dict[str, list[tuple[float, int]]] = {}
    peds: list[int] = []
    ped = int(Kind.PEDESTRIAN)
    for j, (vid, k, lane) in enumerate(zip(view.ids, view.kind.tolist(), lanes)):
        if vid == ego_id:
            continue
        if k == ped:
            peds.append(j)
        elif lane:
            occupancy.setdefault(lane, []).append((pos[j], j))
    xy = view.xy
    row = {vid: j for j, vid in enumerate(view.ids) if vid != ego_id}
    return _Scene(view.speed.tolist(), view.length.tolist(), view.width.tolist(), view.heading.tolist(),
                  xy[:, 0].tolist(), xy[:, 1].tolist(), lanes, occupancy, peds, view.ids, row)


class AutowareController(Controller):
    """``autoware``: every CAV drives itself with its onboard planner on its own detections.

    The RSU does not command anyone (``takes_over = False``); the runner runs the
    :class:`OnboardPlanner` for every CAV, in and out of the zone.
    """

    name = "autoware"
    config_type = AutowareParams  # the onboard planner's settings
    takes_over = False
    onboard_everywhere = True  # the onboard planner drives the CAVs in the zone too
    with_rsu_detections = False  # the CAV also gets the RSU's fused detections (V2I downlink)

    def __init__(self, params: AutowareParams | None = None) -> None:
        self.params = params or AutowareParams()

    @property
    def planner_params(self) -> AutowareParams:
        return self.params

    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        return {}


class CoopPerceptionController(AutowareController):
    """``coop-perception``: the same onboard planner, on its detections fused with the RSU's broadcast."""

    name = "coop-perception"
    with_rsu_detections = True
