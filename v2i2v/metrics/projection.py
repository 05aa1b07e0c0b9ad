"""Road users projected along their paths: the path-aware TTC and the encounter type.

Each road user moves at its current speed along its :class:`~v2i2v.metrics.paths.Path`;
its footprint at time t is the oriented box whose front and rear centre points
lie on the path at arc lengths ``s_front(t) = s_front(0) + v t`` and
``s_front(t) - length`` (heading: rear point to front point, the chord a car
turning through a junction holds), shifted sideways by the offset it has from
its path now (a cyclist beside a car on the same lane stays beside it).

TTC of a pair = the first time in [0, horizon] at which their footprints
overlap (0 if they overlap now), ``inf`` if never. Where both paths are
straight over the distance they cover within the horizon, this is the
translation case, solved exactly (:func:`~v2i2v.metrics.geometry.pair_ttc_and_gap`);
otherwise the horizon is sampled every ``sample_s`` (bounding circles first,
then the separating-axis test) and the first overlap refined by bisection to
``sample_s / 2**iterations``. An overlap shorter than ``sample_s`` can be
missed by the sampling (at 0.1 s: two boxes crossing at a relative speed
above ~40 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from v2i2v.metrics.geometry import pair_overlap, pair_ttc_and_gap
from v2i2v.metrics.paths import Path
from v2i2v.world import footprints

CONFLICT_TYPES = ("rear_end", "merging", "crossing", "pedestrian", "cyclist")
"""Encounter types: same path one behind the other; paths that join (or run side by side);
paths that cross; with a pedestrian; with a cyclist."""

_SAME_DIRECTION_RAD = math.radians(30.0)  # boxes closer than this in heading at contact run side by side
_STRAIGHT_TOL = 1e-6  # |sin| of the angle between segments still counted as one straight line


@dataclass(frozen=True)
class Projection:
    """A set of road users (rows) placed on their paths; padded arrays, one row each."""

    xy: np.ndarray  # (u, k, 2) path points [m]
    s: np.ndarray  # (u, k) arc length of each point [m]
    s_front0: np.ndarray  # (u,) arc length of the front now [m]
    speed: np.ndarray  # (u,) speed along the path [m/s]
    length: np.ndarray  # (u,) footprint length [m]
    width: np.ndarray  # (u,) footprint width [m]
    offset: np.ndarray  # (u,) sideways offset from the path, left positive [m]
    straight: np.ndarray  # (u,) bool, the path is one straight line over what the horizon covers
    lanes: tuple[tuple[str, ...], ...]  # (u,) lanes of each path, current first; () if unknown

    def place(self, rows: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centres (..., 2) and headings (...) of users ``rows`` (m,) at times ``t`` (m, T) or (m,) [s]."""
        t = np.asarray(t, dtype=float)
        flat = t.ndim == 1
        t2 = t[:, None] if flat else t
        s_front = self.s_front0[rows, None] + self.speed[rows, None] * t2  # (m, T)
        xy, s = self.xy[rows], self.s[rows]
        front = _point(xy, s, s_front)
        rear = _point(xy, s, s_front - self.length[rows, None])
        d = front - rear
        heading = np.arctan2(d[..., 1], d[..., 0])
        normal = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
        centre = (front + rear) / 2.0 + self.offset[rows, None, None] * normal
        return (centre[:, 0], heading[:, 0]) if flat else (centre, heading)

    def footprints(self, rows: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(m, 4, 2) footprints of users ``rows`` (m,) at times ``t`` (m,) [s]."""
        centre, heading = self.place(rows, t)
        return footprints(centre, heading, self.length[rows], self.width[rows])


def project(paths: Sequence[Path], s_front0: np.ndarray, speed: np.ndarray, length: np.ndarray,
            width: np.ndarray, centre: np.ndarray, heading: np.ndarray, horizon_s: float) -> Projection:
    """Place road users on their ``paths``; ``centre`` and ``heading`` (their footprint now) give the offset."""
    k = max(len(p.xy) for p in paths) if paths else 2
    u = len(paths)
    xy = np.empty((u, k, 2))
    s = np.empty((u, k))
    for i, p in enumerate(paths):  # pad by repeating the far end (never reached)
        n = len(p.xy)
        xy[i, :n], xy[i, n:] = p.xy, p.xy[-1]
        s[i, :n], s[i, n:] = p.s, p.s[-1]
    s_front0 = np.asarray(s_front0, dtype=float)
    speed = np.maximum(np.asarray(speed, dtype=float), 0.0)
    length, width = np.asarray(length, dtype=float), np.asarray(width, dtype=float)
    # sideways offset of the actual front from the path's point there
    h = np.asarray(heading, dtype=float)
    front_now = np.asarray(centre, dtype=float) + np.stack([np.cos(h), np.sin(h)], axis=-1) * (length[:, None] / 2)
    on_path = _point(xy, s, s_front0[:, None])[:, 0]
    ahead = _point(xy, s, s_front0[:, None] + 0.1)[:, 0] - _point(xy, s, s_front0[:, None] - 0.1)[:, 0]
    tangent = ahead / np.maximum(np.linalg.norm(ahead, axis=-1, keepdims=True), 1e-12)
    rel = front_now - on_path
    offset = rel[:, 1] * tangent[:, 0] - rel[:, 0] * tangent[:, 1]
    straight = _straight(xy, s, s_front0 - length, s_front0 + speed * horizon_s)
    return Projection(xy=xy, s=s, s_front0=s_front0, speed=speed, length=length, width=width,
                      offset=offset, straight=straight, lanes=tuple(p.lanes for p in paths))


def path_ttc(proj: Projection, ia: np.ndarray, ib: np.ndarray, horizon_s: float,
             sample_s: float = 0.1, iterations: int = 8) -> np.ndarray:
    """(p,) TTC [s] of the pairs (ia[q], ib[q]) of ``proj``'s rows; ``inf`` if no overlap within ``horizon_s``."""
    ia, ib = np.asarray(ia, dtype=int), np.asarray(ib, dtype=int)
    ttc = np.full(len(ia), np.inf)
    if not len(ia):
        return ttc
    both = proj.straight[ia] & proj.straight[ib]
    if both.any():  # the translation case, exactly
        q = both.nonzero()[0]
        rows = np.concatenate([ia[q], ib[q]])
        centre, heading = proj.place(rows, np.zeros(len(rows)))
        fp = footprints(centre, heading, proj.length[rows], proj.width[rows])
        vel = proj.speed[rows, None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        m = len(q)
        ttc[q] = pair_ttc_and_gap(fp[:m], vel[:m], fp[m:], vel[m:], horizon_s, with_gap=False)[0]
    q = (~both).nonzero()[0]
    if len(q):
        ttc[q] = _sampled_ttc(proj, ia[q], ib[q], horizon_s, sample_s, iterations)
    return ttc


def _sampled_ttc(proj: Projection, ia: np.ndarray, ib: np.ndarray, horizon_s: float,
                 sample_s: float, iterations: int) -> np.ndarray:
    users = np.unique(np.concatenate([ia, ib]))
    local = np.searchsorted(users, [ia, ib])  # (2, p) rows of ``users``
    times = np.arange(0.0, horizon_s + 1e-9, sample_s)  # (T,)
    centre, heading = proj.place(users, np.broadcast_to(times, (len(users), len(times))))  # (u, T, 2), (u, T)
    radius = np.hypot(proj.length[users], proj.width[users]) / 2.0  # (u,)
    a, b = local
    d = centre[a] - centre[b]  # (p, T, 2)
    near = np.hypot(d[..., 0], d[..., 1]) <= (radius[a] + radius[b])[:, None]
    pk, tk = near.nonzero()
    first = np.full(len(ia), len(times))
    if len(pk):
        ua, ub = users[a[pk]], users[b[pk]]
        fa = footprints(centre[a[pk], tk], heading[a[pk], tk], proj.length[ua], proj.width[ua])
        fb = footprints(centre[b[pk], tk], heading[b[pk], tk], proj.length[ub], proj.width[ub])
        hit = pair_overlap(fa, fb)
        np.minimum.at(first, pk[hit], tk[hit])
    out = np.full(len(ia), np.inf)
    found = first < len(times)
    out[found & (first == 0)] = 0.0
    q = (found & (first > 0)).nonzero()[0]
    if len(q):
        lo, hi = times[first[q] - 1], times[first[q]]
        for _ in range(iterations):  # the first overlap lies in (lo, hi]
            mid = (lo + hi) / 2.0
            hit = pair_overlap(proj.footprints(ia[q], mid), proj.footprints(ib[q], mid))
            hi, lo = np.where(hit, mid, hi), np.where(hit, lo, mid)
        out[q] = hi
    return np.where(out <= horizon_s, out, np.inf)


def encounter_type(proj: Projection, a: int, b: int, foe_kind: str, t_s: float) -> str:
    """The type of the encounter of rows ``a`` (the CAV) and ``b`` at their projected contact time ``t_s``.

    ``foe_kind`` is "pedestrian", "cyclist" or "vehicle". Vehicles: rear-end
    when one's current lane lies on the other's path (one behind the other on
    one path); merging when their paths share a lane further on (they join),
    or when they have no lane in common but touch at headings within 30
    degrees (side by side, a lane change); crossing otherwise. Without lane
    information: rear-end when they touch at headings within 30 degrees one
    behind the other (lateral offset under half their widths), merging when
    side by side, crossing otherwise.
    """
    if foe_kind in ("pedestrian", "cyclist"):
        return foe_kind
    la, lb = proj.lanes[a], proj.lanes[b]
    la, lb = tuple(x for x in la if x), tuple(x for x in lb if x)
    if la and lb:
        if la[0] in lb or lb[0] in la:
            return "rear_end"
        if set(la) & set(lb):
            return "merging"
    t = np.full(2, t_s if math.isfinite(t_s) else 0.0)
    centre, heading = proj.place(np.array([a, b]), t)
    dh = abs((heading[1] - heading[0] + math.pi) % (2 * math.pi) - math.pi)
    if dh > _SAME_DIRECTION_RAD:
        return "crossing"
    if la and lb:
        return "merging"
    rel = centre[1] - centre[0]
    lateral = abs(-rel[0] * math.sin(heading[0]) + rel[1] * math.cos(heading[0]))
    return "rear_end" if lateral < (proj.width[a] + proj.width[b]) / 4.0 else "merging"


def _point(xy: np.ndarray, s: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(m, T, 2) points at arc lengths ``q`` (m, T) on polylines ``xy`` (m, k, 2) with arc lengths ``s`` (m, k)."""
    k = s.shape[1]
    idx = (s[:, None, :] <= q[:, :, None]).sum(axis=-1) - 1  # (m, T) segment of each query
    idx = np.clip(idx, 0, k - 2)
    rows = np.arange(len(s))[:, None]
    s0, s1 = s[rows, idx], s[rows, idx + 1]
    p0, p1 = xy[rows, idx], xy[rows, idx + 1]
    f = (q - s0) / np.maximum(s1 - s0, 1e-12)
    return p0 + f[..., None] * (p1 - p0)


def _straight(xy: np.ndarray, s: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(u,) bool, every segment of path u that overlaps arc lengths [lo, hi] runs in one direction."""
    seg = np.diff(xy, axis=1)  # (u, k-1, 2)
    norm = np.linalg.norm(seg, axis=-1)
    covered = (s[:, 1:] >= lo[:, None]) & (s[:, :-1] <= hi[:, None]) & (norm > 1e-9)
    unit = seg / np.maximum(norm, 1e-12)[..., None]
    first = np.argmax(covered, axis=1)
    ref = unit[np.arange(len(xy)), first]  # (u, 2) direction of the first covered segment
    cross = unit[..., 0] * ref[:, None, 1] - unit[..., 1] * ref[:, None, 0]
    dot = unit[..., 0] * ref[:, None, 0] + unit[..., 1] * ref[:, None, 1]
    bent = covered & ((np.abs(cross) > _STRAIGHT_TOL) | (dot < 0))
    return ~bent.any(axis=1)
