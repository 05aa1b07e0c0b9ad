"""Scripted SUMO scenarios with known answers, and SUMO's own device.ssm beside the tracker.

Each scenario runs once (module fixtures) with the SSM device on every
vehicle; the tracker follows the CAV (type "cav") the way the runner will:
start on departure, update after every step, finish on arrival (SUMO lists a
vehicle it removed after a collision among the arrived ones too).

How SSM's definitions line up with ours (SSM_Device docs and MSDevice_SSM.cpp):

- Following: SSM's space gap is the leader's back bumper minus the follower's
  front bumper, along the lane, minGap *not* included; TTC = gap / dv and
  DRAC = dv^2 / (2 gap). On a straight lane our footprint gap and centre
  closing speed are the same quantities, so the values agree to SSM's output
  precision (``--precision 6``).
- Crossing: SSM's conflict area is the crossing point of the two lanes' centre
  lines widened by each vehicle's width (entry: front bumper reaches the
  crossing point less half the foe's width; exit: back bumper passes it plus
  half the foe's width), with entry and exit interpolated inside the step.
  Ours is the overlap of the two internal lanes' areas (lane buffered by half
  its width). The two coincide when vehicle width = lane width, which these
  nets use (2.0 m); PET then agrees, with both placing events inside the step.
- SSM labels the state reached by the step [t, t + dt] with time t; libsumo's
  clock (and ours) reads t + dt after that step. Event *times* differ by one
  step; TTC, DRAC and PET values do not.
- Crossing TTC and DRAC are defined differently in SSM (from the distance to
  the conflict entry, and only if the leader's estimated exit is later than the
  follower's entry); here neither predicts a collision (SSM: no TTC; ours: inf).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from metric_scenarios import (
    VEH_LENGTH_M,
    conflict_area,
    crossroads_net,
    parse_ssm,
    read_net,
    run,
    straight_lanes,
    straight_net,
    write_routes,
)
from v2i2v.metrics import MetricsConfig, PassageTracker, pairwise_gap, pairwise_ttc
from v2i2v.metrics.geometry import closing_speed, drac
from v2i2v.world import footprints

STEP_S = 0.05
TTC_TOL_S = 1e-3  # our TTC vs SSM's minTTC [s]
DRAC_REL_TOL = 1e-3  # our DRAC vs SSM's maxDRAC [relative]
PET_TOL_S = 1e-3  # our PET vs SSM's PET [s]


def vehicle(vid, vtype, edges, pos, speed):
    return (f'<vehicle id="{vid}" type="{vtype}" depart="0" departPos="{pos}" departSpeed="{speed}" '
            f'insertionChecks="none"><route edges="{edges}"/></vehicle>')


class RunnerLike:
    """Drives a PassageTracker from a running simulation as the runner does."""

    def __init__(self, tracker: PassageTracker) -> None:
        self.tracker = tracker
        self.metrics = {}
        self.events = []

    def __call__(self, sim, users, collisions) -> None:
        for vid in sim.api.simulation.getDepartedIDList():
            if sim.api.vehicle.getTypeID(vid) == "cav":
                self.tracker.start(vid, users.time_s)
        self.events += self.tracker.update(users, collisions)
        for vid in sim.api.simulation.getArrivedIDList():
            if vid in self.tracker.open_ids:
                self.metrics[vid] = self.tracker.finish(vid, users.time_s)

    def close(self, time_s: float) -> None:
        for vid in self.tracker.open_ids:
            self.metrics[vid] = self.tracker.finish(vid, time_s)


@pytest.fixture(scope="module")
def following(tmp_path_factory):
    """Leader at 10 m/s, CAV follower at 15 m/s 40 m behind; at t = 6 s the follower drops to 10 m/s."""
    d = tmp_path_factory.mktemp("following")
    net = straight_net(d)
    routes = write_routes(d, vehicle("lead", "hdv", "AB", 100, 10) + vehicle("ego", "cav", "AB", 55, 15))
    runner = RunnerLike(PassageTracker(MetricsConfig(), [], (0.0, 0.0), 25.0, STEP_S))
    rec = run(net, routes, 160, {"lead": 10.0, "ego": 15.0}, ssm_file=d / "ssm.xml",
              speed_changes={6.0: {"ego": 10.0}}, on_step=runner)
    runner.close(rec.snapshots[-1].time_s)
    return rec, runner


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    """CAV west->east at 10 m/s, a car south->north at 8 m/s entering the crossing ~1.2 s after it left."""
    d = tmp_path_factory.mktemp("crossing")
    net_file = crossroads_net(d)
    net = read_net(net_file)
    area = conflict_area(net, *straight_lanes(net))
    routes = write_routes(d, vehicle("a", "cav", "WC CE", 10.3, 10) + vehicle("b", "hdv", "SC CN", 14.8, 8))
    runner = RunnerLike(PassageTracker(MetricsConfig(), [area], (0.0, 0.0), 25.0, STEP_S))
    rec = run(net_file, routes, 300, {"a": 10.0, "b": 8.0}, ssm_file=d / "ssm.xml", on_step=runner)
    runner.close(rec.snapshots[-1].time_s)
    return rec, runner, area


def test_following_ttc_and_drac_known_answer(following):
    rec, runner = following
    u = next(s for s in rec.snapshots if abs(s.time_s - 3.0) < 1e-6)
    i, j = u.ids.index("ego"), u.ids.index("lead")
    gap = u.lane_pos[j] - VEH_LENGTH_M - u.lane_pos[i]  # leader's back bumper - follower's front bumper
    dv = u.speed[i] - u.speed[j]
    assert dv == pytest.approx(5.0)
    fp = footprints(u.xy, u.heading, u.length, u.width)
    vel = u.velocity
    assert pairwise_ttc(fp[[i]], vel[[i]], fp[[j]], vel[[j]])[0, 0] == pytest.approx(gap / dv)
    d = drac(closing_speed(u.xy[[i]], vel[[i]], u.xy[[j]], vel[[j]]), pairwise_gap(fp[[i]], fp[[j]]))
    assert d[0, 0] == pytest.approx(dv**2 / (2 * gap))
    # over the passage: the smallest gap while closing is at the last step at 15 m/s (t = 6.0 s)
    last = next(s for s in rec.snapshots if abs(s.time_s - 6.0) < 1e-6)
    gap_min = last.lane_pos[last.ids.index("lead")] - VEH_LENGTH_M - last.lane_pos[last.ids.index("ego")]
    m = runner.metrics["ego"]
    assert m.min_ttc_s == pytest.approx(gap_min / 5.0)
    assert m.drac_max == pytest.approx(25.0 / (2 * gap_min))
    assert m.conflicts == 0 and m.collisions == 0 and m.ended_by == "arrived"


def test_following_agrees_with_ssm(following):
    rec, runner = following
    ssm = [c for c in parse_ssm(rec.ssm_file) if c["ego"] == "ego" and c["foe"] == "lead"]
    assert len(ssm) == 1
    m = runner.metrics["ego"]
    assert m.min_ttc_s == pytest.approx(ssm[0]["ttc"], abs=TTC_TOL_S)
    assert m.drac_max == pytest.approx(ssm[0]["drac"], rel=DRAC_REL_TOL)
    # SSM stamps the state after the step [t, t + dt] with t (our clock: t + dt)
    assert ssm[0]["ttc_time"] == pytest.approx(6.0 - STEP_S)


def pet_analytic(rec, area):
    """PET from the first snapshot's kinematics: CAV 'a' eastbound leaves, 'b' northbound enters."""
    u = rec.snapshots[0]
    a, b = u.ids.index("a"), u.ids.index("b")
    min_x, min_y, max_x, _ = area.bounds
    rear_a = u.xy[a, 0] - u.length[a] / 2
    front_b = u.xy[b, 1] + u.length[b] / 2
    t_exit_a = u.time_s + (max_x - rear_a) / u.speed[a]
    t_enter_b = u.time_s + (min_y - front_b) / u.speed[b]
    return t_enter_b - t_exit_a


def test_crossing_pet_known_answer(crossing):
    rec, runner, area = crossing
    expected = pet_analytic(rec, area)
    assert 0.5 < expected < 2.0
    m = runner.metrics["a"]
    # within one step whatever the timing; exact for straight constant-speed motion through a convex area
    assert m.min_pet_s == pytest.approx(expected, abs=STEP_S)
    assert m.min_pet_s == pytest.approx(expected, abs=1e-6)
    assert m.min_ttc_s == math.inf and m.conflicts == 0


def test_crossing_pet_agrees_with_ssm(crossing):
    rec, runner, _ = crossing
    ssm = [c for c in parse_ssm(rec.ssm_file) if c["ego"] == "a" and c["foe"] == "b"]
    assert len(ssm) == 1 and ssm[0]["pet"] is not None
    assert runner.metrics["a"].min_pet_s == pytest.approx(ssm[0]["pet"], abs=PET_TOL_S)
    assert ssm[0]["ttc"] is None and runner.metrics["a"].min_ttc_s == math.inf


def test_junction_collision(tmp_path):
    """Both forced into the crossing at the same time with speed mode 0: SUMO reports it, once."""
    net_file = crossroads_net(tmp_path)
    net = read_net(net_file)
    area = conflict_area(net, *straight_lanes(net))
    # fronts reach the area (x = -2 and y = 0) at the same moment, 8.85 s
    routes = write_routes(tmp_path, vehicle("a", "cav", "WC CE", 10, 10) + vehicle("b", "hdv", "SC CN", 29.6, 8))
    runner = RunnerLike(PassageTracker(MetricsConfig(), [area], (0.0, 0.0), 25.0, STEP_S))
    rec = run(net_file, routes, 240, {"a": 10.0, "b": 8.0}, on_step=runner)
    reported = [c for cs in rec.collisions for c in cs]
    assert len(reported) == 1 and {reported[0].collider, reported[0].victim} == {"a", "b"}
    m = runner.metrics["a"]
    assert m.collisions == 1 and m.conflicts >= 1
    assert m.ended_by == "collision" and m.min_ttc_s == 0.0
    assert m.arrive_s == pytest.approx(reported[0].time_s)
    kinds = [(e.kind, e.other_id) for e in runner.events]
    assert kinds.count(("collision", "b")) == 1 and kinds.count(("conflict", "b")) == 1
    # the conflict came first, from TTC, before the collision
    conflict = next(e for e in runner.events if e.kind == "conflict")
    assert conflict.time_s < reported[0].time_s and 0 < conflict.ttc_s < 1.5
    assert np.isfinite(m.drac_max)
