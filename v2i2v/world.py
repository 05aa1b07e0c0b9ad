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

import numpy as np


SIGNAL_RIGHT = 1  # SUMO's VEH_SIGNAL_BLINKER_RIGHT bit
SIGNAL_LEFT = 2  # SUMO's VEH_SIGNAL_BLINKER_LEFT bit


class Kind(IntEnum):
    """Class of a road user, as a perception system labels it."""

    CAR = 0
    BUS = 1
    PEDESTRIAN = 2
    BICYCLE = 3


def sumo_angle_to_heading(angle_deg: np.ndarray | float) -> np.ndarray:
    """SUMO compass angle [deg, 0 = north, clockwise] -> heading [rad, 0 = east, CCW]."""
    return np.radians(90.0 - np.asarray(angle_deg, dtype=float))


def front_to_centre(front_xy: np.ndarray, heading: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Footprint centre from SUMO's front-bumper position."""
    direction = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    return np.asarray(front_xy, dtype=float) - direction * (np.asarray(length)[..., None] / 2.0)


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
        return self.speed[:, None] * np.stack([np.cos(self.heading), np.sin(self.heading)], axis=1)

    @property
    def is_vru(self) -> np.ndarray:
        """(n,) bool, pedestrian or cyclist."""
        return (self.kind == Kind.PEDESTRIAN) | (self.kind == Kind.BICYCLE)

    def index(self) -> dict[str, int]:
        """Row of each id."""
        return {vid: i for i, vid in enumerate(self.ids)}

    def subset(self, rows: np.ndarray | list[int]) -> "RoadUsers":
        """The users at ``rows`` (an index array or boolean mask)."""
        rows = np.asarray(rows)
        if rows.dtype == bool:
            rows = np.flatnonzero(rows)
        pick = lambda seq: tuple(seq[i] for i in rows)  # noqa: E731
        return RoadUsers(
            time_s=self.time_s,
            ids=pick(self.ids),
            kind=self.kind[rows],
            is_cav=self.is_cav[rows],
            xy=self.xy[rows],
            heading=self.heading[rows],
            speed=self.speed[rows],
            accel=self.accel[rows],
            length=self.length[rows],
            width=self.width[rows],
            lane=pick(self.lane) if self.lane else (),
            lane_pos=self.lane_pos[rows] if len(self.lane_pos) else self.lane_pos,
            signals=self.signals[rows] if len(self.signals) else self.signals,
        )

    @staticmethod
    def empty(time_s: float = 0.0) -> "RoadUsers":
        z = np.zeros(0)
        return RoadUsers(time_s, (), z.astype(int), z.astype(bool), np.zeros((0, 2)), z, z, z, z, z, (), z)


def footprints(xy: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray) -> np.ndarray:
    """(n, 4, 2) corners of oriented rectangles, counter-clockwise from rear-right."""
    c, s = np.cos(heading), np.sin(heading)
    fwd = np.stack([c, s], axis=-1) * (np.asarray(length)[:, None] / 2)
    left = np.stack([-s, c], axis=-1) * (np.asarray(width)[:, None] / 2)
    xy = np.asarray(xy, dtype=float)
    return np.stack([xy - fwd - left, xy + fwd - left, xy + fwd + left, xy - fwd + left], axis=1)
