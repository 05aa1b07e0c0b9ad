"""Detections: the seen road users with sensor noise, and the delay line that makes
controllers see them a perception latency late.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace
from typing import Generic, TypeVar

import numpy as np

from v2i2v.perception.sensors import SensorConfig, effective_latency_s
from v2i2v.world import RoadUsers

Detections = RoadUsers
"""Detections are a :class:`~v2i2v.world.RoadUsers` subset: the same arrays, with noisy
position, speed and heading; class, size, acceleration and lane labels are kept as
ground truth, and ``time_s`` is the time the scene was sensed."""

T = TypeVar("T")

TIME_TOLERANCE_S = 1e-6
"""Two simulation times closer than this are the same time [s]."""


def detect(
    users: RoadUsers, visible: np.ndarray, cfg: SensorConfig, rng: np.random.Generator | None = None,
) -> Detections:
    """The road users a sensor sees (``visible``, (n,) bool), with ``cfg``'s Gaussian noise.

    Noise is drawn from ``rng`` in a fixed order (x and y, speed, heading), only for
    the non-zero standard deviations, so a seeded generator reproduces it; with all
    deviations zero no ``rng`` is needed and the values are exact. A noisy speed is
    clipped at 0 (speed is along the heading) and a noisy heading wrapped to [-pi, pi).
    """
    seen = users.subset(np.asarray(visible, dtype=bool).nonzero()[0])
    if not cfg.has_noise:
        return seen  # exact values (what _add_noise returns then)
    return _add_noise(seen, np.ones(len(seen), dtype=bool), cfg, rng)


def cav_report(
    users: RoadUsers, cav_id: str, visible: np.ndarray, cfg: SensorConfig, rng: np.random.Generator | None = None,
    row: int | None = None,
) -> Detections:
    """What a CAV sends over the V2I uplink: its detections plus its own exact state, in ``users`` order.

    ``row`` is the CAV's row in ``users``, if the caller knows it (looked up by id otherwise).
    """
    rows = np.asarray(visible, dtype=bool).copy()
    own = users.index()[cav_id] if row is None else row
    rows[own] = True
    picked = rows.nonzero()[0]
    return _add_noise(users.subset(picked), picked != own, cfg, rng)


def _add_noise(seen: RoadUsers, noisy: np.ndarray, cfg: SensorConfig, rng: np.random.Generator | None) -> RoadUsers:
    if not cfg.has_noise or not noisy.any():
        return seen
    if rng is None:
        raise ValueError(f"sensor {cfg.name!r} has noise: pass a seeded numpy Generator as rng")
    k = int(noisy.sum())
    xy, speed, heading = seen.xy.copy(), seen.speed.copy(), seen.heading.copy()
    if cfg.pos_noise_std_m:
        xy[noisy] += rng.normal(0.0, cfg.pos_noise_std_m, size=(k, 2))
    if cfg.speed_noise_std_mps:
        speed[noisy] = np.maximum(speed[noisy] + rng.normal(0.0, cfg.speed_noise_std_mps, size=k), 0.0)
    if cfg.heading_noise_std_rad:
        h = heading[noisy] + rng.normal(0.0, cfg.heading_noise_std_rad, size=k)
        heading[noisy] = (h + math.pi) % (2 * math.pi) - math.pi
    return replace(seen, xy=xy, speed=speed, heading=heading)


class LatencyBuffer(Generic[T]):
    """A delay line keyed by simulation time: ``get(now)`` returns what was pushed
    ``delay_s`` earlier, the latency rounded to whole steps (:func:`latency_steps`).

    Items are pushed at the perception rate; ``get`` returns the newest item whose
    time is at most ``now - delay_s`` (with a tolerance), or ``None`` while nothing
    is old enough. Items older than the one returned are dropped.
    """

    def __init__(self, latency_s: float, step_s: float) -> None:
        self.delay_s = effective_latency_s(latency_s, step_s)  # applied latency [s]
        self._items: deque[tuple[float, T]] = deque()

    def push(self, item: T, time_s: float | None = None) -> None:
        """Add ``item`` sensed at ``time_s`` [s] (default: the item's own ``time_s``)."""
        t = float(item.time_s if time_s is None else time_s)
        if self._items and t < self._items[-1][0] - TIME_TOLERANCE_S:
            raise ValueError(f"time went backwards: {t} after {self._items[-1][0]}")
        self._items.append((t, item))

    def get(self, now_s: float) -> T | None:
        """The newest item sensed at or before ``now_s - delay_s`` [s], or None."""
        due = now_s - self.delay_s + TIME_TOLERANCE_S
        while len(self._items) > 1 and self._items[1][0] <= due:
            self._items.popleft()
        if self._items and self._items[0][0] <= due:
            return self._items[0][1]
        return None

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        self._items.clear()
