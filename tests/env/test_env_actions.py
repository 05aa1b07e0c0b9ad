"""Action -> command mapping, lane-change intent in left-hand nets, the external controller."""

from __future__ import annotations

import numpy as np
import pytest

from v2i2v.controllers.base import Command
from v2i2v.env.actions import ExternalController, accel_of, is_lefthand, lane_change_of, lateral_intent, lateral_of
from v2i2v.sites.site import load_site
from v2i2v.world import RoadUsers


def test_accel_piecewise():
    assert accel_of(-1.0, 2.6, 9.0) == -9.0
    assert accel_of(0.0, 2.6, 9.0) == 0.0  # 0 holds speed
    assert accel_of(1.0, 2.6, 9.0) == 2.6
    assert accel_of(0.5, 2.6, 9.0) == pytest.approx(1.3)
    assert accel_of(-0.5, 2.6, 9.0) == pytest.approx(-4.5)
    assert accel_of(3.0, 2.6, 9.0) == 2.6  # clipped


def test_accel_affine():
    assert accel_of(-1.0, 2.6, 9.0, "affine") == pytest.approx(-9.0)
    assert accel_of(1.0, 2.6, 9.0, "affine") == pytest.approx(2.6)
    assert accel_of(0.0, 2.6, 9.0, "affine") == pytest.approx(-3.2)


def test_lateral_intent_thresholds():
    assert [lateral_intent(a) for a in (-1.0, -0.34, -0.33, 0.0, 0.33, 0.34, 1.0)] == [-1, -1, 0, 0, 0, 1, 1]


class _Lane:
    def __init__(self, allows):
        self._allows = allows

    def allows(self, vclass):
        return self._allows


class _Edge:
    def __init__(self, lanes):
        self._lanes = lanes

    def getLanes(self):
        return self._lanes


class _Net:
    """An edge of a sidewalk (0) and two car lanes (1, 2)."""

    def hasEdge(self, e):
        return e == "road"

    def getEdge(self, e):
        return _Edge([_Lane(False), _Lane(True), _Lane(True)])


def test_lane_change_left_hand():
    net = _Net()
    # left-hand traffic: left is towards the kerb, the lower lane index
    assert lane_change_of(-1, "road_2", net, lefthand=True) == -1
    assert lane_change_of(+1, "road_1", net, lefthand=True) == +1
    assert lane_change_of(-1, "road_1", net, lefthand=True) == 0  # lane 0 is the sidewalk
    assert lane_change_of(+1, "road_2", net, lefthand=True) == 0  # no lane beyond the median lane
    assert lane_change_of(-1, ":J_0_0", net, lefthand=True) == 0  # no lane change on a junction
    assert lane_change_of(0, "road_1", net, lefthand=True) == 0
    # right-hand traffic: left is towards the median
    assert lane_change_of(-1, "road_1", net, lefthand=False) == +1


def test_bundled_nets_are_left_hand():
    site = load_site("tokushima")
    assert is_lefthand(site.net_file)
    assert lane_change_of(-1, "w_in_1", site.net, True) == 0  # one car lane: nowhere to go


def test_external_controller_returns_what_was_set():
    c = ExternalController()
    assert c.takes_over
    c.set({"cav.1": Command(1.0), "cav.2": Command(-2.0, -1)})
    out = c.act(RoadUsers.empty(), ["cav.1", "cav.3"])
    assert out == {"cav.1": Command(1.0)}  # cav.3 has no command: it falls back once stale


def test_lateral_of_counts_towards_the_higher_lane_index():
    assert lateral_of(1.0, lefthand=True) == 1.0  # right = towards the median in a left-hand net
    assert lateral_of(-0.5, lefthand=False) == 0.5  # left = towards the median in a right-hand net
    assert lateral_of(3.0, lefthand=True) == 1.0


def test_a_lat_moves_the_car_sideways_and_commands_are_the_delay_old(tmp_path):
    """A sustained a_lat moves the CAV across its lane into the next one (SUMO's sublane model);
    every command it applies acts on a state exactly ``delay_s`` old."""
    import v2i2v

    env = v2i2v.make_parallel_env("hyogo", n_cavs=1, max_episode_s=6.0, warm_start=False, warmup_s=1.0,
                                  vrus=False, cache_dir=str(tmp_path))
    try:
        obs, _ = env.reset(seed=0, options={"movements": ["main"], "hdv_density": 0.0})
        (vid,) = env.agents
        api, net = env.cosim.sim.api, env.site.net
        lane = api.vehicle.getLaneID(vid)
        edge, _, index = lane.rpartition("_")
        upper = index == str(max(j for j, x in enumerate(net.getEdge(edge).getLanes()) if x.allows("passenger")))
        a_lat = -1.0 if upper else 1.0  # left (the kerb, a lower index) from the upper lane, else right
        start = api.vehicle.getLateralLanePosition(vid)
        moved, changed = 0.0, False
        for _ in range(12):  # 1.2 s
            _, _, term, trunc, _ = env.step({vid: np.array([0.0, a_lat], dtype=np.float32)})
            if vid not in env.agents:
                break
            changed |= api.vehicle.getLaneID(vid) != lane
            if not changed:
                moved = api.vehicle.getLateralLanePosition(vid) - start
        direction = -1.0 if upper else 1.0  # lateral positions grow towards the higher lane index
        assert changed or direction * moved > 0.5, (moved, changed)
        ages = env.cosim.actuation.ages
        assert ages and max(abs(a - env.config.delay_s) for a in ages) < 1e-6
    finally:
        env.close()
