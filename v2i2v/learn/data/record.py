"""``v2i2v record``: a drone's-eye recording of a site's human traffic, written in the inD format.

Every vehicle is human-driven: the co-simulation runs the site with the ``rule`` controller and
its CAV population replaced by HDVs (the site's HDV model with its imperfections: sigma,
reaction time, impatience, and the HDV blindness behind buildings), plus the site's random
pedestrians and cyclists. ``action_step_s`` replaces the HDVs' reaction time (SUMO's
``actionStepLength``, how often a driver changes its acceleration): the site's 0.75 s makes a
driver hold its acceleration over 7.5 of the learning env's 0.1 s decisions, so the label of
a decision is nearly always the acceleration the car already has (issue 12); 0.1 s lets the
drivers react at every decision. SUMO steps at 0.05 s (the HDVs' 0.75 s reaction time is not a whole
number of 0.04 s steps), and the 25 Hz frames are linear interpolations of the 0.05 s states
(positions, unwrapped headings, speeds, accelerations), so a frame never lies outside the two
states around it. The whole net is in view. Frame 0 is ``warmup_s`` into the run, so the
recording starts in steady traffic; tracks already under way then start at frame 0, as in inD.

Besides the three inD files, ``XX_sumoTracks.csv`` keeps each track's SUMO id, type and route
(with the route's manoeuvre), and ``XX_v2i2v.json`` how the recording was made; the reader
ignores both.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from v2i2v.learn.data.ind import Recording, Track, write_recording
from v2i2v.sites.site import Site, load_site
from v2i2v.world import Kind

CLASS_OF_KIND = {Kind.CAR: "car", Kind.BUS: "truck_bus", Kind.BICYCLE: "bicycle", Kind.PEDESTRIAN: "pedestrian"}
TIME_EPS_S = 1e-6


@dataclass(frozen=True)
class RecordConfig:
    """One recording of a site's human traffic."""

    site: str  # bundled site name or site folder
    minutes: float = 10.0  # recorded time, after the warm-up [min]
    seed: int = 0  # seed of SUMO and the demand
    warmup_s: float = 30.0  # simulated before frame 0 (the net fills up) [s]
    frame_rate_hz: float = 25.0  # frames per second of the recording (inD's) [Hz]
    step_length_s: float = 0.05  # SUMO step; frames are interpolated between steps [s]
    recording_id: int = 0  # inD recordingId, also the file prefix (00_tracks.csv, ...) [-]
    location_id: int = 0  # inD locationId written into the meta data [-]
    # the HDVs' reaction time, SUMO's actionStepLength: how often a driver changes its
    # acceleration, a whole number of steps; None: the site's (campus: 0.75 s) [s]
    action_step_s: float | None = None

    def __post_init__(self) -> None:
        if not (self.minutes > 0 and math.isfinite(self.minutes)):
            raise ValueError(f"minutes must be positive, got {self.minutes}")
        if not self.warmup_s >= 0:
            raise ValueError(f"warmup_s must be >= 0, got {self.warmup_s}")
        if not self.frame_rate_hz > 0:
            raise ValueError(f"frame_rate_hz must be positive, got {self.frame_rate_hz}")
        if self.recording_id < 0:
            raise ValueError(f"recording_id must be >= 0, got {self.recording_id}")
        if not self.step_length_s > 0:
            raise ValueError(f"step_length_s must be positive, got {self.step_length_s}")
        if self.action_step_s is not None:
            steps = self.action_step_s / self.step_length_s
            if not (math.isfinite(steps) and steps >= 1.0 - 1e-6 and abs(steps - round(steps)) <= 1e-6):
                raise ValueError(f"action_step_s must be a whole multiple (>= 1) of the step length "
                                 f"{self.step_length_s:g} s, got {self.action_step_s:g} s")

    @property
    def prefix(self) -> str:
        return f"{self.recording_id:02d}"

    @property
    def n_frames(self) -> int:
        return int(round(self.minutes * 60.0 * self.frame_rate_hz))


def recorded_site(config: RecordConfig) -> Site:
    """The site of ``config`` with its HDVs' reaction time set to ``config.action_step_s`` (if given)."""
    site = load_site(config.site)
    if config.action_step_s is None:
        return site
    hdv = dataclasses.replace(site.config.hdv, reaction_time_s=float(config.action_step_s))
    return dataclasses.replace(site, config=dataclasses.replace(site.config, hdv=hdv))


def simulate_tracks(config: RecordConfig, on_progress: Callable[[float, int], None] | None = None
                    ) -> tuple[Recording, pd.DataFrame]:
    """Drive the site and return the recording and one row per track of its SUMO id, type and route.

    ``on_progress(recorded_s, tracks_seen)`` is called every simulated second.
    """
    from v2i2v.sim.cosim import CoSimulation, RunConfig

    site = recorded_site(config)
    d = site.config.demand
    run = RunConfig(site=str(site.folder), controller="rule", seed=config.seed, step_length_s=config.step_length_s)
    cosim = CoSimulation(run, site=site, demand_options={"cavs": 0, "hdvs": d.cavs + d.hdvs})
    t0 = config.warmup_s
    t_end = t0 + (config.n_frames - 1) / config.frame_rate_hz
    uid: dict[str, int] = {}
    static: list[tuple[int, float, float]] = []  # per uid: kind, length, width
    route_of: dict[str, tuple[str, str, str]] = {}  # SUMO id -> (type, route, manoeuvre)
    cols: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "uid", "x", "y", "h", "v", "a")}
    cosim.start()
    try:
        next_report = 0.0
        while True:
            users = cosim.users
            t = users.time_s
            if t >= t0 - config.step_length_s - TIME_EPS_S and len(users):
                ids = np.empty(len(users), dtype=int)
                for i, vid in enumerate(users.ids):
                    if vid not in uid:
                        uid[vid] = len(uid)
                        static.append((int(users.kind[i]), float(users.length[i]), float(users.width[i])))
                        route = cosim.demand.route_of.get(vid)
                        kind = cosim.demand.alive.get(vid, "ped")
                        route_of[vid] = (kind, route.id if route else "", route.maneuver if route else "")
                    ids[i] = uid[vid]
                for key, value in (("t", np.full(len(users), t)), ("uid", ids), ("x", users.xy[:, 0]),
                                   ("y", users.xy[:, 1]), ("h", users.heading), ("v", users.speed),
                                   ("a", users.accel)):
                    cols[key].append(np.asarray(value))
            if on_progress is not None and t >= next_report:
                on_progress(max(0.0, t - t0), len(uid))
                next_report = t + 1.0
            if t >= t_end + config.step_length_s - TIME_EPS_S:
                break
            cosim.step()
    finally:
        cosim.close()
    names = list(uid)
    tracks, rows = _tracks(config, {k: np.concatenate(v) if v else np.zeros(0) for k, v in cols.items()}, static)
    sumo = pd.DataFrame([{"trackId": tid, "sumoId": names[u], "type": route_of[names[u]][0],
                          "route": route_of[names[u]][1], "maneuver": route_of[names[u]][2]} for tid, u in rows],
                        columns=["trackId", "sumoId", "type", "route", "maneuver"])
    speed_limit = max(site.config.speed_limits_kmh.values(), default=0.0) / 3.6
    recording = Recording(config.recording_id, config.location_id, config.frame_rate_hz, speed_limit,
                          tuple(tracks), source=f"v2i2v record --site {site.name} --seed {config.seed}"
                          + (f" --action-step {config.action_step_s:g}" if config.action_step_s is not None else ""))
    return recording, sumo


def _tracks(config: RecordConfig, flat: dict[str, np.ndarray], static: list[tuple[int, float, float]]
            ) -> tuple[list[Track], list[tuple[int, int]]]:
    """Resample each road user's states onto the frames; (tracks, (trackId, uid) pairs)."""
    fr, t0, n_frames = config.frame_rate_hz, config.warmup_s, config.n_frames
    order = np.lexsort((flat["t"], flat["uid"]))
    u = flat["uid"][order]
    starts = np.flatnonzero(np.r_[True, u[1:] != u[:-1]]) if len(u) else np.zeros(0, dtype=int)
    ends = np.r_[starts[1:], len(u)]
    found = []
    for s, e in zip(starts, ends):
        rows = order[s:e]
        ts = flat["t"][rows]
        f_lo = max(0, math.ceil((ts[0] - t0) * fr - 1e-6))
        f_hi = min(n_frames - 1, math.floor((ts[-1] - t0) * fr + 1e-6))
        if f_hi - f_lo + 1 < 2:
            continue
        found.append((f_lo, int(u[s]), rows, f_hi))
    found.sort(key=lambda x: (x[0], x[1]))  # track ids by first frame, as a tracker numbers them
    tracks, pairs = [], []
    for tid, (f_lo, uid, rows, f_hi) in enumerate(found):
        ts = flat["t"][rows]
        frames = np.arange(f_lo, f_hi + 1)
        tf = t0 + frames / fr
        xy = np.stack([np.interp(tf, ts, flat["x"][rows]), np.interp(tf, ts, flat["y"][rows])], axis=1)
        heading = np.interp(tf, ts, np.unwrap(flat["h"][rows]))
        speed = np.interp(tf, ts, flat["v"][rows])
        kind, length, width = static[uid]
        if kind == Kind.PEDESTRIAN:  # SUMO reports no acceleration for persons
            accel = np.gradient(speed, tf)
        else:
            accel = np.interp(tf, ts, flat["a"][rows])
        fwd = np.stack([np.cos(heading), np.sin(heading)], axis=1)
        left = np.stack([-fwd[:, 1], fwd[:, 0]], axis=1)
        moved = np.gradient(xy, tf, axis=0)  # sideways moves of the sublane model show here
        tracks.append(Track(
            track_id=tid, cls=CLASS_OF_KIND[Kind(kind)], frames=frames, xy=xy,
            heading=(heading + np.pi) % (2 * np.pi) - np.pi, velocity=speed[:, None] * fwd, speed=speed,
            accel=accel, lat_velocity=(moved * left).sum(1), length=length, width=width))
        pairs.append((tid, uid))
    return tracks, pairs


def record(config: RecordConfig, out: Path, on_progress: Callable[[float, int], None] | None = None) -> dict[str, Path]:
    """Make the recording of ``config`` and write it into folder ``out``; returns the files written."""
    from v2i2v.io.results import git_commit
    from v2i2v.sim.simulation import sumo_version

    recording, sumo = simulate_tracks(config, on_progress)
    out = Path(out)
    files = write_recording(recording, out, config.prefix)
    files["sumoTracks"] = out / f"{config.prefix}_sumoTracks.csv"
    sumo.to_csv(files["sumoTracks"], index=False)
    files["provenance"] = out / f"{config.prefix}_v2i2v.json"
    site = recorded_site(config)
    files["provenance"].write_text(json.dumps({
        "site": site.name, "site_folder": str(site.folder), "seed": config.seed, "minutes": config.minutes,
        "warmup_s": config.warmup_s, "frame_rate_hz": config.frame_rate_hz, "step_length_s": config.step_length_s,
        "hdv_action_step_s": site.config.hdv.reaction_time_s,
        "resampling": "linear interpolation of the SUMO states onto the frames",
        "drivers": "every vehicle an HDV of the site (rule controller, HDV blindness on)",
        "sumo_version": sumo_version(), "git_commit": git_commit(),
    }, indent=2) + "\n")
    return files
