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
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12


def _edge_normals(fp: np.ndarray) -> np.ndarray:
    """(k, 2, 2) unit normals of the first two edges of each quadrilateral (the box's two axes)."""
    edges = fp[:, 1:3] - fp[:, 0:2]  # (k, 2, 2): edges 0->1 and 1->2
    normals = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)
    norm = np.linalg.norm(normals, axis=-1, keepdims=True)
    return normals / np.maximum(norm, _EPS)


def _projections(fp_a: np.ndarray, fp_b: np.ndarray) -> tuple[np.ndarray, ...]:
    """Both footprints of each pair projected on the pair's four candidate separating axes.

    ``fp_a`` and ``fp_b`` are (k, 4, 2), pair i being (fp_a[i], fp_b[i]). Returns
    (axes, lo_a, hi_a, lo_b, hi_b): axes (k, 4, 2); the rest (k, 4). Axes 0-1
    are a's box axes, 2-3 are b's.
    """
    axes = np.concatenate([_edge_normals(fp_a), _edge_normals(fp_b)], axis=1)  # (k, 4, 2)
    on_a = _dot(fp_a[:, None], axes[:, :, None])  # (k, 4 axes, 4 corners)
    on_b = _dot(fp_b[:, None], axes[:, :, None])
    return axes, on_a.min(-1), on_a.max(-1), on_b.min(-1), on_b.max(-1)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot product over the last (x, y) axis, broadcasting the rest."""
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]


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
    _, lo_a, hi_a, lo_b, hi_b = _projections(_as_fp(fp_a), _as_fp(fp_b))
    return np.all((lo_b <= hi_a) & (hi_b >= lo_a), axis=-1)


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
    vel_a = np.asarray(vel_a, dtype=float).reshape(-1, 2)
    vel_b = np.asarray(vel_b, dtype=float).reshape(-1, 2)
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
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    vel_a = np.asarray(vel_a, dtype=float).reshape(-1, 2)
    vel_b = np.asarray(vel_b, dtype=float).reshape(-1, 2)
    axes, lo_a, hi_a, lo_b, hi_b = _projections(fp_a, fp_b)
    rel_v = vel_b - vel_a  # (k, 2): b's motion as seen from a
    s = _dot(axes, rel_v[:, None])  # (k, 4) projected closing rate
    moving = np.abs(s) > _EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        # b's interval [lo_b + s t, hi_b + s t] meets [lo_a, hi_a] for t between these two roots
        t1 = (lo_a - hi_b) / s
        t2 = (hi_a - lo_b) / s
    overlap_axis = (lo_b <= hi_a) & (hi_b >= lo_a)
    enter = np.where(moving, np.minimum(t1, t2), np.where(overlap_axis, -np.inf, np.inf))
    leave = np.where(moving, np.maximum(t1, t2), np.where(overlap_axis, np.inf, -np.inf))
    t_enter = enter.max(axis=-1)  # (k,)
    t_leave = leave.min(axis=-1)
    hit = (t_enter <= t_leave) & (t_leave >= 0.0)
    ttc = np.where(hit, np.maximum(t_enter, 0.0), np.inf)
    ttc = np.where(ttc <= horizon_s, ttc, np.inf)
    if not with_gap:
        return ttc, None
    return ttc, np.where(overlap_axis.all(axis=-1), 0.0, _disjoint_gap(fp_a, fp_b))


def contact_interval(fp: np.ndarray, vel: np.ndarray, polygon_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """When footprints moving at constant velocity overlap a static convex polygon.

    ``fp`` (n, 4, 2), ``vel`` (n, 2), ``polygon_xy`` (k, 2) the polygon's
    vertices in order. Returns (t_enter, t_leave), each (n,) [s] relative to
    now (negative in the past); t_enter > t_leave where they never overlap,
    and +-inf along a direction the footprint does not move in.
    """
    fp = _as_fp(fp)
    vel = np.asarray(vel, dtype=float).reshape(-1, 2)
    poly = np.asarray(polygon_xy, dtype=float).reshape(-1, 2)
    edges = np.roll(poly, -1, axis=0) - poly
    p_axes = np.stack([-edges[:, 1], edges[:, 0]], axis=-1)
    p_axes = p_axes[np.linalg.norm(p_axes, axis=-1) > _EPS]  # (k', 2)
    axes = np.concatenate([_edge_normals(fp), np.broadcast_to(p_axes, (len(fp),) + p_axes.shape)], axis=1)
    on_fp = np.einsum("ncd,nkd->nkc", fp, axes)  # (n, K, 4)
    on_poly = np.einsum("cd,nkd->nkc", poly, axes)  # (n, K, k)
    lo_f, hi_f = on_fp.min(-1), on_fp.max(-1)
    lo_p, hi_p = on_poly.min(-1), on_poly.max(-1)
    s = np.einsum("nkd,nd->nk", axes, vel)
    moving = np.abs(s) > _EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo_p - hi_f) / s
        t2 = (hi_p - lo_f) / s
    overlap_now = (lo_f <= hi_p) & (hi_f >= lo_p)
    enter = np.where(moving, np.minimum(t1, t2), np.where(overlap_now, -np.inf, np.inf))
    leave = np.where(moving, np.maximum(t1, t2), np.where(overlap_now, np.inf, -np.inf))
    return enter.max(axis=-1), leave.min(axis=-1)


def _corner_edge_distance(fp_a: np.ndarray, fp_b: np.ndarray) -> np.ndarray:
    """(k,) smallest distance from a corner of fp_a[i] to an edge of fp_b[i] [m]."""
    px, py = fp_a[:, :, None, 0], fp_a[:, :, None, 1]  # (k, 4, 1)
    sx, sy = fp_b[:, None, :, 0], fp_b[:, None, :, 1]  # (k, 1, 4) edge starts
    nxt = np.roll(fp_b, -1, axis=1)
    dx, dy = nxt[:, None, :, 0] - sx, nxt[:, None, :, 1] - sy  # edge vectors
    wx, wy = px - sx, py - sy
    t = np.clip((wx * dx + wy * dy) / np.maximum(dx * dx + dy * dy, _EPS), 0.0, 1.0)
    ex, ey = wx - t * dx, wy - t * dy  # (k, 4, 4)
    return np.sqrt((ex * ex + ey * ey).min(axis=(1, 2)))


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
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    return np.where(pair_overlap(fp_a, fp_b), 0.0, _disjoint_gap(fp_a, fp_b))


def _disjoint_gap(fp_a: np.ndarray, fp_b: np.ndarray) -> np.ndarray:
    """(k,) gap between paired footprints assumed disjoint (corner-to-edge, both ways)."""
    return np.minimum(_corner_edge_distance(fp_a, fp_b), _corner_edge_distance(fp_b, fp_a))


def closing_speed(xy_a: np.ndarray, vel_a: np.ndarray, xy_b: np.ndarray, vel_b: np.ndarray) -> np.ndarray:
    """(n, m) rate at which the centre distance shrinks [m/s]; positive when closing.

    ``-(dp . dv) / |dp|`` with dp = xy_b - xy_a, dv = vel_b - vel_a; for a
    same-lane car-following pair it equals v_follower - v_leader. NaN where
    the two centres coincide (the direction is undefined).
    """
    xy_a = np.asarray(xy_a, dtype=float).reshape(-1, 2)
    xy_b = np.asarray(xy_b, dtype=float).reshape(-1, 2)
    vel_a = np.asarray(vel_a, dtype=float).reshape(-1, 2)
    vel_b = np.asarray(vel_b, dtype=float).reshape(-1, 2)
    i, j = _all_pairs(len(xy_a), len(xy_b))
    return pair_closing_speed(xy_a[i], vel_a[i], xy_b[j], vel_b[j]).reshape(len(xy_a), len(xy_b))


def pair_closing_speed(xy_a: np.ndarray, vel_a: np.ndarray, xy_b: np.ndarray, vel_b: np.ndarray) -> np.ndarray:
    """(k,) :func:`closing_speed` of k given pairs, (xy_a[i], vel_a[i]) and (xy_b[i], vel_b[i])."""
    dp = np.asarray(xy_b, dtype=float).reshape(-1, 2) - np.asarray(xy_a, dtype=float).reshape(-1, 2)  # (k, 2)
    dv = np.asarray(vel_b, dtype=float).reshape(-1, 2) - np.asarray(vel_a, dtype=float).reshape(-1, 2)
    dist = np.linalg.norm(dp, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = -_dot(dp, dv) / dist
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
