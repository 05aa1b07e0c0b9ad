"""What one training episode is made of: the reset options (a typed schema a curriculum sets
per episode) and where the episode's CAVs start, so that they reach the junction together.

Overlapping arrivals: the episode's N_t CAVs start just outside the RSU's observe ring,
each on its route's first lane at the lane's speed limit (capped by the CAV's top speed),
placed so that, driving on at that speed (slowing only to a later lane's lower limit),
they would reach their conflict areas within ``arrival_spread_s`` of each other. Only
routes whose path enters the service area take part, and only the conflict areas the
path meets inside it count. A CAV's conflict area is where it first meets another CAV of
the episode: the first vehicle conflict area they share, or, on a merge by lane change
(an acceleration lane), the start of the first edge they share (else its first vehicle
area, else its first area of any kind, else the point nearest the RSU). Movements are
drawn by the site's route weights (with two CAVs or more, among the routes the RSU takes
over before their first junction where the site has such: on fukuoka a CAV from the south
is taken over only inside the junction, so its own planner meets the signal first), each after the first among the routes that meet one
already drawn (the first among those that meet some route), and among those on a lane
with room for one more CAV within the spread at the safe headway, where there are such
routes, with a weight divided by (1 + CAVs already on its start lane)^2, so that they
come from different approaches where the site has them. CAVs on the same lane keep a
safe headway (length, standstill gap and time headway at their speed) by starting the
follower further back.

The plan is kept, not only made: until the RSU takes a CAV over (its first command, see
:meth:`~v2i2v.sim.cosim.CoSimulation.cruise`), it drives at its planned speed with car
following only (:meth:`ArrivalPlanner.cruise_speed`, SUMO's Krauss safe speed to the
road user ahead on its path), not with the onboard planner, whose gap acceptance would
yield to the other CAVs at a junction it is still 25-50 m from, nor with SUMO's own
driver, which would brake it for a stop sign or a red light inside the zone; both are
the RSU's to handle once it is inside. Off its start lane, or a braking distance short of
a junction that comes before the zone (:meth:`ArrivalPlanner.may_cruise`), the onboard
planner drives it on. Background vehicles that would hold a CAV up before its
conflict area (on its path from a headway behind its start to the area: a queue at a
stop line, a slower car) are removed at the placement; the demand replaces them at the
fringe. Measured (``V2IParallelEnv.arrival_at_takeover_s``: the takeover time plus the
time from where it was taken over at its speed, what the placement controls; the policy
drives after it), the realised arrivals of 4-CAV episodes fall within the 3 s spread in
20 of 20 seeds on tokushima, campus and hyogo and 19 of 20 on fukuoka; with the onboard
planner on the approach, 1 of 6 on tokushima.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from v2i2v.config import ConfigError, from_dict
from v2i2v.controllers.autoware import AutowareParams
from v2i2v.env.paths import SiteGeometry
from v2i2v.sites.conflicts import LanePath
from v2i2v.sites.site import Route, Site
from v2i2v.sim.simulation import Simulation
from v2i2v.world import Kind, RoadUsers

MANEUVERS = ("left", "straight", "right")
RING_MARGIN_M = 2.0
"""How far outside the observe ring a CAV's front starts (at least) [m]."""


@dataclass(frozen=True)
class EpisodeOptions:
    """The options of one :meth:`~v2i2v.env.parallel.V2IParallelEnv.reset` (``reset(options=...)``);
    a field left out takes the env config's default."""

    n_cavs: int | None = None  # CAVs of the episode (default: the config's, else N ~ U{1..n_cavs_max}) [veh]
    arrival_spread_s: float | None = None  # planned arrivals at the conflict areas within this span [s]
    movements: tuple[str, ...] | None = None  # CAV routes (ids) or manoeuvres (left/straight/right) to draw from
    hdv_density: float | None = None  # background HDVs as a multiple of the config's HDV population [-]
    pedestrian_rate: float | None = None  # pedestrian arrivals from the reset on (default: the site's) [ped/h]
    careless_share: float | None = None  # share of new pedestrians who cross whatever comes [-]

    def __post_init__(self) -> None:
        if self.n_cavs is not None and self.n_cavs < 1:
            raise ValueError(f"n_cavs must be at least 1, got {self.n_cavs}")
        if self.arrival_spread_s is not None and not self.arrival_spread_s >= 0:
            raise ValueError(f"arrival_spread_s must be >= 0, got {self.arrival_spread_s:g}")
        if self.hdv_density is not None and not 0 <= self.hdv_density <= 5:
            raise ValueError(f"hdv_density must be in [0, 5], got {self.hdv_density:g}")
        if self.pedestrian_rate is not None and not self.pedestrian_rate >= 0:
            raise ValueError(f"pedestrian_rate must be >= 0 ped/h, got {self.pedestrian_rate:g}")
        if self.careless_share is not None and not 0 <= self.careless_share <= 1:
            raise ValueError(f"careless_share must be in [0, 1], got {self.careless_share:g}")
        if self.movements is not None and not self.movements:
            raise ValueError("movements must name at least one route or manoeuvre")


def parse_options(options: Mapping[str, Any] | None) -> EpisodeOptions:
    """Check ``reset(options=...)`` against :class:`EpisodeOptions`: a ConfigError names an unknown
    key (and the known ones) or a bad value. ``None`` values mean the default."""
    if options is None:
        return EpisodeOptions()
    if not isinstance(options, Mapping):
        raise ConfigError(f"reset options: expected a mapping, got {type(options).__name__}")
    plain = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in options.items() if v is not None}
    if isinstance(plain.get("movements"), str):
        plain["movements"] = [plain["movements"]]
    return from_dict(EpisodeOptions, plain, source="reset options")


def movement_routes(site: Site, movements: Sequence[str] | None) -> list[Route]:
    """The CAV routes an episode draws from: all of the site's, or those ``movements`` names
    (route ids or manoeuvres); a ConfigError names one that matches none."""
    routes = [r for r in site.config.routes if r.cav]
    if movements is None:
        return routes
    chosen: list[Route] = []
    for m in movements:
        hit = [r for r in routes if r.id == m or r.maneuver == m]
        if not hit:
            known = ", ".join([r.id for r in routes] + [x for x in MANEUVERS if any(r.maneuver == x for r in routes)])
            raise ConfigError(f"reset options: movements: {m!r} is no CAV route or manoeuvre of site "
                              f"{site.name!r} (known: {known})")
        chosen += [r for r in hit if r not in chosen]
    return chosen


@dataclass(frozen=True)
class Placement:
    """Where one CAV of the episode starts, and when it is planned to reach its conflict area."""

    route: Route
    lane: str  # start lane (on the route's first edge)
    lane_pos_m: float  # SUMO lane position of its front bumper [m]
    speed_mps: float  # start speed, held to the conflict area in the plan [m/s]
    start_s: float  # path distance of its front at the start [m]
    conflict_s: float  # path distance of the start of its conflict area from the lane's start [m]
    arrival_s: float  # planned time from the placement to the conflict area [s]


@dataclass(frozen=True)
class _Approach:
    route: Route
    lane: str
    scale: float  # shape length over SUMO length of the start lane [-]
    lane_end_s: float  # path distance where the start lane ends [m]
    ring_s: float  # path distance where the path enters the observe ring [m]
    speed_mps: float  # start speed [m/s]
    areas: dict[int, float]  # conflict area index -> s_in along the path [m]
    vehicle_areas: frozenset[int]  # those between vehicle movements
    starts: tuple[float, ...]  # path distance of each lane's start [m]
    speeds: tuple[float, ...]  # speed on each lane: its limit, capped by the start speed [m/s]
    path: LanePath  # the lanes from the start lane on
    centre_s: float  # path distance of the point nearest the RSU [m]
    zone_s: float  # path distance where the path enters the service area [m]

    def free_flow_s(self, s_from: float, s_to: float, speed_mps: float) -> float:
        """Time [s] from path distance ``s_from`` to ``s_to`` holding ``speed_mps`` on the lane it
        is on, then each later lane's limit where that is lower (the plan's speed model)."""
        t = 0.0
        for a, b, limit in zip(self.starts, (*self.starts[1:], np.inf), self.path.speeds):
            lo, hi = max(a, s_from), min(b, s_to)
            if hi > lo:
                t += (hi - lo) / max(speed_mps if a <= s_from else min(speed_mps, limit), 0.1)
        return t

    def beyond_lane_s(self, s_to: float) -> float:
        """Time [s] from the end of the start lane to path distance ``s_to`` at the lanes' speeds
        (a junction's internal lanes are slower: the onboard planner brakes for them)."""
        t = 0.0
        for a, b, v in zip(self.starts[1:], (*self.starts[2:], np.inf), self.speeds[1:]):
            if s_to <= a:
                break
            t += (min(b, s_to) - a) / v
        return t


class ArrivalPlanner:
    """Draws an episode's movements and places its CAVs for overlapping arrivals (see the module doc)."""

    def __init__(self, site: Site, geometry: SiteGeometry) -> None:
        self.site = site
        self.geometry = geometry
        rsu = site.config.rsu
        self.centre = np.asarray(rsu.position, dtype=float)
        self.ring_m = rsu.service_radius_m + rsu.observe_ring_m
        self._approaches: dict[str, _Approach | None] = {}
        # a follower keeps the larger of its SUMO time headway and the onboard planner's
        # (which drives it until the RSU takes over)
        self.headway_s = max(site.config.cav.tau_s, AutowareParams().time_headway_s)

    def approach(self, route: Route) -> _Approach | None:
        """The start geometry of ``route`` (None if the route has no path in the net)."""
        if route.id not in self._approaches:
            self._approaches[route.id] = self._build(route)
        return self._approaches[route.id]

    def _build(self, route: Route) -> _Approach | None:
        path = self.geometry.path(route, None)
        if path is None:
            return None
        lp = path.lanes
        s = np.arange(0.0, path.length_m, 0.5)
        d = np.array([np.linalg.norm(path.point(x) - self.centre) for x in s])
        zone = s[d <= self.site.config.rsu.service_radius_m]
        if not len(zone):
            return None  # the RSU never controls a CAV on this route
        ring_s = float(s[np.argmax(d <= self.ring_m)])
        cav = self.site.config.cav
        speed = min(lp.speeds[0], cav.max_speed_mps) * cav.speed_factor
        kinds = self.geometry.conflicts.areas
        # the areas the RSU handles: those the path meets inside the service area
        areas = {int(k): float(a) for k, a, b in lp.areas if a <= zone[-1] and b >= zone[0]}
        lane_end = lp.starts[1] if len(lp.starts) > 1 else lp.length_m
        return _Approach(route, lp.lanes[0], lp.scales[0], float(lane_end), ring_s, float(speed), areas,
                         frozenset(k for k in areas if kinds[k].kind != "pedestrian"), tuple(lp.starts),
                         tuple(min(v, speed) for v in lp.speeds), lp, float(s[np.argmin(d)]), float(zone[0]))

    def arrival_after(self, placement: Placement, lane: str, lane_pos_m: float, speed_mps: float) -> float | None:
        """Time [s] a CAV of ``placement`` now at ``lane_pos_m`` on ``lane`` at ``speed_mps`` needs
        to its conflict area in the plan's speed model (0 if it is past the area's start); None
        if the lane is not on its path."""
        ap = self.approach(placement.route)
        s = ap.path.lane_s(lane, lane_pos_m)
        if s is None:
            return None
        return ap.free_flow_s(s, placement.conflict_s, speed_mps)

    def movements(self, routes: Sequence[Route], n: int, rng: np.random.Generator,
                  spread_s: float = np.inf) -> list[Route]:
        """``n`` routes by weight (of the routes whose path enters the service area; for ``n`` > 1
        of those that enter it before their first junction, where there are such), each after
        the first among those conflicting with one drawn (the first, when ``n`` > 1, among those
        that conflict with some route), and among those on a lane with room for one more CAV within ``spread_s`` at the safe
        headway where there are such routes."""
        routes = [r for r in routes if self.approach(r) is not None]
        if not routes:
            raise ValueError(f"site {self.site.name!r}: no CAV route has a path in the net")
        if n > 1:  # the plan holds for CAVs taken over before their junction (not fukuoka's from the south)
            routes = [r for r in routes if self.approach(r).zone_s <= self.approach(r).lane_end_s] or routes
        meets = {(a.id, b.id): self.meeting_s(self.approach(a), self.approach(b)) is not None
                 for a in routes for b in routes}
        # with two CAVs or more, the first is on a route that some other route meets
        meeting = [r for r in routes if any(meets[r.id, o.id] for o in routes)]
        chosen: list[Route] = []
        for _ in range(n):
            pool = ([r for r in routes if any(meets[r.id, c.id] for c in chosen)]
                    or (meeting if n > 1 else []) or routes)
            queued = [sum(self.approach(c).lane == self.approach(r).lane for c in chosen) for r in pool]
            room = [q * self._headway(self.approach(r)) <= spread_s + 1e-9 for r, q in zip(pool, queued)]
            if any(room):
                pool, queued = [r for r, ok in zip(pool, room) if ok], [q for q, ok in zip(queued, room) if ok]
            # a lane that already has CAVs is less likely: a queue on one lane spreads the arrivals
            w = np.array([r.weight / (1 + q) ** 2 for r, q in zip(pool, queued)], dtype=float)
            chosen.append(pool[int(rng.choice(len(pool), p=w / w.sum()))])
        return chosen

    @staticmethod
    def meeting_s(ap: _Approach, other: _Approach) -> float | None:
        """Path distance [m] along ``ap`` where a CAV on it meets one on ``other``: the start of
        the first vehicle conflict area they share, else (a merge by lane change, as on an
        acceleration lane) the start of the first edge they share, if they come from different
        edges; None if they do not meet."""
        shared = ap.vehicle_areas & other.vehicle_areas
        if shared:
            return min(ap.areas[k] for k in shared)
        edge = lambda lane: lane.rpartition("_")[0]  # noqa: E731
        if edge(ap.lane) == edge(other.lane):
            return None
        theirs = {edge(lane) for lane in other.path.lanes if not lane.startswith(":")}
        return next((s for lane, s in zip(ap.path.lanes, ap.path.starts)
                     if not lane.startswith(":") and edge(lane) in theirs), None)

    def _headway(self, ap: _Approach) -> float:
        """Safe time headway [s] of a CAV behind another on ``ap``'s start lane, front to front."""
        cav = self.site.config.cav
        return (cav.length_m + cav.min_gap_m) / ap.speed_mps + self.headway_s

    def place(self, routes: Sequence[Route], spread_s: float, rng: np.random.Generator) -> list[Placement]:
        """Start positions and speeds of CAVs on ``routes`` (one each) for arrivals within ``spread_s``."""
        aps = [self.approach(r) for r in routes]
        conflict = []
        for i, ap in enumerate(aps):
            met = [m for j, other in enumerate(aps) if j != i if (m := self.meeting_s(ap, other)) is not None]
            fallback = [ap.areas[k] for k in ap.vehicle_areas] or list(ap.areas.values()) or [ap.centre_s]
            conflict.append(min(met or fallback))
        offset = self._offsets(aps, spread_s, rng)
        # time to the conflict area: on the start lane at the start speed, then at the lanes' limits
        inner = [ap.beyond_lane_s(c) for ap, c in zip(aps, conflict)]
        # the first arrival is as early as lets every CAV start outside the ring
        t0 = max((ap.lane_end_s - ap.ring_s + RING_MARGIN_M) / ap.speed_mps + t_in - u
                 for ap, t_in, u in zip(aps, inner, offset))
        start = [min(ap.lane_end_s - ap.speed_mps * (t0 + u - t_in), ap.lane_end_s - 0.1)
                 for ap, t_in, u in zip(aps, inner, offset)]
        cav = self.site.config.cav
        for lane in {ap.lane for ap in aps}:
            # front to back along the lane: a follower starts a safe headway behind its leader
            on = sorted((i for i, ap in enumerate(aps) if ap.lane == lane), key=lambda i: -start[i])
            for lead, follow in zip(on, on[1:]):
                gap = cav.length_m + cav.min_gap_m + aps[follow].speed_mps * self.headway_s
                start[follow] = min(start[follow], start[lead] - gap)
        out = []
        for ap, c, s, t_in in zip(aps, conflict, start, inner):
            s = max(s, 0.0)
            out.append(Placement(ap.route, ap.lane, s / ap.scale, ap.speed_mps, s, c,
                                 (ap.lane_end_s - s) / ap.speed_mps + t_in))
        return out

    def _offsets(self, aps: Sequence[_Approach], spread_s: float, rng: np.random.Generator) -> np.ndarray:
        """Each CAV's planned arrival after the first [s]: uniform within the spread, except that
        CAVs on one lane arrive a safe headway apart (uniform over the orders that allow it; one
        after the other at the headway where the spread is too short for them)."""
        offset = np.zeros(len(aps))
        for lane in dict.fromkeys(ap.lane for ap in aps):
            on = [i for i, ap in enumerate(aps) if ap.lane == lane]
            heads = [self._headway(aps[i]) for i in on[1:]]
            slack = max(spread_s - sum(heads), 0.0)
            draws = np.sort(rng.uniform(0.0, slack, len(on))) if slack > 0 else np.zeros(len(on))
            offset[on] = draws + np.concatenate([[0.0], np.cumsum(heads)])
        return offset

    def may_cruise(self, placement: Placement, lane: str, lane_pos_m: float, speed_mps: float) -> bool:
        """Whether a CAV of ``placement`` at ``lane_pos_m`` on ``lane`` at ``speed_mps`` (not yet
        under the RSU) may go on cruising: on its start lane, and, where its path enters the
        service area only after the junction at the lane's end (an RSU off the corner), still
        farther from that junction than its reaction and comfortable braking distance, so
        that the onboard planner gets it in time to stop for a signal or a foe there."""
        ap = self.approach(placement.route)
        if lane != placement.lane:
            return False
        if ap.zone_s <= ap.lane_end_s:
            return True  # taken over before the junction
        cav = self.site.config.cav
        brake = speed_mps * cav.tau_s + speed_mps**2 / (2.0 * cav.decel_mps2)
        return ap.lane_end_s - lane_pos_m * ap.scale > brake + RING_MARGIN_M

    def cruise_speed(self, placement: Placement, users: RoadUsers, row: int,
                     by_lane: Mapping[str, Sequence[int]] | None = None) -> float:
        """Speed [m/s] of an episode CAV (row ``row`` of ``users``) on its approach: its planned
        speed, or less behind a slower road user on its path, by SUMO's own car-following model
        (Krauss' safe speed with the CAV type's reaction time, deceleration and standstill gap).
        ``by_lane``: the rows of ``users`` on each lane (made here if left out)."""
        lanes = users.lane
        path = self.approach(placement.route).path
        s_front = path.lane_s(lanes[row], float(users.lane_pos[row])) if lanes else None
        if s_front is None:
            return placement.speed_mps
        if by_lane is None:
            by_lane = rows_by_lane(users)
        rear, v_leader = np.inf, 0.0
        for lane, start, scale in zip(path.lanes, path.starts, path.scales):
            if start > rear:
                break  # lanes further on cannot hold a nearer leader
            for j in by_lane.get(lane, ()):
                s = start + float(users.lane_pos[j]) * scale - float(users.length[j])
                if j != row and s_front < s < rear:
                    rear, v_leader = s, float(users.speed[j])
        if rear == np.inf:
            return placement.speed_mps
        cav = self.site.config.cav
        b, tau = cav.decel_mps2, cav.tau_s
        gap = max(rear - s_front - cav.min_gap_m, 0.0)
        safe = -b * tau + np.sqrt((b * tau) ** 2 + v_leader**2 + 2.0 * b * gap)
        return float(min(placement.speed_mps, safe))

    def clear(self, sim: Simulation, users: RoadUsers, placements: Sequence[Placement]) -> list[str]:
        """Remove the vehicles of snapshot ``users`` that would hold a placed CAV up before its
        conflict area: on its path from a headway behind its start to the conflict area's start
        (a queue at the stop line, a slower car ahead); returns their ids."""
        cav = self.site.config.cav
        removed: list[str] = []
        vehicles = [j for j in range(len(users)) if users.kind[j] != Kind.PEDESTRIAN] if users.lane else []
        for p in placements:
            path = self.approach(p.route).path
            behind = 5.0 + cav.length_m + p.speed_mps * 1.5
            for j in vehicles:
                vid = users.ids[j]
                s = path.lane_s(users.lane[j], float(users.lane_pos[j]))
                if s is not None and vid not in removed and p.start_s - behind <= s <= p.conflict_s:
                    sim.remove_vehicle(vid)
                    removed.append(vid)
        return removed


def rows_by_lane(users: RoadUsers) -> dict[str, list[int]]:
    """The rows of ``users`` on each lane (vehicles; persons are listed by their edge)."""
    out: dict[str, list[int]] = {}
    for j, lane in enumerate(users.lane):
        out.setdefault(lane, []).append(j)
    return out
