"""Road users at one instant, as numpy arrays: the currency between SUMO, perception,
controllers and metrics.

Positions are footprint centres in net coordinates [m]; heading follows the
math convention (radians, 0 = +x/east, counter-clockwise). SUMO reports a
vehicle's front-bumper centre and a compass angle (degrees, 0 = north,
clockwise); :func:`sumo_angle_to_heading` and :func:`front_to_centre` convert.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np


SIGNAL_RIGHT = 1  # SUMO's VEH_SIGNAL_BLINKER_RIGHT bit
SIGNAL_LEFT = 2  # SUMO's VEH_SIGNAL_BLINKER_LEFT bit


class Kind(IntEnum):
    """Class of a road user, as a perception system labels it."""

    CAR = 0
    BUS = 1
    PEDESTRIAN = 2
    BICYCLE = 3


_PEDESTRIAN, _BICYCLE = int(Kind.PEDESTRIAN), int(Kind.BICYCLE)  # plain ints: an enum member costs more to compare


def sumo_angle_to_heading(angle_deg: np.ndarray | float) -> np.ndarray:
    """SUMO compass angle [deg, 0 = north, clockwise] -> heading [rad, 0 = east, CCW]."""
    return np.radians(90.0 - np.asarray(angle_deg, dtype=float))


def unit_vectors(heading: np.ndarray) -> np.ndarray:
    """(..., 2) unit vectors (cos, sin) of ``heading`` (``np.stack`` of the two, in fewer numpy calls)."""
    c = np.cos(heading)
    out = np.empty(c.shape + (2,))
    out[..., 0] = c
    out[..., 1] = np.sin(heading)
    return out


def front_to_centre(front_xy: np.ndarray, heading: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Footprint centre from SUMO's front-bumper position."""
    half = np.asarray(length) / 2.0
    front_xy = np.asarray(front_xy, dtype=float)
    shape = np.shape(heading) + (2,)
    out = np.empty(shape if front_xy.shape == shape else np.broadcast_shapes(front_xy.shape, shape))
    out[..., 0] = front_xy[..., 0] - np.cos(heading) * half  # component by component: fewer numpy calls
    out[..., 1] = front_xy[..., 1] - np.sin(heading) * half
    return out


@dataclass(frozen=True)
class RoadUsers:
    """A set of road users at one time; every array has one row per user, in ``ids`` order."""

    time_s: float  # simulation time of the snapshot [s]
    ids: tuple[str, ...]  # SUMO vehicle or person ids
    kind: np.ndarray  # (n,) int, a :class:`Kind`
    is_cav: np.ndarray  # (n,) bool, connected automated vehicle
    xy: np.ndarray  # (n, 2) footprint centre [m]
    heading: np.ndarray  # (n,) heading [rad]
    speed: np.ndarray  # (n,) speed along the heading [m/s]
    accel: np.ndarray  # (n,) longitudinal acceleration [m/s^2]
    length: np.ndarray  # (n,) footprint length [m]
    width: np.ndarray  # (n,) footprint width [m]
    lane: tuple[str, ...] = ()  # lane id (vehicles) or edge id (persons); "" if unknown
    lane_pos: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n,) distance along the lane [m]
    # (n,) int, SUMO's signal bits (:data:`SIGNAL_RIGHT`, :data:`SIGNAL_LEFT`: the turn signals, what
    # a camera sees of a vehicle's lights); 0 for persons, -1 where unknown, empty if unknown for all
    signals: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def velocity(self) -> np.ndarray:
        """(n, 2) velocity vector [m/s]."""
        return self.speed[:, None] * unit_vectors(self.heading)

    @property
    def is_vru(self) -> np.ndarray:
        """(n,) bool, pedestrian or cyclist."""
        return (self.kind == _PEDESTRIAN) | (self.kind == _BICYCLE)

    def index(self) -> dict[str, int]:
        """Row of each id."""
        return {vid: i for i, vid in enumerate(self.ids)}

    def subset(self, rows: np.ndarray | list[int]) -> "RoadUsers":
        """The users at ``rows`` (an index array or boolean mask)."""
        rows = np.asarray(rows)
        if rows.dtype == bool:
            rows = rows.ravel().nonzero()[0]
        at = rows.tolist()  # plain ints: indexing a tuple with numpy integers is several times slower
        return RoadUsers.made(
            time_s=self.time_s,
            ids=tuple([self.ids[i] for i in at]),
            kind=self.kind[rows],
            is_cav=self.is_cav[rows],
            xy=self.xy[rows],
            heading=self.heading[rows],
            speed=self.speed[rows],
            accel=self.accel[rows],
            length=self.length[rows],
            width=self.width[rows],
            lane=tuple([self.lane[i] for i in at]) if self.lane else (),
            lane_pos=self.lane_pos[rows] if len(self.lane_pos) else self.lane_pos,
            signals=self.signals[rows] if len(self.signals) else self.signals,
        )

    def rows_between(self, start: int, stop: int) -> "RoadUsers":
        """The users at rows ``start`` to ``stop`` (excluded): :meth:`subset` of that range, its arrays
        views of these (cheaper than a gather)."""
        return RoadUsers.made(
            time_s=self.time_s, ids=self.ids[start:stop], kind=self.kind[start:stop], is_cav=self.is_cav[start:stop],
            xy=self.xy[start:stop], heading=self.heading[start:stop], speed=self.speed[start:stop],
            accel=self.accel[start:stop], length=self.length[start:stop], width=self.width[start:stop],
            lane=self.lane[start:stop] if self.lane else (),
            lane_pos=self.lane_pos[start:stop] if len(self.lane_pos) else self.lane_pos,
            signals=self.signals[start:stop] if len(self.signals) else self.signals,
        )

    @classmethod
    def made(cls, **fields: Any) -> "RoadUsers":
        """``RoadUsers(**fields)`` with every field given, for the per-step code that makes many: the
        frozen dataclass's ``__init__`` (a guarded ``object.__setattr__`` per field) is skipped; there
        is no ``__post_init__`` to skip."""
        obj = object.__new__(cls)
        obj.__dict__.update(fields)
        return obj

    @staticmethod
    def empty(time_s: float = 0.0) -> "RoadUsers":
        z = np.zeros(0)
        return RoadUsers(time_s, (), z.astype(int), z.astype(bool), np.zeros((0, 2)), z, z, z, z, z, (), z)


def footprints(xy: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray) -> np.ndarray:
    """(n, 4, 2) corners of oriented rectangles, counter-clockwise from rear-right."""
    # centre -/+ half the length along the heading, -/+ half the width to the left, component by
    # component (the same operations, in the same order, as on stacked vectors; fewer numpy calls)
    c, s = np.cos(heading), np.sin(heading)
    half_l, half_w = np.asarray(length) / 2, np.asarray(width) / 2
    fx, fy = c * half_l, s * half_l
    lx, ly = -s * half_w, c * half_w
    xy = np.asarray(xy, dtype=float)
    x, y = xy[..., 0], xy[..., 1]
    rear_x, rear_y, front_x, front_y = x - fx, y - fy, x + fx, y + fy
    shape = x.shape if x.shape == fx.shape == lx.shape else np.broadcast_shapes(x.shape, fx.shape, lx.shape)
    out = np.empty(shape + (4, 2))  # (np.broadcast_shapes costs more than the rest where the shapes agree)
    # each corner written in place (out=): the same sums, without a temporary and its copy
    sub, add = np.subtract, np.add
    sub(rear_x, lx, out=out[:, 0, 0]), sub(rear_y, ly, out=out[:, 0, 1])
    sub(front_x, lx, out=out[:, 1, 0]), sub(front_y, ly, out=out[:, 1, 1])
    add(front_x, lx, out=out[:, 2, 0]), add(front_y, ly, out=out[:, 2, 1])
    add(rear_x, lx, out=out[:, 3, 0]), add(rear_y, ly, out=out[:, 3, 1])
    return out
