"""Put a recording onto a site's net: its coordinates (offset, mirror) and each vehicle's lane.

inD is recorded in Germany (right-hand traffic) and the bundled sites drive on the left. The
mirror ``x -> 2 * mirror_axis_x - x`` maps a right-hand recording onto a left-hand site (and
back): headings become ``pi - heading``, lateral quantities change sign, and a left turn (a
counter-clockwise heading change) becomes a right turn. The site's net must cover the recorded
area once the offset and mirror are applied: for a real recording the user brings such a
site folder (``--site PATH``).

Each motor vehicle's and cyclist's frame goes on the nearest lane that admits its class and
runs within :attr:`MapConfig.max_heading_error_deg` of its heading, internal junction lanes
included (:class:`LaneIndex`, all frames at once); pedestrians keep no lane.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from v2i2v.learn.data.ind import InDFormatError, Recording, Track
from v2i2v.sites.site import Site

CHUNK = 2048  # points per block of the point-to-segment distances (memory: CHUNK x segments)


@dataclass(frozen=True)
class MapConfig:
    """How a recording's coordinates become the site's net coordinates."""

    offset_xy: tuple[float, float] = (0.0, 0.0)  # added to the recording's (x, y) before the mirror [m]
    mirror: bool = False  # mirror x about mirror_axis_x (right-hand recording onto a left-hand site)
    mirror_axis_x: float = 0.0  # x of the vertical mirror line, in net coordinates [m]
    max_lane_distance_m: float = 3.0  # a vehicle's centre farther than this from every lane is off the net [m]
    max_heading_error_deg: float = 60.0  # a lane running farther than this from the heading is not the vehicle's [deg]

    def __post_init__(self) -> None:
        if self.max_lane_distance_m <= 0:
            raise ValueError(f"max_lane_distance_m must be positive, got {self.max_lane_distance_m}")
        if not 0 < self.max_heading_error_deg <= 180:
            raise ValueError(f"max_heading_error_deg must be in (0, 180], got {self.max_heading_error_deg}")


def transform_track(track: Track, config: MapConfig) -> Track:
    """``track`` in net coordinates: shifted by the offset, then mirrored if asked."""
    xy = track.xy + np.asarray(config.offset_xy, dtype=float)
    if not config.mirror:
        return dataclasses.replace(track, xy=xy)
    xy = np.stack([2.0 * config.mirror_axis_x - xy[:, 0], xy[:, 1]], axis=1)
    return dataclasses.replace(
        track, xy=xy, heading=np.pi - track.heading, velocity=track.velocity * np.array([-1.0, 1.0]),
        lat_velocity=-track.lat_velocity)


class LaneIndex:
    """Every vehicle lane segment of a net (internal lanes included), for nearest-lane queries."""

    def __init__(self, net) -> None:
        a, b, lane_of, s0, = [], [], [], []
        self.lanes: list[str] = []
        self.scale: list[float] = []  # SUMO length over shape length
        allows = {"passenger": [], "bicycle": []}
        for edge in net.getEdges(withInternal=True):
            if edge.getFunction() in ("crossing", "walkingarea"):
                continue
            for lane in edge.getLanes():
                if not (lane.allows("passenger") or lane.allows("bicycle")):
                    continue
                shape = np.asarray(lane.getShape(), dtype=float)[:, :2]
                if len(shape) < 2:
                    continue
                seg = np.linalg.norm(np.diff(shape, axis=0), axis=1)
                keep = seg > 1e-9
                cum = np.r_[0.0, np.cumsum(seg)][:-1]
                k = len(self.lanes)
                a.append(shape[:-1][keep])
                b.append(shape[1:][keep])
                s0.append(cum[keep])
                lane_of.append(np.full(int(keep.sum()), k))
                self.lanes.append(lane.getID())
                self.scale.append(lane.getLength() / max(seg.sum(), 1e-9))
                for vclass, flags in allows.items():
                    flags.append(lane.allows(vclass))
        self.a = np.concatenate(a)  # (S, 2) segment starts [m]
        self.d = np.concatenate(b) - self.a  # (S, 2) segment vectors [m]
        self.len2 = np.maximum((self.d ** 2).sum(1), 1e-12)
        self.s0 = np.concatenate(s0)  # (S,) shape distance of each segment's start along its lane [m]
        self.lane_of = np.concatenate(lane_of)  # (S,) lane index
        self.heading = np.arctan2(self.d[:, 1], self.d[:, 0])
        self.allows = {c: np.asarray(f, dtype=bool)[self.lane_of] for c, f in allows.items()}  # (S,) per class
        self.scale_arr = np.asarray(self.scale)

    def locate(self, xy: np.ndarray, heading: np.ndarray, vclass: str, max_distance_m: float,
               max_heading_error_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lane index or -1, SUMO lane position [m], distance [m]) of each point (n, 2) with its heading."""
        n = len(xy)
        lane = np.full(n, -1)
        pos = np.zeros(n)
        dist = np.full(n, np.inf)
        ok_class = self.allows.get(vclass, self.allows["passenger"])
        for lo in range(0, n, CHUNK):
            p, h = xy[lo:lo + CHUNK], heading[lo:lo + CHUNK]
            rel = p[:, None, :] - self.a[None]  # (c, S, 2)
            t = np.clip((rel * self.d[None]).sum(-1) / self.len2, 0.0, 1.0)  # (c, S)
            gap = np.linalg.norm(rel - t[..., None] * self.d[None], axis=-1)  # (c, S)
            diff = np.abs((h[:, None] - self.heading[None] + np.pi) % (2 * np.pi) - np.pi)
            gap = np.where((diff <= max_heading_error_rad) & ok_class[None], gap, np.inf)
            k = np.argmin(gap, axis=1)
            rows = np.arange(len(p))
            best = gap[rows, k]
            hit = best <= max_distance_m
            seg = k[hit]
            lane[lo:lo + CHUNK][hit] = self.lane_of[seg]
            pos[lo:lo + CHUNK][hit] = (self.s0[seg] + t[rows[hit], seg] * np.sqrt(self.len2[seg])) * \
                self.scale_arr[self.lane_of[seg]]
            dist[lo:lo + CHUNK] = best
        return lane, pos, dist


def map_recording(recording: Recording, site: Site, config: MapConfig = MapConfig()) -> Recording:
    """``recording`` in the coordinates of ``site``'s net with every vehicle's lane per frame.

    An error if no vehicle frame lies on the net (wrong site, offset or mirror).
    """
    index = LaneIndex(site.net)
    tracks = [transform_track(t, config) for t in recording.tracks]
    on_lanes = [t for t in tracks if t.cls != "pedestrian"]
    out = {t.track_id: dataclasses.replace(t, lane=("",) * len(t), lane_pos=np.zeros(len(t))) for t in tracks}
    hits = total = 0
    for vclass in ("passenger", "bicycle"):
        group = [t for t in on_lanes if (t.cls == "bicycle") == (vclass == "bicycle")]
        if not group:
            continue
        xy = np.concatenate([t.xy for t in group])
        heading = np.concatenate([t.heading for t in group])
        lane, pos, _ = index.locate(xy, heading, vclass, config.max_lane_distance_m,
                                    np.radians(config.max_heading_error_deg))
        hits += int((lane >= 0).sum())
        total += len(lane)
        at = 0
        for t in group:
            k = lane[at:at + len(t)]
            names = tuple(index.lanes[i] if i >= 0 else "" for i in k)
            out[t.track_id] = dataclasses.replace(t, lane=names, lane_pos=pos[at:at + len(t)])
            at += len(t)
    if total and not hits:
        raise InDFormatError(f"{recording.source or 'recording'}: no vehicle lies on a lane of site {site.name!r} "
                             f"(within {config.max_lane_distance_m:g} m): the net must cover the recorded area "
                             "(check the site, the offset and the mirror)")
    return recording.replace_tracks(tuple(out[t.track_id] for t in tracks))


def edges_of(lanes: tuple[str, ...]) -> list[str]:
    """The normal (non-internal) edges a sequence of lanes passes, in order, each once per visit."""
    edges: list[str] = []
    for lane in lanes:
        if not lane or lane.startswith(":"):
            continue
        edge = lane.rpartition("_")[0]
        if not edges or edges[-1] != edge:
            edges.append(edge)
    return edges
