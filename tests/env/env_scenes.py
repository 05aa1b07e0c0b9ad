"""Hand-built RSU views on the tokushima T-junction for the environment tests.

Tokushima (left-hand traffic): the main road runs along y = 0; the eastbound lane
``w_in_1`` is the line y = 1.5 from x = -200 to x = -6.25 (193.75 m), then the
junction (``:T_4_0``, 12.5 m), then ``e_out_1``. Lane 0 of every edge is its
sidewalk. The first conflict area of route ``w_e`` (the crosswalk over the west
arm) starts at the stop line, x = -6.25. The RSU mast stands at (0, 6.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from v2i2v.world import Kind, RoadUsers

STOP_LINE_X = -6.25  # end of w_in_1 and start of the first conflict area of w_e [m]
W_IN_START_X = -200.0  # start of w_in_1 [m]
LANE_Y = 1.5  # centre line of w_in_1 [m]


@dataclass(frozen=True)
class U:
    """One road user of a hand-built view."""

    id: str
    x: float
    y: float
    heading: float = 0.0  # [rad]
    speed: float = 0.0  # [m/s]
    kind: Kind = Kind.CAR
    cav: bool = False
    length: float = 4.5
    width: float = 1.8
    lane: str = ""
    lane_pos: float = 0.0  # front bumper along the lane [m]


def on_w_in(vid: str, front_s: float, speed: float, cav: bool = True, length: float = 4.5) -> U:
    """A car on w_in_1 whose front bumper is ``front_s`` metres along the lane, heading east."""
    return U(vid, W_IN_START_X + front_s - length / 2.0, LANE_Y, 0.0, speed, Kind.CAR, cav, length, 1.8,
             "w_in_1", front_s)


def pedestrian(pid: str, x: float, y: float, speed: float = 0.0, heading: float = 0.0) -> U:
    return U(pid, x, y, heading, speed, Kind.PEDESTRIAN, False, 0.5, 0.5, "w_in_0", 0.0)


def view_of(users: list[U], time_s: float = 10.0, with_lanes: bool = True) -> RoadUsers:
    n = len(users)
    return RoadUsers(
        time_s=time_s,
        ids=tuple(u.id for u in users),
        kind=np.array([int(u.kind) for u in users], dtype=int),
        is_cav=np.array([u.cav for u in users], dtype=bool),
        xy=np.array([(u.x, u.y) for u in users], dtype=float).reshape(n, 2),
        heading=np.array([u.heading for u in users], dtype=float),
        speed=np.array([u.speed for u in users], dtype=float),
        accel=np.zeros(n),
        length=np.array([u.length for u in users], dtype=float),
        width=np.array([u.width for u in users], dtype=float),
        lane=tuple(u.lane for u in users) if with_lanes else (),
        lane_pos=np.array([u.lane_pos for u in users], dtype=float) if with_lanes else np.zeros(0),
    )
