"""Action -> command mapping, lane-change intent in left-hand nets, the external controller."""

from __future__ import annotations

import pytest

from v2i2v.controllers.base import Command
from v2i2v.env.actions import ExternalController, accel_of, is_lefthand, lane_change_of, lateral_intent
from v2i2v.sites.site import NETWORKS_DIR, load_site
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


@pytest.mark.skipif(not (NETWORKS_DIR / "tokushima" / "site.yaml").is_file(), reason="no tokushima yet")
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
