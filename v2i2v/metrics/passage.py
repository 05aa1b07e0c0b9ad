"""Per-passage safety and efficiency metrics of CAVs (DESIGN.md, "Metrics").

A *passage* is one CAV's trip over the site network, from its departure to its
arrival (or its removal after a collision). :class:`PassageTracker` follows
every open passage from ground-truth :class:`~v2i2v.world.RoadUsers` snapshots,
once per simulation step, and turns it into a :class:`PassageMetrics` when it
ends. The runner drives it::

    tracker.start(vid, t)                      # CAV departed
    events = tracker.update(users, collisions) # after every step
    tracker.add_fallback(vid)                  # stale V2I command, onboard fallback
    metrics = tracker.finish(vid, t)           # CAV arrived or was removed

Definitions (the per-pair geometry is in :mod:`v2i2v.metrics.geometry`):

- TTC: constant-velocity projection of both footprints (translation only);
  time until they first overlap; ``inf`` if never within ``ttc_horizon_s``.
  Only foes whose centre is within ``range_m`` of the CAV are evaluated.
- Conflict: a (CAV, foe) pair whose TTC falls below ``ttc_conflict_s``, or
  that collides; counted once per pair per passage.
- DRAC of a pair: closing_speed^2 / (2 gap) (gap between footprints). A pair
  counts as *closing* when its centre distance shrinks and, with
  ``drac_collision_course`` (the default), its TTC is finite: two cars
  passing each other on parallel lanes close in on each other without being
  on a collision course, and would otherwise report large decelerations
  nobody needs. Per step the CAV's DRAC is the max over its closing foes
  (the most demanding one); the passage's ``drac_mean`` is the mean of that
  per-step value over the steps that have a closing foe, ``drac_max`` the max.
- PET: per conflict area, the time between the first road user's footprint
  leaving it and the second one's entering it, for pairs within
  ``pet_window_s``; a passage's ``min_pet_s`` is the smallest PET in which
  its CAV is first or second. Entry and exit are detected in the step
  snapshots (the first snapshot inside, the first one outside again) and
  placed inside that step by extrapolating the footprint's motion back to its
  contact with the area's convex hull (exact for straight motion through a
  convex area; never off by more than one step). Two users that enter an
  area from the same lane are a lead/follow pair on one path, not a crossing,
  and give no PET (the exclusion SUMO's SSM device makes too). A PET is
  credited to the passages open when the second user enters.
- Pedestrian stopping distance: the first time in the passage that the CAV
  comes to a stop (speed drops below ``stop_speed_mps``) with a pedestrian
  ahead of it (centre between 0 and ``ped_stop_search_m`` in front of the
  front bumper, within ``ped_stop_lateral_m`` of its centre line), the distance
  from the front bumper (the footprint's front edge) to the nearest such
  pedestrian's footprint.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Sequence

import numpy as np
import shapely

from v2i2v.metrics.geometry import (
    contact_intervals, drac, pair_closing_speed, pair_gap, pair_ttc_and_gap, pairwise_gap, polygon_axes,
)
from v2i2v.sim.simulation import Collision
from v2i2v.world import Kind, RoadUsers, footprints

ENDINGS = ("arrived", "collision", "timeout")
"""How a passage ends: the CAV arrived, was removed after a collision, or the run gave up on it."""


@dataclass(frozen=True)
class MetricsConfig:
    """Thresholds and ranges of the passage metrics."""

    ttc_conflict_s: float = 1.5  # a pair with TTC below this is a conflict [s]
    range_m: float = 50.0  # foes whose centre is farther from the CAV are not evaluated [m]
    ttc_horizon_s: float = 10.0  # TTCs beyond this count as infinite [s]
    stop_speed_mps: float = 0.1  # below this speed a vehicle is stopped [m/s]
    ped_stop_search_m: float = 30.0  # how far ahead of the front bumper a stop's pedestrian is looked for [m]
    ped_stop_lateral_m: float = 3.0  # how far off the CAV's centre line that pedestrian may be [m]
    pet_window_s: float = 10.0  # only an exit and an entry this close in time make a PET [s]
    drac_collision_course: bool = True  # DRAC only for closing pairs with a finite TTC [-]

    def __post_init__(self) -> None:
        for name in ("ttc_conflict_s", "range_m", "ttc_horizon_s", "ped_stop_search_m",
                     "ped_stop_lateral_m", "pet_window_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.stop_speed_mps < 0:
            raise ValueError(f"stop_speed_mps must be >= 0, got {self.stop_speed_mps}")


@dataclass(frozen=True)
class PassageMetrics:
    """The metrics of one finished CAV passage."""

    vehicle_id: str  # the CAV
    depart_s: float  # departure time [s]
    arrive_s: float  # arrival (or removal) time [s]
    travel_time_s: float  # arrive_s - depart_s [s]
    zone_time_s: float  # time with the centre inside the RSU zone [s]
    stop_time_s: float  # time at speed < stop_speed_mps [s]
    conflicts: int  # distinct foes in conflict with the CAV (TTC < ttc_conflict_s, or collided) [-]
    collisions: int  # distinct foes the CAV collided with [-]
    min_ttc_s: float  # smallest TTC against any foe in range [s]; inf if never on a collision course; 0 on collision
    min_pet_s: float  # smallest PET in a conflict area with the CAV in it [s]; NaN if none
    drac_mean: float  # mean over steps with a closing foe of the step's max DRAC [m/s^2]; NaN if none
    drac_max: float  # max DRAC [m/s^2]; NaN if never a closing foe
    ped_stop_distance_m: float  # front bumper to pedestrian at the first stop for one [m]; NaN if none
    fallbacks: int  # stale-command fallbacks to the onboard stack [-]
    ended_by: str  # how it ended, one of ENDINGS

    def namespaced(self) -> dict[str, float | int | str]:
        """The metrics under namespaced keys (``safety/...``, ``traffic/...``) for logs."""
        d = asdict(self)
        out: dict[str, float | int | str] = {"passage/vehicle_id": d.pop("vehicle_id"),
                                             "passage/ended_by": d.pop("ended_by")}
        for key in ("depart_s", "arrive_s", "travel_time_s", "zone_time_s", "stop_time_s"):
            out[f"traffic/{key}"] = d.pop(key)
        out.update({f"safety/{k}": v for k, v in d.items()})
        return out


@dataclass(frozen=True)
class MetricEvent:
    """An abnormal event of a passage, logged the first time it happens for a pair."""

    time_s: float  # simulation time [s]
    kind: str  # "conflict" or "collision"
    vehicle_id: str  # the CAV
    other_id: str  # the foe
    x: float  # CAV centre x (last known if SUMO removed it) [m]
    y: float  # CAV centre y [m]
    ttc_s: float  # TTC at the event [s]; 0 for a collision
    gap_m: float  # footprint gap at the event [m]; NaN if a vehicle is gone
    closing_speed_mps: float  # centre closing speed at the event [m/s]; NaN if unknown


@dataclass
class _Passage:
    vid: str
    depart_s: float
    zone_time_s: float = 0.0
    stop_time_s: float = 0.0
    conflict_foes: set[str] = field(default_factory=set)
    collision_foes: set[str] = field(default_factory=set)
    min_ttc_s: float = math.inf
    critical_foe: str | None = None  # the foe of min_ttc_s (the collided one after a collision)
    min_pet_s: float = math.nan
    drac_sum: float = 0.0
    drac_steps: int = 0
    drac_max: float = math.nan
    ped_stop_distance_m: float = math.nan
    fallbacks: int = 0
    stopped: bool = False
    xy: tuple[float, float] = (math.nan, math.nan)


class PassageTracker:
    """Follows every open CAV passage, step by step, and computes its :class:`PassageMetrics`.

    ``conflict_areas`` are the polygons where paths cross or merge (for PET);
    ``zone_xy`` and ``zone_radius_m`` the RSU service area; ``step_length_s``
    the time each :meth:`update` stands for.
    """

    def __init__(
        self,
        config: MetricsConfig,
        conflict_areas: Sequence[shapely.Polygon],
        zone_xy: np.ndarray | Sequence[float],
        zone_radius_m: float,
        step_length_s: float,
    ) -> None:
        if not step_length_s > 0:
            raise ValueError(f"step_length_s must be positive, got {step_length_s}")
        self.config = config
        self.zone_xy = np.asarray(zone_xy, dtype=float).reshape(2)
        self.zone_radius_m = float(zone_radius_m)
        self.step_length_s = float(step_length_s)
        self._areas = np.array(list(conflict_areas), dtype=object)
        if len(self._areas) and shapely.is_empty(self._areas).any():
            raise ValueError("conflict_areas holds an empty geometry")
        shapely.prepare(self._areas)
        # convex hull vertices and edge normals of each area, to place entries and exits inside their
        # step, padded to common counts (by repeats) so that all of a step's are placed at once
        hulls = [shapely.get_coordinates(shapely.convex_hull(g)) for g in self._areas]
        self._hull_xy = _padded(hulls)  # (areas, k, 2)
        self._hull_axes = _padded([polygon_axes(h) for h in hulls])  # (areas, k', 2)
        self._passages: dict[str, _Passage] = {}
        # per area: users inside now (id -> lane they entered from) and recent exits (id, time, lane)
        self._inside: list[dict[str, str]] = [{} for _ in self._areas]
        self._exits: list[list[tuple[str, float, str]]] = [[] for _ in self._areas]
        self._bounds = shapely.bounds(self._areas).reshape(-1, 4)  # (areas, 4) for a bounding-box prefilter
        # the last step's ids and who was inside each area then, to find the areas that changed
        self._last_ids: tuple[str, ...] = ()
        self._last_inside = np.zeros((len(self._areas), 0), dtype=bool)

    @property
    def open_ids(self) -> tuple[str, ...]:
        """CAVs with an open passage."""
        return tuple(self._passages)

    def critical_foe(self, vid: str) -> str | None:
        """The open passage's most critical foe so far: the one of its smallest TTC, or the one it
        collided with; None while it has met no foe on a collision course."""
        return self._passage(vid).critical_foe

    def start(self, vid: str, time_s: float) -> None:
        """Open the passage of CAV ``vid``, departed at ``time_s``."""
        if vid in self._passages:
            raise ValueError(f"passage of {vid!r} is already open")
        self._passages[vid] = _Passage(vid=vid, depart_s=float(time_s))

    def add_fallback(self, vid: str) -> None:
        """Count a fallback of CAV ``vid`` to its onboard stack."""
        self._passage(vid).fallbacks += 1

    def finish(self, vid: str, time_s: float, ended_by: str | None = None) -> PassageMetrics:
        """Close the passage of ``vid`` at ``time_s`` and return its metrics.

        ``ended_by`` is one of :data:`ENDINGS`; left out, it is "collision" if
        the tracker saw the CAV collide and "arrived" otherwise (SUMO lists a
        vehicle it removed after a collision among the arrived ones, so the
        runner need not tell the two apart).
        """
        p = self._passage(vid)
        if ended_by is None:
            ended_by = "collision" if p.collision_foes else "arrived"
        if ended_by not in ENDINGS:
            raise ValueError(f"ended_by must be one of {', '.join(ENDINGS)}; got {ended_by!r}")
        del self._passages[vid]
        return PassageMetrics(
            vehicle_id=vid,
            depart_s=p.depart_s,
            arrive_s=float(time_s),
            travel_time_s=float(time_s) - p.depart_s,
            zone_time_s=p.zone_time_s,
            stop_time_s=p.stop_time_s,
            conflicts=len(p.conflict_foes),
            collisions=len(p.collision_foes),
            min_ttc_s=p.min_ttc_s,
            min_pet_s=p.min_pet_s,
            drac_mean=p.drac_sum / p.drac_steps if p.drac_steps else math.nan,
            drac_max=p.drac_max,
            ped_stop_distance_m=p.ped_stop_distance_m,
            fallbacks=p.fallbacks,
            ended_by=ended_by,
        )

    def update(self, users: RoadUsers, collisions: Sequence[Collision] = ()) -> list[MetricEvent]:
        """Account one step: ``users`` is the ground truth after it, ``collisions`` SUMO's report of it."""
        t = float(users.time_s)
        events: list[MetricEvent] = []
        index = users.index()
        ego = [(vid, index[vid]) for vid in self._passages if vid in index]
        fp = footprints(users.xy, users.heading, users.length, users.width)  # (n, 4, 2)
        if ego:
            self._update_ego(users, fp, ego, t, events)
        for c in collisions:
            self._collision(c, users, index, t, events)
        if len(self._areas):
            self._update_pet(users, fp, index, t)
        return events

    def _passage(self, vid: str) -> _Passage:
        try:
            return self._passages[vid]
        except KeyError:
            raise KeyError(f"no open passage for {vid!r}") from None

    def _update_ego(self, users: RoadUsers, fp: np.ndarray, ego: list[tuple[str, int]], t: float,
                    events: list[MetricEvent]) -> None:
        cfg = self.config
        rows = np.array([r for _, r in ego])
        e, n = len(rows), len(users)
        vel = users.velocity  # (n, 2)
        xy = users.xy
        dx, dy = xy[None, :, 0] - xy[rows, None, 0], xy[None, :, 1] - xy[rows, None, 1]  # (e, n)
        foe = np.sqrt(dx * dx + dy * dy) <= cfg.range_m
        foe[np.arange(e), rows] = False
        # only the pairs within range are evaluated; the others keep TTC inf, gap and closing NaN
        pk, pj = np.nonzero(foe)  # (p,) each
        pi = rows[pk]
        row_ttc = np.full(e, np.inf)
        step_drac = np.full(e, -np.inf)  # most demanding closing foe
        pair_ttc = np.full(len(pk), np.inf)
        if len(pk):
            pair_ttc = pair_ttc_and_gap(fp[pi], vel[pi], fp[pj], vel[pj], cfg.ttc_horizon_s, with_gap=False)[0]
            pair_closing = pair_closing_speed(xy[pi], vel[pi], xy[pj], vel[pj])
            closing_pair = pair_closing > 0
            if cfg.drac_collision_course:
                closing_pair &= np.isfinite(pair_ttc)
            # the gap only for the DRAC of the closing pairs (usually few or none) and conflict events
            with_gap = closing_pair.nonzero()[0]
            pair_gap_m = np.full(len(pk), np.nan)
            if len(with_gap):
                pair_gap_m[with_gap] = pair_gap(fp[pi[with_gap]], fp[pj[with_gap]])
                pair_drac = np.where(closing_pair, drac(pair_closing, pair_gap_m), np.nan)
                np.maximum.at(step_drac, pk, np.where(np.isfinite(pair_drac), pair_drac, -np.inf))
            np.minimum.at(row_ttc, pk, pair_ttc)
        zx, zy = xy[rows, 0] - self.zone_xy[0], xy[rows, 1] - self.zone_xy[1]
        in_zone = np.sqrt(zx * zx + zy * zy) <= self.zone_radius_m
        stopped = users.speed[rows] < cfg.stop_speed_mps
        peds = None  # looked up when a CAV first stops
        dt = self.step_length_s
        for (vid, row), (x_k, y_k), zone_k, stopped_k, ttc_k, drac_k in zip(
                ego, xy[rows].tolist(), in_zone.tolist(), stopped.tolist(), row_ttc.tolist(), step_drac.tolist()):
            p = self._passages[vid]
            p.xy = (x_k, y_k)
            if zone_k:
                p.zone_time_s += dt
            if stopped_k:
                if not p.stopped and math.isnan(p.ped_stop_distance_m):
                    peds = (users.kind == Kind.PEDESTRIAN).nonzero()[0] if peds is None else peds
                    if len(peds):
                        p.ped_stop_distance_m = self._ped_ahead_distance(users, row, peds)
                p.stop_time_s += dt
            p.stopped = stopped_k
            if ttc_k < p.min_ttc_s:  # a new most critical foe (rare: look it up only then)
                mine = pi == row
                p.critical_foe = users.ids[int(pj[mine][np.argmin(pair_ttc[mine])])]
            p.min_ttc_s = min(p.min_ttc_s, ttc_k)
            if drac_k > -math.inf:
                p.drac_sum += drac_k
                p.drac_steps += 1
                p.drac_max = drac_k if math.isnan(p.drac_max) else max(p.drac_max, drac_k)
        for q in (pair_ttc < cfg.ttc_conflict_s).nonzero()[0].tolist():
            vid = ego[pk[q]][0]
            p, other = self._passages[vid], users.ids[pj[q]]
            if other not in p.conflict_foes:
                p.conflict_foes.add(other)
                gap_m = pair_gap_m[q] if closing_pair[q] else pair_gap(fp[pi[q]], fp[pj[q]])[0]
                events.append(MetricEvent(t, "conflict", vid, other, p.xy[0], p.xy[1],
                                          float(pair_ttc[q]), float(gap_m), float(pair_closing[q])))

    def _ped_ahead_distance(self, users: RoadUsers, row: int, peds: np.ndarray) -> float:
        """Front bumper of ``row`` to the nearest pedestrian ahead of it [m]; NaN if none is."""
        cfg = self.config
        h = np.array([math.cos(users.heading[row]), math.sin(users.heading[row])])
        left = np.array([-h[1], h[0]])
        front = users.xy[row] + h * users.length[row] / 2
        rel = users.xy[peds] - front  # (p, 2)
        along, lateral = rel @ h, rel @ left
        ahead = peds[(along >= 0) & (along <= cfg.ped_stop_search_m) & (np.abs(lateral) <= cfg.ped_stop_lateral_m)]
        if not ahead.size:
            return math.nan
        # the front edge as a zero-length box: its distance to a footprint is the bumper's distance
        bumper = footprints(front[None], users.heading[row:row + 1], np.zeros(1), users.width[row:row + 1])
        ped_fp = footprints(users.xy[ahead], users.heading[ahead], users.length[ahead], users.width[ahead])
        return float(pairwise_gap(bumper, ped_fp).min())

    def _collision(self, c: Collision, users: RoadUsers, index: dict[str, int], t: float,
                   events: list[MetricEvent]) -> None:
        for vid, other in ((c.collider, c.victim), (c.victim, c.collider)):
            p = self._passages.get(vid)
            if p is None:
                continue
            if vid in index:
                row = index[vid]
                p.xy = (float(users.xy[row, 0]), float(users.xy[row, 1]))
            p.min_ttc_s = 0.0
            p.critical_foe = other
            if other not in p.conflict_foes:
                p.conflict_foes.add(other)
                events.append(MetricEvent(t, "conflict", vid, other, p.xy[0], p.xy[1], 0.0, math.nan, math.nan))
            if other not in p.collision_foes:
                p.collision_foes.add(other)
                events.append(MetricEvent(t, "collision", vid, other, p.xy[0], p.xy[1], 0.0, math.nan, math.nan))

    def _update_pet(self, users: RoadUsers, fp: np.ndarray, index: dict[str, int], t: float) -> None:
        window, dt = self.config.pet_window_s, self.step_length_s
        inside_now = self._inside_areas(fp)  # (areas, n)
        # Only the areas whose occupants changed since the last step have entries or exits to place.
        before = np.zeros_like(inside_now)
        vanished = np.zeros(len(self._areas), dtype=bool)
        if len(self._last_ids):
            cols = np.array([index.get(uid, -1) for uid in self._last_ids])
            kept = cols >= 0
            before[:, cols[kept]] = self._last_inside[:, kept]
            vanished = self._last_inside[:, ~kept].any(axis=1)
        changed = ((inside_now != before).any(axis=1) | vanished).nonzero()[0]
        self._last_ids, self._last_inside = users.ids, inside_now
        lanes = users.lane if users.lane else ("",) * len(users)
        todo = []  # (area, exits, users that left it, users that entered it) with a contact to place
        for a in changed.tolist():
            inside = self._inside[a]
            now = {users.ids[j]: j for j in inside_now[a].nonzero()[0].tolist()}
            entered = [(uid, j) for uid, j in now.items() if uid not in inside]
            left = [uid for uid in inside if uid not in now]
            # exits older than the window are dropped here, when the area next changes: they
            # could only be paired with an entry, and entries happen only in a changed area
            exits = self._exits[a] = [e for e in self._exits[a] if t - e[1] <= window]
            # a user that vanished inside the area never left it: drop it without an exit
            moved = [(uid, index[uid]) for uid in left if uid in index]
            for uid in left:
                if uid not in index:
                    del inside[uid]
            if moved or entered:
                todo.append((a, exits, moved, entered))
        if not todo:
            return
        # every contact of the step placed at once: (row, area) for each exit, then each entry, area by area
        rows = np.array([j for _, _, moved, entered in todo for _, j in moved + entered])
        areas = np.array([a for a, _, moved, entered in todo for _ in range(len(moved) + len(entered))])
        vel = users.velocity[rows]
        t_in, t_out = contact_intervals(fp[rows], vel, self._hull_xy[areas], self._hull_axes[areas])
        t_in, t_out = t_in.tolist(), t_out.tolist()
        k = 0
        for a, exits, moved, entered in todo:
            inside = self._inside[a]
            for uid, _ in moved:
                exits.append((uid, t + _within_step(t_out[k], dt), inside.pop(uid)))
                k += 1
            for uid, j in entered:
                t_enter = t + _within_step(t_in[k], dt)
                k += 1
                lane = inside[uid] = lanes[j]
                for other, t_exit, other_lane in exits:
                    if other == uid or (lane and lane == other_lane) or t_enter - t_exit > window:
                        continue
                    self._record_pet(uid, other, max(t_enter - t_exit, 0.0))

    def _inside_areas(self, fp: np.ndarray) -> np.ndarray:
        """(areas, n) bool, footprint j intersects conflict area a (touching counts), as shapely decides.

        Bounding boxes rule out most pairs; shapely's exact predicate decides the rest.
        """
        lo, hi = fp.min(axis=1), fp.max(axis=1)  # (n, 2) footprint bounds
        b = self._bounds  # (areas, 4): xmin, ymin, xmax, ymax
        near = ((lo[None, :, 0] <= b[:, None, 2]) & (hi[None, :, 0] >= b[:, None, 0])
                & (lo[None, :, 1] <= b[:, None, 3]) & (hi[None, :, 1] >= b[:, None, 1]))  # (areas, n)
        inside = np.zeros_like(near)
        a, j = np.nonzero(near)
        if len(a):
            inside[a, j] = shapely.intersects(self._areas[a], shapely.polygons(fp[j]))
        return inside

    def _record_pet(self, a: str, b: str, pet_s: float) -> None:
        for vid in (a, b):
            p = self._passages.get(vid)
            if p is not None and not pet_s >= p.min_pet_s:  # NaN-aware min
                p.min_pet_s = pet_s


def _within_step(dt_event: float, step_s: float) -> float:
    """An event time relative to the snapshot, extrapolated back, kept inside the step it happened in."""
    return min(max(dt_event, -step_s), 0.0) if math.isfinite(dt_event) else 0.0


def _padded(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """(len, k, 2): (k_i, 2) point arrays padded to the longest by repeating their last point."""
    k = max([1, *(len(a) for a in arrays)])
    out = np.zeros((len(arrays), k, 2))
    for i, a in enumerate(arrays):
        out[i, :len(a)], out[i, len(a):] = a, (a[-1] if len(a) else 0.0)
    return out


def cumulative_conflict_rate(conflicts_per_passage: Sequence[int] | np.ndarray) -> np.ndarray:
    """R_conf(n) = N_conf_total(n) / n over the first n passages, for n = 1..N."""
    c = np.asarray(conflicts_per_passage, dtype=float)
    return np.cumsum(c) / np.arange(1, len(c) + 1)
