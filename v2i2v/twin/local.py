"""The RSU's local digital twin: what the RSU and each CAV perceive, fused.

Every perception tick the twin computes, against the site's buildings, what
the RSU's LiDAR and each CAV's onboard LiDAR see (and what each HDV driver
sees); sends each CAV's report to the RSU over the V2I uplink (delayed like
every message); fuses the RSU's own detections of the tick with the reports
once they have arrived (the uplink delay later) and makes the fused view
available a perception latency after that, stamped with the time of its oldest
detection (:attr:`LocalTwin.fused_state_s`); broadcasts the fused list over the
downlink (for cooperative perception); and hides from each HDV's junction model
the foes its driver cannot see. The uplink delay and the RSU's perception
latency (``rsu.latency_s``) must be whole numbers of steps, and both are 0 by
default: the paper's 50 ms is the end-to-end delay of the downlink (``--delay``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from v2i2v.channel.v2i import ChannelConfig, V2IChannel
from v2i2v.perception import (
    IgnoreIdsCache,
    LatencyBuffer,
    Perception,
    SensorConfig,
    apply_ignore_ids,
    cav_report,
    detect,
    driver_eyes,
    fuse,
    fuse_with_times,
    hidden_foes,
    onboard_lidar,
    rsu_lidar,
)
from v2i2v.sim.simulation import steps_of
from v2i2v.sites.site import Site
from v2i2v.world import RoadUsers


@dataclass(frozen=True)
class PerceptionConfig:
    """Sensors and the perception schedule."""

    enabled: bool = True  # False: controllers see ground truth (no occlusion, no latency)
    interval_s: float = 0.1  # perception tick [s]
    # the RSU's LiDAR (range from site.yaml); its latency_s is the RSU's perception latency, a
    # whole number of steps, 0 by default (the paper's 50 ms is end to end, see the module doc)
    rsu: SensorConfig = field(default_factory=lambda: rsu_lidar(latency_s=0.0))
    onboard: SensorConfig = field(default_factory=onboard_lidar)  # each CAV's LiDAR
    driver: SensorConfig = field(default_factory=driver_eyes)  # an HDV driver's sight
    hdv_blindness: bool = True  # hide unseen foes from HDVs' junction model (junctionModel.ignoreIDs)
    report_max_age_s: float = 0.5  # a CAV report older than this is dropped from fusion [s]


class LocalTwin:
    """Per-tick perception, uplink reports and fusion for one run."""

    def __init__(self, site: Site, config: PerceptionConfig, uplink: ChannelConfig, broadcast: ChannelConfig,
                 step_length_s: float, rng: np.random.Generator) -> None:
        self.config = config
        self.step_length_s = step_length_s
        self.every = max(1, steps_of(config.interval_s, step_length_s, "perception interval"))
        steps_of(config.rsu.latency_s, step_length_s, "RSU perception latency")  # an error, not a rounding
        rsu_cfg = dataclasses.replace(config.rsu, range_m=site.config.rsu.lidar_range_m)
        self.perception = Perception.from_site(site, onboard=config.onboard, driver=config.driver, rsu=rsu_cfg)
        self.rsu_cfg = rsu_cfg
        self.rng = rng
        self.uplink: V2IChannel[RoadUsers] = V2IChannel(uplink, step_length_s, np.random.default_rng(rng.integers(2**32)))
        self.broadcast: V2IChannel[RoadUsers] = V2IChannel(broadcast, step_length_s,
                                                           np.random.default_rng(rng.integers(2**32)))
        # the RSU's detections wait for the CAV reports of their tick, then fusion takes the perception latency
        self._rsu_buffer: LatencyBuffer[RoadUsers] = LatencyBuffer(uplink.delay_s, step_length_s)
        self._view_line: LatencyBuffer[tuple[RoadUsers, float]] = LatencyBuffer(rsu_cfg.latency_s, step_length_s)
        self._fusion: tuple[RoadUsers, float] | None = None
        self._onboard_buffers: dict[str, LatencyBuffer[RoadUsers]] = {}
        self._reports: dict[str, RoadUsers] = {}
        self._broadcast_view: RoadUsers | None = None
        self.ignore_ids = IgnoreIdsCache()  # HDVs' junctionModel.ignoreIDs (blindness; cosim adds lock releases)
        self._ticks = 0
        self.rsu_first_seen: dict[str, float] = {}  # road user id -> first time the RSU saw it [s]
        self.onboard_first_seen: dict[tuple[str, str], float] = {}  # (CAV, road user) -> first time [s]
        self._onboard_seen: dict[str, set[str]] = {}  # CAV -> the road users in onboard_first_seen for it
        self.fused: RoadUsers = RoadUsers.empty()
        self.fused_state_s = 0.0  # time of the oldest detection in ``fused`` [s]
        self.now = 0.0

    def tick(self, users: RoadUsers, sim: Any, hdv_ids: Sequence[str] = ()) -> None:
        """Sense (on a perception tick), move reports over the links, refresh the fused view.

        ``hdv_ids`` are the human-driven vehicles whose drivers' sight hides foes
        from SUMO's junction model (set through ``sim``, the
        :class:`~v2i2v.sim.simulation.Simulation`).
        """
        now = self.now = users.time_s
        if self._ticks % self.every == 0:
            self._sense(users, now, sim, hdv_ids if self.config.hdv_blindness else ())
        self._ticks += 1
        for msg in self.uplink.deliver(now):
            self._reports[msg.sender] = msg.payload
        for msg in self.broadcast.deliver(now):
            self._broadcast_view = msg.payload
        present = set(users.ids)
        for cav in [c for c, r in self._reports.items() if c not in present or now - r.time_s > self.config.report_max_age_s]:
            del self._reports[cav]
        own = self._rsu_buffer.get(now)
        sources = (own, *self._reports.values())
        last = getattr(self, "_fused_sources", ())
        # new detections arrive every other step: fuse again only when a source changed (same inputs, same result)
        if own is None or len(sources) != len(last) or any(a is not b for a, b in zip(sources, last)):
            fused, times = fuse_with_times(own if own is not None else RoadUsers.empty(now), list(sources[1:]))
            self._fusion = (fused, float(times.min()) if len(times) else float(fused.time_s))
            self._fused_sources = sources
        self._view_line.push(self._fusion, now)
        ready = self._view_line.get(now)
        if ready is not None:
            self.fused, self.fused_state_s = ready

    def _sense(self, users: RoadUsers, now: float, sim: Any, hdv_ids: Sequence[str]) -> None:
        cav_rows = users.is_cav.nonzero()[0].tolist()
        cav_ids = [users.ids[i] for i in cav_rows]
        index = users.index()
        hdv_ids = [h for h in hdv_ids if h in index]
        views = self.perception.sense(users, cav_ids=cav_ids, hdv_ids=hdv_ids)
        ids = users.ids
        ids_array = np.array([*ids, None], dtype=object)[:-1]  # (a None keeps it 1-D)
        _first_seen(self.rsu_first_seen, ids_array[views.rsu].tolist(), self.rsu_first_seen, now, lambda u: u)
        self._rsu_buffer.push(detect(users, views.rsu, self.rsu_cfg, self.rng), now)
        onboard = self.config.onboard
        # without noise, every CAV's detections and report are plain row subsets: taken in one gather
        # and sliced (the same values as detect and cav_report, which draw noise CAV by CAV otherwise)
        batch = _onboard_subsets(users, views.cav, cav_rows) if not onboard.has_noise and cav_ids else None
        first_seen, known = self.onboard_first_seen, self._onboard_seen
        for k, cav in enumerate(cav_ids):
            seen = views.cav[k]
            mine = known.get(cav)
            if mine is None:
                mine = known[cav] = set()
            _first_seen(mine, ids_array[seen].tolist(), first_seen, now, lambda u, cav=cav: (cav, u))
            buf = self._onboard_buffers.get(cav)
            if buf is None:
                buf = self._onboard_buffers[cav] = LatencyBuffer(onboard.latency_s, self.step_length_s)
            if batch is not None:
                detections, report = batch[2 * k], batch[2 * k + 1]
            else:
                detections = detect(users, seen, onboard, self.rng)
                report = cav_report(users, cav, seen, onboard, self.rng, cav_rows[k])
            buf.push(detections, now)
            self.uplink.send(now, cav, "rsu", report)
        for cav in set(self._onboard_buffers) - set(cav_ids):
            del self._onboard_buffers[cav]
        if self.fused is not None and len(self.fused):
            self.broadcast.send(now, "rsu", "*", self.fused)
        if hdv_ids:
            apply_ignore_ids(sim, hidden_foes([index[h] for h in hdv_ids], users, views.hdv), self.ignore_ids,
                             users.ids)

    def onboard_view(self, cav_id: str, with_rsu: bool = False) -> RoadUsers:
        """What CAV ``cav_id``'s onboard stack sees: its own detections, plus the RSU's broadcast if ``with_rsu``."""
        buf = self._onboard_buffers.get(cav_id)
        own = buf.get(self.now) if buf is not None else None
        own = own if own is not None else RoadUsers.empty(self.now)
        if with_rsu and self._broadcast_view is not None:
            return fuse(own, [self._broadcast_view])
        return own


def _first_seen(known: Any, seen: list[str], first: dict[Any, float], now: float, key: Callable[[str], Any]) -> None:
    """``first.setdefault(key(u), now)`` for each road user ``u`` in ``seen``, in order, where ``known``
    (a set or dict) holds those already recorded (added to it if a set): the common case, nothing
    new, costs one set difference instead of a dictionary look-up per road user."""
    if not seen or not set(seen).difference(known):
        return
    for u in seen:
        if u not in known:
            first.setdefault(key(u), now)
            if isinstance(known, set):
                known.add(u)


def _onboard_subsets(users: RoadUsers, seen: np.ndarray, cav_rows: Sequence[int]) -> list[RoadUsers]:
    """Each CAV's noiseless detections (the rows it sees) and uplink report (those and its own row),
    in users' order, CAV by CAV: [detections 0, report 0, detections 1, ...], as
    :func:`~v2i2v.perception.detect` and :func:`~v2i2v.perception.cav_report` give them without noise.
    One gather for all of them, then slices."""
    report = seen.copy()
    report[np.arange(len(cav_rows)), cav_rows] = True
    parts = []
    for k in range(len(cav_rows)):
        parts += [seen[k].nonzero()[0], report[k].nonzero()[0]]
    big = users.subset(np.concatenate(parts))
    ends = np.cumsum([len(p) for p in parts]).tolist()
    return [big.rows_between(a, b) for a, b in zip([0] + ends[:-1], ends)]
