"""SUMO's drivers settle a junction lock among themselves, as drivers do.

SUMO's junction model can lock human-driven vehicles inside a junction: each has
entered, and each stands for a foe that stands too (on cross75 a right-turner
inside the junction stands for a pedestrian who waits at the crosswalk ahead for
it to pass, while a main-road car stands behind the right-turner's body and a
minor-road car stands for the main-road car). Nobody moves
again, and with teleporting off (the testbed turns it off so that no CAV is ever
teleported out of trouble) the run stalls until its gridlock check ends it.
Drivers in such a knot look at each other, and one whose way is clear goes.

:class:`JunctionUnlock` does that for SUMO's drivers (HDVs and cyclists; never a
CAV, whose controller is what is under test). A driver is released once it has
stood ``wait_s`` on a junction-internal lane while

- its way through the rest of the junction, and its own length beyond, is clear
  of every other road user's footprint (so it can move, and ignoring a foe
  cannot make it drive into one), and
- it yields to at least one standing road user (SUMO's junction foes at a
  standstill, or a pedestrian standing at one of the junction's crossings, who
  waits for the driver as the driver waits for them): the foes it stands for
  are standing too, which moving traffic never is.

The released driver ignores those standing foes (SUMO's
``junctionModel.ignoreIDs``, joined to the foes its blindness hides) until it
has left the junction; a foe that starts moving is seen again at the next step.
One driver per junction is released at a time, the one that stood longest
(then the smallest id); one that still stands ``wait_s`` after its release
(something else holds it) is withdrawn, and not released again until it has
moved, so that another can go. Each release is logged; a run's summary counts them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString
from shapely.ops import substring

from v2i2v.sites.conflicts import ConflictMap
from v2i2v.world import Kind, RoadUsers, footprints

_STANDSTILL_MPS = 0.1  # slower than this a vehicle stands [m/s]
_CLEARANCE_M = 0.3  # room kept a side between the released driver's corridor and another footprint [m]
_BEYOND_M = 1.0  # the corridor runs this far past the released driver's own length beyond the junction [m]
_SUMO_DRIVEN = (int(Kind.CAR), int(Kind.BUS), int(Kind.BICYCLE))


def _sumo_driven(kind: np.ndarray) -> np.ndarray:
    """(n,) bool, ``kind`` is one of :data:`_SUMO_DRIVEN`: ``np.isin``, in a fraction of its time."""
    car, bus, bicycle = _SUMO_DRIVEN
    return (kind == car) | (kind == bus) | (kind == bicycle)


@dataclass(frozen=True)
class Release:
    """One released driver of a junction lock."""

    time_s: float  # [s]
    vehicle_id: str
    junction: str
    ignored: tuple[str, ...]  # the standing foes it went past, sorted
    stood_s: float  # how long it had stood in the junction [s]


class JunctionUnlock:
    """Releases locked SUMO drivers inside junctions (see the module doc); one per run."""

    def __init__(self, conflicts: ConflictMap, wait_s: float, foe_range_m: float = 50.0) -> None:
        if not wait_s > 0.0:
            raise ValueError(f"junction unlock wait must be > 0 s, got {wait_s}")
        self.map = conflicts
        self.wait_s = wait_s
        self.foe_range_m = foe_range_m
        self.releases: list[Release] = []
        self._standing_since: dict[str, float] = {}  # SUMO driver in a junction -> when it came to stand [s]
        self._released: dict[str, tuple[str, frozenset[str]]] = {}  # junction -> (driver, foes it ignores)
        self._released_at: dict[str, float] = {}  # driver -> when it was last released [s]
        self._tried: set[str] = set()  # drivers released that stood on regardless, while they stand

    def ignored(self) -> dict[str, frozenset[str]]:
        """The foes each released driver ignores now."""
        return {vid: foes for vid, foes in self._released.values()}

    def update(self, users: RoadUsers, sim: Any) -> bool:
        """One step: forget drivers that left, release new ones. ``sim`` is the
        :class:`~v2i2v.sim.simulation.Simulation` (junction foes). True if :meth:`ignored` changed."""
        now = float(users.time_s)
        lanes = users.lane if users.lane else ("",) * len(users)
        # every step: the SUMO drivers at a standstill, in one vector test, then their lanes
        still = (users.speed < _STANDSTILL_MPS) & ~users.is_cav & _sumo_driven(users.kind)
        standing = {}
        for i in np.flatnonzero(still).tolist():
            if self.map.movement_of(lanes[i]) is not None:
                vid = users.ids[i]
                standing[vid] = self._standing_since.get(vid, now)
        self._standing_since = standing
        self._tried &= set(standing)  # a driver that moved may be released again
        if not standing and not self._released:
            return False  # nobody stands in a junction and nobody is released: the usual step
        rows = users.index()
        changed = False
        for junction, (vid, foes) in list(self._released.items()):
            i = rows.get(vid)
            if i is None or self.map.movement_of(lanes[i]) is None:
                del self._released[junction]  # through the junction (or gone)
                changed = True
                continue
            if vid in standing and now - self._released_at[vid] >= self.wait_s - 1e-9:
                del self._released[junction]  # released, it still cannot move: let another try
                self._tried.add(vid)
                changed = True
                continue
            still = frozenset(f for f in foes if f in rows and float(users.speed[rows[f]]) < _STANDSTILL_MPS)
            if still != foes:
                self._released[junction] = (vid, still)  # a foe that moves is a foe again
                changed = True
        for vid in sorted(standing, key=lambda v: (standing[v], v)):
            if now - standing[vid] < self.wait_s - 1e-9:
                break
            i = rows[vid]
            mv = self.map.movement_of(lanes[i])[0]
            if mv.junction in self._released or vid in self._tried:
                continue
            foes = frozenset(f for f in sim.junction_foes(vid, self.foe_range_m)
                             if f in rows and float(users.speed[rows[f]]) < _STANDSTILL_MPS)
            foes |= self._waiting_walkers(users, lanes, mv.junction)
            if not foes or not self._way_clear(users, i):
                continue
            self._released[mv.junction] = (vid, foes)
            self._released_at[vid] = now
            self.releases.append(Release(now, vid, mv.junction, tuple(sorted(foes)), now - standing[vid]))
            changed = True
        return changed

    @staticmethod
    def _waiting_walkers(users: RoadUsers, lanes: tuple[str, ...], junction: str) -> frozenset[str]:
        """Pedestrians standing on the junction's walking areas and crossings (one waiting for a gap
        while a driver waits for them to cross is the other common knot)."""
        prefixes = (f":{junction}_w", f":{junction}_c")
        ped = int(Kind.PEDESTRIAN)
        return frozenset(users.ids[j] for j in np.flatnonzero(users.kind == ped).tolist()
                         if lanes[j].startswith(prefixes) and float(users.speed[j]) < _STANDSTILL_MPS)

    def _way_clear(self, users: RoadUsers, i: int) -> bool:
        """Whether the rest of row ``i``'s way through the junction, and its length beyond, is clear of
        every other road user's footprint (``_CLEARANCE_M`` a side)."""
        lane = users.lane[i]
        mv, _, offset = self.map.movement_of(lane)
        line = mv.line
        s = min(offset + float(users.lane_pos[i]) * self.map.lane_scale(lane), line.length)
        length, width = float(users.length[i]), float(users.width[i])
        parts = [substring(line, s, line.length)] if s < line.length else []
        exit_line = self.map.lane_line(mv.to_lane)
        if exit_line is not None:
            parts.append(substring(exit_line, 0.0, min(exit_line.length, length + _BEYOND_M)))
        points = [p for part in parts for p in part.coords]
        if len(points) < 2:
            return True
        corridor = LineString(points).buffer(width / 2.0 + _CLEARANCE_M, cap_style="flat")
        others = np.flatnonzero(np.arange(len(users)) != i)
        if not len(others):
            return True
        near = others[np.hypot(*(users.xy[others] - users.xy[i]).T) <= line.length + length + 20.0]
        if not len(near):
            return True
        corners = footprints(users.xy[near], users.heading[near], users.length[near], users.width[near])
        return not shapely.intersects(corridor, shapely.polygons(corners)).any()
