"""Post-encroachment time at conflict areas (DESIGN.md, "Metrics").

PET, per conflict area: the time between the first road user's footprint
leaving it and the second one's entering it, for pairs within ``window_s``.
Entry and exit are detected in the step snapshots (the first snapshot inside,
the first one outside again) and placed inside that step by extrapolating the
footprint's motion back to its contact with the area's convex hull (exact for
straight motion through a convex area; never off by more than one step). Two
users that enter an area from the same lane are a lead/follow pair on one
path, not a crossing, and give no PET (the exclusion SUMO's SSM device makes
too).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import shapely

from v2i2v.metrics.geometry import contact_intervals, polygon_axes
from v2i2v.world import RoadUsers


class PetTracker:
    """Entries into and exits from conflict areas, step by step; :meth:`update` returns the PETs."""

    def __init__(self, conflict_areas: Sequence[shapely.Polygon], window_s: float, step_length_s: float) -> None:
        self.window_s = float(window_s)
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
        # per area: users inside now (id -> lane they entered from) and recent exits (id, time, lane)
        self._inside: list[dict[str, str]] = [{} for _ in self._areas]
        self._exits: list[list[tuple[str, float, str]]] = [[] for _ in self._areas]
        self._bounds = shapely.bounds(self._areas).reshape(-1, 4)  # (areas, 4) for a bounding-box prefilter
        # the last step's ids and who was inside each area then, to find the areas that changed
        self._last_ids: tuple[str, ...] = ()
        self._last_inside = np.zeros((len(self._areas), 0), dtype=bool)
        self._last_fp: np.ndarray | None = None  # the last step's footprints, rows as _last_ids

    def __len__(self) -> int:
        return len(self._areas)

    def update(self, users: RoadUsers, fp: np.ndarray, index: dict[str, int], t: float) -> list[tuple[str, str, float]]:
        """Account one snapshot; returns (second user, first user, PET [s]) of every entry that makes one."""
        window, dt = self.window_s, self.step_length_s
        # each of the last step's users: its row now (-1 gone)
        cols = np.array([index.get(uid, -1) for uid in self._last_ids]) if len(self._last_ids) else None
        inside_now = self._inside_areas(fp, cols)  # (areas, n)
        # Only the areas whose occupants changed since the last step have entries or exits to place.
        before = np.zeros_like(inside_now)
        vanished = np.zeros(len(self._areas), dtype=bool)
        if cols is not None:
            kept = cols >= 0
            before[:, cols[kept]] = self._last_inside[:, kept]
            vanished = np.logical_or.reduce(self._last_inside[:, ~kept], axis=1)
        changed = (np.logical_or.reduce(inside_now != before, axis=1) | vanished).nonzero()[0]
        self._last_ids, self._last_inside, self._last_fp = users.ids, inside_now, fp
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
            return []
        # every contact of the step placed at once: (row, area) for each exit, then each entry, area by area
        rows = np.array([j for _, _, moved, entered in todo for _, j in moved + entered])
        areas = np.array([a for a, _, moved, entered in todo for _ in range(len(moved) + len(entered))])
        vel = users.velocity[rows]
        t_in, t_out = contact_intervals(fp[rows], vel, self._hull_xy[areas], self._hull_axes[areas])
        t_in, t_out = t_in.tolist(), t_out.tolist()
        k = 0
        pets = []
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
                    pets.append((uid, other, max(t_enter - t_exit, 0.0)))
        return pets

    def _inside_areas(self, fp: np.ndarray, cols: np.ndarray | None = None) -> np.ndarray:
        """(areas, n) bool, footprint j intersects conflict area a (touching counts), as shapely decides.

        Bounding boxes rule out most pairs; shapely's exact predicate decides the rest. ``cols``: the
        row now of each of the last call's footprints (-1 gone); one that has not moved (a standing
        car) has the answers it had (the same footprint, the same predicate), not asked again.
        """
        # (n, 2) footprint bounds: the corners' min and max, pairwise (a reduction over the short
        # middle axis costs several times more)
        lo = np.minimum(np.minimum(fp[:, 0], fp[:, 1]), np.minimum(fp[:, 2], fp[:, 3]))
        hi = np.maximum(np.maximum(fp[:, 0], fp[:, 1]), np.maximum(fp[:, 2], fp[:, 3]))
        b = self._bounds  # (areas, 4): xmin, ymin, xmax, ymax
        near = ((lo[None, :, 0] <= b[:, None, 2]) & (hi[None, :, 0] >= b[:, None, 0])
                & (lo[None, :, 1] <= b[:, None, 3]) & (hi[None, :, 1] >= b[:, None, 1]))  # (areas, n)
        inside = np.zeros_like(near)
        last = self._last_fp
        if cols is not None and last is not None and len(last) == len(cols):
            was = (cols >= 0).nonzero()[0]  # rows of the last call
            now = cols[was]
            same = (fp[now] == last[was]).reshape(len(was), 8).all(axis=1)  # (the 4 corners, x and y)
            if same.any():
                inside[:, now[same]] = self._last_inside[:, was[same]]
                near[:, now[same]] = False  # decided
        a, j = near.nonzero()
        if len(a):
            inside[a, j] = shapely.intersects(self._areas[a], shapely.polygons(fp[j]))
        return inside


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
