"""Pairwise surrogate-safety geometry on oriented-rectangle footprints, all pairs at once.

Every function takes two sets of road users, ``a`` (n of them) and ``b`` (m),
and returns an (n, m) matrix. Footprints are (k, 4, 2) corner arrays as
:func:`v2i2v.world.footprints` builds them (any convex quadrilateral works);
velocities are (k, 2) vectors [m/s]. Motion is extrapolated at constant
velocity, translation only (headings do not turn).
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
    """Both footprints projected on the four candidate separating axes of each pair.

    Returns (axes, lo_a, hi_a, lo_b, hi_b): axes (n, m, 4, 2); the rest (n, m, 4).
    Axes 0-1 are a's box axes, 2-3 are b's.
    """
    n, m = len(fp_a), len(fp_b)
    ax_a = _edge_normals(fp_a)  # (n, 2, 2)
    ax_b = _edge_normals(fp_b)  # (m, 2, 2)
    # a on its own axes and on b's; b likewise.  (corners (k, 4, 2) . axes (k', 2, 2) -> (.., 2, 4))
    a_on_a = np.einsum("ncd,nkd->nkc", fp_a, ax_a)  # (n, 2, 4)
    b_on_b = np.einsum("mcd,mkd->mkc", fp_b, ax_b)  # (m, 2, 4)
    b_on_a = np.einsum("mcd,nkd->nmkc", fp_b, ax_a)  # (n, m, 2, 4)
    a_on_b = np.einsum("ncd,mkd->nmkc", fp_a, ax_b)  # (n, m, 2, 4)
    lo_a = np.concatenate([np.broadcast_to(a_on_a.min(-1)[:, None], (n, m, 2)), a_on_b.min(-1)], axis=2)
    hi_a = np.concatenate([np.broadcast_to(a_on_a.max(-1)[:, None], (n, m, 2)), a_on_b.max(-1)], axis=2)
    lo_b = np.concatenate([b_on_a.min(-1), np.broadcast_to(b_on_b.min(-1)[None], (n, m, 2))], axis=2)
    hi_b = np.concatenate([b_on_a.max(-1), np.broadcast_to(b_on_b.max(-1)[None], (n, m, 2))], axis=2)
    axes = np.concatenate(
        [np.broadcast_to(ax_a[:, None], (n, m, 2, 2)), np.broadcast_to(ax_b[None], (n, m, 2, 2))], axis=2
    )
    return axes, lo_a, hi_a, lo_b, hi_b


def pairwise_overlap(fp_a: np.ndarray, fp_b: np.ndarray) -> np.ndarray:
    """(n, m) bool, the footprints overlap or touch now (separating-axis test)."""
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    _, lo_a, hi_a, lo_b, hi_b = _projections(fp_a, fp_b)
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
    after ``horizon_s``. Exact for convex footprints: by the separating-axis
    theorem two convex polygons overlap exactly when their projections overlap
    on every edge normal, so the overlap time is the intersection over the four
    axes of the per-axis overlap intervals.
    """
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    vel_a = np.asarray(vel_a, dtype=float).reshape(-1, 2)
    vel_b = np.asarray(vel_b, dtype=float).reshape(-1, 2)
    axes, lo_a, hi_a, lo_b, hi_b = _projections(fp_a, fp_b)
    rel_v = vel_b[None, :, :] - vel_a[:, None, :]  # (n, m, 2): b's motion as seen from a
    s = np.einsum("nmkd,nmd->nmk", axes, rel_v)  # (n, m, 4) projected closing rate
    moving = np.abs(s) > _EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        # b's interval [lo_b + s t, hi_b + s t] meets [lo_a, hi_a] for t between these two roots
        t1 = (lo_a - hi_b) / s
        t2 = (hi_a - lo_b) / s
    overlap_now = (lo_b <= hi_a) & (hi_b >= lo_a)
    enter = np.where(moving, np.minimum(t1, t2), np.where(overlap_now, -np.inf, np.inf))
    leave = np.where(moving, np.maximum(t1, t2), np.where(overlap_now, np.inf, -np.inf))
    t_enter = enter.max(axis=-1)  # (n, m)
    t_leave = leave.min(axis=-1)
    hit = (t_enter <= t_leave) & (t_leave >= 0.0)
    ttc = np.where(hit, np.maximum(t_enter, 0.0), np.inf)
    return np.where(ttc <= horizon_s, ttc, np.inf)


def _point_segment_distance(p: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    """Distance of points p (..., 2) to segments s0-s1 (..., 2), broadcast."""
    d = s1 - s0
    dd = np.einsum("...d,...d->...", d, d)
    t = np.clip(np.einsum("...d,...d->...", p - s0, d) / np.maximum(dd, _EPS), 0.0, 1.0)
    return np.linalg.norm(p - (s0 + t[..., None] * d), axis=-1)


def pairwise_gap(fp_a: np.ndarray, fp_b: np.ndarray) -> np.ndarray:
    """(n, m) distance between footprints [m]; 0 where they overlap or touch.

    For two disjoint convex polygons the closest points include a corner of
    one of them, so the minimum of every corner-to-edge distance, both ways,
    is exact.
    """
    fp_a, fp_b = _as_fp(fp_a), _as_fp(fp_b)
    ea0, ea1 = fp_a, np.roll(fp_a, -1, axis=1)  # (n, 4, 2) edge starts and ends
    eb0, eb1 = fp_b, np.roll(fp_b, -1, axis=1)
    # corners of a (n, 1, 4, 1, 2) against edges of b (1, m, 1, 4, 2) -> (n, m, 4, 4)
    d_ab = _point_segment_distance(fp_a[:, None, :, None], eb0[None, :, None], eb1[None, :, None])
    d_ba = _point_segment_distance(fp_b[None, :, :, None], ea0[:, None, None], ea1[:, None, None])
    gap = np.minimum(d_ab.min(axis=(2, 3)), d_ba.min(axis=(2, 3)))
    return np.where(pairwise_overlap(fp_a, fp_b), 0.0, gap)


def closing_speed(xy_a: np.ndarray, vel_a: np.ndarray, xy_b: np.ndarray, vel_b: np.ndarray) -> np.ndarray:
    """(n, m) rate at which the centre distance shrinks [m/s]; positive when closing.

    ``-(dp . dv) / |dp|`` with dp = xy_b - xy_a, dv = vel_b - vel_a; for a
    same-lane car-following pair it equals v_follower - v_leader. NaN where
    the two centres coincide (the direction is undefined).
    """
    xy_a = np.asarray(xy_a, dtype=float).reshape(-1, 2)
    xy_b = np.asarray(xy_b, dtype=float).reshape(-1, 2)
    dp = xy_b[None] - xy_a[:, None]  # (n, m, 2)
    dv = np.asarray(vel_b, dtype=float).reshape(-1, 2)[None] - np.asarray(vel_a, dtype=float).reshape(-1, 2)[:, None]
    dist = np.linalg.norm(dp, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = -np.einsum("nmd,nmd->nm", dp, dv) / dist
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
