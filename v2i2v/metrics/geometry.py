"""Pairwise surrogate-safety geometry on oriented-rectangle footprints, all pairs at once.

The ``pairwise_*`` functions and :func:`closing_speed` take two sets of road
users, ``a`` (n of them) and ``b`` (m), and return an (n, m) matrix; the
``pair_*`` functions take k given pairs, row i of ``a`` against row i of
``b``, and return (k,), so a caller evaluates only the pairs it needs (those
within range) rather than every combination.
Footprints are (k, 4, 2) corner arrays as :func:`v2i2v.world.footprints`
builds them: rectangles (any parallelogram works, since only two edge
directions per footprint are used as separating axes); velocities are (k, 2)
vectors [m/s]. Motion is extrapolated at constant velocity, translation only
(headings do not turn).

Inside, coordinates are held component-first, ``x`` and ``y`` as (corner, k)
arrays with the pairs along the last axis: the reductions over the 4 corners
or 4 axes then run across contiguous rows, which numpy does many times faster
than reducing a short trailing axis.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12
_NEXT = [1, 2, 3, 0]  # corner i's edge runs to corner _NEXT[i]


def _sweep(lo_a, hi_a, lo_b, hi_b, s):
    """Time window in which interval b, moving at rate ``s`` along each axis, overlaps the fixed
    interval a on every axis (axis first): (t_enter, t_leave), empty when t_enter > t_leave."""
    moving = np.abs(s) > _EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        # [lo_b + s t, hi_b + s t] meets [lo_a, hi_a] for t between these two roots
        t1 = (lo_a - hi_b) / s
        t2 = (hi_a - lo_b) / s
    overlap_now = (lo_b <= hi_a) & (hi_b >= lo_a)
    enter = np.where(moving, np.minimum(t1, t2), np.where(overlap_now, -np.inf, np.inf))
    leave = np.where(moving, np.maximum(t1, t2), np.where(overlap_now, np.inf, -np.inf))
    return np.maximum.reduce(enter, axis=0), np.minimum.reduce(leave, axis=0)


def _components(fp_a: np.ndarray, fp_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y of the corners of k pairs of (k, 4, 2) footprints, each (4, 2k): a's in columns
    :k, b's in k: (both handled in one pass)."""
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    if len(fp_a) != len(fp_b):
        raise ValueError(f"pairs need as many a as b footprints, got {len(fp_a)} and {len(fp_b)}")
    xy = np.ascontiguousarray(np.concatenate([fp_a, fp_b]).transpose(2, 1, 0))  # (2, 4, 2k)
    return xy[0], xy[1]


def _box_axes(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (x, y components, each (2, k)) of edges 0->1 and 1->2 (the box's two axes)."""
    nx, ny = -(y[1:3] - y[0:2]), x[1:3] - x[0:2]
    norm = np.maximum(np.sqrt(nx * nx + ny * ny), _EPS)
    return nx / norm, ny / norm


def _projections(x: np.ndarray, y: np.ndarray, k: int) -> tuple[np.ndarray, ...]:
    """Both footprints of each pair projected on the pair's four candidate separating axes.

    ``x``, ``y`` are the (4, 2k) corners of :func:`_components`. Returns (ax,
    ay, lo, hi): the axes, (4, k), 0-1 a's box axes and 2-3 b's; and each
    footprint's extent on its pair's axes, (4, 2k), a's in columns :k, b's in k:.
    """
    bx, by = _box_axes(x, y)  # (2, 2k)
    ax, ay = np.concatenate([bx[:, :k], bx[:, k:]]), np.concatenate([by[:, :k], by[:, k:]])  # (4, k)
    # the corners as (4, 2, k), a's and b's, against the pair's axes broadcast over both: the same
    # products and sums as on axes tiled to (4, 2k), without the tiling
    x2, y2 = x.reshape(4, 2, k), y.reshape(4, 2, k)
    on = (x2[None] * ax[:, None, None] + y2[None] * ay[:, None, None]).reshape(4, 4, 2 * k)  # (axes, corners, 2k)
    return ax, ay, np.minimum.reduce(on, axis=1), np.maximum.reduce(on, axis=1)


def _all_pairs(n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Row indices (n*m,) of a and of b for every (a, b) pair, a-major."""
    return np.repeat(np.arange(n), m), np.tile(np.arange(m), n)


def pairwise_overlap(fp_a: np.ndarray, fp_b: np.ndarray) -> np.ndarray:
    """(n, m) bool, the footprints overlap or touch now (separating-axis test)."""
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    i, j = _all_pairs(len(fp_a), len(fp_b))
    return pair_overlap(fp_a[i], fp_b[j]).reshape(len(fp_a), len(fp_b))


def pair_overlap(fp_a: np.ndarray, fp_b: np.ndarray) -> np.ndarray:
    """(k,) bool, footprint fp_a[i] overlaps or touches fp_b[i] (k pairs, (k, 4, 2) each)."""
    x, y = _components(fp_a, fp_b)
    return _overlap(x, y, x.shape[1] // 2)


def stacked_pair_overlap(fp: np.ndarray) -> np.ndarray:
    """:func:`pair_overlap` of ``fp[:k]`` against ``fp[k:]``, (2k, 4, 2) footprints stacked a's over b's: a
    caller that builds both sides in one :func:`~v2i2v.world.footprints` call passes them as they are."""
    xy = np.ascontiguousarray(_as_fp(fp).transpose(2, 1, 0))  # (2, 4, 2k), as _components has it
    return _overlap(xy[0], xy[1], xy.shape[2] // 2)


def _overlap(x: np.ndarray, y: np.ndarray, k: int) -> np.ndarray:
    """:func:`pair_overlap` of the (4, 2k) corners of :func:`_components`."""
    _, _, lo, hi = _projections(x, y, k)
    return np.logical_and.reduce((lo[:, k:] <= hi[:, :k]) & (hi[:, k:] >= lo[:, :k]), axis=0)


def pairwise_ttc(
    fp_a: np.ndarray,
    vel_a: np.ndarray,
    fp_b: np.ndarray,
    vel_b: np.ndarray,
    horizon_s: float = np.inf,
) -> np.ndarray:
    """(n, m) time to collision [s]: when the footprints, moving at constant velocity, first overlap.

    0 for footprints that overlap now; ``inf`` if they never overlap, or only
    after ``horizon_s``. Exact: by the separating-axis theorem two convex
    polygons overlap exactly when their projections overlap on every edge
    normal (two per rectangle), so the overlap times are the intersection over
    the four axes of the per-axis overlap intervals.
    """
    return pairwise_ttc_and_gap(fp_a, vel_a, fp_b, vel_b, horizon_s, with_gap=False)[0]


def pairwise_ttc_and_gap(
    fp_a: np.ndarray,
    vel_a: np.ndarray,
    fp_b: np.ndarray,
    vel_b: np.ndarray,
    horizon_s: float = np.inf,
    with_gap: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """(ttc, gap): :func:`pairwise_ttc` and :func:`pairwise_gap` at once, sharing the projections.

    gap is None when ``with_gap`` is false.
    """
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    vel_a, vel_b = _as_vec(vel_a), _as_vec(vel_b)
    n, m = len(fp_a), len(fp_b)
    i, j = _all_pairs(n, m)
    ttc, gap = pair_ttc_and_gap(fp_a[i], vel_a[i], fp_b[j], vel_b[j], horizon_s, with_gap)
    return ttc.reshape(n, m), None if gap is None else gap.reshape(n, m)


def pair_ttc_and_gap(
    fp_a: np.ndarray,
    vel_a: np.ndarray,
    fp_b: np.ndarray,
    vel_b: np.ndarray,
    horizon_s: float = np.inf,
    with_gap: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """As :func:`pairwise_ttc_and_gap` for k given pairs: (fp_a[i], vel_a[i]) against (fp_b[i], vel_b[i]).

    Returns (ttc, gap), each (k,); gap is None when ``with_gap`` is false. A
    caller that needs only some pairs (those within range) evaluates just those.
    """
    x, y = _components(fp_a, fp_b)
    k = x.shape[1] // 2
    vel_a, vel_b = _as_vec(vel_a), _as_vec(vel_b)
    ax, ay, lo, hi = _projections(x, y, k)
    lo_a, hi_a, lo_b, hi_b = lo[:, :k], hi[:, :k], lo[:, k:], hi[:, k:]
    # b's motion as seen from a, projected on each axis: (4, k) closing rates
    s = ax * (vel_b[:, 0] - vel_a[:, 0]) + ay * (vel_b[:, 1] - vel_a[:, 1])
    t_enter, t_leave = _sweep(lo_a, hi_a, lo_b, hi_b, s)  # (k,)
    hit = (t_enter <= t_leave) & (t_leave >= 0.0)
    ttc = np.where(hit, np.maximum(t_enter, 0.0), np.inf)
    ttc = np.where(ttc <= horizon_s, ttc, np.inf)
    if not with_gap:
        return ttc, None
    overlapping = np.logical_and.reduce((lo_b <= hi_a) & (hi_b >= lo_a), axis=0)
    return ttc, np.where(overlapping, 0.0, _disjoint_gap(x, y))


def contact_interval(fp: np.ndarray, vel: np.ndarray, polygon_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """When footprints moving at constant velocity overlap a static convex polygon.

    ``fp`` (n, 4, 2), ``vel`` (n, 2), ``polygon_xy`` (k, 2) the polygon's
    vertices in order. Returns (t_enter, t_leave), each (n,) [s] relative to
    now (negative in the past); t_enter > t_leave where they never overlap,
    and +-inf along a direction the footprint does not move in.
    """
    poly = np.asarray(polygon_xy, dtype=float).reshape(-1, 2)
    axes = polygon_axes(poly)
    n = len(_as_fp(fp))
    return contact_intervals(fp, vel, np.broadcast_to(poly, (n, *poly.shape)), np.broadcast_to(axes, (n, *axes.shape)))


def polygon_axes(polygon_xy: np.ndarray) -> np.ndarray:
    """(k', 2) normals (not normalised) of a polygon's edges, (k, 2) vertices in order; zero-length edges left out."""
    poly = np.asarray(polygon_xy, dtype=float).reshape(-1, 2)
    edges = np.roll(poly, -1, axis=0) - poly
    p_axes = np.stack([-edges[:, 1], edges[:, 0]], axis=-1)
    return p_axes[np.linalg.norm(p_axes, axis=-1) > _EPS]


def contact_intervals(
    fp: np.ndarray, vel: np.ndarray, polygons: np.ndarray, axes: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`contact_interval` with a convex polygon per footprint, all at once.

    ``polygons`` (n, k, 2) are the vertices of footprint i's polygon and
    ``axes`` (n, k', 2) their :func:`polygon_axes`; polygons with fewer
    vertices or axes are padded by repeating one (a repeat changes nothing).
    """
    xy = np.ascontiguousarray(_as_fp(fp).transpose(2, 1, 0))  # (2, 4, n)
    x, y = xy[0], xy[1]
    vel = _as_vec(vel)
    bx, by = _box_axes(x, y)  # (2, n)
    ax = np.concatenate([bx, axes[:, :, 0].T])  # (K, n)
    ay = np.concatenate([by, axes[:, :, 1].T])
    on_fp = x[None] * ax[:, None] + y[None] * ay[:, None]  # (K, 4, n)
    on_poly = polygons[:, :, 0].T[None] * ax[:, None] + polygons[:, :, 1].T[None] * ay[:, None]  # (K, k, n)
    lo_f, hi_f = np.minimum.reduce(on_fp, axis=1), np.maximum.reduce(on_fp, axis=1)
    lo_p, hi_p = np.minimum.reduce(on_poly, axis=1), np.maximum.reduce(on_poly, axis=1)
    s = ax * vel[:, 0] + ay * vel[:, 1]
    return _sweep(lo_p, hi_p, lo_f, hi_f, s)


def _corner_edge_distance(xa: np.ndarray, ya: np.ndarray, xb: np.ndarray, yb: np.ndarray) -> np.ndarray:
    """(k,) smallest distance from a corner of footprint a to an edge of footprint b [m]; corners (4, k)."""
    px, py = xa[:, None], ya[:, None]  # (4 corners, 1, k)
    sx, sy = xb[None], yb[None]  # (1, 4 edges, k) edge starts
    dx, dy = xb[_NEXT][None] - sx, yb[_NEXT][None] - sy  # edge vectors
    wx, wy = px - sx, py - sy
    t = np.clip((wx * dx + wy * dy) / np.maximum(dx * dx + dy * dy, _EPS), 0.0, 1.0)
    ex, ey = wx - t * dx, wy - t * dy  # (4, 4, k)
    return np.sqrt(np.minimum.reduce(ex * ex + ey * ey, axis=(0, 1)))


def pairwise_gap(fp_a: np.ndarray, fp_b: np.ndarray) -> np.ndarray:
    """(n, m) distance between footprints [m]; 0 where they overlap or touch.

    For two disjoint convex polygons the closest points include a corner of
    one of them, so the minimum of every corner-to-edge distance, both ways,
    is exact.
    """
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    i, j = _all_pairs(len(fp_a), len(fp_b))
    return pair_gap(fp_a[i], fp_b[j]).reshape(len(fp_a), len(fp_b))


def pair_gap(fp_a: np.ndarray, fp_b: np.ndarray) -> np.ndarray:
    """(k,) distance between footprints fp_a[i] and fp_b[i] [m]; 0 where they overlap or touch."""
    x, y = _components(fp_a, fp_b)  # once, for both
    return np.where(_overlap(x, y, x.shape[1] // 2), 0.0, _disjoint_gap(x, y))


def _disjoint_gap(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(k,) gap between paired footprints assumed disjoint (corner-to-edge, both ways, in one pass).

    ``x``, ``y`` are the (4, 2k) corners of :func:`_components`.
    """
    k = x.shape[1] // 2
    xs, ys = np.concatenate([x[:, k:], x[:, :k]], axis=1), np.concatenate([y[:, k:], y[:, :k]], axis=1)  # b | a
    d = _corner_edge_distance(x, y, xs, ys)  # (2k,): a's corners to b's edges, then b's to a's
    return np.minimum(d[:k], d[k:])


def closing_speed(xy_a: np.ndarray, vel_a: np.ndarray, xy_b: np.ndarray, vel_b: np.ndarray) -> np.ndarray:
    """(n, m) rate at which the centre distance shrinks [m/s]; positive when closing.

    ``-(dp . dv) / |dp|`` with dp = xy_b - xy_a, dv = vel_b - vel_a; for a
    same-lane car-following pair it equals v_follower - v_leader. NaN where
    the two centres coincide (the direction is undefined).
    """
    xy_a, xy_b, vel_a, vel_b = _as_vec(xy_a), _as_vec(xy_b), _as_vec(vel_a), _as_vec(vel_b)
    i, j = _all_pairs(len(xy_a), len(xy_b))
    return pair_closing_speed(xy_a[i], vel_a[i], xy_b[j], vel_b[j]).reshape(len(xy_a), len(xy_b))


def pair_closing_speed(xy_a: np.ndarray, vel_a: np.ndarray, xy_b: np.ndarray, vel_b: np.ndarray) -> np.ndarray:
    """(k,) :func:`closing_speed` of k given pairs, (xy_a[i], vel_a[i]) and (xy_b[i], vel_b[i])."""
    dp = (_as_vec(xy_b) - _as_vec(xy_a)).T  # (2, k)
    dv = (_as_vec(vel_b) - _as_vec(vel_a)).T
    dist = np.sqrt(dp[0] * dp[0] + dp[1] * dp[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        out = -(dp[0] * dv[0] + dp[1] * dv[1]) / dist
    return np.where(dist > _EPS, out, np.nan)


def drac(closing: np.ndarray, gap: np.ndarray) -> np.ndarray:
    """Deceleration rate to avoid a crash [m/s^2]: closing^2 / (2 gap).

    Defined only where the pair is closing (closing > 0) and apart (gap > 0);
    NaN elsewhere. A gap of 0 means the footprints already touch: that is a
    collision (TTC 0), not a finite deceleration, so it is NaN here rather
    than infinite, and the collision is counted by the tracker instead.
    """
    closing = np.asarray(closing, dtype=float)
    gap = np.asarray(gap, dtype=float)
    ok = (closing > 0) & (gap > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ok, closing**2 / (2.0 * gap), np.nan)


def _as_fp(fp: np.ndarray) -> np.ndarray:
    return np.asarray(fp, dtype=float).reshape(-1, 4, 2)


def _as_vec(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float).reshape(-1, 2)
