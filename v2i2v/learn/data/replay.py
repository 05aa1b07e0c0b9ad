"""Offline transitions from a recording: each vehicle track replayed as if it were a CAV under the RSU.

For every motor-vehicle track (the *ego*) and every decision of the env's clock (every
``decision_interval_s`` from the recording's start) while the ego is within the RSU's service
radius, as the env's agent would be from its takeover to its hand-back:

- x: the centralized observation of the scene at that instant through the shared codec
  (:class:`v2i2v.codec.Codec`), the other tracks as road users (HDVs, pedestrians, cyclists)
  and the ego as a controlled CAV, its token moved to row 0, its route the site's route with
  the ego's entry and exit edges, or one built from the lanes it drove. The ego is the only
  controlled CAV, unless ``multi_cav``: then every replayed vehicle in the service area at that
  decision (from its own first decision there to its last) is one, as the env marks its agents,
  each with its route and its own action as the label of its row (``Transitions.labels``);
- a: the normalised ``[a_long, a_lat]`` that reproduces its recorded motion (:func:`invert_actions`):
  the mean acceleration and lateral speed over the interval the env's command would act on
  (``delay_s`` after the decision, for one interval) through the inverses of the codec's
  acceleration mapping and of the lateral mapping (:mod:`v2i2v.controllers.lateral`);
- r: the env's reward terms (:func:`v2i2v.env.reward.reward_terms`) for that step with this one
  CAV: route progress, the paper TTCs to every road user within the safety radius after the
  step, footprint overlaps as collisions, the action change, and the success bonus when the
  ego leaves the area (or arrives) without a collision;
- x': the observation at the next decision; done on the ego's last step (handed back, arrived
  or collided).

The recorded states are linear interpolations of the 25 Hz frames at the decision times.
Recordings hold no traffic-light states: the right-of-way feature reads the static priority.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from v2i2v.codec import Codec, CodecConfig
from v2i2v.codec.observation import FEATURES, Observation, distance_to_destination
from v2i2v.controllers.lateral import lateral_speed_limit_mps
from v2i2v.env.reward import RewardConfig, pair_ttcs, reward_terms
from v2i2v.learn.data.ind import Recording, Track
from v2i2v.learn.data.maneuver import ManeuverConfig, maneuver_of
from v2i2v.learn.data.mapping import edges_of
from v2i2v.learn.data.transitions import ALL_ARRAYS, MANEUVERS, Transitions, stacked
from v2i2v.metrics.geometry import pairwise_gap
from v2i2v.sites.site import Route, Site
from v2i2v.world import RoadUsers, footprints


@dataclass(frozen=True)
class ReplayConfig:
    """How tracks become transitions (defaults: the learning env's)."""

    decision_interval_s: float = 0.1  # time between two decisions, the env's [s]
    delay_s: float = 0.05  # a decision's command acts from this long after it, for one interval (the env's delay) [s]
    max_speed_lat_mps: float = 1.0  # the CAV's maxSpeedLat (SUMO's default; the site's CAV type keeps it) [m/s]
    skip_cut_tracks: bool = True  # leave out tracks the recording cuts (at its first or last frame) [-]
    # every replayed vehicle in the service area is a controlled CAV of the observation, each
    # controlled row with its own label (as the env's observation marks its agents); False:
    # the ego is the only one, the others are HDVs [-]
    multi_cav: bool = False
    codec: CodecConfig = field(default_factory=CodecConfig)  # the observation/action codec
    reward: RewardConfig = field(default_factory=RewardConfig)  # the env's reward weights
    maneuver: ManeuverConfig = field(default_factory=ManeuverConfig)  # manoeuvre of a track

    def __post_init__(self) -> None:
        if not self.decision_interval_s > 0:
            raise ValueError(f"decision_interval_s must be positive, got {self.decision_interval_s}")
        if not self.delay_s >= 0:
            raise ValueError(f"delay_s must be >= 0, got {self.delay_s}")
        if not self.max_speed_lat_mps > 0:
            raise ValueError(f"max_speed_lat_mps must be positive, got {self.max_speed_lat_mps}")


def inverse_accel(accel_mps2: np.ndarray, accel_max_mps2: float, emergency_decel_mps2: float,
                  mapping: str = "piecewise") -> np.ndarray:
    """Normalised ``a_long`` in [-1, 1] whose acceleration (:func:`v2i2v.codec.actions.accel_of`) is
    ``accel_mps2``, clipped where the CAV cannot reach it."""
    a = np.asarray(accel_mps2, dtype=float)
    if mapping == "affine":
        out = 2.0 * (a + emergency_decel_mps2) / (accel_max_mps2 + emergency_decel_mps2) - 1.0
    else:
        out = np.where(a >= 0.0, a / accel_max_mps2, a / emergency_decel_mps2)
    return np.clip(out, -1.0, 1.0)


def applied_accel(a_long: np.ndarray, accel_max_mps2: float, emergency_decel_mps2: float,
                  mapping: str = "piecewise") -> np.ndarray:
    """:func:`~v2i2v.codec.actions.accel_of` over an array [m/s^2]."""
    a = np.clip(np.asarray(a_long, dtype=float), -1.0, 1.0)
    if mapping == "affine":
        return -emergency_decel_mps2 + (a + 1.0) / 2.0 * (accel_max_mps2 + emergency_decel_mps2)
    return np.where(a >= 0.0, a * accel_max_mps2, a * emergency_decel_mps2)


@dataclass(frozen=True)
class _States:
    """A track's states at some times (interpolated between frames)."""

    xy: np.ndarray  # (k, 2) [m]
    heading: np.ndarray  # (k,) [rad]
    speed: np.ndarray  # (k,) [m/s]
    accel: np.ndarray  # (k,) [m/s^2]
    nearest: np.ndarray  # (k,) row of the nearest frame


def _at(track: Track, times_s: np.ndarray, frame_rate_hz: float) -> _States:
    u = np.clip(np.asarray(times_s) * frame_rate_hz - track.first_frame, 0.0, len(track) - 1)
    lo = np.floor(u).astype(int)
    hi = np.minimum(lo + 1, len(track) - 1)
    w = u - lo
    mix = lambda a: a[lo] * (1 - w) + a[hi] * w  # noqa: E731
    h = np.unwrap(track.heading)
    return _States(xy=track.xy[lo] * (1 - w)[:, None] + track.xy[hi] * w[:, None],
                   heading=(mix(h) + np.pi) % (2 * np.pi) - np.pi, speed=mix(track.speed), accel=mix(track.accel),
                   nearest=np.rint(u).astype(int))


def _project(path, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(path distance [m], lateral offset [m], left positive) of each point (k, 2) on ``path``'s centreline."""
    a, d = path.xy[:-1], np.diff(path.xy, axis=0)  # (m, 2)
    dd = np.maximum((d ** 2).sum(1), 1e-12)
    rel = xy[:, None, :] - a[None]  # (k, m, 2)
    t = np.clip((rel * d[None]).sum(-1) / dd, 0.0, 1.0)  # (k, m)
    off = rel - t[..., None] * d[None]
    dist = np.linalg.norm(off, axis=-1)
    j = np.argmin(dist, axis=1)
    k = np.arange(len(xy))
    cross = d[j, 0] * rel[k, j, 1] - d[j, 1] * rel[k, j, 0]
    return path.s[j] + t[k, j] * np.sqrt(dd[j]), np.copysign(dist[k, j], cross)


@dataclass
class _Scenes:
    """Every track's state at each decision time, built once; the RoadUsers of a decision on demand."""

    recording: Recording
    interval_s: float
    cache: dict[int, RoadUsers] = field(default_factory=dict)

    def __post_init__(self) -> None:
        rec, fr = self.recording, self.recording.frame_rate_hz
        parts = []
        for i, t in enumerate(rec.tracks):
            n_lo = math.ceil(t.first_frame / fr / self.interval_s - 1e-9)
            n_hi = math.floor(t.last_frame / fr / self.interval_s + 1e-9)
            if n_hi < n_lo:
                continue
            n = np.arange(n_lo, n_hi + 1)
            st = _at(t, n * self.interval_s, fr)
            parts.append((n, np.full(len(n), i), st))
        n = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, dtype=int)
        order = np.argsort(n, kind="stable")
        self.n = n[order]
        self.track = np.concatenate([p[1] for p in parts])[order] if parts else np.zeros(0, dtype=int)
        cat = lambda name: np.concatenate([getattr(p[2], name) for p in parts])[order]  # noqa: E731
        self.xy, self.heading, self.speed, self.accel, self.nearest = (
            cat("xy"), cat("heading"), cat("speed"), cat("accel"), cat("nearest")) if parts else (np.zeros((0, 2)),) * 5
        self.bounds = np.searchsorted(self.n, np.arange((self.n.max() + 2) if len(self.n) else 1))

    def users(self, n: int) -> RoadUsers:
        """Every track present at decision ``n`` (the ego's flags and lane are set by the caller)."""
        if n not in self.cache:
            lo, hi = (self.bounds[n], self.bounds[n + 1]) if n + 1 < len(self.bounds) else (0, 0)
            rows = np.arange(lo, hi)
            tracks = [self.recording.tracks[i] for i in self.track[rows]]
            self.cache[n] = RoadUsers(
                time_s=n * self.interval_s, ids=tuple(str(t.track_id) for t in tracks),
                kind=np.array([int(t.kind) for t in tracks], dtype=int), is_cav=np.zeros(len(rows), dtype=bool),
                xy=self.xy[rows], heading=self.heading[rows], speed=self.speed[rows], accel=self.accel[rows],
                length=np.array([t.length for t in tracks]), width=np.array([t.width for t in tracks]),
                lane=tuple(t.lane[k] if t.lane else "" for t, k in zip(tracks, self.nearest[rows])),
                lane_pos=np.array([t.lane_pos[k] if len(t.lane_pos) else 0.0
                                   for t, k in zip(tracks, self.nearest[rows])]))
        return self.cache[n]


def route_of_track(track: Track, site: Site, maneuver: str) -> Route | None:
    """The site route the track drove (same edges, else same entry and exit edges), or a route of
    the edges it drove; None if it drove on no lane."""
    edges = edges_of(track.lane)
    if not edges:
        return None
    routes = site.config.routes
    for r in routes:
        if list(r.edges) == edges:
            return r
    for r in routes:
        if r.edges[0] == edges[0] and r.edges[-1] == edges[-1]:
            return r
    return Route(id=f"track{track.track_id}", edges=edges, maneuver=maneuver)


@dataclass
class ReplayReport:
    """What the replay made of a recording: counts, and how well the actions reproduce the motion."""

    tracks: int = 0  # tracks in the recording
    egos: dict[str, int] = field(default_factory=lambda: dict.fromkeys(MANEUVERS, 0))  # replayed egos per manoeuvre
    transitions: dict[str, int] = field(default_factory=lambda: dict.fromkeys(MANEUVERS, 0))  # per manoeuvre
    skipped: dict[str, int] = field(default_factory=dict)  # tracks left out, by reason
    route_agreement: dict[str, int] = field(default_factory=lambda: {"agree": 0, "disagree": 0})  # vs site routes
    accel_err: list[np.ndarray] = field(default_factory=list)  # per ego: applied - recorded (mean) accel [m/s^2]
    accel_column_err: list[np.ndarray] = field(default_factory=list)  # per ego: applied - lonAcceleration [m/s^2]
    lat_err: list[np.ndarray] = field(default_factory=list)  # per ego: applied - recorded lateral speed [m/s]
    pos_err: list[np.ndarray] = field(default_factory=list)  # per ego: open-loop position error [m]
    clipped: int = 0  # actions clipped to [-1, 1] (the CAV cannot do what the driver did)
    collisions: int = 0  # footprint overlaps of an ego (ends its episode)
    terms: dict[str, float] = field(default_factory=dict)  # summed reward terms
    labelled_rows: int = 0  # controlled rows with a label, over all transitions (the ego's included)

    def skip(self, why: str) -> None:
        self.skipped[why] = self.skipped.get(why, 0) + 1

    def summary(self) -> dict:
        """JSON-ready figures: counts and RMS / max reconstruction errors."""
        cat = lambda xs: np.concatenate(xs) if xs else np.zeros(0)  # noqa: E731
        acc, lat, pos = cat(self.accel_err), cat(self.lat_err), cat(self.pos_err)
        col = cat(self.accel_column_err)
        rms = lambda x: float(np.sqrt(np.mean(x ** 2))) if len(x) else 0.0  # noqa: E731
        n = int(sum(self.transitions.values()))
        return {
            "tracks": self.tracks, "egos": dict(self.egos), "transitions": dict(self.transitions),
            "skipped": dict(self.skipped), "route_agreement": dict(self.route_agreement),
            "accel_rms_mps2": rms(acc), "accel_max_mps2": float(np.abs(acc).max()) if len(acc) else 0.0,
            "accel_vs_column_rms_mps2": rms(col), "lateral_speed_rms_mps": rms(lat), "position_rms_m": rms(pos),
            "position_max_m": float(pos.max()) if len(pos) else 0.0,
            "clipped_share": self.clipped / max(2 * n, 1), "collisions": self.collisions,
            "labelled_rows_per_transition": self.labelled_rows / max(n, 1),
            "reward_terms_mean": {k: v / max(n, 1) for k, v in self.terms.items()},
        }


def invert_actions(track: Track, times_s: np.ndarray, path, internal: np.ndarray, site: Site,
                   config: ReplayConfig, frame_rate_hz: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(k, 2) actions of the decisions at ``times_s`` and their reconstruction errors.

    Each action covers ``[t + delay, t + delay + interval]`` (clamped to the track): ``a_long`` from
    the mean acceleration, ``a_lat`` from the mean lateral speed off the route's centreline (0 on
    an internal lane, where the lateral mapping moves nothing). The errors come from replaying
    the actions kinematically from the first window's recorded state: accel and lateral speed
    (applied - recorded) and the open-loop position error along and across the path.
    """
    cav, mapping = site.config.cav, config.codec.accel_mapping
    span = (track.first_frame / frame_rate_hz, track.last_frame / frame_rate_hz)
    t_a = np.clip(times_s + config.delay_s, *span)
    t_b = np.clip(times_s + config.delay_s + config.decision_interval_s, *span)
    dt = t_b - t_a
    k = len(times_s)
    both = _at(track, np.concatenate([t_a, t_b, (t_a + t_b) / 2.0]), frame_rate_hz)
    # the recording's own acceleration column over the window (Simpson's rule)
    column = (both.accel[:k] + 4.0 * both.accel[2 * k:] + both.accel[k:2 * k]) / 6.0
    s, off = _project(path, both.xy[:2 * k])
    v_a, v_b = both.speed[:k], both.speed[k:2 * k]
    ok = dt > 1e-9
    safe = np.where(ok, dt, 1.0)
    accel = np.where(ok, (v_b - v_a) / safe, 0.0)
    v_left = np.where(ok, (off[k:] - off[:k]) / safe, 0.0)
    a_long = inverse_accel(accel, cav.accel_mps2, cav.emergency_decel_mps2, mapping)
    limit = np.array([lateral_speed_limit_mps(v, config.max_speed_lat_mps) for v in v_b])
    a_lat = np.where((limit > 1e-6) & ~internal, np.clip(-v_left / np.maximum(limit, 1e-6), -1.0, 1.0), 0.0)
    applied = applied_accel(a_long, cav.accel_mps2, cav.emergency_decel_mps2, mapping)
    lat_applied = -a_lat * limit
    # open loop: speed and lateral offset integrated from the first window's recorded state
    v = np.empty(k + 1)
    v[0] = v_a[0]
    for i in range(k):
        v[i + 1] = max(0.0, v[i] + applied[i] * dt[i])
    s_rep = s[0] + np.cumsum((v[:-1] + v[1:]) / 2.0 * dt)
    off_rep = off[0] + np.cumsum(lat_applied * dt)
    pos = np.hypot(s_rep - s[k:], off_rep - off[k:])
    clipped = int(np.sum(np.abs(applied - accel) > 1e-6) + np.sum(np.abs(lat_applied - v_left) > 1e-6))
    return np.stack([a_long, a_lat], axis=1).astype(np.float32), {
        "accel": (applied - accel)[ok], "accel_column": (applied - column)[ok], "lat": (lat_applied - v_left)[ok],
        "pos": pos, "clipped": clipped}


@dataclass(frozen=True)
class _Ego:
    """One replayed vehicle: its route and its decisions in the service area, with their actions."""

    track: Track
    maneuver: str
    route: Route
    obs_n: np.ndarray  # (k+1,) decisions from its first in the area; the last: the observation after its last step
    lanes: list[tuple[str, float]]  # (lane on the route, lane position [m]) at each of obs_n
    actions: np.ndarray  # (k, 2) the actions of its decisions
    hits: list[set[str]]  # road users its footprint touches after each step kept (a touch ends them)
    left_area: bool  # it leaves the service area before its track ends

    @property
    def id(self) -> str:
        return str(self.track.track_id)

    @property
    def steps(self) -> int:
        """Steps kept: up to its first collision (which ends its episode)."""
        return len(self.hits)


def replay(recording: Recording, site: Site, config: ReplayConfig = ReplayConfig(),
           on_progress: Callable[[int, int], None] | None = None) -> tuple[Transitions, ReplayReport]:
    """The transitions of every vehicle track of ``recording`` (mapped onto ``site``: see the module doc)."""
    codec = Codec(site, config.codec)
    rcfg = config.reward
    scenes = _Scenes(recording, config.decision_interval_s)
    report = ReplayReport(tracks=len(recording.tracks))
    egos = [t for t in recording.tracks if t.is_motor_vehicle]
    plans = []
    for done_count, track in enumerate(egos):
        if on_progress is not None:
            on_progress(done_count, 2 * len(egos))
        plan = _plan(track, recording, site, codec, config, scenes, report)
        if plan is not None:
            plans.append(plan)
    # who is a controlled CAV at each decision: every replayed vehicle in the area (multi-CAV), with its label
    schedule: dict[int, dict[str, tuple[_Ego, int]]] = {}
    for p in plans if config.multi_cav else ():
        for j in range(p.steps):
            schedule.setdefault(int(p.obs_n[j]), {})[p.id] = (p, j)
    E, F = config.codec.observation.max_entities, len(FEATURES)
    out: dict[str, list] = {k: [] for k in ALL_ARRAYS}
    cache: dict[tuple[int, tuple[str, ...]], Observation] = {}
    labelled = 0
    for done_count, p in enumerate(plans):
        if on_progress is not None:
            on_progress(len(egos) + done_count * len(egos) // max(len(plans), 1), 2 * len(egos))
        ego, maneuver = p.id, p.maneuver
        views, observations = [], []
        for j in range(p.steps + 1):
            n = int(p.obs_n[j])
            cavs = {**schedule.get(n, {}), ego: (p, j)}
            users = scenes.users(n)
            cavs = _nearest_cavs(users, ego, cavs, E)
            view = _as_cavs(users, {vid: q.lanes[k] for vid, (q, k) in cavs.items()})
            key = (n, tuple(sorted(cavs)))  # the egos of one decision share its scene
            obs = cache.get(key)
            if obs is None:
                obs = codec.observe(view, list(cavs), {vid: q.route for vid, (q, _) in cavs.items()})
                if config.multi_cav:
                    cache[key] = obs
            observations.append(_ego_first(obs, ego, cavs))
            views.append(view)
        to_go = [distance_to_destination(v, ego, p.route, codec.geometry) for v in views]
        actions = p.actions
        for k in range(p.steps):
            nxt, hit = views[k + 1], p.hits[k]
            last = k == p.steps - 1
            success = last and not hit and (p.left_area or (to_go[-1] or 0.0) < 1.0)
            terms = reward_terms(
                rcfg, success=success, advanced_m=[(to_go[k] or 0.0) - (to_go[k + 1] or 0.0)],
                pair_ttc=pair_ttcs(nxt, [ego], rcfg.safety_radius_m, rcfg.eps, rcfg.relative_speed),
                collisions=len(hit), action_deltas=(actions[k] - actions[k - 1])[None] if k else np.zeros((0, 2)))
            for name, value in terms.items():
                report.terms[name] = report.terms.get(name, 0.0) + value
            (tokens, mask, labels, label_track), (tokens2, mask2, _, _) = observations[k], observations[k + 1]
            for name, value in (("tokens", tokens), ("mask", mask), ("action", actions[k]),
                                ("reward", sum(terms.values())), ("next_tokens", tokens2), ("next_mask", mask2),
                                ("done", last), ("maneuver", MANEUVERS.index(maneuver)), ("track", p.track.track_id),
                                ("labels", labels), ("label_track", label_track)):
                out[name].append(value)
            labelled += int((label_track >= 0).sum())
            report.transitions[maneuver] += 1
            if hit:
                report.collisions += 1
    if on_progress is not None:
        on_progress(2 * len(egos), 2 * len(egos))
    report.labelled_rows = labelled
    meta = {"features": [f.name for f in FEATURES], "scales": [float(f.scale) for f in FEATURES],
            "site": site.name, "source": recording.source, "replay": report.summary()}
    # single-CAV: the ego's row, as before the row labels
    return stacked(out, E, F, meta, row_labels=config.multi_cav), report


def _plan(track: Track, recording: Recording, site: Site, codec: Codec, config: ReplayConfig, scenes: _Scenes,
          report: ReplayReport) -> _Ego | None:
    """The replay of ``track`` as a CAV, or None (the reason counted in ``report``)."""
    fr, dt = recording.frame_rate_hz, config.decision_interval_s
    rsu = site.config.rsu
    centre, radius = np.asarray(rsu.position, dtype=float), rsu.service_radius_m
    if config.skip_cut_tracks and (track.first_frame == 0 or track.last_frame == recording.n_frames - 1):
        report.skip("cut by the recording")
        return None
    maneuver = maneuver_of(track, fr, config.maneuver)
    route = route_of_track(track, site, maneuver)
    if route is None:
        report.skip("on no lane")
        return None
    if route.id in {r.id for r in site.config.routes}:
        report.route_agreement["agree" if route.maneuver == maneuver else "disagree"] += 1
    first_lane = next((ln for ln in track.lane if ln and not ln.startswith(":")), None)
    path = codec.geometry.path(route, first_lane)
    if path is None:
        report.skip("no path on the net")
        return None
    n_lo = math.ceil(track.first_frame / fr / dt - 1e-9)
    n_hi = math.floor(track.last_frame / fr / dt + 1e-9)
    grid = np.arange(n_lo, n_hi + 1)
    st = _at(track, grid * dt, fr)
    inside = np.linalg.norm(st.xy - centre, axis=1) <= radius
    if not inside.any():
        report.skip("never in the service area")
        return None
    k0 = int(np.argmax(inside))
    after = np.flatnonzero(~inside[k0:])
    k1 = k0 + int(after[0]) if len(after) else len(grid) - 1  # the observation after the last decision
    if k1 - k0 < 1:
        report.skip("too short in the service area")
        return None
    obs_n = grid[k0:k1 + 1]
    s_centre, _ = _project(path, st.xy[k0:k1 + 1])
    lanes = [_route_lane(track, st.nearest[k0 + j], s_centre[j], path, route) for j in range(len(obs_n))]
    internal = np.array([lane.startswith(":") for lane, _ in lanes[:-1]])
    actions, errs = invert_actions(track, obs_n[:-1] * dt, path, internal, site, config, fr)
    ego, hits = str(track.track_id), []
    for n in obs_n[1:]:
        hits.append(_overlaps(scenes.users(int(n)), ego))
        if hits[-1]:
            break  # a collision ends its episode
    report.egos[maneuver] += 1
    report.accel_err.append(errs["accel"])
    report.accel_column_err.append(errs["accel_column"])
    report.lat_err.append(errs["lat"])
    report.pos_err.append(errs["pos"])
    report.clipped += errs["clipped"]
    return _Ego(track, maneuver, route, obs_n, lanes, actions, hits, bool(len(after)))


def _nearest_cavs(users: RoadUsers, ego: str, cavs: dict, max_entities: int) -> dict:
    """``cavs`` cut to the ``max_entities`` nearest the ego (the ego among them), so its row stays."""
    if len(cavs) <= max_entities:
        return cavs
    index = users.index()
    nearest = sorted(cavs, key=lambda v: (v != ego, np.linalg.norm(users.xy[index[v]] - users.xy[index[ego]]), v))
    return {v: cavs[v] for v in nearest[:max_entities]}


def _ego_first(obs: Observation, ego: str, cavs: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(tokens, mask, labels, label_track) of ``obs`` with the ego's row moved to row 0 (the other
    rows keep their order): each controlled row labelled with its vehicle's action at that
    decision (none for the ego's observation after its last step)."""
    r = obs.row(ego)
    order = np.r_[r, np.delete(np.arange(len(obs.mask)), r)]
    ids = [obs.ids[i] if i < len(obs.ids) else None for i in order]
    labels = np.zeros((len(order), 2), dtype=np.float32)
    label_track = np.full(len(order), -1, dtype=np.int64)
    for row, vid in enumerate(ids[:obs.n_controlled]):
        q, k = cavs[vid]
        if k < q.steps:
            labels[row], label_track[row] = q.actions[k], q.track.track_id
    return obs.tokens[order], obs.mask[order], labels, label_track


def _route_lane(track: Track, nearest: int, s_centre: float, path, route: Route) -> tuple[str, float]:
    """The lane and lane position of a replayed vehicle on its route: the lane the frame was mapped
    to if that is a lane of the route's edges, else the path's lane at its front bumper."""
    lane = track.lane[nearest] if track.lane else ""
    if lane and not lane.startswith(":") and lane.rpartition("_")[0] in route.edges:
        return lane, float(track.lane_pos[nearest])
    s_front = float(s_centre) + track.length / 2.0
    lane = path.lane_at(s_front)
    j = path.lanes.lanes.index(lane)
    return lane, (s_front - path.lanes.starts[j]) / max(path.lanes.scales[j], 1e-9)


def _as_cavs(users: RoadUsers, lanes: dict[str, tuple[str, float]]) -> RoadUsers:
    """``users`` with the vehicles of ``lanes`` flagged as CAVs, each on its (lane, position) of its route."""
    index = users.index()
    lane, lane_pos, is_cav = list(users.lane), users.lane_pos.copy(), users.is_cav.copy()
    for vid, (ln, pos) in lanes.items():
        i = index[vid]
        lane[i], lane_pos[i], is_cav[i] = ln, pos, True
    return dataclasses.replace(users, is_cav=is_cav, lane=tuple(lane), lane_pos=lane_pos)


def _overlaps(users: RoadUsers, ego: str) -> set[str]:
    """Road users whose footprint touches the ego's."""
    i = users.index()[ego]
    near = np.flatnonzero(np.linalg.norm(users.xy - users.xy[i], axis=1) < 10.0)
    near = near[near != i]
    if not len(near):
        return set()
    fp = footprints(users.xy, users.heading, users.length, users.width)
    gap = pairwise_gap(fp[[i]], fp[near])[0]
    return {users.ids[j] for j in near[gap <= 0.0]}
