"""Sensor noise, latency rounding and the perception delay line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from v2i2v.perception import LatencyBuffer, cav_report, detect, effective_latency_s, latency_steps, onboard_lidar
from v2i2v.world import Kind


@pytest.fixture
def scene(make_users):
    return make_users([
        ("cav1", Kind.CAR, 0.0, 0.0, 0.0, True),
        ("a", Kind.CAR, 10.0, 0.0, 3.1),
        ("b", Kind.PEDESTRIAN, 5.0, 5.0, 0.0),
        ("c", Kind.BICYCLE, -5.0, 5.0, 1.0),
    ], time_s=2.5)


NOISY = onboard_lidar(pos_noise_std_m=0.3, speed_noise_std_mps=0.5, heading_noise_std_rad=0.1)


def test_no_noise_when_std_is_zero(scene):
    seen = detect(scene, np.array([False, True, True, False]), onboard_lidar())
    assert seen.ids == ("a", "b")
    np.testing.assert_array_equal(seen.xy, scene.xy[[1, 2]])
    np.testing.assert_array_equal(seen.speed, scene.speed[[1, 2]])
    np.testing.assert_array_equal(seen.heading, scene.heading[[1, 2]])
    assert seen.time_s == 2.5


def test_noise_is_seeded_reproducible_and_keeps_class_and_size(scene):
    visible = np.array([False, True, True, True])
    one = detect(scene, visible, NOISY, np.random.default_rng(7))
    two = detect(scene, visible, NOISY, np.random.default_rng(7))
    other = detect(scene, visible, NOISY, np.random.default_rng(8))
    np.testing.assert_array_equal(one.xy, two.xy)
    np.testing.assert_array_equal(one.speed, two.speed)
    np.testing.assert_array_equal(one.heading, two.heading)
    assert not np.allclose(one.xy, other.xy)
    assert not np.allclose(one.xy, scene.xy[1:])
    assert np.all(one.speed >= 0) and np.all(np.abs(one.heading) <= math.pi)
    np.testing.assert_array_equal(one.kind, scene.kind[1:])
    np.testing.assert_array_equal(one.length, scene.length[1:])
    np.testing.assert_array_equal(one.width, scene.width[1:])
    assert one.lane == scene.lane[1:]


def test_noise_needs_a_generator(scene):
    with pytest.raises(ValueError, match="Generator"):
        detect(scene, np.ones(4, dtype=bool), NOISY)


def test_cav_report_holds_its_own_exact_state(scene):
    report = cav_report(scene, "cav1", np.array([False, True, False, False]), NOISY, np.random.default_rng(0))
    assert report.ids == ("cav1", "a")
    np.testing.assert_array_equal(report.xy[0], scene.xy[0])
    assert report.speed[0] == scene.speed[0]
    assert not np.allclose(report.xy[1], scene.xy[1])


def test_latency_rounds_half_up_to_whole_steps():
    assert latency_steps(0.0288, 0.05) == 1  # the paper's 28.8 ms at a 0.05 s step
    assert effective_latency_s(0.0288, 0.05) == pytest.approx(0.05)
    assert latency_steps(0.024, 0.05) == 0
    assert latency_steps(0.025, 0.05) == 1  # exactly half a step rounds up
    assert latency_steps(0.075, 0.05) == 2  # 1.4999999... in floating point is still half
    assert latency_steps(0.0288, 0.01) == 3
    assert latency_steps(0.0, 0.05) == 0
    with pytest.raises(ValueError):
        latency_steps(0.03, 0.0)
    with pytest.raises(ValueError):
        latency_steps(-0.01, 0.05)


def test_delay_line_returns_the_snapshot_sensed_latency_earlier(scene):
    from dataclasses import replace

    step, buffer = 0.05, LatencyBuffer(0.0288, 0.05)
    assert buffer.delay_s == pytest.approx(0.05)
    t, got = 0.0, {}
    for k in range(10):  # perception every other step (0.1 s), time accumulated in floats
        if k % 2 == 0:
            buffer.push(replace(scene, time_s=t))
        snap = buffer.get(t)
        got[k] = None if snap is None else snap.time_s
        t += step
    assert got[0] is None
    assert got[1] == pytest.approx(0.0)
    assert got[2] == pytest.approx(0.0)  # the 0.1 s snapshot is not due before 0.15 s
    assert got[3] == pytest.approx(0.1)
    assert got[8] == pytest.approx(0.3) and got[9] == pytest.approx(0.4)
    assert len(buffer) <= 2


def test_delay_line_zero_latency_and_order(scene):
    buffer = LatencyBuffer(0.0, 0.05)
    buffer.push("x", time_s=1.0)
    assert buffer.get(1.0) == "x"
    with pytest.raises(ValueError, match="backwards"):
        buffer.push("y", time_s=0.5)
