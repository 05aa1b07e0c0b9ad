"""Trajectory recordings in the inD format: the reader (with its errors) and the writer.

An inD recording ``XX`` is three CSV files in one folder (the drone dataset's layout):

- ``XX_recordingMeta.csv``: one row, ``recordingId, locationId, frameRate [Hz], speedLimit [m/s]``
  and more (:data:`RECORDING_META_COLUMNS`; the others are read when present);
- ``XX_tracksMeta.csv``: one row per track, :data:`TRACKS_META_COLUMNS`, its ``class`` one of
  :data:`CLASSES` (width and length are 0 for pedestrians and cyclists in inD: the reader then
  uses :data:`VRU_SIZE`);
- ``XX_tracks.csv``: one row per track and frame, :data:`TRACKS_COLUMNS`; a track's frames run
  from its ``initialFrame`` to its ``finalFrame`` without a gap.

Coordinates are metres in the recording's frame, ``heading`` degrees counter-clockwise from +x
(inD's convention, the net's too). Anything the format does not allow is an
:class:`InDFormatError` that names the file, the row (its line in the file: the header is
line 1) and the track. :func:`read_recording` gives a :class:`Recording`; mapping it onto a
site's net (coordinates, mirror, lanes) is :mod:`v2i2v.learn.data.mapping`.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from v2i2v.world import Kind

CLASSES: dict[str, Kind] = {
    "car": Kind.CAR, "van": Kind.CAR, "motorcycle": Kind.CAR, "truck_bus": Kind.BUS,
    "bicycle": Kind.BICYCLE, "pedestrian": Kind.PEDESTRIAN,
}
"""inD's track classes and the road-user class each becomes (a motorcycle drives on the lanes as a car)."""
VEHICLE_CLASSES = ("car", "van", "truck_bus", "motorcycle")
"""Motor vehicles: the tracks that can be replayed as a CAV."""
VRU_SIZE = {"pedestrian": (0.5, 0.5), "bicycle": (1.6, 0.65)}
"""(length, width) [m] of a pedestrian or cyclist whose track gives none (inD gives 0): SUMO's defaults."""

RECORDING_META_COLUMNS = ("recordingId", "locationId", "frameRate", "speedLimit")
"""Columns of ``XX_recordingMeta.csv`` the reader needs."""
RECORDING_META_OPTIONAL = ("weekday", "startTime", "duration", "numTracks", "numVehicles", "numVRUs",
                           "latLocation", "lonLocation", "xUtmOrigin", "yUtmOrigin", "orthoPxToMeter")
"""Further inD columns of ``XX_recordingMeta.csv`` (kept in :attr:`Recording.meta` when present)."""
TRACKS_META_COLUMNS = ("trackId", "initialFrame", "finalFrame", "numFrames", "width", "length", "class")
TRACKS_COLUMNS = ("recordingId", "trackId", "frame", "trackLifetime", "xCenter", "yCenter", "heading", "width",
                  "length", "xVelocity", "yVelocity", "xAcceleration", "yAcceleration", "lonVelocity",
                  "latVelocity", "lonAcceleration", "latAcceleration")


class InDFormatError(ValueError):
    """A recording that does not follow the inD format; the message names the file, row and track."""


@dataclass(frozen=True)
class Track:
    """One road user's trajectory, a row per frame (frames contiguous)."""

    track_id: int  # inD trackId
    cls: str  # inD class (see CLASSES)
    frames: np.ndarray  # (n,) int, consecutive frame numbers
    xy: np.ndarray  # (n, 2) centre [m]
    heading: np.ndarray  # (n,) heading [rad], 0 = +x, counter-clockwise
    velocity: np.ndarray  # (n, 2) velocity [m/s]
    speed: np.ndarray  # (n,) longitudinal velocity (inD lonVelocity) [m/s]
    accel: np.ndarray  # (n,) longitudinal acceleration (inD lonAcceleration) [m/s^2]
    lat_velocity: np.ndarray  # (n,) lateral velocity, left positive (inD latVelocity) [m/s]
    length: float  # footprint length [m]
    width: float  # footprint width [m]
    lane: tuple[str, ...] = ()  # (n,) net lane per frame once mapped ("" off the net or not a vehicle)
    lane_pos: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n,) SUMO lane position [m], once mapped

    @property
    def kind(self) -> Kind:
        return CLASSES[self.cls]

    @property
    def is_motor_vehicle(self) -> bool:
        return self.cls in VEHICLE_CLASSES

    @property
    def first_frame(self) -> int:
        return int(self.frames[0])

    @property
    def last_frame(self) -> int:
        return int(self.frames[-1])

    def __len__(self) -> int:
        return len(self.frames)


@dataclass(frozen=True)
class Recording:
    """One inD recording: its meta data and tracks (by ascending trackId)."""

    recording_id: int  # inD recordingId
    location_id: int  # inD locationId
    frame_rate_hz: float  # frames per second [Hz]
    speed_limit_mps: float  # inD speedLimit [m/s]
    tracks: tuple[Track, ...]
    source: str = ""  # folder and prefix it was read from ("" if built in memory)
    meta: dict[str, Any] = field(default_factory=dict)  # every recordingMeta column as read

    @property
    def n_frames(self) -> int:
        """One past the last frame of any track."""
        return max((t.last_frame for t in self.tracks), default=-1) + 1

    def replace_tracks(self, tracks: tuple[Track, ...]) -> "Recording":
        return dataclasses.replace(self, tracks=tracks)


def recording_prefixes(folder: Path) -> list[str]:
    """The recording prefixes (``"00"``, ``"01"``, ...) with a tracks file in ``folder``, sorted."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder")
    return sorted(m.group(1) for p in folder.iterdir() if (m := re.fullmatch(r"(.+)_tracks\.csv", p.name)))


def recording_files(folder: Path, prefix: str) -> dict[str, Path]:
    """The three files of recording ``prefix`` in ``folder`` (they need not exist)."""
    folder = Path(folder)
    return {part: folder / f"{prefix}_{part}.csv" for part in ("recordingMeta", "tracksMeta", "tracks")}


def _read_csv(path: Path, required: tuple[str, ...]) -> pd.DataFrame:
    if not path.is_file():
        raise InDFormatError(f"{path}: file not found (an inD recording needs XX_recordingMeta.csv, "
                             "XX_tracksMeta.csv and XX_tracks.csv)")
    try:
        df = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InDFormatError(f"{path}: not a CSV file ({' '.join(str(exc).split())})") from None
    df.columns = [c.strip() for c in df.columns]
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise InDFormatError(f"{path}: missing column(s) {', '.join(missing)}")
    return df


def _numbers(df: pd.DataFrame, column: str, path: Path, integer: bool = False,
             track: np.ndarray | None = None) -> np.ndarray:
    """Column ``column`` as floats (or ints); an error naming the first row that is not a number."""
    values = pd.to_numeric(df[column].str.strip(), errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if integer:
        bad |= np.isfinite(values) & (values != np.round(values))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        who = f", track {int(track[i])}" if track is not None and np.isfinite(track[i]) else ""
        kind = "an integer" if integer else "a finite number"
        raise InDFormatError(f"{path}: row {i + 2}{who}: {column} must be {kind}, got {df[column].iloc[i]!r}")
    return values.astype(np.int64) if integer else values


def read_recording(folder: Path, prefix: str | None = None) -> Recording:
    """Read recording ``prefix`` of ``folder`` (default: the only one there), checking the format."""
    folder = Path(folder)
    if prefix is None:
        prefixes = recording_prefixes(folder)
        if not prefixes:
            raise InDFormatError(f"{folder}: no inD recording (no XX_tracks.csv)")
        if len(prefixes) > 1:
            raise InDFormatError(f"{folder}: several recordings ({', '.join(prefixes)}): name one")
        prefix = prefixes[0]
    files = recording_files(folder, prefix)

    path = files["recordingMeta"]
    rec = _read_csv(path, RECORDING_META_COLUMNS)
    if len(rec) != 1:
        raise InDFormatError(f"{path}: expected one row, found {len(rec)}")
    meta = {c: rec[c].iloc[0] for c in rec.columns}
    recording_id = int(_numbers(rec, "recordingId", path, integer=True)[0])
    location_id = int(_numbers(rec, "locationId", path, integer=True)[0])
    frame_rate = float(_numbers(rec, "frameRate", path)[0])
    speed_limit = float(_numbers(rec, "speedLimit", path)[0])
    if frame_rate <= 0:
        raise InDFormatError(f"{path}: row 2: frameRate must be positive, got {frame_rate:g}")

    path = files["tracksMeta"]
    tm = _read_csv(path, TRACKS_META_COLUMNS)
    tm_id = _numbers(tm, "trackId", path, integer=True)
    first = _numbers(tm, "initialFrame", path, integer=True, track=tm_id)
    last = _numbers(tm, "finalFrame", path, integer=True, track=tm_id)
    count = _numbers(tm, "numFrames", path, integer=True, track=tm_id)
    widths = _numbers(tm, "width", path, track=tm_id)
    lengths = _numbers(tm, "length", path, track=tm_id)
    classes = tm["class"].str.strip().tolist()
    meta_row: dict[int, int] = {}
    for i, (tid, cls) in enumerate(zip(tm_id.tolist(), classes)):
        if cls not in CLASSES:
            raise InDFormatError(f"{path}: row {i + 2}, track {tid}: unknown class {cls!r} "
                                 f"(inD classes: {', '.join(CLASSES)})")
        if tid in meta_row:
            raise InDFormatError(f"{path}: row {i + 2}, track {tid}: trackId already on row {meta_row[tid] + 2}")
        if last[i] < first[i] or count[i] != last[i] - first[i] + 1:
            raise InDFormatError(f"{path}: row {i + 2}, track {tid}: numFrames {count[i]} does not match "
                                 f"initialFrame {first[i]} to finalFrame {last[i]}")
        meta_row[tid] = i

    path = files["tracks"]
    tr = _read_csv(path, TRACKS_COLUMNS)
    tid = _numbers(tr, "trackId", path, integer=True)
    frame = _numbers(tr, "frame", path, integer=True, track=tid)
    cols = {c: _numbers(tr, c, path, track=tid) for c in TRACKS_COLUMNS if c not in ("trackId", "frame")}
    order = np.argsort(tid, kind="stable")  # a track's rows in file order
    same = np.r_[False, tid[order][1:] == tid[order][:-1]]
    step = np.r_[1, np.diff(frame[order])]
    for bad, what in ((same & (step <= 0), "out of order"), (same & (step > 1), "gap")):
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            row, prev = int(order[k]), int(order[k - 1])
            if what == "gap":
                raise InDFormatError(f"{path}: row {row + 2}, track {tid[row]}: frame {frame[row]} follows frame "
                                     f"{frame[prev]} (row {prev + 2}): a gap of {frame[row] - frame[prev] - 1} frame(s)")
            raise InDFormatError(f"{path}: row {row + 2}, track {tid[row]}: frame {frame[row]} after frame "
                                 f"{frame[prev]} (row {prev + 2}): frames out of order")
    starts = np.flatnonzero(~same)
    ends = np.r_[starts[1:], len(order)]
    tracks = []
    for s, e in zip(starts, ends):
        rows = order[s:e]
        track_id = int(tid[rows[0]])
        if track_id not in meta_row:
            raise InDFormatError(f"{path}: row {rows[0] + 2}, track {track_id}: not in {files['tracksMeta'].name}")
        m = meta_row.pop(track_id)
        if frame[rows[0]] != first[m] or frame[rows[-1]] != last[m]:
            raise InDFormatError(f"{path}: row {rows[0] + 2}, track {track_id}: frames {frame[rows[0]]}..{frame[rows[-1]]}"
                                 f" but {files['tracksMeta'].name} row {m + 2} says {first[m]}..{last[m]}")
        cls = classes[m]
        length, width = float(lengths[m]), float(widths[m])
        if (length <= 0 or width <= 0) and cls in VRU_SIZE:
            length, width = VRU_SIZE[cls]
        tracks.append(Track(
            track_id=track_id, cls=cls, frames=frame[rows], xy=np.stack([cols["xCenter"][rows], cols["yCenter"][rows]], 1),
            heading=np.radians(cols["heading"][rows]),
            velocity=np.stack([cols["xVelocity"][rows], cols["yVelocity"][rows]], 1),
            speed=cols["lonVelocity"][rows], accel=cols["lonAcceleration"][rows], lat_velocity=cols["latVelocity"][rows],
            length=length, width=width))
    if meta_row:
        track_id, m = next(iter(meta_row.items()))
        raise InDFormatError(f"{files['tracksMeta']}: row {m + 2}, track {track_id}: no rows in {path.name}")
    tracks.sort(key=lambda t: t.track_id)
    return Recording(recording_id, location_id, frame_rate, speed_limit, tuple(tracks),
                     source=str(folder / prefix), meta=meta)


# -- writing ------------------------------------------------------------------------------------

FLOAT_FORMAT = "%.5f"
"""Decimals written (10 um, 1e-5 deg): enough for replay, and a fixed text for the same data."""


def write_recording(recording: Recording, folder: Path, prefix: str) -> dict[str, Path]:
    """Write ``recording`` as the three inD files ``prefix_*.csv`` in ``folder``; returns their paths.

    The acceleration columns inD derives are filled from the tracks: xAcceleration/yAcceleration
    from the longitudinal acceleration along the heading plus the lateral (centripetal) one,
    speed times the heading's rate of change.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = recording_files(folder, prefix)
    rid = recording.recording_id
    fr = recording.frame_rate_hz
    vehicles = sum(t.is_motor_vehicle for t in recording.tracks)
    meta = {"recordingId": rid, "locationId": recording.location_id, "frameRate": fr,
            "speedLimit": recording.speed_limit_mps, "weekday": "", "startTime": 0,
            "duration": recording.n_frames / fr, "numTracks": len(recording.tracks), "numVehicles": vehicles,
            "numVRUs": len(recording.tracks) - vehicles, "latLocation": 0.0, "lonLocation": 0.0,
            "xUtmOrigin": 0.0, "yUtmOrigin": 0.0, "orthoPxToMeter": 1.0}
    meta.update({k: v for k, v in recording.meta.items() if k not in meta})
    pd.DataFrame([meta]).to_csv(files["recordingMeta"], index=False, float_format=FLOAT_FORMAT)
    pd.DataFrame([{
        "recordingId": rid, "trackId": t.track_id, "initialFrame": t.first_frame, "finalFrame": t.last_frame,
        "numFrames": len(t), "width": t.width, "length": t.length, "class": t.cls,
    } for t in recording.tracks], columns=["recordingId", *TRACKS_META_COLUMNS]).to_csv(
        files["tracksMeta"], index=False, float_format=FLOAT_FORMAT)
    parts = []
    for t in recording.tracks:
        h = np.unwrap(t.heading)
        yaw_rate = np.gradient(h, t.frames / fr) if len(t) > 1 else np.zeros(len(t))
        lat_acc = t.speed * yaw_rate
        c, s = np.cos(t.heading), np.sin(t.heading)
        parts.append(pd.DataFrame({
            "recordingId": rid, "trackId": t.track_id, "frame": t.frames, "trackLifetime": t.frames - t.first_frame,
            "xCenter": t.xy[:, 0], "yCenter": t.xy[:, 1], "heading": np.degrees(t.heading) % 360.0,
            "width": t.width, "length": t.length, "xVelocity": t.velocity[:, 0], "yVelocity": t.velocity[:, 1],
            "xAcceleration": t.accel * c - lat_acc * s, "yAcceleration": t.accel * s + lat_acc * c,
            "lonVelocity": t.speed, "latVelocity": t.lat_velocity, "lonAcceleration": t.accel,
            "latAcceleration": lat_acc,
        }))
    table = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=list(TRACKS_COLUMNS))
    table.to_csv(files["tracks"], index=False, float_format=FLOAT_FORMAT)
    return files
