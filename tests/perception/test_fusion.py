"""RSU-side fusion of its own detections with the CAVs' reports."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from v2i2v.perception import fuse, fuse_with_times
from v2i2v.world import SIGNAL_RIGHT, Kind, RoadUsers


def test_fusion_dedups_by_id_and_keeps_the_freshest(make_users):
    rsu = make_users([("b", Kind.CAR, 1.0, 0.0, 0.0), ("a", Kind.PEDESTRIAN, 2.0, 0.0, 0.0)], time_s=1.0)
    late = make_users([("cav1", Kind.CAR, 9.0, 0.0, 0.0, True), ("b", Kind.CAR, 1.5, 0.0, 0.0),
                       ("c", Kind.BICYCLE, 3.0, 0.0, 0.0)], time_s=0.95)
    tie = make_users([("cav2", Kind.CAR, 8.0, 0.0, 0.0, True), ("a", Kind.PEDESTRIAN, 2.5, 0.0, 0.0)], time_s=1.0)
    fresh = make_users([("cav3", Kind.CAR, 7.0, 0.0, 0.0, True), ("c", Kind.BICYCLE, 3.3, 0.0, 0.0)], time_s=1.05)

    fused, times = fuse_with_times(rsu, [late, tie, fresh])
    assert fused.ids == ("a", "b", "c", "cav1", "cav2", "cav3")  # sorted; every reporting CAV included
    x = dict(zip(fused.ids, fused.xy[:, 0]))
    assert x["a"] == 2.0  # tie in time: the RSU's own detection wins
    assert x["b"] == 1.0  # the RSU's is fresher than the late report
    assert x["c"] == 3.3  # the freshest report wins
    np.testing.assert_allclose(times, [1.0, 1.0, 1.05, 0.95, 1.0, 1.05])
    assert fused.time_s == pytest.approx(1.05)
    assert fused.is_cav.tolist() == [False, False, False, True, True, True]
    assert fused.kind.tolist() == [Kind.PEDESTRIAN, Kind.CAR, Kind.BICYCLE, Kind.CAR, Kind.CAR, Kind.CAR]
    assert fused.lane == ("lane_a", "lane_b", "lane_c", "lane_cav1", "lane_cav2", "lane_cav3")
    assert fuse(rsu, [late, tie, fresh]).ids == fused.ids


def test_fusion_of_nothing_and_of_unlabelled_reports(make_users):
    assert len(fuse(RoadUsers.empty(2.0), [])) == 0
    assert fuse(RoadUsers.empty(2.0), []).time_s == 2.0
    rsu = make_users([("a", Kind.CAR, 0.0, 0.0, 0.0)], time_s=1.0)
    bare = make_users([("z", Kind.CAR, 0.0, 0.0, 0.0)], time_s=1.0)
    bare = RoadUsers(bare.time_s, bare.ids, bare.kind, bare.is_cav, bare.xy, bare.heading, bare.speed,
                     bare.accel, bare.length, bare.width)  # no lane labels
    fused = fuse(rsu, [RoadUsers.empty(1.0), bare])
    assert fused.ids == ("a", "z")
    assert fused.lane == ("lane_a", "")
    assert fused.lane_pos[0] == 0.0 and np.isnan(fused.lane_pos[1])
    assert len(fused.signals) == 0  # nobody saw a signal


def test_fusion_keeps_turn_signals_and_marks_the_unseen_unknown(make_users):
    rsu = make_users([("a", Kind.CAR, 0.0, 0.0, 0.0), ("b", Kind.CAR, 5.0, 0.0, 0.0)], time_s=1.0)
    rsu = dataclasses.replace(rsu, signals=np.array([SIGNAL_RIGHT, 0]))
    report = make_users([("c", Kind.CAR, 9.0, 0.0, 0.0)], time_s=1.0)  # a report without signals
    fused = fuse(rsu, [report])
    assert fused.ids == ("a", "b", "c")
    assert fused.signals.tolist() == [SIGNAL_RIGHT, 0, -1]
    assert fused.subset([2, 0]).signals.tolist() == [-1, SIGNAL_RIGHT]
