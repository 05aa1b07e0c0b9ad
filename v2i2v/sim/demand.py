"""Traffic demand: vehicle types, a constant population of CAVs and HDVs,
random pedestrians and cyclists, and the campus's scripted scenarios.

All randomness comes from one seeded numpy Generator, so the same seed gives
the same demand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from v2i2v.sim.simulation import Simulation, steps_of
from v2i2v.sites.site import Route, Scenario, Site, VehicleParams

CAV_TYPE = "cav"
HDV_TYPE = "hdv"
BIKE_TYPE = "bike"
PED_TYPE = "ped"
CARELESS_PED_TYPE = "ped_careless"


def _vtype_xml(type_id: str, p: VehicleParams, vclass: str, step_length_s: float) -> str:
    attrs = {
        "id": type_id,
        "vClass": vclass,
        "length": p.length_m,
        "width": p.width_m,
        "minGap": p.min_gap_m,
        "maxSpeed": p.max_speed_mps,
        "accel": p.accel_mps2,
        "decel": p.decel_mps2,
        "emergencyDecel": p.emergency_decel_mps2,
        "sigma": p.sigma,
        "tau": p.tau_s,
        "impatience": p.impatience,
        "speedFactor": f"normc({p.speed_factor},{p.speed_dev},0.2,2)" if p.speed_dev > 0 else p.speed_factor,
        "jmIgnoreFoeProb": p.jm_ignore_foe_prob,
        "jmTimegapMinor": p.jm_timegap_minor_s,
    }
    if p.reaction_time_s > 0:
        steps_of(p.reaction_time_s, step_length_s, f"reaction_time_s of vehicle type {type_id!r}")
        attrs["actionStepLength"] = p.reaction_time_s
    body = " ".join(f"{k}={quoteattr(str(v))}" for k, v in attrs.items())
    return f"    <vType {body}/>"


def write_vtypes(site: Site, path: Path, step_length_s: float) -> Path:
    """Write the site's vehicle and pedestrian types as a SUMO additional file."""
    cfg = site.config
    lines = [
        "<additional>",
        _vtype_xml(CAV_TYPE, cfg.cav, "passenger", step_length_s),
        _vtype_xml(HDV_TYPE, cfg.hdv, "passenger", step_length_s),
        _vtype_xml(BIKE_TYPE, cfg.bike, "bicycle", step_length_s),
        f'    <vType id="{PED_TYPE}" vClass="pedestrian" speedFactor="normc(1,0.1,0.7,1.3)"/>',
        # a careless pedestrian crosses whatever comes: blind-spot risk is about people who
        # appear without warning
        f'    <vType id="{CARELESS_PED_TYPE}" vClass="pedestrian" jmIgnoreFoeProb="1" '
        'jmIgnoreFoeSpeed="50" speedFactor="normc(1.1,0.1,0.8,1.4)"/>',
        "</additional>",
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


@dataclass
class Demand:
    """Keeps the scenario populated and says which CAVs belong to the run.

    Background mode keeps ``cavs`` CAVs and ``hdvs`` HDVs in the network at all
    times (an arriving vehicle is replaced by one of its kind on a route drawn
    from the site's mix) and adds pedestrians and cyclists as Poisson arrivals.
    Scenario mode repeats a scripted scenario, each repetition a fresh
    seed-derived variation of start times and pedestrian timing.
    """

    site: Site
    sim: Simulation
    rng: np.random.Generator
    scenario: str | None = None
    cavs: int | None = None  # override of the site's CAV population [veh]
    hdvs: int | None = None  # override of the site's HDV population [veh]
    vrus: bool = True  # generate random pedestrians and cyclists
    pedestrians: bool = True  # include a scripted scenario's pedestrians
    refill_cavs: bool = True  # replace arriving CAVs (False: an episode's fixed set of CAVs)
    pedestrians_per_hour: float | None = None  # override of the site's pedestrian rate [ped/h]
    careless_share: float | None = None  # override of the site's share of careless pedestrians [-]
    alive: dict[str, str] = field(default_factory=dict)  # vehicle id -> type id, not yet gone
    route_of: dict[str, Route] = field(default_factory=dict)  # vehicle id -> route
    scheduled: dict[str, float] = field(default_factory=dict)  # scripted vehicle id -> departure time [s]
    repetition: int = 0
    _count: int = 0
    _filled: bool = False
    _rep_start_s: float = 0.0
    _rep_ids: set[str] = field(default_factory=set)
    _walks: list[tuple[list[str], float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        cfg = self.site.config
        if self.scenario is not None and self.scenario not in cfg.scenarios:
            known = ", ".join(sorted(cfg.scenarios)) or "none"
            raise ValueError(f"site {cfg.name!r} has no scenario {self.scenario!r} (scenarios: {known})")
        self._routes = {
            kind: [r for r in cfg.routes if getattr(r, kind)] for kind in ("cav", "hdv", "bike")
        }
        for kind in ("cav", "hdv"):
            if not self._routes[kind]:
                raise ValueError(f"site {cfg.name!r} has no route for {kind.upper()}s")

    @property
    def scenario_config(self) -> Scenario | None:
        return self.site.config.scenarios[self.scenario] if self.scenario else None

    def install(self, fill: bool = True) -> None:
        """Add the site's routes and walking routes to the running simulation, and (``fill``)
        its first vehicles; without ``fill`` a loaded state (:meth:`adopt`) brings them."""
        for r in self.site.config.routes:
            self.sim.add_route(r.id, r.edges)
        self._walks = []
        for w in self.site.config.walks:
            edges = self.sim.walking_route(w.from_edge, w.to_edge)
            if not edges:
                raise ValueError(f"site {self.site.name!r}: no walking route from {w.from_edge} to {w.to_edge}")
            self._walks.append((edges, w.weight))
        if not fill:
            return
        if self.scenario is None:
            self._refill(self.sim.time_s)
        else:
            self._start_repetition(self.sim.time_s)

    def adopt(self) -> None:
        """Rebuild the bookkeeping from the simulation's own state, after ``loadState``: every
        vehicle in it (running or pending) with its type and route, and a counter past every id
        in use, so that new road users never take a loaded one's id."""
        if self.scenario is not None:
            raise ValueError("a saved state cannot start a scripted scenario")
        sim = self.sim
        by_id = {r.id: r for r in self.site.config.routes}
        by_edges = {tuple(r.edges): r for r in self.site.config.routes}
        self.alive, self.route_of, self.scheduled = {}, {}, {}
        vehicles = list(sim.vehicle_ids()) + list(sim.pending_vehicle_ids())
        for vid in vehicles:
            route = by_id.get(sim.route_id(vid)) or by_edges.get(sim.route_edges(vid))
            if route is None:
                raise ValueError(f"loaded vehicle {vid!r} follows a route the site does not have")
            self.alive[vid] = sim.type_of(vid)
            self.route_of[vid] = route
        numbers = [int(n) for i in (*vehicles, *sim.person_ids())
                   if (n := i.rpartition(".")[2]).isdigit()]
        self._count = max(numbers, default=0)
        self._filled = True

    def add_cav(self, route: Route, lane_index: int, lane_pos_m: float, speed_mps: float) -> str:
        """Add a CAV on ``route`` now, its front at ``lane_pos_m`` on lane ``lane_index`` of the
        route's first edge, at ``speed_mps``; returns its id."""
        return self._add_vehicle(CAV_TYPE, CAV_TYPE, route, depart_lane=str(lane_index),
                                 depart_pos=f"{lane_pos_m:.2f}", depart_speed=f"{speed_mps:.3f}")

    def _pick(self, routes: list[Route]) -> Route:
        w = np.array([r.weight for r in routes], dtype=float)
        return routes[int(self.rng.choice(len(routes), p=w / w.sum()))]

    def _add_vehicle(self, prefix: str, type_id: str, route: Route, depart: str = "now",
                     depart_speed: str = "max", depart_lane: str = "best", depart_pos: str = "base") -> str:
        self._count += 1
        vid = f"{prefix}.{self._count}"
        self.sim.add_vehicle(vid, route.id, type_id, depart=depart, depart_lane=depart_lane,
                             depart_pos=depart_pos, depart_speed=depart_speed)
        self.alive[vid] = type_id
        self.route_of[vid] = route
        return vid

    def _add_person(self, pid: str, edges: list[str], depart: float, careless: bool,
                    depart_pos: float = 0.0, speed: float | None = None) -> None:
        """Add a walker; ``depart`` is a time [s], or -3 for now (libsumo's DEPARTFLAG_NOW)."""
        self.sim.add_person(pid, edges, CARELESS_PED_TYPE if careless else PED_TYPE, depart,
                            depart_pos_m=depart_pos, speed_mps=speed)

    def _refill(self, now_s: float) -> None:
        d = self.site.config.demand
        targets = {CAV_TYPE: d.cavs if self.cavs is None else self.cavs,
                   HDV_TYPE: d.hdvs if self.hdvs is None else self.hdvs}
        if self.scenario_config is not None:
            targets = {CAV_TYPE: 0, HDV_TYPE: self.scenario_config.background_hdvs}
        if not self.refill_cavs and self._filled:
            targets[CAV_TYPE] = 0
        counts = {t: 0 for t in targets}
        for t in self.alive.values():
            if t in counts:
                counts[t] += 1
        # interleave the kinds so that neither queues behind the other at the entries
        while any(counts[t] < targets[t] for t in targets):
            for t in (CAV_TYPE, HDV_TYPE):
                if counts[t] < targets[t]:
                    self._add_vehicle(t, t, self._pick(self._routes[t]))
                    counts[t] += 1
        self._filled = True

    def _spawn_vrus(self, now_s: float) -> None:
        d = self.site.config.demand
        dt = self.sim.step_length_s
        rate = d.pedestrians_per_hour if self.pedestrians_per_hour is None else self.pedestrians_per_hour
        share = d.careless_pedestrian_share if self.careless_share is None else self.careless_share
        if self._walks and self.rng.random() < rate * dt / 3600.0:
            w = np.array([wt for _, wt in self._walks])
            edges, _ = self._walks[int(self.rng.choice(len(self._walks), p=w / w.sum()))]
            self._count += 1
            careless = bool(self.rng.random() < share)
            self._add_person(f"ped.{self._count}", edges, -3, careless)
        if self._routes["bike"] and self.rng.random() < d.cyclists_per_hour * dt / 3600.0:
            self._add_vehicle(BIKE_TYPE, BIKE_TYPE, self._pick(self._routes["bike"]))

    def _start_repetition(self, now_s: float) -> None:
        sc = self.scenario_config
        assert sc is not None
        self.repetition += 1
        self._rep_start_s = now_s
        self._rep_ids = set()
        rep = self.repetition
        step = self.sim.step_length_s
        for v in sc.vehicles:
            t = now_s + step + v.depart_s + self.rng.uniform(-v.depart_jitter_s, v.depart_jitter_s)
            t = max(now_s + step, round(t / step) * step)
            vid = f"{v.id}.r{rep}"
            type_id = CAV_TYPE if v.cav else HDV_TYPE
            route = self.site.route(v.route)
            self.sim.add_vehicle(vid, route.id, type_id, depart=f"{t:.2f}", depart_lane="best",
                                 depart_speed=f"{v.depart_speed_mps:g}")
            self.alive[vid] = type_id
            self.route_of[vid] = route
            self.scheduled[vid] = t
            self._rep_ids.add(vid)
        for p in sc.pedestrians if self.pedestrians else ():
            t = now_s + step + p.depart_s + self.rng.uniform(-p.depart_jitter_s, p.depart_jitter_s)
            t = max(now_s + step, round(t / step) * step)
            self._add_person(f"{p.id}.r{rep}", p.edges, round(t, 2), p.careless, p.depart_pos_m, p.speed_mps)

    def waiting(self, vid: str, now_s: float) -> bool:
        """Whether scripted vehicle ``vid`` has not been inserted yet: SUMO lists a vehicle
        (running or pending) only after the step that follows its departure time."""
        return self.scheduled.get(vid, -math.inf) >= now_s - 1e-6

    def update(self, gone: list[str]) -> list[str]:
        """After a step: forget ``gone`` vehicles and top the scenario up.

        Returns the vehicles it removed because their scripted repetition ran
        out of time (they did not finish a passage).
        """
        for vid in gone:
            self.alive.pop(vid, None)
            self.scheduled.pop(vid, None)
        now = self.sim.time_s
        sc = self.scenario_config
        removed: list[str] = []
        if sc is not None:
            rep_over = not (self._rep_ids & self.alive.keys())
            if rep_over or now - self._rep_start_s >= sc.duration_s:
                for vid in sorted(self._rep_ids & self.alive.keys()):
                    self.sim.remove_vehicle(vid)
                    self.alive.pop(vid, None)
                    self.scheduled.pop(vid, None)
                    removed.append(vid)
                self._start_repetition(now)
        self._refill(now)
        if self.vrus and sc is None:
            self._spawn_vrus(now)
        return removed
