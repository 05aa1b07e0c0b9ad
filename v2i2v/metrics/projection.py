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
then the separating-axis test) and the first overlap refined to
``sample_s / 2**iterations`` (the first overlapping sub-sample of the interval). An overlap shorter than ``sample_s`` can be
missed by the sampling (at 0.1 s: two boxes crossing at a relative speed
above ~40 m/s).

:func:`braking_contact` is the collision-course test SUMO's SSM device applies
to crossing and merging encounters: do the footprints still meet when each
road user that is braking keeps its current deceleration until it stops?

All road users of a step are placed at once: their paths are concatenated
into one array of arc lengths (row i's shifted by ``i * _ROW_OFFSET_M``), so
one ``np.interp`` places every user at every sample time, shapes (users, T).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from v2i2v.metrics.geometry import pair_ttc_and_gap, stacked_pair_overlap
from v2i2v.metrics.paths import Path
from v2i2v.world import footprints, unit_vectors

CONFLICT_TYPES = ("rear_end", "merging", "crossing", "pedestrian", "cyclist")
"""Encounter types: same path one behind the other; paths that join (or run side by side);
paths that cross; with a pedestrian; with a cyclist."""

_SAME_DIRECTION_RAD = math.radians(30.0)  # boxes closer than this in heading at contact run side by side
# arc-length shift between consecutive rows of the concatenated paths [m]: more than a path's span
# (its far extensions are 1e4 m each way), small enough to keep float64 positions to ~1e-8 m
_ROW_OFFSET_M = 1.0e6
# project()'s four points of each path: the front, 0.1 m ahead of and behind it, and the rear [m, in lengths]
_AROUND_FRONT = np.array([0.0, 0.1, -0.1, 0.0])
_AT_REAR = np.array([0, 0, 0, 1.0])


@dataclass(frozen=True)
class Projection:
    """A set of road users (rows) placed on their paths; their paths concatenated (see the module docstring)."""

    s_cat: np.ndarray  # (N,) arc lengths of every path's points, row i's shifted by i * _ROW_OFFSET_M [m]
    x_cat: np.ndarray  # (N,) x of those points [m]
    y_cat: np.ndarray  # (N,) y of those points [m]
    s_front0: np.ndarray  # (u,) arc length of the front now [m]
    speed: np.ndarray  # (u,) speed along the path [m/s]
    accel: np.ndarray  # (u,) longitudinal acceleration [m/s^2]
    length: np.ndarray  # (u,) footprint length [m]
    width: np.ndarray  # (u,) footprint width [m]
    offset: np.ndarray  # (u,) sideways offset from the path, left positive [m]
    straight: np.ndarray  # (u,) bool, the path is one straight line over what the horizon covers
    lanes: tuple[tuple[str, ...], ...]  # (u,) lanes of each path, current first; () if unknown
    centre0: np.ndarray  # (u, 2) footprint centre on the path now (= the actual centre) [m]
    heading0: np.ndarray  # (u,) heading on the path now (the chord rear to front) [rad]

    def point(self, rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        """(..., 2) points at arc lengths ``s`` (rows.shape + ...) on the paths of users ``rows``."""
        x, y = self._xy(rows, s)
        return np.stack([x, y], axis=-1)

    def _xy(self, rows: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows = np.asarray(rows)
        q = np.asarray(s, dtype=float) + (rows * _ROW_OFFSET_M).reshape(rows.shape + (1,) * (np.ndim(s) - rows.ndim))
        return np.interp(q, self.s_cat, self.x_cat), np.interp(q, self.s_cat, self.y_cat)

    def place_at(self, rows: np.ndarray, ds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centres (m, T, 2) and headings (m, T) of users ``rows`` (m,) moved ``ds`` (m, T) along their paths [m]."""
        s_front = self.s_front0[rows, None] + ds  # (m, T)
        m, n_t = s_front.shape
        # front and rear points in one interpolation: (m, 2, T)
        both = np.empty((m, 2, n_t))  # front and rear arc lengths (np.stack of the two)
        both[:, 0] = s_front
        both[:, 1] = s_front - self.length[rows, None]
        x, y = self._xy(rows, both)
        return _centre_heading(x[:, 0], y[:, 0], x[:, 1], y[:, 1], self.offset[rows, None])

    def place(self, rows: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centres (..., 2) and headings (...) of users ``rows`` (m,) at times ``t`` (m, T) or (m,) [s]."""
        t = np.asarray(t, dtype=float)
        flat = t.ndim == 1
        t2 = t[:, None] if flat else t
        centre, heading = self.place_at(rows, self.speed[rows, None] * t2)
        return (centre[:, 0], heading[:, 0]) if flat else (centre, heading)

    def footprints(self, rows: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(m, 4, 2) footprints of users ``rows`` (m,) at times ``t`` (m,) [s]."""
        centre, heading = self.place(rows, t)
        return footprints(centre, heading, self.length[rows], self.width[rows])


@dataclass(frozen=True)
class PathSet:
    """Paths concatenated for :func:`project` (see the module docstring); built once for a list of
    paths and reused while the same path objects come in the same order (:meth:`of`)."""

    paths: tuple[Path, ...]  # held, so that their ids stay theirs while this lives
    s_cat: np.ndarray  # (N,) arc lengths, row i's shifted by i * _ROW_OFFSET_M [m]
    x_cat: np.ndarray  # (N,) x [m]
    y_cat: np.ndarray  # (N,) y [m]
    run_cat: np.ndarray  # (N,) straight run of each point's segment
    lanes: tuple[tuple[str, ...], ...]  # (u,) lanes of each path

    @staticmethod
    def build(paths: Sequence[Path]) -> "PathSet":
        u = len(paths)
        if u:
            shift = np.arange(u) * _ROW_OFFSET_M
            sizes = [len(p.s) for p in paths]
            s_cat = np.concatenate([p.s for p in paths]) + np.repeat(shift, sizes)
            xy_cat = np.concatenate([p.xy for p in paths])
            run_cat = np.concatenate([p.runs for p in paths])
        else:
            s_cat, xy_cat, run_cat = np.zeros(0), np.zeros((0, 2)), np.zeros(0, dtype=int)
        return PathSet(tuple(paths), s_cat, np.ascontiguousarray(xy_cat[:, 0]), np.ascontiguousarray(xy_cat[:, 1]),
                       run_cat, tuple([p.lanes for p in paths]))

    def of(self, paths: Sequence[Path]) -> "PathSet":
        """This set if ``paths`` are its paths (the same objects, in order), else a new one built from them."""
        mine = self.paths
        if len(mine) == len(paths) and all(a is b for a, b in zip(mine, paths)):
            return self
        return PathSet.build(paths)


def project(paths: Sequence[Path], s_front0: np.ndarray, speed: np.ndarray, length: np.ndarray,
            width: np.ndarray, centre: np.ndarray, heading: np.ndarray, horizon_s: float,
            accel: np.ndarray | None = None, path_set: PathSet | None = None) -> Projection:
    """Place road users on their ``paths``; ``centre`` and ``heading`` (their footprint now) give the offset;
    ``accel`` (default 0) is used only by :func:`braking_contact`; ``path_set``: the paths already
    concatenated (:class:`PathSet`), else they are here."""
    u = len(paths)
    cat = path_set if path_set is not None else PathSet.build(paths)
    s_cat, x_cat, y_cat, run_cat = cat.s_cat, cat.x_cat, cat.y_cat, cat.run_cat
    s_front0 = np.asarray(s_front0, dtype=float)
    speed = np.maximum(np.asarray(speed, dtype=float), 0.0)
    length, width = np.asarray(length, dtype=float), np.asarray(width, dtype=float)
    accel = np.zeros(u) if accel is None else np.asarray(accel, dtype=float)
    if not u:
        return Projection(s_cat=s_cat, x_cat=x_cat, y_cat=y_cat, s_front0=s_front0, speed=speed, accel=accel,
                          length=length, width=width, offset=np.zeros(u), straight=np.zeros(u, dtype=bool),
                          lanes=cat.lanes, centre0=np.zeros((u, 2)), heading0=np.zeros(u))
    shift = np.arange(u) * _ROW_OFFSET_M
    # the path's points at the front now, 0.1 m either side of it, and at the rear: (u, 4)
    q = s_front0[:, None] + _AROUND_FRONT - _AT_REAR * length[:, None]
    q = q + shift[:, None]  # as Projection._xy shifts them
    px, py = np.interp(q, s_cat, x_cat), np.interp(q, s_cat, y_cat)
    # sideways offset of the actual front from the path's point there
    h = np.asarray(heading, dtype=float)
    centre = np.asarray(centre, dtype=float)
    fx, fy = centre[:, 0] + np.cos(h) * length / 2, centre[:, 1] + np.sin(h) * length / 2
    tx, ty = px[:, 1] - px[:, 2], py[:, 1] - py[:, 2]
    norm = np.maximum(np.hypot(tx, ty), 1e-12)
    offset = ((fy - py[:, 0]) * tx - (fx - px[:, 0]) * ty) / norm
    centre0, heading0 = _centre_heading(px[:, :1], py[:, :1], px[:, 3:], py[:, 3:], offset[:, None])
    # straight: the segments under the rear now and under the front at the horizon lie on one straight run
    lo = s_cat.searchsorted(s_front0 - length + shift, side="right") - 1
    hi = s_cat.searchsorted(s_front0 + speed * horizon_s + shift, side="right") - 1
    straight = run_cat[lo] == run_cat[hi]
    return Projection(s_cat=s_cat, x_cat=x_cat, y_cat=y_cat, s_front0=s_front0, speed=speed, accel=accel,
                      length=length, width=width, offset=offset, straight=straight, lanes=cat.lanes,
                      centre0=centre0[:, 0], heading0=heading0[:, 0])


def _centre_heading(fx: np.ndarray, fy: np.ndarray, rx: np.ndarray, ry: np.ndarray,
                    offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres (m, T, 2) and headings (m, T) of boxes with front and rear centre points (fx, fy), (rx, ry)
    on the path (m, T each), shifted ``offset`` (m, 1) to the left."""
    dx, dy = fx - rx, fy - ry
    heading = np.arctan2(dy, dx)
    norm = np.hypot(dx, dy)
    norm = np.where(norm > 1e-12, norm, 1.0)
    centre = np.empty(fx.shape + (2,))
    centre[..., 0] = (fx + rx) / 2.0 - dy / norm * offset
    centre[..., 1] = (fy + ry) / 2.0 + dx / norm * offset
    return centre, heading


def path_ttc(proj: Projection, ia: np.ndarray, ib: np.ndarray, horizon_s: float,
             sample_s: float = 0.1, iterations: int = 8, refine_below: np.ndarray | None = None) -> np.ndarray:
    """(p,) TTC [s] of the pairs (ia[q], ib[q]) of ``proj``'s rows; ``inf`` if no overlap within ``horizon_s``.

    ``refine_below`` (p,): a sampled TTC known to be at least ``refine_below[q]``
    is left unrefined, at the upper end of its sample interval (a caller that
    only needs values below a bound saves the bisection); None refines all.
    """
    ia, ib = np.asarray(ia, dtype=int), np.asarray(ib, dtype=int)
    ttc = np.empty(len(ia))
    ttc.fill(np.inf)
    if not len(ia):
        return ttc
    both = proj.straight[ia] & proj.straight[ib]
    if both.any():  # the translation case, exactly
        q = both.nonzero()[0]
        rows = np.concatenate([ia[q], ib[q]])
        heading = proj.heading0[rows]
        fp = footprints(proj.centre0[rows], heading, proj.length[rows], proj.width[rows])
        vel = proj.speed[rows, None] * unit_vectors(heading)
        m = len(q)
        ttc[q] = pair_ttc_and_gap(fp[:m], vel[:m], fp[m:], vel[m:], horizon_s, with_gap=False)[0]
    q = (~both).nonzero()[0]
    if len(q):
        below = None if refine_below is None else np.asarray(refine_below, dtype=float)[q]
        ttc[q] = _sampled_ttc(proj, ia[q], ib[q], horizon_s, sample_s, iterations, below)
    return ttc


def _first_overlap(proj: Projection, ia: np.ndarray, ib: np.ndarray, ds_of) -> tuple[np.ndarray, np.ndarray]:
    """(first, T): per pair the first sample index at which the footprints overlap (T if none).

    ``ds_of(users)`` gives the (u, T) distances the users have moved at each sample.
    """
    mask = np.zeros(len(proj.s_front0), dtype=bool)  # np.unique of ia and ib, by a mask
    mask[ia] = True
    mask[ib] = True
    users = mask.nonzero()[0]
    a, b = users.searchsorted(ia), users.searchsorted(ib)  # rows of ``users``
    centre, heading = proj.place_at(users, ds_of(users))  # (u, T, 2), (u, T)
    n_t = heading.shape[1]
    radius = np.hypot(proj.length[users], proj.width[users]) / 2.0  # (u,)
    d = centre[a] - centre[b]  # (p, T, 2)
    reach = (radius[a] + radius[b])[:, None]
    near = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] <= reach * reach  # bounding circles meet
    pk, tk = near.nonzero()
    first = np.empty(len(ia), dtype=int)
    first.fill(n_t)
    if len(pk):
        # both sides' footprints at the near samples in one call: a's rows, then b's
        at, tt = np.concatenate([a[pk], b[pk]]), np.concatenate([tk, tk])
        rows = users[at]
        hit = stacked_pair_overlap(footprints(centre[at, tt], heading[at, tt], proj.length[rows], proj.width[rows]))
        np.minimum.at(first, pk[hit], tk[hit])
    return first, n_t


def _sampled_ttc(proj: Projection, ia: np.ndarray, ib: np.ndarray, horizon_s: float,
                 sample_s: float, iterations: int, refine_below: np.ndarray | None = None) -> np.ndarray:
    times = np.arange(0.0, horizon_s + 1e-9, sample_s)  # (T,)
    first, n_t = _first_overlap(proj, ia, ib, lambda users: proj.speed[users, None] * times)
    out = np.empty(len(ia))
    out.fill(np.inf)
    found = first < n_t
    out[found & (first == 0)] = 0.0
    q = (found & (first > 0)).nonzero()[0]
    if len(q) and refine_below is not None:  # the first overlap lies in (lo, hi]: above the bound, leave it
        out[q] = times[first[q]]
        q = q[times[first[q] - 1] < refine_below[q]]
    if len(q):
        # refine: the first of the 2**iterations sub-samples of (lo, hi] at which they overlap (the grid
        # a bisection would search, all at once); none (an overlap shorter than a sub-sample): hi
        n = 2 ** iterations
        lo = times[first[q] - 1]
        sub = lo[:, None] + (np.arange(1, n + 1) / n)[None, :] * sample_s  # (r, n)
        flat = sub.ravel()
        both = np.concatenate([ia[q].repeat(n), ib[q].repeat(n)])  # a's rows, then b's, at the same times
        hit = stacked_pair_overlap(proj.footprints(both, np.concatenate([flat, flat]))).reshape(-1, n)
        k = np.where(hit.any(axis=1), hit.argmax(axis=1), n - 1)
        out[q] = sub[np.arange(len(q)), k]
    return np.where(out <= horizon_s, out, np.inf)


def braking_contact(proj: Projection, ia: np.ndarray, ib: np.ndarray, horizon_s: float,
                    sample_s: float = 0.1) -> np.ndarray:
    """(p,) bool, the footprints of pair (ia[q], ib[q]) still overlap within ``horizon_s`` when each road
    user that is braking (acceleration below 0) keeps that deceleration until it stops, and the others
    keep their speed: on a collision course despite the braking under way.

    SUMO's SSM device counts a crossing or merging encounter as a conflict
    only then (it estimates both arrival times at the conflict area with
    ``min(0, acceleration)``); the TTC value stays the constant-speed one.
    """
    ia, ib = np.asarray(ia, dtype=int), np.asarray(ib, dtype=int)
    if not len(ia):
        return np.zeros(0, dtype=bool)
    times = np.arange(0.0, horizon_s + 1e-9, sample_s)  # (T,)

    def travelled(users: np.ndarray) -> np.ndarray:
        v, a = proj.speed[users, None], np.minimum(proj.accel[users, None], 0.0)
        braking = a < 0
        t_stop = np.where(braking, v / np.where(braking, -a, 1.0), np.inf)
        t = np.minimum(times[None, :], t_stop)  # (u, T): a braking user stands still after its stop
        return v * t + 0.5 * a * t * t

    first, n_t = _first_overlap(proj, ia, ib, travelled)
    return first < n_t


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
