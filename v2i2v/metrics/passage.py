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

Definitions (paths in :mod:`v2i2v.metrics.paths`, the projection along them in
:mod:`v2i2v.metrics.projection`, PET in :mod:`v2i2v.metrics.pet`):

- TTC: each road user projected at its current speed along its own path (a
  vehicle along its route's lanes, junction-internal lanes included; a person
  along its walking path), time until the two footprints first overlap;
  ``inf`` if never within ``ttc_horizon_s``. Only foes whose centre is within
  ``range_m`` of the CAV are evaluated. Without a path provider (``paths``),
  or for a road user whose path is unknown, it goes straight along its
  heading (the translation-only TTC).
- Scope: the RSU is responsible for a CAV whose centre is within
  ``scope_radius_m`` of the RSU (the service radius plus the observe ring by
  default). ``conflicts``, the per-type counts, ``min_ttc_s`` and the DRAC
  count steps in scope; ``conflicts_trip`` counts the whole trip.
- Conflict: an encounter of the CAV and another road user whose TTC falls
  below ``ttc_conflict_s``, or that collides. An encounter is a pair's stretch
  of time within ``range_m`` of each other: it is one event (one row in the
  events), logged at its first step below the threshold, whatever the TTC does
  after, and in scope if the CAV was in scope then. A CAV–CAV encounter is one
  event: it counts in both passages' ``conflicts`` (and ``conflicts_trip``),
  and in the per-type counts of one of them only, its *owner* (the first CAV
  by id with the event in scope; the event row's ``vehicle_id``), so summing a
  run's per-type counts counts every event once.
- Conflict type (:data:`~v2i2v.metrics.projection.CONFLICT_TYPES`): with a
  pedestrian, with a cyclist, else rear-end, merging or crossing from the two
  paths (:func:`~v2i2v.metrics.projection.encounter_type`).
- Braking gate (``braking_gate``, on by default): a merging or crossing pair
  below ``ttc_conflict_s`` counts (and its TTC is kept, for ``min_ttc_s`` and
  DRAC) only if it is on a collision course with the decelerations under way
  (:func:`~v2i2v.metrics.projection.braking_contact`), as SUMO's SSM device
  decides crossing and merging conflicts; otherwise its TTC is ``inf``.
  Rear-end pairs are not gated (nor in SSM).
- DRAC of a pair: closing_speed^2 / (2 gap) (gap between footprints, centre
  closing speed with each velocity along its path), for a pair on a collision
  course along the paths: closing and with a finite TTC (with
  ``drac_collision_course``, the default). Per step the CAV's DRAC is the max
  over such foes; the passage's ``drac_mean`` is the mean of that per-step
  value over the steps in scope that have one, ``drac_max`` the max.
- PET: :mod:`v2i2v.metrics.pet`; a passage's ``min_pet_s`` is the smallest
  PET in which its CAV is first or second, credited when the second enters.
- Pedestrian stopping distance and yielding: :mod:`v2i2v.metrics.pedestrians`
  (the first stop with a pedestrian ahead; the lowest speed with a pedestrian on
  or entering a crosswalk ahead).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Sequence

import numpy as np
import shapely

from v2i2v.metrics.geometry import drac, pair_closing_speed, pair_gap
from v2i2v.metrics.paths import Path, RoutePaths, straight_path
from v2i2v.metrics.pedestrians import occupied_crosswalk_ahead, pedestrian_ahead_distance
from v2i2v.metrics.pet import PetTracker
from v2i2v.metrics.projection import (CONFLICT_TYPES, PathSet, Projection, braking_contact, encounter_type, path_ttc,
                                     project)
from v2i2v.sim.simulation import Collision
from v2i2v.world import Kind, RoadUsers, footprints, unit_vectors

_PEDESTRIAN, _BICYCLE = int(Kind.PEDESTRIAN), int(Kind.BICYCLE)  # plain ints: an enum member costs a lookup per use

ENDINGS = ("arrived", "collision", "timeout")
"""How a passage ends: the CAV arrived, was removed after a collision, or the run gave up on it."""


@dataclass(frozen=True)
class MetricsConfig:
    """Thresholds and ranges of the passage metrics."""

    ttc_conflict_s: float = 1.5  # a pair with TTC below this is a conflict [s]
    range_m: float = 50.0  # foes whose centre is farther from the CAV are not evaluated [m]
    ttc_horizon_s: float = 10.0  # TTCs beyond this count as infinite [s]
    ttc_sample_s: float = 0.1  # sampling of the horizon for pairs on curved paths [s]
    ttc_bisections: int = 8  # bisections refining a sampled TTC (to ttc_sample_s / 2**n) [-]
    scope_radius_m: float | None = None  # conflicts count with the CAV this close to the RSU; None: service radius + observe ring [m]
    stop_speed_mps: float = 0.1  # below this speed a vehicle is stopped [m/s]
    ped_stop_search_m: float = 30.0  # how far ahead of the front bumper a stop's pedestrian (or crosswalk) is looked for [m]
    ped_stop_lateral_m: float = 3.0  # how far off the CAV's centre line that pedestrian may be [m]
    ped_yield_approach_m: float = 1.5  # a pedestrian on a walking area this close to a crosswalk is about to enter it [m]
    pet_window_s: float = 10.0  # only an exit and an entry this close in time make a PET [s]
    drac_collision_course: bool = True  # DRAC only for closing pairs with a finite TTC [-]
    braking_gate: bool = True  # a merging or crossing pair below ttc_conflict_s counts only if on a collision course with the braking under way (as SSM) [-]

    def __post_init__(self) -> None:
        for name in ("ttc_conflict_s", "range_m", "ttc_horizon_s", "ttc_sample_s", "ped_stop_search_m",
                     "ped_stop_lateral_m", "pet_window_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.scope_radius_m is not None and not self.scope_radius_m > 0:
            raise ValueError(f"scope_radius_m must be positive, got {self.scope_radius_m}")
        if self.ttc_bisections < 0:
            raise ValueError(f"ttc_bisections must be >= 0, got {self.ttc_bisections}")
        for name in ("stop_speed_mps", "ped_yield_approach_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class PassageMetrics:
    """The metrics of one finished CAV passage."""

    vehicle_id: str  # the CAV
    depart_s: float  # departure time [s]
    arrive_s: float  # arrival (or removal) time [s]
    travel_time_s: float  # arrive_s - depart_s [s]
    zone_time_s: float  # time with the centre inside the RSU zone [s]
    stop_time_s: float  # time at speed < stop_speed_mps [s]
    conflicts: int  # conflict events with the CAV in scope (a CAV-CAV one in both passages) [-]
    conflicts_trip: int  # conflict events over the whole trip (a CAV-CAV one in both passages) [-]
    conflicts_rear_end: int  # in-scope rear-end conflict events this passage owns [-]
    conflicts_merging: int  # in-scope merging conflict events this passage owns [-]
    conflicts_crossing: int  # in-scope crossing conflict events this passage owns [-]
    conflicts_pedestrian: int  # in-scope conflict events with a pedestrian [-]
    conflicts_cyclist: int  # in-scope conflict events with a cyclist [-]
    collisions: int  # distinct road users the CAV collided with [-]
    min_ttc_s: float  # smallest TTC in scope [s]; inf if never on a collision course; 0 on collision
    min_pet_s: float  # smallest PET in a conflict area with the CAV in it [s]; NaN if none
    drac_mean: float  # mean over steps in scope with a closing foe of the step's max DRAC [m/s^2]; NaN if none
    drac_max: float  # max DRAC in scope [m/s^2]; NaN if never a closing foe
    ped_stop_distance_m: float  # front bumper to pedestrian at the first stop for one [m]; NaN if none
    ped_yield_distance_m: float  # front bumper to the crosswalk, along the path, at the lowest yield speed [m]; NaN if none
    ped_yield_speed_mps: float  # the lowest speed with a pedestrian on or entering a crosswalk ahead [m/s]; NaN if none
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
    """An abnormal event of a passage: a conflict (once per encounter) or a collision (once per pair)."""

    time_s: float  # simulation time [s]
    kind: str  # "conflict" or "collision"
    vehicle_id: str  # the CAV (of a CAV-CAV conflict: its owner, see the module docstring)
    other_id: str  # the other road user
    x: float  # CAV centre x (last known if SUMO removed it) [m]
    y: float  # CAV centre y [m]
    ttc_s: float  # TTC at the event [s]; 0 for a collision
    gap_m: float  # footprint gap at the event [m]; NaN if a vehicle is gone
    closing_speed_mps: float  # centre closing speed at the event [m/s]; NaN if unknown
    conflict_type: str | None = None  # one of CONFLICT_TYPES ("" if unknown); None for a collision
    in_scope: bool = True  # the event counts in ``conflicts`` (a CAV in it was in scope)


@dataclass
class _Passage:
    vid: str
    depart_s: float
    zone_time_s: float = 0.0
    stop_time_s: float = 0.0
    conflicts: int = 0
    conflicts_trip: int = 0
    by_type: dict[str, int] = field(default_factory=lambda: dict.fromkeys(CONFLICT_TYPES, 0))
    collision_foes: set[str] = field(default_factory=set)
    min_ttc_s: float = math.inf
    critical_foe: str | None = None  # the foe of min_ttc_s (the collided one after a collision)
    min_pet_s: float = math.nan
    drac_sum: float = 0.0
    drac_steps: int = 0
    drac_max: float = math.nan
    ped_stop_distance_m: float = math.nan
    yield_speed: float = math.nan
    yield_distance: float = math.nan
    fallbacks: int = 0
    stopped: bool = False
    xy: tuple[float, float] = (math.nan, math.nan)


class PassageTracker:
    """Follows every open CAV passage, step by step, and computes its :class:`PassageMetrics`.

    ``conflict_areas`` are the polygons where paths cross or merge (for PET);
    ``zone_xy`` and ``zone_radius_m`` the RSU service area; ``step_length_s``
    the time each :meth:`update` stands for; ``scope_radius_m`` the distance
    from ``zone_xy`` within which conflicts count (infinite if left out and
    ``config.scope_radius_m`` is None); ``paths`` the provider of the road
    users' paths (straight along the heading without one).
    """

    def __init__(
        self,
        config: MetricsConfig,
        conflict_areas: Sequence[shapely.Polygon],
        zone_xy: np.ndarray | Sequence[float],
        zone_radius_m: float,
        step_length_s: float,
        scope_radius_m: float | None = None,
        paths: RoutePaths | None = None,
    ) -> None:
        if not step_length_s > 0:
            raise ValueError(f"step_length_s must be positive, got {step_length_s}")
        self.config = config
        self.zone_xy = np.asarray(zone_xy, dtype=float).reshape(2)
        self.zone_radius_m = float(zone_radius_m)
        self.step_length_s = float(step_length_s)
        scope = config.scope_radius_m if config.scope_radius_m is not None else scope_radius_m
        self.scope_radius_m = math.inf if scope is None else float(scope)
        self.paths = paths
        self._pet = PetTracker(conflict_areas, config.pet_window_s, step_length_s)
        self._passages: dict[str, _Passage] = {}
        self._encounters: set[tuple[str, str]] = set()  # pairs (sorted ids) in a conflict encounter now
        self._last: RoadUsers | None = None  # the previous snapshot (a collided foe may be gone from this one)
        self._path_set: PathSet | None = None  # the paths of the last projection, concatenated
        # (factor, reverse, lane length) of _path_set's paths, as _projection reads them
        self._path_columns: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._updates = 0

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
            conflicts=p.conflicts,
            conflicts_trip=p.conflicts_trip,
            **{f"conflicts_{k}": v for k, v in p.by_type.items()},
            collisions=len(p.collision_foes),
            min_ttc_s=p.min_ttc_s,
            min_pet_s=p.min_pet_s,
            drac_mean=p.drac_sum / p.drac_steps if p.drac_steps else math.nan,
            drac_max=p.drac_max,
            ped_stop_distance_m=p.ped_stop_distance_m,
            ped_yield_distance_m=p.yield_distance,
            ped_yield_speed_mps=p.yield_speed,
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
        for c in collisions:  # first: the encounter a collision ends may be in range no more
            self._collision(c, users, index, t, events)
        if ego:
            self._update_ego(users, fp, ego, t, events)
        elif self._encounters:
            self._encounters.clear()
        if len(self._pet):
            for a, b, pet in self._pet.update(users, fp, index, t):
                self._record_pet(a, b, pet)
        self._last = users
        self._updates += 1
        if self.paths is not None and self._updates % 200 == 0:
            self.paths.retain(frozenset(users.ids))
        return events

    def _passage(self, vid: str) -> _Passage:
        try:
            return self._passages[vid]
        except KeyError:
            raise KeyError(f"no open passage for {vid!r}") from None

    # -- one step of the open passages -----------------------------------------------------------

    def _projection(self, users: RoadUsers, rows: np.ndarray) -> tuple[Projection, list[Path]]:
        """Road users ``rows`` placed on their paths (straight along the heading where none is known)."""
        is_person = users.kind[rows] == _PEDESTRIAN
        at = rows.tolist()
        lanes = [users.lane[r] for r in at] if users.lane else [""] * len(at)
        paths: list[Path | None] = [None] * len(at)
        if self.paths is not None:
            ids, heading = users.ids, users.heading.tolist()
            uids, persons, headings = [ids[r] for r in at], is_person.tolist(), [heading[r] for r in at]
            batch = getattr(self.paths, "paths_of", None)  # RoutePaths has it; another provider, path() alone
            paths = batch(uids, persons, lanes, headings) if batch is not None else [
                self.paths.path(u, person, lane, h) if lane else None
                for u, person, lane, h in zip(uids, persons, lanes, headings)]
        known = np.array([p is not None for p in paths], dtype=bool)
        for k in (~known).nonzero()[0].tolist():
            paths[k] = straight_path(users.xy[rows[k]], float(users.heading[rows[k]]))
        length = users.length[rows]
        # the same paths as the last step's, mostly: their concatenation is kept, and what is read of them
        path_set = self._path_set.of(paths) if self._path_set is not None else PathSet.build(paths)
        if path_set is not self._path_set or self._path_columns is None:
            factor = np.array([p.lane_geom_factor for p in paths])
            self._path_columns = (factor, np.array([p.reverse for p in paths], dtype=bool),
                                  np.array([p.lane_length_m for p in paths]) * factor)
        self._path_set = path_set
        factor, reverse, lane_len = self._path_columns
        # the front's arc length: SUMO places vehicles by their front bumper, persons by their centre
        s = users.lane_pos[rows] * factor if len(users.lane_pos) else np.zeros(len(rows))
        s = np.where(reverse, lane_len - s, s) + np.where(is_person, length / 2.0, 0.0)
        s_front0 = np.where(known, s, length / 2.0)  # a straight path's 0 is the centre now
        proj = project(paths, s_front0, users.speed[rows], length, users.width[rows], users.xy[rows],
                       users.heading[rows], self.config.ttc_horizon_s, accel=users.accel[rows],
                       path_set=self._path_set)
        return proj, paths

    def _update_ego(self, users: RoadUsers, fp: np.ndarray, ego: list[tuple[str, int]], t: float,
                    events: list[MetricEvent]) -> None:
        cfg = self.config
        rows = np.array([r for _, r in ego])
        e = len(rows)
        xy = users.xy
        dx, dy = xy[None, :, 0] - xy[rows, None, 0], xy[None, :, 1] - xy[rows, None, 1]  # (e, n)
        foe = np.sqrt(dx * dx + dy * dy) <= cfg.range_m
        foe[np.arange(e), rows] = False
        pk, pj = foe.nonzero()  # (p,) each: the pairs within range
        pi = rows[pk]
        # every ego and every foe in range placed on its path once; li, lj their rows in the projection
        involved = _unique_rows(rows, pj, len(users))
        proj, paths = self._projection(users, involved)
        li, lj = involved.searchsorted(pi), involved.searchsorted(pj)
        zx, zy = xy[rows, 0] - self.zone_xy[0], xy[rows, 1] - self.zone_xy[1]
        dist = np.sqrt(zx * zx + zy * zy)
        in_zone, in_scope = dist <= self.zone_radius_m, dist <= self.scope_radius_m
        row_ttc = _filled(e, np.inf)
        step_drac = _filled(e, -np.inf)  # most demanding closing foe
        # a sampled TTC needs refining only where it may fall below the conflict threshold or the
        # passage's smallest TTC so far (in scope); elsewhere its sample interval's upper end does
        min_so_far = np.array([self._passages[vid].min_ttc_s for vid, _ in ego])
        bound = np.where(in_scope, np.maximum(min_so_far, cfg.ttc_conflict_s), cfg.ttc_conflict_s)
        pair_ttc = path_ttc(proj, li, lj, cfg.ttc_horizon_s, cfg.ttc_sample_s, cfg.ttc_bisections,
                            refine_below=bound[pk])
        pair_type = self._gate(users, proj, pj, li, lj, pair_ttc)
        pair_closing = _filled(len(pk), np.nan)
        # Most pairs never meet (TTC inf): that changes no minimum, and their closing speed is read
        # nowhere (DRAC on a collision course and the conflict events need a TTC), so only the
        # others are computed on; without drac_collision_course DRAC needs every pair's.
        live = (pair_ttc != np.inf).nonzero()[0]
        need = live if cfg.drac_collision_course else np.arange(len(pk))
        if len(need):
            heading0 = proj.heading0
            vel = users.speed[involved, None] * unit_vectors(heading0)
            pair_closing[need] = pair_closing_speed(xy[pi[need]], vel[li[need]], xy[pj[need]], vel[lj[need]])
            closing_pair = (pair_closing > 0) & in_scope[pk]
            if cfg.drac_collision_course:
                closing_pair &= np.isfinite(pair_ttc)
            q = closing_pair.nonzero()[0]
            if len(q):
                pair_drac = drac(pair_closing[q], pair_gap(fp[pi[q]], fp[pj[q]]))
                np.maximum.at(step_drac, pk[q], np.where(np.isfinite(pair_drac), pair_drac, -np.inf))
        if len(live):
            scoped = live[in_scope[pk[live]]]
            np.minimum.at(row_ttc, pk[scoped], pair_ttc[scoped])
        stopped = (users.speed[rows] < cfg.stop_speed_mps).tolist()
        peds = (users.kind == _PEDESTRIAN).nonzero()[0]
        dt = self.step_length_s
        # the loop reads plain Python values (a numpy scalar per read costs more than the work)
        ego_at = involved.searchsorted(rows).tolist()  # each ego's row in the projection
        s_front = proj.s_front0.tolist()
        yields = len(peds) and self.paths is not None
        for k, ((vid, row), (x_k, y_k), zone_k, stopped_k, ttc_k, drac_k) in enumerate(zip(
                ego, xy[rows].tolist(), in_zone.tolist(), stopped, row_ttc.tolist(), step_drac.tolist())):
            p = self._passages[vid]
            p.xy = (x_k, y_k)
            if zone_k:
                p.zone_time_s += dt
            if stopped_k:
                if not p.stopped and math.isnan(p.ped_stop_distance_m) and len(peds):
                    p.ped_stop_distance_m = pedestrian_ahead_distance(users, row, peds, cfg.ped_stop_search_m,
                                                                      cfg.ped_stop_lateral_m)
                p.stop_time_s += dt
            p.stopped = stopped_k
            path = paths[ego_at[k]]
            if yields and path.crosswalks:
                self._ped_yield(p, users, row, path, s_front[ego_at[k]], peds)
            if ttc_k < p.min_ttc_s:  # a new most critical foe (rare: look it up only then)
                mine = (pi == row) & in_scope[pk]
                p.critical_foe = users.ids[int(pj[mine][np.argmin(pair_ttc[mine])])]
            p.min_ttc_s = min(p.min_ttc_s, ttc_k)
            if drac_k > -math.inf:
                p.drac_sum += drac_k
                p.drac_steps += 1
                p.drac_max = drac_k if math.isnan(p.drac_max) else max(p.drac_max, drac_k)
        self._conflicts(users, fp, pi, pj, pair_ttc, pair_type, pair_closing, t, events)

    def _gate(self, users: RoadUsers, proj: Projection, pj: np.ndarray, li: np.ndarray, lj: np.ndarray,
              pair_ttc: np.ndarray) -> dict[int, str]:
        """The encounter type of each pair below the conflict threshold (by pair index); with
        ``braking_gate``, a merging or crossing one not on a collision course given the decelerations
        under way (:func:`~v2i2v.metrics.projection.braking_contact`) gets TTC ``inf`` (in place)."""
        cfg = self.config
        below = (pair_ttc < cfg.ttc_conflict_s).nonzero()[0].tolist()
        types = {q: encounter_type(proj, int(li[q]), int(lj[q]), _foe_kind(users.kind[pj[q]]), float(pair_ttc[q]))
                 for q in below}
        gated = [q for q in below if types[q] in ("merging", "crossing")] if cfg.braking_gate else []
        if gated:
            g = np.array(gated)
            course = braking_contact(proj, li[g], lj[g], cfg.ttc_horizon_s, cfg.ttc_sample_s)
            pair_ttc[g[~course]] = np.inf
        return types

    def _conflicts(self, users: RoadUsers, fp: np.ndarray, pi: np.ndarray, pj: np.ndarray, pair_ttc: np.ndarray,
                   pair_type: dict[int, str], pair_closing: np.ndarray, t: float, events: list[MetricEvent]) -> None:
        """Open an encounter (one event) for each pair newly below the TTC threshold; end those out of range."""
        ids = users.ids
        if self._encounters:  # an encounter ends when its pair is no longer within range
            near = {(ids[a], ids[b]) for a, b in zip(pi.tolist(), pj.tolist())}
            self._encounters = {k for k in self._encounters if k in near or (k[1], k[0]) in near}
        for q in (pair_ttc < self.config.ttc_conflict_s).nonzero()[0].tolist():
            a, b = int(pi[q]), int(pj[q])
            key = tuple(sorted((ids[a], ids[b])))
            if key in self._encounters:
                continue
            self._encounters.add(key)
            ctype = pair_type[q]
            gap_m = float(pair_gap(fp[[a]], fp[[b]])[0])
            self._event(ids[a], ids[b], ctype, float(pair_ttc[q]), gap_m, float(pair_closing[q]), t, events)

    def _event(self, vid: str, other: str, ctype: str, ttc: float, gap_m: float, closing: float, t: float,
               events: list[MetricEvent]) -> None:
        """Count a conflict event of the pair (vid, other) in the passages open in it, and log it once."""
        sides = [self._passages[v] for v in sorted((vid, other)) if v in self._passages]
        scoped = [math.dist(s.xy, self.zone_xy) <= self.scope_radius_m for s in sides]
        owner = next((s for s, in_scope in zip(sides, scoped) if in_scope), None)
        for s, in_scope in zip(sides, scoped):
            s.conflicts_trip += 1
            s.conflicts += in_scope
        if owner is not None and ctype in owner.by_type:
            owner.by_type[ctype] += 1
        logged = owner if owner is not None else self._passages[vid]
        foe = other if logged.vid == vid else vid
        events.append(MetricEvent(t, "conflict", logged.vid, foe, logged.xy[0], logged.xy[1], ttc, gap_m,
                                  closing, ctype, owner is not None))

    def _ped_yield(self, p: _Passage, users: RoadUsers, row: int, path: Path, s_front: float,
                   peds: np.ndarray) -> None:
        """Lowest speed (and the distance to the crosswalk then) with a pedestrian on or entering a crosswalk ahead."""
        speed = float(users.speed[row])
        if not speed < p.yield_speed and not math.isnan(p.yield_speed):
            return  # not lower than the lowest so far: nothing to look up
        ahead = occupied_crosswalk_ahead(users, path, s_front, peds, self.paths.crosswalks,
                                         self.config.ped_stop_search_m, self.config.ped_yield_approach_m)
        if ahead is not None:
            p.yield_speed, p.yield_distance = speed, ahead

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
            key = tuple(sorted((vid, other)))
            if key not in self._encounters and other not in p.collision_foes:  # not yet a conflict
                self._encounters.add(key)
                self._event(vid, other, self._collision_type(vid, other), 0.0, math.nan, math.nan, t, events)
            if other not in p.collision_foes:
                p.collision_foes.add(other)
                events.append(MetricEvent(t, "collision", vid, other, p.xy[0], p.xy[1], 0.0, math.nan, math.nan))

    def _collision_type(self, vid: str, other: str) -> str:
        """The type of a collision's encounter, from the last snapshot with both in it ("" if none has)."""
        users = self._last
        index = users.index() if users is not None else {}
        if vid not in index or other not in index:
            return ""
        rows = np.array(sorted((index[vid], index[other])))
        proj, _ = self._projection(users, rows)
        a, b = (0, 1) if rows[0] == index[vid] else (1, 0)
        return encounter_type(proj, a, b, _foe_kind(users.kind[index[other]]), 0.0)

    def _record_pet(self, a: str, b: str, pet_s: float) -> None:
        for vid in (a, b):
            p = self._passages.get(vid)
            if p is not None and not pet_s >= p.min_pet_s:  # NaN-aware min
                p.min_pet_s = pet_s


def _unique_rows(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """``np.unique`` of the rows (in 0..n-1) in ``a`` and ``b``, by a mask (cheaper for a few dozen)."""
    mask = np.zeros(n, dtype=bool)
    mask[a] = True
    mask[b] = True
    return mask.nonzero()[0]


def _filled(n: int, value: float) -> np.ndarray:
    """``np.full(n, value)`` (float), in two cheap calls."""
    out = np.empty(n)
    out.fill(value)
    return out


def _foe_kind(kind: int) -> str:
    return "pedestrian" if kind == _PEDESTRIAN else "cyclist" if kind == _BICYCLE else "vehicle"


def cumulative_conflict_rate(conflicts_per_passage: Sequence[int] | np.ndarray) -> np.ndarray:
    """R_conf(n) = N_conf_total(n) / n over the first n passages, for n = 1..N."""
    c = np.asarray(conflicts_per_passage, dtype=float)
    return np.cumsum(c) / np.arange(1, len(c) + 1)
