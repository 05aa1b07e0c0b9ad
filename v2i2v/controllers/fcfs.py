"""``rsu-fcfs``: the classic centralised intersection manager.

The RSU reserves the junction's conflict areas (:mod:`v2i2v.sites.conflicts`)
first come, first served: CAVs in the order they came under its control each
get the earliest time they can reach their first conflict area such that none
of their areas is held, a buffer either side, by an earlier reservation or by
a road user the RSU does not drive. HDVs, cyclists, CAVs it does not drive and
pedestrians on (or stepping onto) a crossing hold their areas (save where a
vehicle must yield, below): their occupancy is predicted from the current state (for an HDV of unknown
route, every connection of its lane that its turn signal allows). Each
controlled CAV then gets the acceleration that reaches its first area no
earlier than its slot, bounded by car-following to the leader on its path, red
signals and its own limits.

The plan is rebuilt every decision from the current state (a rolling horizon),
but a reservation once granted is kept (as in Dresner and Stone's AIM): a CAV
too close to stop comfortably before its first area, or inside the junction,
keeps its slot and the windows it was granted, is planned first and the others
route around it; it gets a new slot only when an HDV or a pedestrian takes one
of its areas while it can still stop (else it stops before the first taken area
it still can, or goes). HDVs are predicted by the right of way: one that must
yield to a CAV's movement by the junction's rules, sees the CAV coming and can
still stop comfortably yields to it; one merging behind a CAV follows it, and so does one
behind a CAV on the CAV's own lanes, on into the junction. A CAV
that has stood inside the junction for a while no longer waits for standing
vehicles off its way (they wait for it). All times below are seconds from the
decision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import shapely

from v2i2v.codec import Codec
from v2i2v.controllers.autoware import AutowareParams
from v2i2v.controllers.base import Command, ControlContext, Controller
from v2i2v.controllers.kinematics import (
    IDMParams, accel_to_arrive, accel_to_stop, arrival_speed, idm_accel, stopping_distance, travel_time,
)
from v2i2v.sites.conflicts import ConflictMap, LanePath
from v2i2v.world import SIGNAL_LEFT, SIGNAL_RIGHT, Kind, RoadUsers, footprints

_STOP_STATES = frozenset("ru")
_YELLOW_STATES = frozenset("yY")


@dataclass(frozen=True)
class FCFSConfig:
    """Reservation and prediction settings of :class:`FCFSController`."""

    buffer_s: float = 1.0  # time kept free between two road users' occupancy of one area [s]
    horizon_s: float = 30.0  # occupancy predicted to start later than this is ignored [s]
    lookahead_m: float = 150.0  # conflict areas further along the path are not reserved yet [m]
    stop_margin_m: float = 0.5  # distance kept before a red stop line or an area the CAV waits for [m]
    ped_reach_m: float = 2.0  # a pedestrian this close to a crossing and walking onto it holds it [m]
    ped_radius_m: float = 0.5  # a pedestrian's extent along the crossing [m]
    ped_min_speed_mps: float = 0.5  # slowest walking speed assumed for a moving pedestrian [m/s]
    ped_standing_mps: float = 0.2  # slower, a pedestrian on a crossing may go either way: holds all of it [m/s]
    lane_change_s: float = 3.0  # a lane change takes this long (3.25 m at SUMO's 1 m/s lateral speed) [s]
    # A lane that ends is left in its last stretch this long; the default, longer than any lane: as
    # soon as a safe gap opens (hyogo, 200 passages: 36 of 38 commanded lane changes complete under
    # the RSU, against 4 of 37 within 45 m: its zone covers only the first 20 m of the 60 m
    # acceleration lane) [m]
    lane_change_within_m: float = 1000.0
    # A lane change under way is called off (the car steers back to the centre of its own lane, its
    # centre still in it) when a vehicle on the target lane comes within half the standstill gap of
    # it, alongside included: SUMO's drivers do not always leave the gap they were given (hyogo,
    # 100 passages: a ramp CAV pushed on into an HDV beside it). A new start needs a safe gap again.
    abort_lane_change: bool = True
    hdv_exit_accel_mps2: float = 1.0  # acceleration assumed when predicting when an HDV clears an area [m/s^2]
    # An HDV's turn signal, as the RSU's camera sees it, narrows the movements it may make: this close
    # to its stop line a driver who turns signals it (SUMO's drivers from 7 s at the limit ahead; Japan's
    # road traffic law asks for 30 m), so an unlit vehicle goes straight on [m]; 0 ignores signals.
    turn_signal_within_m: float = 20.0
    max_iterations: int = 30  # slot search steps before falling back to "after everything" [-]
    # Reservations kept once granted (Dresner and Stone's AIM): a CAV that can no longer stop before
    # its first area at its comfortable deceleration (after one reaction step) keeps its slot and the
    # areas it reserved; later plans route around it. It gets a new slot only if an HDV or a
    # pedestrian takes an area of it while it can still stop (at its emergency deceleration).
    # False rebuilds every plan at every decision, a granted slot moving with it.
    keep_reservations: bool = True
    reaction_s: float = 0.1  # a CAV's command takes effect this late (the V2I delay, a decision) [s]
    # Right of way: an HDV that must yield to a CAV's movement by the net's rules (SUMO's response
    # matrix on a minor link, a stop sign, a minor green "g") and can still stop before its stop line
    # is predicted to yield, if it sees the CAV (no building between them) and the CAV, at its full
    # acceleration, comes before the HDV would have cleared the area plus the minor-road time gap
    # SUMO's drivers keep. False: every HDV keeps priority.
    hdv_right_of_way: bool = True
    # An HDV counts as committed (it goes) while it could not stop before its stop line at its
    # comfortable deceleration after this reaction time: the margin for a careless driver [s]
    hdv_reaction_s: float = 1.0
    # Two vehicles merging into one lane: one whose front is this much further from the merge
    # end than a CAV's front (plus the distance it needs to brake to the CAV's speed) follows it
    # (SUMO's drivers follow the one nearer the merge), so it does not hold the merge against it [m]
    merge_follow_m: float = 1.0
    # A vehicle behind a CAV on the CAV's own lanes (still on the approach once the CAV has entered
    # the junction) can only come to the CAV's areas after it: it does not hold them against it.
    # False: it does (the CAV yields to its own follower's predicted arrival).
    follow_through: bool = True
    # Deadlock breaker: a CAV standing inside the junction this long no longer waits for vehicles
    # that stand too and are not in its way (their footprint off its movement): they wait for it [s]
    deadlock_s: float = 3.0
    # the CAVs' onboard planner, which drives them outside the RSU's zone
    planner: AutowareParams = field(default_factory=AutowareParams)


@dataclass
class _Plan:
    """One controlled CAV's state and path for this decision."""

    vid: str
    row: int
    v: float  # speed [m/s]
    length: float  # [m]
    v_max: float  # speed cap up to its last conflict area [m/s]
    path: LanePath | None
    areas: list[tuple[int, float, float]] = field(default_factory=list)  # (area, front enters, rear leaves) [m]
    stop_at: float | None = None  # distance to a red stop line [m]
    leader_gap: float = math.inf  # [m]
    leader_speed: float = 0.0  # [m/s]
    committed: bool = False  # cannot stop before its next area
    slot: float | None = None  # time the front reaches its first not-entered area [s]
    earliest: float | None = None  # the earliest it could [s]
    s_first: float | None = None  # distance to that area [m]
    lane_change: int = 0  # direction of the lane change to make now (+1 towards the median)
    lane_end: float | None = None  # distance to the end of a lane it still has to leave [m]
    merge: tuple[str, float, float] | None = None  # (target lane, front on it [m], own lane position [m])
    yield_decel: float = 0.0  # braking to drop back behind a merging CAV beside it [m/s^2]
    stuck: bool = False  # has stood inside the junction for ``deadlock_s``
    stop_inside: float | None = None  # distance to a later area it must stop before, past its first [m]


@dataclass(frozen=True)
class _Holder:
    """A vehicle the RSU does not drive, holding an area on one of its (possible) paths: what a
    CAV's plan needs to know whether it gives way there."""

    row: int  # its row in the view
    path: LanePath
    s_front: float  # path distance of its front [m]
    speed: float  # [m/s]
    stop_at: float | None  # path distance of the point it can still stop before comfortably; None: committed [m]


@dataclass
class _Kept:
    """A reservation kept once granted."""

    since: float  # when it was kept [s, absolute]
    slot: float  # time the front reaches its first area [s, absolute]
    windows: dict[int, tuple[float, float]]  # area -> (t_in, t_out) [s, absolute]


# an area's holders: (t_in [s], t_out [s], who): a vehicle the RSU does not drive, the id of a
# controlled CAV standing in it (held before any plan is made), or None (a pedestrian, a planned CAV)
_Held = dict[int, list[tuple[float, float, "_Holder | str | None"]]]


class FCFSController(Controller):
    """First-come-first-served reservation of conflict areas by the RSU."""

    name = "rsu-fcfs"
    config_type = FCFSConfig
    takes_over = True

    def __init__(self, config: FCFSConfig | None = None) -> None:
        self.config = config or FCFSConfig()
        self.arrival: dict[str, float] = {}  # CAV id -> time it came under control [s]
        self.slots: dict[str, float] = {}  # CAV id -> absolute time of its slot at its first area [s]
        # CAV id -> (area id, t_in, t_out) of its last plan [s, absolute]
        self.reservations: dict[str, list[tuple[str, float, float]]] = {}
        self._lc: dict[str, str] = {}  # CAV id -> target lane of the lane change under way
        self._upstream: dict[str, list[tuple[str, float]]] = {}
        self._kept: dict[str, _Kept] = {}  # CAV id -> its kept reservation
        self._spans: dict[int, dict[int, tuple[float, float]]] = {}  # id(path) -> area -> (s_in, s_out) [m]
        self._yields: dict[tuple[str, str], bool] = {}  # (movement, foe movement) -> it must yield to the foe
        self._signals: dict[str, str] = {}  # this decision's signal states by lane
        self._standing: dict[str, float] = {}  # CAV id -> since when it stands inside the junction [s]
        self._footprints: dict[int, shapely.Polygon] = {}  # row -> footprint, this decision
        self._view: RoadUsers | None = None  # this decision's view
        self._sight: dict[tuple[int, int], bool] = {}  # (viewer row, target row) -> sees it, this decision

    @property
    def planner_params(self) -> AutowareParams:
        return self.config.planner

    def reset(self, ctx: ControlContext) -> None:
        super().reset(ctx)
        self.arrival.clear()
        self.slots.clear()
        self.reservations.clear()
        self._lc.clear()
        self._upstream.clear()
        self._kept.clear()
        self._standing.clear()
        self._spans.clear()
        self._yields.clear()
        cav = ctx.site.config.cav
        self.idm = IDMParams(a_max=cav.accel_mps2, b_comf=cav.decel_mps2, min_gap_m=cav.min_gap_m,
                             time_headway_s=cav.tau_s)
        self.map: ConflictMap = ctx.conflicts
        self.codec = ctx.codec if ctx.codec is not None else Codec(ctx.site)
        buildings = [shapely.Polygon(b.polygon) for b in ctx.site.config.buildings]
        self._buildings = shapely.union_all(buildings) if buildings else None
        if self._buildings is not None:
            shapely.prepare(self._buildings)

    # -- one decision ------------------------------------------------------------------------

    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        now = view.time_s
        for vid in controlled:
            self.arrival.setdefault(vid, now)
        active = set(controlled)
        for vid in [v for v in self.arrival if v not in active]:
            del self.arrival[vid]
            self.slots.pop(vid, None)
            self.reservations.pop(vid, None)
            self._lc.pop(vid, None)
            self._kept.pop(vid, None)
            self._standing.pop(vid, None)

        rows = view.index()
        occupancy = self._lane_occupancy(view)
        signals: dict[str, str] = {}
        self._signals = signals
        self._view = view
        self._footprints.clear()
        self._sight.clear()
        held: _Held = {}
        self._hold_others(view, active, occupancy, held, signals)
        self._hold_pedestrians(view, held, signals)

        commands: dict[str, Command] = {}
        plans = []
        for vid in controlled:
            i = rows.get(vid)
            if i is None:  # not perceived: brake comfortably
                commands[vid] = Command(-self.ctx.site.config.cav.decel_mps2)
                continue
            plan = self._plan(vid, i, view, occupancy, signals)
            inside = plan.path is not None and self.map.movement_of(plan.path.lanes[0]) is not None
            if inside and plan.v < 0.1:
                plan.stuck = now - self._standing.setdefault(vid, now) >= self.config.deadlock_s - 1e-9
            else:
                self._standing.pop(vid, None)
            plans.append(plan)
        self._yield_to_mergers(plans, view)
        # kept reservations first, in the order they were kept; then CAVs that cannot stop; then first come
        kept = self._kept
        plans.sort(key=lambda p: (p.vid not in kept, kept[p.vid].since if p.vid in kept else 0.0,
                                  not p.committed, self.arrival[p.vid], p.s_first or 0.0, p.vid))
        if self.config.keep_reservations:
            self._hold_inside(plans, held)
        for plan in plans:
            self._schedule(plan, held, now)
            commands[plan.vid] = Command(self._accel(plan), lane_change=plan.lane_change,
                                         lateral=self._lateral(plan, view))
        return commands

    def _hold_inside(self, plans: list[_Plan], held: _Held) -> None:
        """Every controlled CAV holds the areas it is in, at least until it could leave them, before
        any plan is made: whatever the order, no plan runs into a CAV standing in its way."""
        cav = self.ctx.site.config.cav
        for plan in plans:
            for k, s_in, s_out in plan.areas:
                if s_in <= 0.0:
                    held.setdefault(k, []).append((0.0, travel_time(s_out, plan.v, cav.accel_mps2, plan.v_max),
                                                   plan.vid))

    def _lateral(self, plan: _Plan, view: RoadUsers) -> float:
        """The lateral action: all the way towards the target lane of a lane change under way
        (until SUMO has the car's centre in it), else back to the centre of its own lane."""
        if plan.lane_change:
            return float(plan.lane_change)
        lane = view.lane[plan.row] if view.lane else ""
        return self.codec.centring_lateral(lane, view.xy[plan.row])

    # -- road users the RSU does not drive ------------------------------------------------------

    def _lane_occupancy(self, view: RoadUsers) -> dict[str, list[tuple[float, int]]]:
        """Lane -> (lane position of the front [m], row) of each vehicle on it, back to front."""
        out: dict[str, list[tuple[float, int]]] = {}
        if not view.lane:
            return out
        is_ped = (view.kind == int(Kind.PEDESTRIAN)).tolist()
        pos = view.lane_pos.tolist()
        for i, lane in enumerate(view.lane):
            if lane and not is_ped[i]:
                out.setdefault(lane, []).append((pos[i], i))
        for items in out.values():
            items.sort()
        return out

    def _signal(self, lane: str, cache: dict[str, str]) -> str:
        if lane not in cache:
            cache[lane] = self.ctx.signal_state(lane)
        return cache[lane]

    def _hold_others(self, view: RoadUsers, active: set[str], occupancy: dict, held: _Held, signals: dict) -> None:
        """Predicted occupancy of every vehicle the RSU does not drive.

        Entry: at its current speed (no faster than the vehicle ahead of it on its lane),
        with its current acceleration if it is speeding up; a vehicle standing before an
        area holds it only once it moves. Exit: a slow start from the entry speed; a
        vehicle inside an area holds it until then even when standing. Vehicles queued
        behind a controlled CAV on its lane are left out: they cannot enter before it, and
        so are those that wait at a red light (or at a yellow they can stop for comfortably).
        """
        cfg, hdv = self.config, self.ctx.site.config.hdv
        speed, accel, length = view.speed.tolist(), view.accel.tolist(), view.length.tolist()
        routes = self.ctx.cav_routes
        signals_of = view.signals.tolist() if len(view.signals) == len(view) else [-1] * len(view)
        picked: list[tuple[LanePath, float, float, float, float, int]] = []  # (path, s_front, v, a, length, row)
        for lane, items in occupancy.items():
            for j in range(len(items) - 1, -1, -1):  # front to back
                pos, i = items[j]
                vid = view.ids[i]
                if vid in active:
                    break  # the rest queue behind a CAV the RSU drives: they follow it through
                v = speed[i]
                if j + 1 < len(items):  # queued: no faster than the one ahead
                    v = min(v, speed[items[j + 1][1]])
                a = min(max(accel[i], 0.0), hdv.accel_mps2)
                reach = min(cfg.lookahead_m, v * cfg.horizon_s + 0.5 * a * cfg.horizon_s ** 2)
                route = routes.get(vid)
                path = self.map.path(route.edges, lane) if route is not None else None
                paths = [path] if path is not None else self._signalled(self.map.lane_paths(lane), pos, signals_of[i])
                for p in paths:
                    s_f = p.front_s(pos)
                    if p.last_out - s_f + length[i] <= 0.0 or p.first_in - s_f >= reach:
                        continue
                    if p.entries and p.entries[0][0] > s_f:
                        state = self._signal(p.entries[0][1], signals)
                        if state in _STOP_STATES:
                            continue  # waits at its red light
                        if cfg.hdv_right_of_way and state in _YELLOW_STATES and \
                                stopping_distance(v, hdv.decel_mps2, cfg.hdv_reaction_s) < p.entries[0][0] - s_f:
                            continue  # stops for its yellow
                    picked.append((p, s_f, v, a, length[i], i))
        if not picked:
            return
        counts = [len(p.area_index) for p, *_ in picked]
        rep = lambda values: np.repeat(np.asarray(values, dtype=float), counts)  # noqa: E731
        s_f, v, a, veh_len = (rep([x[k] for x in picked]) for k in (1, 2, 3, 4))
        v_lane = rep([p.speeds[0] for p, *_ in picked])
        v_chain = rep([min(p.speeds) for p, *_ in picked])
        k = np.concatenate([p.area_index for p, *_ in picked])
        d_in = np.concatenate([p.area_in for p, *_ in picked]) - s_f
        d_out = np.concatenate([p.area_out for p, *_ in picked]) - s_f + veh_len
        t_in = travel_time(d_in, v, a, np.maximum(v, v_lane))
        t_out = t_in + travel_time(d_out - np.maximum(d_in, 0.0), np.minimum(v, v_chain), cfg.hdv_exit_accel_mps2,
                                   v_chain)
        keep = (d_out > 0.0) & ((d_in <= 0.0) | (t_in <= cfg.horizon_s))  # inside, or coming
        owner = np.repeat(np.arange(len(picked)), counts)
        holders = [_Holder(i, p, s, v_i, self._stop_point(p, s, v_i)) for p, s, v_i, _, _, i in picked]
        for area, t0, t1, o in zip(k[keep].tolist(), t_in[keep].tolist(), t_out[keep].tolist(), owner[keep].tolist()):
            held.setdefault(area, []).append((t0, t1, holders[o]))

    def _stop_point(self, path: LanePath, s_front: float, v: float) -> float | None:
        """Path distance of the point an HDV can still stop before comfortably, after its reaction
        time: its stop line, or, on the first lane of a movement that waits inside the junction
        (a turn across oncoming traffic), the wait position; None if it is past it or too close."""
        hit = self.map.movement_of(path.lanes[0])
        if hit is None:
            stop = path.entries[0][0] if path.entries else None
        elif hit[1] == 0 and len(hit[0].lanes) > 1 and len(path.starts) > 1:
            stop = path.starts[1]
        else:
            stop = None
        hdv = self.ctx.site.config.hdv
        if stop is None or stopping_distance(v, hdv.decel_mps2, self.config.hdv_reaction_s) >= stop - s_front:
            return None
        return stop

    def _signalled(self, paths: list[LanePath], lane_pos: float, signal: int) -> list[LanePath]:
        """The paths an HDV of unknown route may take from its lane: near the stop line, those its
        turn signal allows. A lit signal may also mean a lane change, so straight on stays allowed."""
        within = self.config.turn_signal_within_m
        if within <= 0.0 or signal < 0 or len(paths) < 2 or not paths[0].entries:
            return paths
        if paths[0].entries[0][0] - paths[0].front_s(lane_pos) > within:
            return paths
        allowed = {"s"}
        if signal & SIGNAL_RIGHT:
            allowed |= {"r", "R", "t"}
        if signal & SIGNAL_LEFT:
            allowed |= {"l", "L", "t"}
        return [p for p in paths if p.turn in allowed] or paths

    def _hold_pedestrians(self, view: RoadUsers, held: _Held, signals: dict) -> None:
        """Pedestrians on a crossing, or within reach of it and walking onto it, hold its areas; one
        standing at the kerb (on the walking area) of a crossing that shows red waits there. One
        walking onto a red crossing still holds it: it may not stop."""
        cfg = self.config
        peds = np.flatnonzero(view.kind == int(Kind.PEDESTRIAN))
        if not len(peds) or not self.map.crossings:
            return
        xy = view.xy[peds]
        vel = view.velocity[peds]
        speed = view.speed[peds]
        lanes = [view.lane[i] if view.lane else "" for i in peds]
        r, reach = cfg.ped_radius_m, cfg.ped_reach_m
        for c in self.map.crossings:
            rel = xy - c.start
            s = rel @ c.direction
            lat = np.abs(rel[:, 0] * c.direction[1] - rel[:, 1] * c.direction[0])
            near = (lat <= c.width_m / 2 + reach) & (s >= -reach) & (s <= c.length_m + reach)
            if not near.any():
                continue
            vs = vel @ c.direction
            red = self._signal(c.lane, signals) in _STOP_STATES
            for j in np.flatnonzero(near):
                on = lanes[j] == c.lane or (lat[j] <= c.width_m / 2 and 0.0 <= s[j] <= c.length_m)
                standing = speed[j] < cfg.ped_standing_mps or abs(vs[j]) < 0.1
                if on and standing:
                    if red and lanes[j] != c.lane:
                        continue  # waits at the kerb for its green
                    for k, _, _ in c.areas:  # standing on the crossing: may go either way
                        held.setdefault(k, []).append((0.0, cfg.horizon_s, None))
                    continue
                if not on:
                    walking_on = (s[j] < 0.0 and vs[j] > 0.1) or (s[j] > c.length_m and vs[j] < -0.1)
                    if not walking_on:
                        continue
                vp = max(abs(vs[j]), cfg.ped_min_speed_mps)
                for k, c_in, c_out in c.areas:
                    if vs[j] > 0:
                        if c_out + r < s[j]:
                            continue
                        a, b = max(0.0, c_in - r - s[j]) / vp, (c_out + r - s[j]) / vp
                    else:
                        if c_in - r > s[j]:
                            continue
                        a, b = max(0.0, s[j] - c_out - r) / vp, (s[j] - c_in + r) / vp
                    if a <= cfg.horizon_s:
                        held.setdefault(k, []).append((float(a), float(b), None))

    # -- controlled CAVs -------------------------------------------------------------------------

    def _plan(self, vid: str, i: int, view: RoadUsers, occupancy: dict, signals: dict) -> _Plan:
        cfg, cav = self.config, self.ctx.site.config.cav
        v = float(view.speed[i])
        length = float(view.length[i])
        route = self.ctx.cav_routes.get(vid)
        lane = view.lane[i] if view.lane else ""
        path = self.map.path(route.edges, lane) if route is not None and lane else None
        plan = _Plan(vid, i, v, length, cav.max_speed_mps, path)
        if path is None:
            return plan
        s_f = path.front_s(float(view.lane_pos[i]))
        for k, s_in, s_out in path.areas:
            a, b = s_in - s_f, s_out - s_f + length
            if b > 0.0 and a < cfg.lookahead_m:
                plan.areas.append((k, a, b))
        # A red (or a yellow it can stop for) ends the plan at the stop line.
        for s_e, lane0 in path.entries:
            d = s_e - s_f
            if d <= 0.0:
                continue
            if d > cfg.lookahead_m:
                break
            state = self._signal(lane0, signals)
            if state in _STOP_STATES and stopping_distance(v, cav.emergency_decel_mps2) < d:
                plan.stop_at = d
            elif state in _YELLOW_STATES and stopping_distance(v, cav.decel_mps2) < d:
                plan.stop_at = d
            if plan.stop_at is not None:
                plan.areas = [a for a in plan.areas if a[1] < d]
                break
        # Speed cap: the slowest lane up to the last area (or the current lane).
        reach = max((b for _, _, b in plan.areas), default=0.0)
        v_max = cav.max_speed_mps
        for start, speed in zip(path.starts, path.speeds):
            if start - s_f >= reach and start > 0.0:
                break
            v_max = min(v_max, speed)
        plan.v_max = v_max
        plan.leader_gap, plan.leader_speed = self._leader(i, path, s_f, view, occupancy)
        future = [a for _, a, _ in plan.areas if a > 0.0]
        if future:
            plan.s_first = min(future)
            plan.committed = stopping_distance(v, cav.emergency_decel_mps2) > plan.s_first
        self._plan_lane_change(plan, path, s_f, float(view.lane_pos[i]), view, occupancy)
        return plan

    def _leader(self, i: int, path: LanePath, s_f: float, view: RoadUsers, occupancy: dict) -> tuple[float, float]:
        """(gap [m], speed [m/s]) of the nearest vehicle ahead on the path's lanes, reaching into
        its current lane from beside, or on a movement from the same lane that has not yet
        diverged from the path's; (inf, 0) if none within the lookahead."""
        best, speed = math.inf, 0.0
        length = view.length
        for j, lane_j in enumerate(path.lanes):
            base = path.starts[j] - s_f
            if base > self.config.lookahead_m:
                break
            for pos, r in occupancy.get(lane_j, ()):
                ahead = base + pos * path.scales[j]
                if r != i and ahead > 0.0 and ahead - float(length[r]) < best:
                    best, speed = ahead - float(length[r]), float(view.speed[r])
            if j == 0:  # half-way through a lane change into this one
                gap, speed_r = self._intruder(i, path, s_f, view, occupancy)
                if gap < best:
                    best, speed = gap, speed_r
            hit = self.map.movement_of(lane_j)
            if hit is not None and hit[1] == 0:
                for sibling, shared in self.map.siblings[hit[0].id]:
                    offset = 0.0
                    for lane_k in self.map.movements[sibling].lanes:
                        for pos, r in occupancy.get(lane_k, ()):
                            s_k = offset + pos * self.map.lane_scale(lane_k)
                            ahead = base + s_k
                            if r != i and ahead > 0.0 and s_k - float(length[r]) < shared \
                                    and ahead - float(length[r]) < best:
                                best, speed = ahead - float(length[r]), float(view.speed[r])
                        offset += self.map.shape_length(lane_k)
            if best < math.inf:
                break
        return best, speed

    def _intruder(self, i: int, path: LanePath, s_f: float, view: RoadUsers,
                  occupancy: dict) -> tuple[float, float]:
        """(gap [m], speed [m/s]) of the nearest vehicle ahead on a neighbouring lane whose body
        reaches into the current lane; (inf, 0) if none."""
        lane = path.lanes[0]
        line = self.map.lane_line(lane)
        best, speed = math.inf, 0.0
        if line is None:
            return best, speed
        for other in self.map.neighbours(lane):
            for pos, r in occupancy.get(other, ()):
                ahead = pos * path.scales[0] - s_f
                if r == i or ahead <= 0.0 or ahead - float(view.length[r]) > self.config.lookahead_m:
                    continue
                corners = footprints(view.xy[r:r + 1], view.heading[r:r + 1], view.length[r:r + 1],
                                     view.width[r:r + 1])[0]
                if shapely.distance(line, shapely.points(corners)).min() < float(view.width[i]) / 2.0 + 0.3:
                    gap = ahead - float(view.length[r])
                    if gap < best:
                        best, speed = gap, float(view.speed[r])
        return best, speed

    def _yield_to_mergers(self, plans: list[_Plan], view: RoadUsers) -> None:
        """First come, first served at a lane change too: a CAV on the target lane that came
        under control after a merging CAV whose front is ahead of its own opens a gap for it."""
        mergers = [p for p in plans if p.merge is not None]
        if not mergers:
            return
        cav = self.ctx.site.config.cav
        for plan in plans:
            lane = view.lane[plan.row] if view.lane else ""
            for m in mergers:
                target, m_front, _ = m.merge
                if m is plan or self.arrival[m.vid] > self.arrival[plan.vid]:
                    continue
                if lane == target:
                    own = float(view.lane_pos[plan.row]) * self.map.lane_scale(target)
                else:
                    up = dict(self._upstream_of(target)).get(lane)
                    if up is None:
                        continue
                    own = float(view.lane_pos[plan.row]) * self.map.lane_scale(lane) - up
                if m_front <= own:
                    continue
                # Keep a standstill gap more than car-following would, so the merger's new
                # follower gap is clearly acceptable.
                gap = m_front - m.length - own - self.idm.min_gap_m
                if gap <= 0.5:  # alongside: drop back
                    plan.yield_decel = max(plan.yield_decel, cav.decel_mps2)
                elif gap < plan.leader_gap:
                    plan.leader_gap, plan.leader_speed = gap, m.v

    def _upstream_of(self, lane: str) -> list[tuple[str, float]]:
        """(lane, distance from its start to the start of ``lane`` [m]) for the movements into
        ``lane`` and the lanes they leave from."""
        if lane not in self._upstream:
            out = []
            for mv in self.map.movements.values():
                if mv.to_lane != lane or mv.is_crossing:
                    continue
                total = sum(self.map.shape_length(x) for x in mv.lanes)
                offset = 0.0
                for x in mv.lanes:
                    out.append((x, total - offset))
                    offset += self.map.shape_length(x)
                out.append((mv.from_lane, total + self.map.shape_length(mv.from_lane)))
            self._upstream[lane] = out
        return self._upstream[lane]

    def _plan_lane_change(self, plan: _Plan, path: LanePath, s_f: float, lane_pos: float, view: RoadUsers,
                          occupancy: dict) -> None:
        """Change lanes into a safe gap (for itself and its new follower) or get ready to stop
        before the lane ends; once started, go through with it."""
        need = self.map.lane_change_of(path)
        if need is None:
            self._lc.pop(plan.vid, None)
            return
        target, direction, end_s = need
        plan.lane_end = end_s - s_f
        v, cav = plan.v, self.ctx.site.config.cav
        front, rear = lane_pos * self.map.lane_scale(target), lane_pos * self.map.lane_scale(target) - plan.length
        lead_gap, lead_v, lag_gap, lag_v = math.inf, 0.0, math.inf, 0.0
        candidates = [(pos * self.map.lane_scale(target), r) for pos, r in occupancy.get(target, ())]
        for lane, dist in self._upstream_of(target):
            candidates += [(pos * self.map.lane_scale(lane) - dist, r) for pos, r in occupancy.get(lane, ())]
        for pos, r in candidates:
            if r == plan.row:
                continue
            length = float(view.length[r])
            if pos - length / 2.0 >= front - plan.length / 2.0:
                if pos - length - front < lead_gap:
                    lead_gap, lead_v = pos - length - front, float(view.speed[r])
            elif rear - pos < lag_gap:
                lag_gap, lag_v = rear - pos, float(view.speed[r])
        a_lead = idm_accel(v, max(v, plan.v_max), lead_gap, v - lead_v, self.idm)
        safe = min(lead_gap, lag_gap) >= self.idm.min_gap_m and a_lead >= -cav.decel_mps2
        if safe and lag_gap < math.inf:
            safe = idm_accel(lag_v, max(lag_v, plan.v_max), lag_gap, lag_v - v, self.idm) >= -cav.decel_mps2
        # room to finish before the lane ends (a standing car slides over where it stands)
        room = v * self.config.lane_change_s < plan.lane_end - self.config.stop_margin_m or v < 0.1
        due = plan.lane_end <= self.config.lane_change_within_m
        plan.merge = (target, front, lane_pos) if due else None
        under_way = self._lc.get(plan.vid) == target
        if under_way and self.config.abort_lane_change and min(lead_gap, lag_gap) < self.idm.min_gap_m / 2.0:
            del self._lc[plan.vid]
            under_way = False
        if under_way or (safe and room and due):
            self._lc[plan.vid] = target
            plan.lane_change = direction
            if lead_gap < plan.leader_gap:
                plan.leader_gap, plan.leader_speed = lead_gap, lead_v

    def _schedule(self, plan: _Plan, held: _Held, now: float) -> None:
        """Give ``plan`` its slot (its kept one, if it has one it can keep) and add its occupancy to ``held``."""
        cfg, cav = self.config, self.ctx.site.config.cav
        a_max, b, buf = cav.accel_mps2, cav.decel_mps2, cfg.buffer_s
        v, vm = plan.v, plan.v_max
        windows: list[tuple[int, float, float]] = []
        kept = self._kept.get(plan.vid)
        if plan.s_first is None:
            self.slots.pop(plan.vid, None)
            self._kept.pop(plan.vid, None)
            kept = None
            for k, _, s_out in plan.areas:
                windows.append((k, 0.0, travel_time(s_out, v, a_max, vm)))
        else:
            s0 = plan.s_first
            T = travel_time(s0, v, a_max, vm)
            if plan.leader_gap < math.inf:  # not before the leader's rear has cleared the point
                behind = s0 + cav.min_gap_m - plan.leader_gap
                if behind > 0.0:
                    T = max(T, travel_time(behind, plan.leader_speed, a_max, vm))
            plan.earliest = T
            future = [(k, s_in, s_out) for k, s_in, s_out in plan.areas if s_in > 0.0]
            # what holds each area against this CAV: everything but the vehicles that give way to it
            blocking = {k: [(h0, h1) for h0, h1, who in held.get(k, ())
                            if who is None or (who != plan.vid if isinstance(who, str)
                                               else not self._gives_way(who, h1, plan, k, s_in, s_out))]
                        for k, s_in, s_out in future}

            def occupancy(T: float) -> list[tuple[int, float, float]]:
                v_arr = arrival_speed(v, s0, T, vm, a_max, b)
                return [(k, T + travel_time(s_in - s0, v_arr, a_max, vm), T + travel_time(s_out - s0, v_arr, a_max, vm))
                        for k, s_in, s_out in future]

            def clashes(occ: list[tuple[int, float, float]]) -> list[tuple[float, float]]:
                """(shift, s_in): how much later the slot must be to clear each area's holders, buffer included."""
                out = []
                for (k, t_in, t_out), (_, s_in, _) in zip(occ, future):
                    for h_in, h_out in blocking[k]:
                        if t_in < h_out + buf and t_out + buf > h_in:
                            out.append((h_out + buf - t_in, s_in))
                return out

            def shift_of(occ: list[tuple[int, float, float]]) -> float:
                return max((x for x, _ in clashes(occ)), default=0.0)

            if kept is not None:
                T = max(T, kept.slot - now)
                if T > plan.earliest + 0.05:  # it waits for its kept slot: an earlier one, if one is free now
                    T = self._earlier(plan, occupancy, shift_of, T, now)
                occ = occupancy(T)
                # an HDV or a pedestrian took an area (or an earlier kept CAV runs late): a new slot
                # only if it can still stop before its first area; else it goes and the others yield
                if shift_of(occ) > 1e-6 and self._can_stop(plan):
                    del self._kept[plan.vid]
                    kept = None
                    T = plan.earliest
            if kept is None:
                occ = occupancy(T)
                if not plan.committed:
                    for _ in range(cfg.max_iterations):
                        shift = shift_of(occ)
                        if shift <= 1e-6:
                            break
                        T += max(shift, 0.05)
                        occ = occupancy(T)
                    else:  # no slot found by stepping: after everything it meets
                        T = max([h_out for k, _, _ in future for _, h_out in blocking[k]] + [T]) + buf
                        occ = occupancy(T)
            if kept is not None or plan.committed:
                self._stop_inside(plan, [s_in for x, s_in in clashes(occ) if x > 1e-6])
                if plan.stop_inside is not None:  # it will stand before that area, in those before it
                    occ = [(k, t_in, cfg.horizon_s if s_in < plan.stop_inside else t_out)
                           for (k, t_in, t_out), (_, s_in, _) in zip(occ, future)]
            plan.slot = T
            v_arr = arrival_speed(v, s0, T, vm, a_max, b)
            for k, s_in, s_out in plan.areas:
                if s_in <= 0.0:  # already inside: holds it until its rear leaves
                    windows.append((k, 0.0, T if s_out <= s0 else T + travel_time(s_out - s0, v_arr, a_max, vm)))
            windows.extend(occ)
            self.slots[plan.vid] = now + T
        if kept is not None and not kept.windows:  # granted again, earlier
            kept.windows = {k: (now + t_in, now + t_out) for k, t_in, t_out in windows}
        elif kept is not None:  # what it was granted stays held, beside where it now expects to be
            windows = [(k, min(t_in, kept.windows[k][0] - now), max(t_out, kept.windows[k][1] - now))
                       if k in kept.windows else (k, t_in, t_out) for k, t_in, t_out in windows]
            kept.windows = {k: (now + t_in, now + t_out) for k, t_in, t_out in windows}
        elif cfg.keep_reservations and plan.s_first is not None and self._keeps(plan):
            granted = {k: (now + t_in, now + t_out) for k, t_in, t_out in windows}
            self._kept[plan.vid] = _Kept(now, now + plan.slot, granted)
        for k, t_in, t_out in windows:
            held.setdefault(k, []).append((t_in, t_out, None))
        areas = self.map.areas
        self.reservations[plan.vid] = [(areas[k].id, now + t_in, now + t_out) for k, t_in, t_out in windows]

    def _earlier(self, plan: _Plan, occupancy, shift_of, T: float, now: float) -> float:
        """An earlier slot than the kept one at ``T`` [s] for a CAV that waits for it, if one is free
        of every holder and of every other kept reservation (those kept after it were granted
        around its own); the kept reservation moves there. ``T`` if none is."""
        buf = self.config.buffer_s
        others = [kp.windows for vid, kp in self._kept.items() if vid != plan.vid]

        def shift(occ: list[tuple[int, float, float]]) -> float:
            out = shift_of(occ)
            for k, t_in, t_out in occ:
                for w in others:
                    if k in w and t_in < w[k][1] - now + buf and t_out + buf > w[k][0] - now:
                        out = max(out, w[k][1] - now + buf - t_in)
            return out

        t = plan.earliest
        for _ in range(self.config.max_iterations):
            step = shift(occupancy(t))
            if step <= 1e-6:
                break
            t += max(step, 0.05)
            if t >= T - 0.05:
                return T
        else:
            return T
        kept = self._kept[plan.vid]
        kept.slot, kept.windows = now + t, {}
        return t

    def _stop_inside(self, plan: _Plan, taken: list[float]) -> None:
        """A CAV that goes on past its first area (it cannot stop before it) stops before the nearest
        later area it meets taken (``taken``: their distances [m]) that it still can stop before."""
        cav = self.ctx.site.config.cav
        reach = stopping_distance(plan.v, cav.emergency_decel_mps2, self.config.reaction_s) + self.config.stop_margin_m
        plan.stop_inside = min((d for d in taken if d > reach), default=None)

    def _keeps(self, plan: _Plan) -> bool:
        """Whether a CAV keeps the slot it has just been given: it could not stop before its first
        area at its comfortable deceleration after one reaction step, or it is inside the junction."""
        cav = self.ctx.site.config.cav
        inside = bool(plan.path is not None and self.map.movement_of(plan.path.lanes[0]) is not None)
        return inside or (plan.v > 0.1 and stopping_distance(plan.v, cav.decel_mps2, self.config.reaction_s)
                          > plan.s_first - self.config.stop_margin_m)

    def _can_stop(self, plan: _Plan) -> bool:
        """Whether a CAV can still stop before its first area, braking as hard as it can after one reaction step."""
        cav = self.ctx.site.config.cav
        return stopping_distance(plan.v, cav.emergency_decel_mps2, self.config.reaction_s) < plan.s_first

    # -- who gives way to a CAV ----------------------------------------------------------------------

    def _span(self, path: LanePath, k: int) -> tuple[float, float]:
        """(s_in, s_out) of area ``k`` on ``path`` [m]."""
        spans = self._spans.get(id(path))  # paths live in the conflict map's cache: ids stay unique
        if spans is None:
            spans = self._spans[id(path)] = {kk: (a, b) for kk, a, b in path.areas}
        return spans[k]

    def _gives_way(self, who: _Holder, h_out: float, plan: _Plan, k: int, s_in: float, s_out: float) -> bool:
        """Whether vehicle ``who``, predicted to hold area ``k`` until ``h_out`` [s], lets the CAV of
        ``plan`` (its front ``s_in``/``s_out`` [m] from the area's ends) through first."""
        cfg, hdv = self.config, self.ctx.site.config.hdv
        area = self.map.areas[k]
        if plan.stuck and who.speed < 0.1 and not self._in_the_way(who.row, plan):
            return True  # it stands too, off the CAV's way: it waits for the CAV
        if cfg.follow_through and self._follows(who, plan, k):
            return True
        h_in_s, h_out_s = self._span(who.path, k)
        if area.kind == "merging":
            # both go on in one lane: the one further from the merge's end follows the other
            behind = (h_out_s - who.s_front) - (s_out - plan.length)
            if behind >= cfg.merge_follow_m + max(0.0, who.speed ** 2 - plan.v ** 2) / (2.0 * hdv.decel_mps2):
                return True
        if not cfg.hdv_right_of_way or who.stop_at is None or h_in_s < who.stop_at - 1e-6:
            return False
        # it yields to a CAV it sees coming before it would have cleared the area (SUMO's drivers take a
        # foe's arrival at its full acceleration from its current speed)
        if travel_time(s_in, plan.v, self.ctx.site.config.cav.accel_mps2, plan.v_max) > h_out + hdv.jm_timegap_minor_s:
            return False
        mine, theirs = area.lanes if area.lanes[0] in plan.path.lanes else area.lanes[::-1]
        return self._must_yield(theirs, mine) and self._sees(who.row, plan.row)

    def _follows(self, who: _Holder, plan: _Plan, k: int) -> bool:
        """Whether vehicle ``who`` comes to area ``k`` behind the CAV of ``plan`` on the CAV's own lanes:
        it cannot enter the area before the CAV, so it does not hold it against it. (A vehicle on the
        CAV's lane behind it is left out of the holders altogether; this covers the one still on the
        approach once the CAV has entered the junction. Without it, the CAV yields to its own
        follower's predicted arrival, brakes inside the junction, the follower brakes behind it, and
        the queue crawls through its green: fukuoka's one-lane cross street lost most of its
        capacity so.)"""
        cav_lane = plan.path.lanes[0]
        s_cav = who.path.lane_s(cav_lane, float(self._view.lane_pos[plan.row]))
        if s_cav is None or s_cav <= who.s_front:
            return False  # not on its way to the CAV's lane, or not behind the CAV
        hit = self.map.movement_of(cav_lane)
        first = hit[0].lanes[0] if hit is not None else None  # the first lane of the CAV's movement
        return any(lane in who.path.lanes and (lane in plan.path.lanes or lane == first)
                   for lane in self.map.areas[k].lanes)

    def _in_the_way(self, row: int, plan: _Plan) -> bool:
        """Whether the footprint of the vehicle in ``row`` reaches onto the movement ``plan``'s CAV is on."""
        if row not in self._footprints:
            view = self._view
            corners = footprints(view.xy[row:row + 1], view.heading[row:row + 1], view.length[row:row + 1],
                                 view.width[row:row + 1])[0]
            self._footprints[row] = shapely.Polygon(corners)
        movement = self.map.movement_of(plan.path.lanes[0])[0]
        return bool(movement.band.intersects(self._footprints[row]))

    def _must_yield(self, movement: str, foe: str) -> bool:
        """Whether ``movement`` must yield to ``foe`` by the junction's rules now: SUMO's response
        matrix on an unsignalised minor link (a stop sign included; not an all-way stop or a
        zipper), or on a minor green ("g"); never on a major green, a red or a yellow."""
        state = self._signal(movement, self._signals)
        if state not in "gO":
            return False
        key = (movement, foe)
        if key not in self._yields:
            conn, foe_conn = self._connection(movement), self._connection(foe)
            self._yields[key] = conn is not None and foe_conn is not None and conn.getState() not in "wZ" \
                and bool(conn.getJunction().forbids(foe_conn, conn))
        return self._yields[key]

    def _connection(self, movement: str):
        """The sumolib connection of a movement (None if it has none)."""
        node = self.map.net.getNode(self.map.movements[movement].junction)
        return next((c for c in node.getConnections() if c.getViaLaneID() == movement), None)

    def _sees(self, viewer: int, target: int) -> bool:
        """Whether the driver in row ``viewer`` sees the vehicle in row ``target``: no building hides
        all of it (its centre and corners) from a point 1 m ahead of the driver's footprint centre
        (the twin hides what a driver cannot see from SUMO's junction model, so such a driver does
        not yield)."""
        if self._buildings is None:
            return True
        if (viewer, target) in self._sight:
            return self._sight[viewer, target]
        view = self._view
        h = float(view.heading[viewer])
        eye = view.xy[viewer] + np.array([math.cos(h), math.sin(h)])
        corners = footprints(view.xy[target:target + 1], view.heading[target:target + 1],
                             view.length[target:target + 1], view.width[target:target + 1])[0]
        points = np.vstack([view.xy[target:target + 1], corners])
        rays = shapely.linestrings([[eye, q] for q in points])
        seen = self._sight[viewer, target] = not bool(shapely.intersects(self._buildings, rays).all())
        return seen

    def _accel(self, plan: _Plan) -> float:
        """The command: the slowest of the slot profile, the speed cap, the leader and a red light."""
        cav, dt = self.ctx.site.config.cav, self.ctx.step_length_s
        v, vm = plan.v, plan.v_max
        a = min(cav.accel_mps2, max(-cav.decel_mps2, (vm - v) / dt))
        if plan.slot is not None and not plan.committed and plan.slot > plan.earliest + 1e-3:
            # Aim a margin short of the area: a CAV that waits stands clear of it.
            a = min(a, accel_to_arrive(v, plan.s_first - self.config.stop_margin_m, plan.slot, vm,
                                       cav.accel_mps2, cav.decel_mps2, dt))
        if plan.leader_gap < math.inf:
            a = min(a, idm_accel(v, max(vm, v), plan.leader_gap, v - plan.leader_speed, self.idm))
        if plan.stop_at is not None:  # a red light
            a = min(a, self._stop_before(v, vm, plan.stop_at))
        if plan.stop_inside is not None:
            a = min(a, self._stop_before(v, vm, plan.stop_inside))
        if plan.yield_decel:
            a = min(a, -plan.yield_decel)
        if plan.lane_end is not None and not plan.lane_change:  # no gap yet: be ready to stop at the lane's end
            a = min(a, self._stop_before(v, vm, plan.lane_end))
        return float(min(cav.accel_mps2, max(-cav.emergency_decel_mps2, a)))

    def _stop_before(self, v: float, vm: float, distance: float) -> float:
        """Approach a point ``distance`` ahead as a standing obstacle, braking harder than
        comfortable only if it must."""
        cav, margin = self.ctx.site.config.cav, self.config.stop_margin_m
        a = idm_accel(v, max(vm, v), max(distance + self.idm.min_gap_m - margin, 0.0), v, self.idm)
        if stopping_distance(v, cav.decel_mps2) >= distance - margin:
            a = min(a, accel_to_stop(v, distance - margin, cav.emergency_decel_mps2))
        return a
