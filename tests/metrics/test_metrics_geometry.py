"""Pairwise TTC, gap, closing speed and DRAC against hand-computed answers."""

import math

import numpy as np
import pytest
import shapely

from v2i2v.metrics.geometry import (
    closing_speed,
    contact_interval,
    contact_intervals,
    drac,
    pair_closing_speed,
    pair_gap,
    pair_ttc_and_gap,
    pairwise_gap,
    pairwise_overlap,
    pairwise_ttc,
    pairwise_ttc_and_gap,
    polygon_axes,
)
from v2i2v.world import footprints


def boxes(*specs):
    """Footprints and velocities of (x, y, heading, length, width, speed) boxes moving along their heading."""
    a = np.array(specs, dtype=float).reshape(-1, 6)
    fp = footprints(a[:, :2], a[:, 2], a[:, 3], a[:, 4])
    vel = a[:, 5:6] * np.stack([np.cos(a[:, 2]), np.sin(a[:, 2])], axis=1)
    return fp, vel, a[:, :2]


def test_head_on():
    # 4 m cars, centres 20 m apart, 10 m/s each towards the other: gap 16 m, closing 20 m/s
    fa, va, xa = boxes((0, 0, 0, 4, 2, 10))
    fb, vb, xb = boxes((20, 0, math.pi, 4, 2, 10))
    assert pairwise_gap(fa, fb)[0, 0] == pytest.approx(16.0)
    assert pairwise_ttc(fa, va, fb, vb)[0, 0] == pytest.approx(0.8)
    assert closing_speed(xa, va, xb, vb)[0, 0] == pytest.approx(20.0)
    assert drac(20.0, 16.0) == pytest.approx(20.0**2 / 32.0)


def test_following_pair():
    # follower at 15 m/s, leader 20 m ahead at 10 m/s: gap 16 m, TTC 16/5, DRAC 5^2/(2*16)
    ff, vf, xf = boxes((0, 0, 0, 4, 2, 15))
    fl, vl, xl = boxes((20, 0, 0, 4, 2, 10))
    assert pairwise_ttc(ff, vf, fl, vl)[0, 0] == pytest.approx(3.2)
    assert pairwise_ttc(fl, vl, ff, vf)[0, 0] == pytest.approx(3.2)  # symmetric
    c = closing_speed(xf, vf, xl, vl)[0, 0]
    assert c == pytest.approx(5.0)
    assert drac(c, pairwise_gap(ff, fl)[0, 0]) == pytest.approx(25.0 / 32.0)


def test_perpendicular_crossing():
    # A eastbound: x in [-22+10t, -18+10t], y in [-1, 1]; B northbound: x in [-1, 1], y in [-14+5t, -10+5t]
    # x-overlap for t in [1.7, 2.3], y-overlap for t in [1.8, 3.0] -> TTC 1.8
    fa, va, _ = boxes((-20, 0, 0, 4, 2, 10))
    fb, vb, _ = boxes((0, -12, math.pi / 2, 4, 2, 5))
    assert pairwise_ttc(fa, va, fb, vb)[0, 0] == pytest.approx(1.8)
    # B 3 m further back: y-overlap only from t = 2.4, after A has passed -> never
    fb2, vb2, _ = boxes((0, -15, math.pi / 2, 4, 2, 5))
    assert pairwise_ttc(fa, va, fb2, vb2)[0, 0] == math.inf


def test_already_overlapping():
    fa, va, _ = boxes((0, 0, 0, 4, 2, 0))
    fb, vb, _ = boxes((3, 0.5, 0.3, 4, 2, 5))
    assert pairwise_overlap(fa, fb)[0, 0]
    assert pairwise_ttc(fa, va, fb, vb)[0, 0] == 0.0
    assert pairwise_gap(fa, fb)[0, 0] == 0.0
    assert math.isnan(drac(3.0, 0.0))


def test_never_meeting():
    # side by side on adjacent lanes at the same speed; and a leader pulling away
    fa, va, xa = boxes((0, 0, 0, 4, 2, 10))
    fb, vb, xb = boxes((0, 3.5, 0, 4, 2, 10), (10, 0, 0, 4, 2, 12))
    assert np.all(pairwise_ttc(fa, va, fb, vb) == math.inf)
    assert closing_speed(xa, va, xb, vb)[0, 1] == pytest.approx(-2.0)
    assert np.all(np.isnan(drac(closing_speed(xa, va, xb, vb), pairwise_gap(fa, fb))))


def test_horizon():
    ff, vf, _ = boxes((0, 0, 0, 4, 2, 11))
    fl, vl, _ = boxes((24, 0, 0, 4, 2, 10))  # gap 20 m, closing 1 m/s -> 20 s
    assert pairwise_ttc(ff, vf, fl, vl)[0, 0] == pytest.approx(20.0)
    assert pairwise_ttc(ff, vf, fl, vl, horizon_s=10.0)[0, 0] == math.inf


def test_rotated_boxes():
    # a 2x2 square turned 45 deg reaches x = sqrt(2); an axis-aligned 2x2 square at x = 5 starts at x = 4
    fa, va, _ = boxes((0, 0, math.pi / 4, 2, 2, 0))
    fb, vb, _ = boxes((5, 0, math.pi, 2, 2, 1))  # moving towards -x at 1 m/s
    assert pairwise_gap(fa, fb)[0, 0] == pytest.approx(4 - math.sqrt(2))
    assert pairwise_ttc(fa, va, fb, vb)[0, 0] == pytest.approx(4 - math.sqrt(2))
    # two 4 m boxes on a line at 30 deg, 10 m apart: gap 6 m, closing 2 m/s -> 3 s
    h = math.radians(30)
    fa, va, _ = boxes((0, 0, h, 4, 2, 2))
    fb, vb, _ = boxes((10 * math.cos(h), 10 * math.sin(h), h, 4, 2, 0))
    assert pairwise_gap(fa, fb)[0, 0] == pytest.approx(6.0)
    assert pairwise_ttc(fa, va, fb, vb)[0, 0] == pytest.approx(3.0)


def test_corner_to_corner_gap():
    fa, _, _ = boxes((0, 0, 0, 2, 2, 0))
    fb, _, _ = boxes((3, 3, 0, 2, 2, 0))
    assert pairwise_gap(fa, fb)[0, 0] == pytest.approx(math.sqrt(2))


def test_matrices_match_shapely_and_pairwise_answers():
    rng = np.random.default_rng(0)
    n, m = 7, 9
    a = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-np.pi, np.pi, n),
                         rng.uniform(1, 5, n), rng.uniform(0.5, 2.5, n), rng.uniform(0, 15, n)])
    b = np.column_stack([rng.uniform(-20, 20, (m, 2)), rng.uniform(-np.pi, np.pi, m),
                         rng.uniform(1, 5, m), rng.uniform(0.5, 2.5, m), rng.uniform(0, 15, m)])
    fa, va, _ = boxes(*a)
    fb, vb, _ = boxes(*b)
    gap = pairwise_gap(fa, fb)
    ttc = pairwise_ttc(fa, va, fb, vb)
    assert gap.shape == ttc.shape == (n, m)
    pa, pb = shapely.polygons(fa), shapely.polygons(fb)
    np.testing.assert_allclose(gap, shapely.distance(pa[:, None], pb[None, :]), atol=1e-9)
    hits = 0
    for i in range(n):
        for j in range(m):
            t = ttc[i, j]
            if not np.isfinite(t) or t == 0:
                continue
            hits += 1
            moved = lambda s: shapely.distance(  # noqa: E731
                shapely.polygons(fa[i] + va[i] * s), shapely.polygons(fb[j] + vb[j] * s))
            assert moved(t) == pytest.approx(0.0, abs=1e-6)
            assert moved(t - 1e-3) > 0
    assert hits > 0


def test_empty_sets():
    fb, vb, xb = boxes((0, 0, 0, 4, 2, 1), (5, 0, 0, 4, 2, 1))
    none = np.zeros((0, 4, 2))
    assert pairwise_ttc(none, np.zeros((0, 2)), fb, vb).shape == (0, 2)
    assert pairwise_gap(fb, none).shape == (2, 0)
    assert closing_speed(np.zeros((0, 2)), np.zeros((0, 2)), xb, vb).shape == (0, 2)


def test_coincident_centres_have_no_closing_speed():
    assert math.isnan(closing_speed([[0, 0]], [[1, 0]], [[0, 0]], [[0, 0]])[0, 0])


def test_contact_interval_with_a_square_area():
    # a 4x2 box eastbound at 10 m/s, centre x = -10; area x in [-1, 1]: enters at 0.7 s, leaves at 1.3 s
    fp, vel, _ = boxes((-10, 0, 0, 4, 2, 10))
    area = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    t_in, t_out = contact_interval(fp, vel, area)
    assert t_in[0] == pytest.approx(0.7)
    assert t_out[0] == pytest.approx(1.3)


def test_pair_functions_equal_the_matrices_at_their_pairs():
    # the tracker evaluates only the pairs in range: the same numbers, bit for bit
    rng = np.random.default_rng(1)
    specs = np.column_stack([rng.uniform(-30, 30, (12, 2)), rng.uniform(-np.pi, np.pi, 12),
                             rng.uniform(0.4, 12, 12), rng.uniform(0.4, 2.5, 12), rng.uniform(0, 15, 12)])
    fp, vel, xy = boxes(*specs)
    ttc, gap = pairwise_ttc_and_gap(fp[:5], vel[:5], fp, vel, 10.0)
    closing = closing_speed(xy[:5], vel[:5], xy, vel)
    i, j = np.nonzero(rng.random((5, 12)) < 0.5)
    t, g = pair_ttc_and_gap(fp[i], vel[i], fp[j], vel[j], 10.0)
    np.testing.assert_array_equal(t, ttc[i, j])
    np.testing.assert_array_equal(g, gap[i, j])
    np.testing.assert_array_equal(pair_gap(fp[i], fp[j]), gap[i, j])
    np.testing.assert_array_equal(pair_closing_speed(xy[i], vel[i], xy[j], vel[j]), closing[i, j])
    assert pair_ttc_and_gap(fp[i], vel[i], fp[j], vel[j], with_gap=False)[1] is None
    empty = pair_ttc_and_gap(np.zeros((0, 4, 2)), np.zeros((0, 2)), np.zeros((0, 4, 2)), np.zeros((0, 2)))
    assert empty[0].shape == empty[1].shape == (0,)


def test_contact_intervals_with_padded_polygons_match_one_polygon_at_a_time():
    fp, vel, _ = boxes((-10, 0, 0, 4, 2, 10), (0, -8, math.pi / 2, 4, 2, 5), (3, 3, 0.4, 4, 2, 0))
    square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float)  # closed, like a shapely ring
    hexagon = np.array([[2 * math.cos(a), 2 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 7)[:-1]])
    polys = [square, hexagon, square + 2.0]
    k = max(len(p) for p in polys)
    axes = [polygon_axes(p) for p in polys]
    ka = max(len(a) for a in axes)
    pad = lambda a, n: np.concatenate([a, np.repeat(a[-1:], n - len(a), axis=0)])  # noqa: E731
    t_in, t_out = contact_intervals(fp, vel, np.stack([pad(p, k) for p in polys]), np.stack([pad(a, ka) for a in axes]))
    for r, poly in enumerate(polys):
        one_in, one_out = contact_interval(fp[r:r + 1], vel[r:r + 1], poly)
        assert (t_in[r], t_out[r]) == (one_in[0], one_out[0])
    assert len(polygon_axes(square)) == 4  # the closing point's zero-length edge is left out
