"""Fusion in the RSU's local twin: its own detections merged with the CAVs' reports.

Reports arrive over the V2I uplink already delayed by the channel; fusion only
merges. One row per road-user id: the freshest (largest ``time_s``) wins; on a
tie the RSU's own detection wins, then the earlier report in the list. The
fused set is sorted by id, so its order does not depend on who saw what.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from v2i2v.perception.detections import TIME_TOLERANCE_S
from v2i2v.world import RoadUsers


def fuse(rsu_detections: RoadUsers, reports: Sequence[RoadUsers]) -> RoadUsers:
    """The fused object list; its ``time_s`` is that of its freshest source."""
    return fuse_with_times(rsu_detections, reports)[0]


def fuse_with_times(rsu_detections: RoadUsers, reports: Sequence[RoadUsers]) -> tuple[RoadUsers, np.ndarray]:
    """As :func:`fuse`, plus (n,) the time each fused row was sensed [s]."""
    sources = [rsu_detections, *reports]
    best: dict[str, tuple[float, int]] = {}  # id -> (time, row in the concatenation)
    offset = 0
    held_times: list[float] = []  # the times of the sources that gave rows to best
    for src in sources:
        t = float(src.time_s)
        n = len(src)
        if n:
            # Every row of a source has its time: where it is fresher than every row held, or not
            # fresher than any (x + tol grows with x), the rule takes all of its rows, or only its new
            # ids, in one dict update (the common cases); otherwise row by row.
            # (an id twice in one source keeps its first row: row by row)
            rows = zip([t] * n, range(offset, offset + n))
            unique = len(set(src.ids)) == n
            if unique and (not best or t > max(held_times) + TIME_TOLERANCE_S):
                best.update(zip(src.ids, rows))
            elif unique and t <= min(held_times) + TIME_TOLERANCE_S:
                fresh = dict(zip(src.ids, rows))
                fresh.update(best)
                best = fresh
            else:
                for i, vid in enumerate(src.ids, offset):
                    held = best.get(vid)
                    if held is None or t > held[0] + TIME_TOLERANCE_S:
                        best[vid] = (t, i)
            held_times.append(t)
        offset += n
    order = sorted(best)
    chosen = [best[v] for v in order]
    rows = np.array([c[1] for c in chosen], dtype=int)
    times = np.array([c[0] for c in chosen], dtype=float)
    fused_time = float(times.max()) if len(times) else max(float(s.time_s) for s in sources)
    return _concat(sources, fused_time, rows, ids=tuple(order)), times


def _concat(parts: Sequence[RoadUsers], time_s: float, rows: np.ndarray | None = None,
            ids: tuple[str, ...] | None = None) -> RoadUsers:
    """The rows ``rows`` (default all) of ``parts`` put end to end, in one snapshot stamped ``time_s``;
    missing lane labels become "" / nan, missing signals -1 (unknown). ``ids``: the ids of those
    rows, where the caller has them."""
    at = None if rows is None else rows.tolist()  # plain ints index tuples several times faster
    pick = (lambda seq: tuple(seq)) if at is None else (lambda seq: tuple([seq[i] for i in at]))  # noqa: E731
    take = (lambda a: a) if rows is None else (lambda a: a[rows])  # noqa: E731
    filled = [p for p in parts if len(p)]
    with_lanes = any(len(p.lane) for p in filled)
    lanes: tuple[str, ...] = ()
    lane_pos = np.zeros(0)
    if with_lanes:
        lanes = pick([lane for p in parts for lane in (p.lane if len(p.lane) else ("",) * len(p))])
        lane_pos = take(np.concatenate(
            [p.lane_pos if len(p.lane_pos) == len(p) else np.full(len(p), np.nan) for p in parts]
        ))
    signals = np.zeros(0, dtype=int)
    if any(len(p.signals) for p in filled):
        signals = take(np.concatenate(
            [p.signals if len(p.signals) == len(p) else np.full(len(p), -1) for p in parts]
        )).astype(int, copy=False)
    cat = lambda name: take(np.concatenate([getattr(p, name) for p in parts]))  # noqa: E731
    return RoadUsers.made(
        time_s=time_s,
        ids=ids if ids is not None else pick([v for p in parts for v in p.ids]),
        kind=cat("kind").astype(int, copy=False),
        is_cav=cat("is_cav").astype(bool, copy=False),
        xy=take(np.concatenate([p.xy.reshape(-1, 2) for p in parts])),
        heading=cat("heading"),
        speed=cat("speed"),
        accel=cat("accel"),
        length=cat("length"),
        width=cat("width"),
        lane=lanes,
        lane_pos=lane_pos,
        signals=signals,
    )
