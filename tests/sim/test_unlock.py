"""SUMO's drivers settle a junction lock (v2i2v.sim.unlock), in real libsumo runs of the generated
cross75 crossroads: a car standing inside the junction (held there, as a broken-down car) holds a
minor-road right-turner at its waiting point for good; released, the right-turner goes past it
without touching it, and one whose way the standing car blocks is never released."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from v2i2v.perception.blindness import IgnoreIdsCache
from v2i2v.sim.cosim import RunConfig
from v2i2v.sim.simulation import Simulation, SimulationConfig
from v2i2v.sim.unlock import JunctionUnlock
from v2i2v.sites.conflicts import conflict_map

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "layouts"))
from generate_layouts import write_layout  # noqa: E402

WAIT_S = 5.0  # the release wait of these tests [s]
STEPS = 800  # 40 s


@pytest.fixture(scope="module")
def cross75(tmp_path_factory):
    return write_layout("cross75", tmp_path_factory.mktemp("unlock"))


def run_lock(site, hold_at_m: float, unlock: bool) -> dict:
    """B (north -> south, straight) is held standing with its front ``hold_at_m`` into the junction; A (south -> east,
    a right turn across B's way) comes after. What became of A, with or without the unlock."""
    sim = Simulation(SimulationConfig(step_length_s=0.05, seed=0, collision_action="warn"))
    sim.start(site.net_file)
    api = sim.api
    try:
        sim.add_route("ns", ["n_in", "s_out"])
        sim.add_route("se", ["s_in", "e_out"])
        sim.add_vehicle("B", "ns", "DEFAULT_VEHTYPE", depart_speed="5")
        api.vehicle.moveTo("B", "n_in_1", api.lane.getLength("n_in_1") - 20.0)
        locks = JunctionUnlock(conflict_map(site), WAIT_S) if unlock else None
        cache = IgnoreIdsCache()
        held, collisions, ignored, lanes = False, [], set(), []
        for _ in range(STEPS):
            if not held and "B" in sim.vehicle_ids() and api.vehicle.getLaneID("B").startswith(":") \
                    and sim.lane_position_m("B") >= hold_at_m:
                sim.set_speed("B", 0.0)
                held = True
                sim.add_vehicle("A", "se", "DEFAULT_VEHTYPE", depart_speed="5")
                api.vehicle.moveTo("A", "s_in_1", api.lane.getLength("s_in_1") - 25.0)
            sim.step()
            collisions += sim.collisions()
            users = sim.road_users()
            if locks is not None and locks.update(users, sim):
                cache.set_extra(sim, locks.ignored(), set(users.ids))
                if "A" in users.ids:
                    ignored.add(sim.parameter("A", "junctionModel.ignoreIDs"))
            if "A" in users.ids:
                lanes.append(users.lane[users.index()["A"]])
        return {"lanes": lanes, "collisions": collisions, "releases": locks.releases if locks else [],
                "ignored": ignored, "b_lane": api.vehicle.getLaneID("B")}
    finally:
        sim.close()


def test_a_driver_standing_for_a_standing_car_in_the_junction_goes_past_it(cross75):
    locked = run_lock(cross75, hold_at_m=0.2, unlock=False)
    assert locked["lanes"][-1].startswith(":C_"), "without the unlock, A stands in the junction for good"
    released = run_lock(cross75, hold_at_m=0.2, unlock=True)
    # B, a SUMO driver too, stood longer and goes first; it cannot move (held), so after WAIT_S its
    # release is withdrawn and A's turn comes
    assert [(r.vehicle_id, r.ignored) for r in released["releases"]] == [("B", ("A",)), ("A", ("B",))]
    assert released["releases"][1].time_s - released["releases"][0].time_s == pytest.approx(WAIT_S, abs=0.06)
    assert "B" in released["ignored"]  # SUMO's junctionModel.ignoreIDs of A held B
    assert released["lanes"][-1] == "e_out_1", "released, A drives through the junction"
    assert released["collisions"] == []
    assert released["b_lane"].startswith(":C_")  # B, still held, still stands there


def test_a_driver_whose_way_the_standing_car_blocks_is_not_released(cross75):
    blocked = run_lock(cross75, hold_at_m=2.0, unlock=True)
    assert blocked["lanes"][-1].startswith(":C_")
    assert [r.vehicle_id for r in blocked["releases"]] == ["B"]  # (held, B never moves); A never goes
    assert blocked["collisions"] == []


def test_the_unlock_wait_must_be_positive_or_off():
    with pytest.raises(ValueError, match="junction_unlock_s"):
        RunConfig(site="campus", junction_unlock_s=0.0).validate()
    RunConfig(site="campus", junction_unlock_s=None).validate()
