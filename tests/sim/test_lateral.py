"""The lateral action: the mapping, and real libsumo runs of a CAV under RSU control on hyogo and fukuoka."""

from __future__ import annotations

import pytest

from v2i2v.channel.v2i import Message
from v2i2v.controllers.base import Command
from v2i2v.controllers.lateral import (
    LATERAL_SPEED_FACTOR, centring_action, is_lefthand, lane_offset_m, lateral_bounds_m, lateral_speed_limit_mps,
    lateral_speed_mps,
)
from v2i2v.sim.actuation import Actuation
from v2i2v.sim.cosim import CoSimulation, RunConfig
from v2i2v.sim.demand import CAV_TYPE, write_vtypes
from v2i2v.sim.simulation import Simulation, SimulationConfig
from v2i2v.sites.site import load_site
from v2i2v.twin.handover import RSU_LANE_CHANGE_MODE, RSU_SPEED_MODE

DT = 0.05


def test_lateral_speed_limit_is_zero_standing_and_grows_with_speed_to_max_speed_lat():
    assert lateral_speed_limit_mps(0.0, 1.0) == 0.0
    assert lateral_speed_limit_mps(1.0, 1.0) == pytest.approx(LATERAL_SPEED_FACTOR)
    assert lateral_speed_limit_mps(20.0, 1.0) == 1.0
    assert lateral_speed_mps(-1.0, 20.0, 1.0) == -1.0
    assert lateral_speed_mps(0.5, 20.0, 1.0) == 0.5
    assert lateral_speed_mps(3.0, 20.0, 1.0) == 1.0  # clipped to [-1, 1]
    assert lateral_speed_mps(0.0, 20.0, 1.0) == 0.0


def test_centring_action_points_back_to_the_lane_centre():
    assert centring_action(1.0) == -1.0
    assert centring_action(-0.25) == pytest.approx(0.5)
    assert centring_action(0.01) == 0.0


def _two_lane_edge(site):
    """The longest normal edge of ``site`` with at least two adjacent car lanes: (edge, lower car lane index)."""
    best = None
    for edge in site.net.getEdges():
        if edge.getFunction() == "internal":
            continue
        car = [j for j, lane in enumerate(edge.getLanes()) if lane.allows("passenger")]
        pairs = [j for j in car if j + 1 in car]
        if pairs and (best is None or edge.getLength() > best[0].getLength()):
            best = (edge, pairs[0])
    return best[0].getID(), best[1]


def _drive(site_name, tmp_path, lane_offset, lateral, seconds):
    """One CAV alone on the site's longest two-lane edge, taken over as the RSU does and given a
    constant lateral action; returns its (time [s], lane, SUMO lateral position [m], centre offset [m])
    each step, and the actuation."""
    site = load_site(site_name)
    edge, low = _two_lane_edge(site)
    lane = low + lane_offset
    vtypes = write_vtypes(site, tmp_path / "vtypes.add.xml", DT)
    rou = tmp_path / "one.rou.xml"
    rou.write_text(f'<routes><route id="r" edges="{edge}"/><vehicle id="c" type="{CAV_TYPE}" route="r" depart="0" '
                   f'departLane="{lane}" departPos="5" departSpeed="10"/></routes>')
    lefthand = is_lefthand(site.net_file)
    trace = []
    with Simulation(SimulationConfig(step_length_s=DT)) as sim:
        sim.start(site.net_file, [vtypes, rou], cav_types=(CAV_TYPE,))
        sim.step()
        api = sim.api
        api.vehicle.setSpeedMode("c", RSU_SPEED_MODE)
        api.vehicle.setLaneChangeMode("c", RSU_LANE_CHANGE_MODE)
        act = Actuation(sim, site.net, DT, hold_s=0.3, fallback_decel_mps2=4.5)
        t0 = sim.time_s
        for _ in range(int(round(seconds / DT))):
            users = sim.road_users()
            now = users.time_s
            act.receive([Message(now, "rsu", "c", Command(0.0, lateral=lateral, state_s=now))])
            act.apply(users, {"c": t0}, now)
            i = users.index()["c"]
            trace.append((now - t0, users.lane[i], api.vehicle.getLateralLanePosition("c"),
                          lane_offset_m(site.net, users.lane[i], users.xy[i], lefthand)))
            sim.step()
    return trace, edge, lane, act


@pytest.mark.parametrize("site_name", ["hyogo", "fukuoka"])
def test_sustained_lateral_action_changes_lanes_within_4_s(site_name, tmp_path):
    trace, edge, lane, _ = _drive(site_name, tmp_path, 0, +1.0, 4.0)
    reached = [t for t, lane_id, _, _ in trace if lane_id == f"{edge}_{lane + 1}"]
    assert reached, f"never reached {edge}_{lane + 1}: {trace[-1]}"
    # its centre crosses the boundary half a lane over, at the 1 m/s lateral limit (10 m/s * 0.3 > 1)
    width = load_site(site_name).net.getLane(f"{edge}_{lane}").getWidth()
    assert reached[0] == pytest.approx(width / 2.0, abs=0.15)
    assert all(lane_id in (f"{edge}_{lane}", f"{edge}_{lane + 1}") for _, lane_id, _, _ in trace)


@pytest.mark.parametrize("site_name", ["hyogo", "fukuoka"])
def test_zero_lateral_action_keeps_the_cav_in_its_lane(site_name, tmp_path):
    trace, edge, lane, _ = _drive(site_name, tmp_path, 0, 0.0, 4.0)
    assert {lane_id for _, lane_id, _, _ in trace} == {f"{edge}_{lane}"}
    assert max(abs(lat) for _, _, lat, _ in trace) < 0.01


def test_lateral_action_stops_at_the_outermost_lane(tmp_path):
    site = load_site("hyogo")
    trace, edge, lane, _ = _drive("hyogo", tmp_path, 1, +1.0, 4.0)  # already on the upper car lane
    _, high = lateral_bounds_m(site.net, f"{edge}_{lane}", site.config.cav.width_m)
    assert {lane_id for _, lane_id, _, _ in trace} == {f"{edge}_{lane}"}
    assert max(lat for _, _, lat, _ in trace) == pytest.approx(high, abs=0.02)


def test_centre_offset_from_the_net_agrees_with_sumo(tmp_path):
    """lane_offset_m (what rsu-fcfs reads off the view) has SUMO's sign and size: + towards the
    higher lane index in a left-hand net."""
    trace, *_ = _drive("hyogo", tmp_path, 0, -0.4, 1.0)  # 0.4 m towards the kerb, within its lane
    trace2, *_ = _drive("hyogo", tmp_path, 0, +0.4, 1.0)  # and towards the median
    for t in (trace, trace2):
        _, _, lat, off = t[-1]
        assert abs(lat) > 0.1
        assert off == pytest.approx(lat, abs=0.15)


def test_rsu_fcfs_lane_changes_complete_and_are_logged():
    """On hyogo the acceleration lane ends: rsu-fcfs moves a ramp CAV over with a sustained lateral
    action; the run logs how many of its commanded lane changes completed."""
    result = CoSimulation(RunConfig(site="hyogo", controller="rsu-fcfs", passages=25, seed=0)).run()
    s = result.summary
    assert s["lane_changes_commanded"] >= 1 and s["lane_changes_completed"] >= 1
    assert s["lane_change_completion_share"] == pytest.approx(s["lane_changes_completed"] / s["lane_changes_commanded"])
    changes = [e for e in result.events if e["kind"] == "lane_change"]
    assert len(changes) == s["lane_changes_commanded"]
    assert sum("completed=True" in e["detail"] for e in changes) == s["lane_changes_completed"]
