"""What one training episode is made of: the reset options (a typed schema a curriculum sets
per episode) and where the episode's CAVs start, so that they reach the junction together.

Overlapping arrivals: the episode's N_t CAVs start just outside the RSU's observe ring,
each on its route's first lane at the lane's speed limit (capped by the CAV's top speed),
placed so that, driving on at that speed, they would reach their conflict areas within
``arrival_spread_s`` of each other. A CAV's conflict area is the first one on its path
that it shares with another CAV of the episode (else the first vehicle-vehicle area on
its path, else its first area of any kind). Movements are drawn by the site's route
weights, each after the first among the routes that conflict with one already drawn
where there is such a route, so CAVs meet at the junction rather than pass each other by, and
with a weight divided by (1 + CAVs already on its start lane)^2, so that they come from
different approaches where the site has them.
CAVs on the same lane keep a safe headway (length, standstill gap and time headway at
their speed) by starting the follower further back, which can push its arrival past the
spread. Background HDVs and cyclists too close to a placement (they would make the
insertion unsafe or brake the CAV at once) are removed; the demand replaces them at the
fringe.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from v2i2v.config import ConfigError, from_dict
from v2i2v.controllers.autoware import AutowareParams
from v2i2v.env.paths import SiteGeometry
from v2i2v.sites.site import Route, Site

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
        inside = np.flatnonzero([np.linalg.norm(path.point(x) - self.centre) <= self.ring_m for x in s])
        ring_s = float(s[inside[0]]) if len(inside) else path.length_m
        cav = self.site.config.cav
        speed = min(lp.speeds[0], cav.max_speed_mps) * cav.speed_factor
        kinds = self.geometry.conflicts.areas
        areas = {int(k): float(a) for k, a, _ in lp.areas}
        lane_end = lp.starts[1] if len(lp.starts) > 1 else lp.length_m
        return _Approach(route, lp.lanes[0], lp.scales[0], float(lane_end), ring_s, float(speed), areas,
                         frozenset(k for k in areas if kinds[k].kind != "pedestrian"), tuple(lp.starts),
                         tuple(min(v, speed) for v in lp.speeds))

    def movements(self, routes: Sequence[Route], n: int, rng: np.random.Generator) -> list[Route]:
        """``n`` routes by weight, each after the first among those conflicting with one drawn."""
        routes = [r for r in routes if self.approach(r) is not None]
        if not routes:
            raise ValueError(f"site {self.site.name!r}: no CAV route has a path in the net")
        chosen: list[Route] = []
        for _ in range(n):
            taken = set().union(*(self.approach(r).vehicle_areas for r in chosen)) if chosen else set()
            pool = [r for r in routes if self.approach(r).vehicle_areas & taken] or routes
            # a lane that already has CAVs is less likely: a queue on one lane spreads the arrivals
            queued = [sum(self.approach(c).lane == self.approach(r).lane for c in chosen) for r in pool]
            w = np.array([r.weight / (1 + q) ** 2 for r, q in zip(pool, queued)], dtype=float)
            chosen.append(pool[int(rng.choice(len(pool), p=w / w.sum()))])
        return chosen

    def place(self, routes: Sequence[Route], spread_s: float, rng: np.random.Generator) -> list[Placement]:
        """Start positions and speeds of CAVs on ``routes`` (one each) for arrivals within ``spread_s``."""
        aps = [self.approach(r) for r in routes]
        conflict = []
        for i, ap in enumerate(aps):
            others = set().union(*(a.vehicle_areas for j, a in enumerate(aps) if j != i)) if len(aps) > 1 else set()
            shared = [ap.areas[k] for k in ap.vehicle_areas & others]
            fallback = [ap.areas[k] for k in ap.vehicle_areas] or list(ap.areas.values()) or [ap.ring_s + self.ring_m]
            conflict.append(min(shared or fallback))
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
        cav = self.site.config.cav
        offset = np.zeros(len(aps))
        for lane in dict.fromkeys(ap.lane for ap in aps):
            on = [i for i, ap in enumerate(aps) if ap.lane == lane]
            heads = [(cav.length_m + cav.min_gap_m) / aps[i].speed_mps + self.headway_s for i in on[1:]]
            slack = max(spread_s - sum(heads), 0.0)
            draws = np.sort(rng.uniform(0.0, slack, len(on))) if slack > 0 else np.zeros(len(on))
            offset[on] = draws + np.concatenate([[0.0], np.cumsum(heads)])
        return offset

    def clear(self, api: Any, placements: Sequence[Placement], keep: set[str] = frozenset()) -> list[str]:
        """Remove the vehicles (not in ``keep``) that block a placement: on its lane from a
        headway behind it to a headway ahead of it; returns their ids."""
        cav = self.site.config.cav
        removed = []
        for p in placements:
            behind = 5.0 + cav.length_m + p.speed_mps * 1.5
            ahead = cav.min_gap_m + p.speed_mps * 1.5 + 10.0
            for vid in api.lane.getLastStepVehicleIDs(p.lane):
                if vid in keep or vid in removed:
                    continue
                pos = api.vehicle.getLanePosition(vid)
                if p.lane_pos_m - behind <= pos <= p.lane_pos_m + ahead:
                    api.vehicle.remove(vid)
                    removed.append(vid)
        return removed
