"""Hand-made road-user snapshots for the perception tests."""

from __future__ import annotations

import numpy as np
import pytest

from v2i2v.world import Kind, RoadUsers

SIZES = {Kind.CAR: (4.5, 1.8), Kind.BUS: (12.0, 2.5), Kind.PEDESTRIAN: (0.5, 0.5), Kind.BICYCLE: (1.6, 0.65)}


def users_from(rows: list[tuple], time_s: float = 0.0) -> RoadUsers:
    """Rows of (id, kind, x, y, heading[, length, width][, is_cav]) -> RoadUsers; speed 5 m/s."""
    ids, kind, xy, heading, length, width, cav = [], [], [], [], [], [], []
    for row in rows:
        vid, k, x, y, h, *rest = row
        size = SIZES[k]
        if len(rest) >= 2:
            size, rest = (rest[0], rest[1]), rest[2:]
        ids.append(vid)
        kind.append(int(k))
        xy.append((x, y))
        heading.append(h)
        length.append(size[0])
        width.append(size[1])
        cav.append(bool(rest[0]) if rest else False)
    n = len(ids)
    return RoadUsers(
        time_s=time_s,
        ids=tuple(ids),
        kind=np.array(kind, dtype=int),
        is_cav=np.array(cav, dtype=bool),
        xy=np.array(xy, dtype=float).reshape(n, 2),
        heading=np.array(heading, dtype=float),
        speed=np.full(n, 5.0),
        accel=np.zeros(n),
        length=np.array(length, dtype=float),
        width=np.array(width, dtype=float),
        lane=tuple(f"lane_{v}" for v in ids),
        lane_pos=np.arange(n, dtype=float),
    )


@pytest.fixture
def make_users():
    return users_from
