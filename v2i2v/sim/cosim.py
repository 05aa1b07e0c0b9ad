"""The co-simulation loop: SUMO, the RSU's zone and view, the controller, the V2I
channel, actuation and the passage log, one 0.05 s step at a time.

One step::

    snapshot -> handover -> (decision tick) view -> controller -> downlink
             -> deliver due commands -> apply (or fall back) -> SUMO step
             -> collisions, departures, arrivals -> metrics -> passage log
"""

from __future__ import annotations

import dataclasses
import math
import signal
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from sumolib.geomhelper import positionAtShapeOffset

from v2i2v.channel.v2i import V2IChannel
from v2i2v.config import to_dict
from v2i2v.codec import Codec
from v2i2v.controllers import controller_config_dict, make_controller
from v2i2v.controllers.base import Command, ControlContext, Controller
from v2i2v.metrics.passage import MetricEvent, PassageTracker
from v2i2v.metrics.paths import RoutePaths
from v2i2v.metrics.summary import summarize
from v2i2v.sim.actuation import Actuation
from v2i2v.sim.demand import CAV_TYPE, Demand, write_vtypes
from v2i2v.sim.onboard import OnboardStack
from v2i2v.sim.run_config import RunConfig
from v2i2v.sim.simulation import Collision, Simulation, SimulationConfig, steps_of, sumo_version
from v2i2v.sim.unlock import JunctionUnlock
from v2i2v.perception.blindness import IgnoreIdsCache
from v2i2v.sites.conflicts import conflict_areas, conflict_map
from v2i2v.sites.site import Site, load_site
from v2i2v.twin.handover import HandoverEvent, ServiceZone
from v2i2v.twin.local import LocalTwin
from v2i2v.world import RoadUsers

__all__ = ["EVENT_COLUMNS", "PASSAGE_COLUMNS", "STRING_COLUMNS", "CoSimulation", "RunConfig", "RunResult",
           "StepResult"]  # RunConfig lives in v2i2v.sim.run_config; imported from here as before

PASSAGE_COLUMNS = [
    "passage", "vehicle_id", "site", "controller", "seed", "route", "maneuver", "depart_s", "arrive_s",
    "travel_time_s", "zone_time_s", "stop_time_s", "conflicts", "conflicts_trip", "conflicts_rear_end",
    "conflicts_merging", "conflicts_crossing", "conflicts_pedestrian", "conflicts_cyclist", "collisions",
    "min_ttc_s", "min_pet_s", "drac_mean", "drac_max", "ped_stop_distance_m", "ped_yield_distance_m",
    "ped_yield_speed_mps", "fallbacks", "ended_by",
    "first_seen_onboard_s", "first_seen_rsu_s",
]
EVENT_COLUMNS = ["time_s", "kind", "vehicle_id", "other_id", "x", "y", "conflict_type", "detail"]
# Columns of passages.parquet / events.parquet that hold text: typed string even when all null,
# so that every run's files have the same schema (the others are float64 when all null).
STRING_COLUMNS = {"vehicle_id", "other_id", "kind", "detail", "site", "controller", "route", "maneuver",
                  "ended_by", "scenario", "conflict_type"}


@dataclass(frozen=True)
class StepResult:
    """What one :meth:`CoSimulation.step` did; the env reads this, not the co-simulation's attributes."""

    time_s: float  # simulation time after the step [s]
    users: RoadUsers  # every road user after the step (ground truth)
    view: RoadUsers  # what the RSU sees after the step (the twin's fused detections; ground truth without perception)
    view_state_s: float  # time of the oldest detection in ``view`` [s]
    signals: dict[str, str]  # traffic-light states after the step (tls id -> state string), as controllers get them
    controlled: tuple[str, ...]  # CAVs under RSU control during the step, by id
    in_zone: tuple[str, ...]  # CAVs inside the service radius after it: those the RSU controls from the next step
    collisions: tuple[Collision, ...]  # SUMO's collisions in the step
    handovers: tuple[HandoverEvent, ...]  # takeovers, hand-backs and releases at the start of the step
    passages: tuple[dict[str, Any], ...]  # passage rows finished in the step
    left: tuple[str, ...]  # vehicles that left the network in the step (arrived, collided or removed)
    events: tuple[dict[str, Any], ...]  # the event rows logged in the step (events.parquet's columns)


@dataclass
class RunResult:
    """What a run produced."""

    summary: dict[str, Any]
    passages: list[dict[str, Any]]
    events: list[dict[str, Any]]
    interrupted: bool = False


def _event_row(e: Any) -> dict[str, Any]:
    if isinstance(e, HandoverEvent):
        return {"time_s": e.time_s, "kind": e.kind, "vehicle_id": e.vehicle_id, "other_id": None,
                "x": e.x, "y": e.y, "detail": None}
    row = {k: getattr(e, k, None) for k in EVENT_COLUMNS}
    extra = {f.name: getattr(e, f.name) for f in dataclasses.fields(e) if f.name not in EVENT_COLUMNS}
    row["detail"] = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in extra.items()) or None
    return row


class CoSimulation:
    """One configured experiment, stepped 0.05 s at a time (:meth:`step`) or run to its
    passage count (:meth:`run`)."""

    def __init__(self, config: RunConfig, site: Site | None = None, controller: Controller | None = None,
                 demand_options: dict[str, Any] | None = None) -> None:
        config.validate()
        self.config = config
        self.site = site if site is not None else load_site(config.site)
        if config.radius_m is not None:
            rsu = dataclasses.replace(self.site.config.rsu, service_radius_m=config.radius_m)
            self.site = dataclasses.replace(self.site, config=dataclasses.replace(self.site.config, rsu=rsu))
        if config.scenario is not None and config.scenario not in self.site.config.scenarios:
            known = ", ".join(sorted(self.site.config.scenarios)) or "none"
            raise ValueError(f"site {self.site.name!r} has no scenario {config.scenario!r} (scenarios: {known})")
        self.controller = controller if controller is not None else make_controller(config.controller,
                                                                                    config.controller_options)
        self.codec = Codec(self.site, config.codec)  # the run's observation/action codec, in every controller's context
        self.demand_options = dict(demand_options or {})
        self.sim: Simulation | None = None
        self.writer: Any = None

    def resolved(self) -> dict[str, Any]:
        """The resolved config with the seed, SUMO version and git commit."""
        from v2i2v.io.results import git_commit

        return {
            "run": to_dict(self.config),
            "controller": {"name": self.config.controller, "class": type(self.controller).__name__,
                           "config": (controller_config_dict(self.config.controller, self.config.controller_options)
                                      if self.controller.name == self.config.controller else {})},
            "site": {"folder": str(self.site.folder), **to_dict(self.site.config)},
            "seed": self.config.seed,
            "sumo_version": sumo_version(),
            "git_commit": git_commit(),
        }

    # -- lifecycle ---------------------------------------------------------------------------

    def start(self, seed: int | None = None, writer: Any = None, target: int | None = None,
              state_file: Path | None = None) -> None:
        """Start SUMO and the run's state; ``seed`` overrides the config's (episodes of an env);
        ``state_file``: a SUMO state (``simulation.saveState``) to start the traffic from."""
        cfg = self.config
        site = self.site
        dt = cfg.step_length_s
        self.close()
        self.seed = cfg.seed if seed is None else seed
        self.writer = writer
        self.target = target
        self.decide_every = steps_of(cfg.decision_interval_s, dt, "decision interval")
        self.fallback_decel = cfg.fallback_decel_mps2 or site.config.cav.decel_mps2
        self.sim = Simulation(SimulationConfig(step_length_s=dt, seed=self.seed, gui=cfg.gui,
                                               extra_options=list(cfg.sumo_options)))
        self.rng = np.random.default_rng(self.seed)
        self.downlink: V2IChannel[Command] = V2IChannel(cfg.downlink, dt, np.random.default_rng([self.seed, 1]))
        self.zone = ServiceZone(site.config.rsu, takes_over=self.controller.takes_over)
        self.twin = LocalTwin(site, cfg.perception, cfg.uplink, cfg.downlink, dt,
                              np.random.default_rng([self.seed, 2])) if cfg.perception.enabled else None
        # PET on crossing and pedestrian areas: a merge area is the whole overlap of two lanes,
        # where PET would be the follower's headway minus the overlap's length, not a conflict.
        pet_areas = [a.polygon for a in conflict_areas(site) if a.kind != "merging"]
        rsu = site.config.rsu
        self.tracker = PassageTracker(cfg.metrics, pet_areas, np.asarray(rsu.position, dtype=float),
                                      rsu.service_radius_m, dt, scope_radius_m=rsu.service_radius_m + rsu.observe_ring_m,
                                      paths=RoutePaths(site.net, self.sim)) if cfg.track_passages else None
        self.passages: list[dict[str, Any]] = []
        self.events: list[dict[str, Any]] = []
        self.logged: set[str] = set()  # CAVs whose passage is being measured
        self.collided: set[str] = set()
        self.actuation = Actuation(self.sim, site.net, dt, cfg.command_hold_s, self.fallback_decel)
        self.latest = self.actuation.latest  # CAV id -> newest delivered command message
        # decisions wait for the reports and detections of a perception tick to be in (uplink, perception latency)
        self.decide_offset = steps_of(cfg.sensing_delay_s, dt, "uplink delay plus perception latency")
        self._sensed: RoadUsers | None = None  # the snapshot the twin last sensed
        # SUMO's drivers locked in a junction; their junctionModel.ignoreIDs are the twin's (HDV blindness)
        self.unlock = (JunctionUnlock(conflict_map(site), cfg.junction_unlock_s)
                       if cfg.junction_unlock_s is not None else None)
        self._ignore_ids = self.twin.ignore_ids if self.twin is not None else IgnoreIdsCache()
        self.aborted = 0
        self.steps = 0
        self._picture_pending = cfg.perception_picture is not None and self.twin is not None
        self._tmp = tempfile.TemporaryDirectory(prefix="v2i2v-")
        vtypes = write_vtypes(site, Path(self._tmp.name) / "vtypes.add.xml", dt)
        self.sim.start(site.net_file, [vtypes], cav_types=(CAV_TYPE,))
        self.demand = Demand(site, self.sim, self.rng, scenario=cfg.scenario,
                             pedestrians=cfg.scenario_pedestrian, **self.demand_options)
        self.ctx = ControlContext(site=site, step_length_s=dt, cav_routes={}, signal_links=self.sim.signal_links(),
                                  signals=self.sim.signal_states(), codec=self.codec)
        self.controller.reset(self.ctx)
        self.demand.install(fill=state_file is None)
        # -- warm start (v2i2v.env.warmstart): the saved traffic replaces the empty network, and
        # the demand's bookkeeping is rebuilt from it
        if state_file is not None:
            self.sim.load_state(state_file)
            self.demand.adopt()
        # -- end warm start
        # the planner drives every CAV the RSU does not
        self.onboard = OnboardStack(self.sim, site, self.controller, dt, cfg.command_hold_s, self.twin,
                                    signal_state=self.ctx.signal_state)
        self.users = self.sim.road_users()

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None
        if getattr(self, "_tmp", None) is not None:
            self._tmp.cleanup()
            self._tmp = None

    def _log(self, new: list[Any]) -> None:
        rows = [_event_row(e) for e in new]
        self.events.extend(rows)
        if self.writer is not None and rows:
            self.writer.add_events(rows)

    # -- one step ----------------------------------------------------------------------------

    def _perception_picture(self, users: RoadUsers, force: bool = False) -> None:
        """Write the perception PNG at the first moment the RSU sees a road user that a CAV
        near the zone cannot (the blind spot), or now if ``force``."""
        cavs = [users.ids[i] for i in np.flatnonzero(users.is_cav)]
        if not cavs:
            return
        views = self.twin.perception.sense(users, cav_ids=cavs)
        reach = self.site.config.rsu.service_radius_m + self.site.config.rsu.observe_ring_m
        near = np.linalg.norm(users.xy - self.zone.centre, axis=1) <= reach
        best, best_hidden = None, 0
        for k, cav in enumerate(cavs):
            if not near[users.index()[cav]]:
                continue
            blind = int((views.rsu & ~views.cav[k] & near).sum())
            if blind > best_hidden:
                best, best_hidden = k, blind
        if best is None and not force:
            return
        k = best if best is not None else 0
        from v2i2v.perception import plot_perception

        path = Path(self.config.perception_picture)
        path.parent.mkdir(parents=True, exist_ok=True)
        plot_perception(self.site, users, views.rsu, cavs[k], views.cav[k], path)
        self._picture_pending = False

    def view(self) -> RoadUsers:
        """What the RSU's controllers see now: the twin's fused detections (ground truth without perception)."""
        return self.twin.fused if self.twin is not None else self.users

    def step(self) -> StepResult:
        """Advance one simulation step; what happened in it (:class:`StepResult`)."""
        cfg = self.config
        sim, dt = self.sim, cfg.step_length_s
        users = self.users
        now = users.time_s
        logged_before = len(self.events)
        self._sense(users)
        handovers = self.zone.update(users, sim)
        self._log(handovers)
        if self.controller.takes_over:
            tick = self.steps - self.decide_offset
            if tick >= 0 and tick % self.decide_every == 0 and self.zone.controlled:
                controlled = sorted(self.zone.controlled)
                self.controller.ctx.cav_routes = {v: self.demand.route_of[v] for v in controlled}
                state_s = self.view_state_s()
                for vid, cmd in self.controller.act(self.view(), controlled).items():
                    # the message carries the time of the state the command was computed from
                    stamped = cmd if cmd.state_s is not None else dataclasses.replace(cmd, state_s=state_s)
                    self.downlink.send(now, "rsu", vid, stamped)
            self.actuation.receive(self.downlink.deliver(now))
            self._actuate(users, now)
        if self.onboard.planner is not None:  # the CAVs the RSU does not drive (v2i2v.sim.onboard)
            self.onboard.drive(users, now, tick=self.steps % self.decide_every == 0, controlled=self.zone.controlled,
                               delivered=self.latest, routes=self.demand.route_of)
        sim.step()
        self.steps += 1
        collisions = sim.collisions()
        for c in collisions:
            self.collided.update((c.collider, c.victim))
        for vid in sim.departed_ids():
            if self.demand.alive.get(vid) == CAV_TYPE and sim.time_s >= cfg.warmup_s - 1e-9 and cfg.track_passages:
                self.tracker.start(vid, sim.departure_s(vid))
                self.logged.add(vid)
        self.users = users = sim.road_users()
        # the view and the signal states are fresh when the next decision (or an env's observation) reads them
        self.ctx.signals = sim.signal_states() if self.ctx.signal_links else {}
        self._sense(users)
        if self.unlock is not None and self.unlock.update(users, sim):
            self._ignore_ids.set_extra(sim, self.unlock.ignored(), set(users.ids))
        self._log(self.tracker.update(users, collisions) if self.tracker is not None else self._collision_events(collisions))
        present = set(users.ids) | set(sim.pending_vehicle_ids())
        gone = [v for v in self.demand.alive if v not in present and not self.demand.waiting(v, sim.time_s)]
        done = []
        for vid in gone:
            self.actuation.forget(vid)
            if vid in self.logged:
                row = self._finish(vid)
                if row is not None:
                    done.append(row)
        removed = self.demand.update(gone)
        for vid in removed:
            self.actuation.forget(vid)
            if vid in self.logged:  # a scripted repetition ran out of time: no passage
                self.logged.discard(vid)
                self.tracker.finish(vid, sim.time_s, "timeout")
                self.aborted += 1
        if removed:  # the next step must not drive the vehicles just taken out
            self.users = users = sim.road_users()
            self._sense(users)
        return self._result(collisions=tuple(collisions), handovers=tuple(handovers), passages=tuple(done),
                            left=tuple(gone), events=tuple(self.events[logged_before:]))

    def refresh(self) -> StepResult:
        """Read the road users again after a change made between steps (an env placing its CAVs),
        sense them and return them as a :class:`StepResult` in which nothing happened."""
        self.users = self.sim.road_users()
        self.ctx.signals = self.sim.signal_states() if self.ctx.signal_links else {}
        self._sense(self.users)
        return self._result()

    def _result(self, **happened: Any) -> StepResult:
        """The state after a step (``self.users``, the view, the signals) with what ``happened`` in it."""
        users = self.users
        inside = self.zone.inside(users.xy) & users.is_cav if len(users) else np.zeros(0, dtype=bool)
        base = dict(collisions=(), handovers=(), passages=(), left=(), events=())
        return StepResult(time_s=users.time_s, users=users, view=self.view(), view_state_s=self.view_state_s(),
                          signals=dict(self.ctx.signals), controlled=tuple(sorted(self.zone.controlled)),
                          in_zone=tuple(sorted(users.ids[i] for i in np.flatnonzero(inside))), **{**base, **happened})

    def _sense(self, users: RoadUsers) -> None:
        """The twin's perception of snapshot ``users``, once per snapshot (also the first after a start)."""
        if self.twin is None or self._sensed is users:
            return
        self._sensed = users
        self.twin.tick(users, self.sim, [v for v, t in self.demand.alive.items() if t != CAV_TYPE])
        if self._picture_pending and self.steps % 10 == 0:
            self._perception_picture(users)

    def _collision_events(self, collisions: list[Any]) -> list[MetricEvent]:
        """Without the passage tracker (``track_passages`` False): one "collision" event per CAV
        in a collision, as the tracker logs it (at the collision's lane position: SUMO has
        removed the vehicles)."""
        rows = []
        for c in collisions:
            try:
                x, y = positionAtShapeOffset(self.site.net.getLane(c.lane).getShape(), c.lane_pos_m)[:2]
            except (KeyError, ValueError, IndexError):  # a lane sumolib's net lacks (a walking area)
                x = y = math.nan
            for vid, other in ((c.collider, c.victim), (c.victim, c.collider)):
                if self.demand.alive.get(vid) == CAV_TYPE:
                    rows.append(MetricEvent(c.time_s, "collision", vid, other, x, y, 0.0, math.nan, math.nan))
        return rows

    def view_state_s(self) -> float:
        """Time of the oldest detection in :meth:`view` [s]: the state a decision on it is computed from."""
        return self.twin.fused_state_s if self.twin is not None else self.users.time_s

    def _actuate(self, users: RoadUsers, now: float) -> None:
        """Apply each controlled CAV's latest command, or brake if it is stale (:mod:`v2i2v.sim.actuation`)."""
        events = self.actuation.apply(users, self.zone.controlled, now)
        for e in events:
            if e.kind == "fallback" and self.tracker is not None:
                self.tracker.add_fallback(e.vehicle_id)
        self._log(events)

    def _finish(self, vid: str) -> dict[str, Any] | None:
        self.logged.discard(vid)
        first_seen = self._first_seen(vid)
        m = self.tracker.finish(vid, self.sim.time_s, "collision" if vid in self.collided else "arrived")
        if self.target is not None and len(self.passages) >= self.target:
            return None  # two passages ended in the last step: keep exactly the requested count
        route = self.demand.route_of[vid]
        cfg = self.config
        row = {"passage": len(self.passages), "vehicle_id": vid, "site": self.site.name,
               "controller": cfg.controller, "seed": self.seed, "route": route.id,
               "maneuver": route.maneuver, **dataclasses.asdict(m), **first_seen}
        self.passages.append(row)
        if self.writer is not None:
            self.writer.add_passage(row)
        return row

    # -- approach of a learning episode's CAVs (the onboard stack's, v2i2v.sim.onboard) --------

    def cruise(self, vid: str, speed_mps: float) -> None:
        """Drive CAV ``vid`` on its approach at ``speed_mps`` until the RSU actuates it
        (a learning episode's CAVs, :meth:`OnboardStack.cruise`)."""
        self.onboard.cruise(vid, speed_mps)

    @property
    def cruising(self) -> set[str]:
        """The CAVs on their approach, driven by :meth:`cruise` (the stack's own set: discard to hand one to the planner)."""
        return self.onboard.cruising

    def _first_seen(self, vid: str) -> dict[str, float]:
        """When the CAV's own sensor and the RSU first saw the passage's most critical foe [s]; NaN if never."""
        foe = self.tracker.critical_foe(vid)
        if self.twin is None or foe is None:
            return {"first_seen_onboard_s": math.nan, "first_seen_rsu_s": math.nan}
        return {"first_seen_onboard_s": self.twin.onboard_first_seen.get((vid, foe), math.nan),
                "first_seen_rsu_s": self.twin.rsu_first_seen.get(foe, math.nan)}

    # -- a whole run -------------------------------------------------------------------------

    def run(self, writer: Any = None, on_passage: Callable[[int], None] | None = None) -> RunResult:
        """Run until ``passages`` CAV passages are done, keeping every finished passage if it ends early.

        ``summary["ended_by"]`` says how it ended: ``passages`` (the count is reached),
        ``max_sim_time``, ``gridlock`` (no passage finished for ``gridlock_s`` while CAVs
        were in the network; ``summary["gridlock"]`` says where they stand) or
        ``interrupted`` (Ctrl-C or SIGTERM; ``summary["interrupted_by"]`` names the signal).
        """
        cfg = self.config
        max_time = cfg.max_sim_time_s if cfg.max_sim_time_s is not None else 300.0 * cfg.passages
        interrupted_by: str | None = None
        gridlock: dict[str, Any] | None = None
        started = time.perf_counter()
        sim_time = float("nan")
        previous = _sigterm_as_interrupt()
        try:
            self.start(writer=writer, target=cfg.passages)
            progress_s = self.sim.time_s  # last time a passage finished, or no CAV was in the net
            while len(self.passages) < cfg.passages and self.sim.time_s < max_time:
                finished = self.step().passages
                if finished and on_passage is not None:
                    on_passage(len(self.passages))
                now = self.sim.time_s
                if finished or not self.users.is_cav.any() or now < cfg.warmup_s:
                    progress_s = now
                elif now - progress_s > cfg.gridlock_s:
                    gridlock = _where_cavs_stand(self, since_s=progress_s)
                    break
        except KeyboardInterrupt as stop:
            interrupted_by = "SIGTERM" if isinstance(stop, _Terminated) else "SIGINT"
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
            if self.sim is not None and self.sim.running:
                sim_time = self.sim.time_s
                if self._picture_pending:
                    self._perception_picture(self.users, force=True)
            self.close()

        import pandas as pd

        passages = self.passages
        interrupted = interrupted_by is not None
        summary = summarize(pd.DataFrame(passages, columns=PASSAGE_COLUMNS))
        summary.update({
            "site": self.site.name, "controller": cfg.controller, "scenario": cfg.scenario, "seed": self.seed,
            "requested_passages": cfg.passages, "aborted_passages": self.aborted, "interrupted": interrupted,
            "sim_time_s": sim_time, "wall_time_s": time.perf_counter() - started,
            "downlink": self.downlink.stats(), "sumo_version": sumo_version(),
            "git_commit": self.resolved()["git_commit"],
        })
        # latency as configured and as measured at the CAVs, and the RSU's lane changes
        summary.update({"command_age_configured_s": cfg.command_age_s, "command_hold_s": cfg.command_hold_s,
                        **self.actuation.stats(), "warnings": cfg.warnings()})
        summary["controller_stats"] = self.controller.stats()  # the controller's own figures (policy: T_dec)
        releases = self.unlock.releases if self.unlock is not None else []
        summary["junction_unlocks"] = len(releases)  # SUMO drivers released from a junction lock (v2i2v.sim.unlock)
        summary["junction_unlock_log"] = [dataclasses.asdict(r) for r in releases[:_UNLOCK_LOG]]
        if interrupted:
            summary.update(ended_by="interrupted", interrupted_by=interrupted_by)
        elif gridlock is not None:
            summary.update(ended_by="gridlock", gridlock=gridlock)
        elif len(passages) < cfg.passages:
            summary.update(ended_by="max_sim_time", stopped_by=f"max_sim_time_s ({max_time:g} s)")
        else:
            summary["ended_by"] = "passages"
        return RunResult(summary=summary, passages=passages, events=self.events, interrupted=interrupted)


_UNLOCK_LOG = 100  # releases listed one by one in a summary (all are counted)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C's KeyboardInterrupt would be, so both end a run the same way."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise _Terminated()


def _sigterm_as_interrupt() -> Any:
    """Handle SIGTERM like Ctrl-C during a run; returns the handler to restore (None off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None  # signal handlers can only be set from the main thread
    return signal.signal(signal.SIGTERM, _raise_terminated)


def _where_cavs_stand(cosim: CoSimulation, since_s: float) -> dict[str, Any]:
    """Where a gridlocked run's CAVs stand: CAVs per edge and the oldest unfinished passage."""
    users, sim = cosim.users, cosim.sim
    cavs = [users.ids[i] for i in np.flatnonzero(users.is_cav)]
    rows = users.index()
    edges: dict[str, int] = {}
    for vid in cavs:
        edge = sim.edge_of(vid)
        edges[edge] = edges.get(edge, 0) + 1
    logged = [v for v in cavs if v in cosim.logged] or cavs
    oldest = min(logged, key=lambda v: (sim.departure_s(v), v))
    return {
        "since_s": since_s, "time_s": users.time_s, "cavs": len(cavs),
        "cavs_by_edge": dict(sorted(edges.items(), key=lambda kv: (-kv[1], kv[0]))),
        "oldest_passage": {"vehicle_id": oldest, "depart_s": sim.departure_s(oldest),
                           "lane": users.lane[rows[oldest]], "lane_pos_m": float(users.lane_pos[rows[oldest]]),
                           "speed_mps": float(users.speed[rows[oldest]])},
    }
