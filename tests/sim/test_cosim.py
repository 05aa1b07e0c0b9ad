"""Short real co-simulations on every site (libsumo, netconvert-built nets, no mocks)."""

import pandas as pd
import pytest

from v2i2v.channel.v2i import ChannelConfig
from v2i2v.controllers.fcfs import FCFSConfig
from v2i2v.io.results import RunWriter, read_jsonl
from v2i2v.sim.cosim import EVENT_COLUMNS, PASSAGE_COLUMNS, CoSimulation, RunConfig
from v2i2v.sites.conflicts import conflict_map
from v2i2v.twin.handover import OWN_SPEED_MODE, RSU_SPEED_MODE
from v2i2v.world import SIGNAL_LEFT, SIGNAL_RIGHT, Kind


@pytest.mark.parametrize("site", ["hyogo", "fukuoka", "tokushima", "campus"])
@pytest.mark.parametrize("controller", ["rule", "rsu-fcfs"])
def test_every_site_runs_with_both_controllers(site, controller):
    result = CoSimulation(RunConfig(site=site, controller=controller, passages=3, seed=1)).run()
    assert len(result.passages) == 3
    for p in result.passages:
        assert p["travel_time_s"] > 0 and p["arrive_s"] > p["depart_s"]
        assert p["ended_by"] in ("arrived", "collision")
    kinds = {e["kind"] for e in result.events}
    assert "takeover" in kinds
    assert result.summary["passages"] == 3


@pytest.mark.parametrize("scenario", ["crossing", "merging"])
def test_campus_scenarios_repeat_with_fresh_variations(scenario):
    result = CoSimulation(RunConfig(site="campus", controller="rsu-fcfs", scenario=scenario, passages=4, seed=0)).run()
    ids = [p["vehicle_id"] for p in result.passages]
    assert len(ids) == 4
    assert {i.split(".")[0] for i in ids} <= {"cav1", "cav2"}
    assert len({i.split(".")[1] for i in ids}) >= 2  # at least two repetitions
    departs = sorted(p["depart_s"] for p in result.passages if p["vehicle_id"].startswith("cav1"))
    assert len(departs) >= 2


def test_same_seed_same_passages():
    a = CoSimulation(RunConfig(site="hyogo", controller="rsu-fcfs", passages=3, seed=3)).run()
    b = CoSimulation(RunConfig(site="hyogo", controller="rsu-fcfs", passages=3, seed=3)).run()
    c = CoSimulation(RunConfig(site="hyogo", controller="rsu-fcfs", passages=3, seed=4)).run()
    fa, fb, fc = (pd.DataFrame(r.passages) for r in (a, b, c))
    pd.testing.assert_frame_equal(fa, fb)
    assert not fa.equals(fc)


def test_takeover_sets_speed_mode_and_handback_restores_it():
    cosim = CoSimulation(RunConfig(site="tokushima", controller="rsu-fcfs", passages=10**6, seed=0))
    cosim.start()
    api = cosim.sim.api
    seen_control, handed_back = set(), set()
    radius = cosim.site.config.rsu.service_radius_m
    try:
        for _ in range(1600):
            cosim.step()
            for vid in cosim.zone.controlled:
                if vid in cosim.users.ids:
                    assert api.vehicle.getSpeedMode(vid) == RSU_SPEED_MODE
                    assert api.vehicle.getLaneChangeMode(vid) == 0
                    seen_control.add(vid)
            for e in cosim.events:
                if e["kind"] == "handback" and e["vehicle_id"] in cosim.users.ids:
                    vid = e["vehicle_id"]
                    if vid not in cosim.zone.controlled and vid not in handed_back:
                        assert api.vehicle.getSpeedMode(vid) == OWN_SPEED_MODE
                        assert api.vehicle.getLaneChangeMode(vid) == 1621
                        handed_back.add(vid)
    finally:
        cosim.close()
    assert seen_control and handed_back
    import numpy as np

    rsu = np.asarray(cosim.site.config.rsu.position)
    for e in cosim.events:
        if e["kind"] == "takeover":
            d = np.hypot(e["x"] - rsu[0], e["y"] - rsu[1])
            assert d <= radius + 1e-6
            assert d > radius - 2.5  # taken over on entry, within one step's travel


def test_stale_commands_make_the_cav_fall_back():
    link = ChannelConfig(loss="bernoulli", loss_prob=0.9)
    result = CoSimulation(RunConfig(site="tokushima", controller="rsu-fcfs", passages=1, seed=0, downlink=link)).run()
    falls = [e for e in result.events if e["kind"] == "fallback"]
    assert falls
    assert sum(p["fallbacks"] for p in result.passages) >= 1


def test_rule_controller_never_takes_over():
    cosim = CoSimulation(RunConfig(site="tokushima", controller="rule", passages=10**6, seed=0))
    cosim.start()
    in_zone = set()
    try:
        for _ in range(800):
            cosim.step()
            for vid in cosim.zone.controlled:
                assert cosim.sim.api.vehicle.getSpeedMode(vid) == OWN_SPEED_MODE
                in_zone.add(vid)
    finally:
        cosim.close()
    assert in_zone  # CAVs did pass through the zone, and SUMO kept driving them
    assert not any(e["kind"] == "fallback" for e in cosim.events)


@pytest.mark.parametrize("kwargs, message", [
    ({"downlink": ChannelConfig(delay_s=0.07)}, "not a whole multiple of the step"),
    ({"radius_m": 0.0}, "radius must be positive"),
    ({"passages": 0}, "passages must be at least 1"),
    ({"controller": "magic"}, "unknown controller"),
    ({"scenario": "crossing"}, "has no scenario"),
])
def test_bad_config_is_a_clear_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        CoSimulation(RunConfig(site="tokushima", **kwargs))


def test_interrupted_run_keeps_finished_passages(tmp_path):
    writer = RunWriter(tmp_path / "run", passage_columns=PASSAGE_COLUMNS, event_columns=EVENT_COLUMNS)

    def stop_after_two(n):
        if n == 2:
            raise KeyboardInterrupt

    result = CoSimulation(RunConfig(site="hyogo", controller="rule", passages=50, seed=0)).run(writer, stop_after_two)
    writer.close()
    assert result.interrupted
    assert len(result.passages) == 2
    assert len(pd.read_parquet(tmp_path / "run" / "passages.parquet")) == 2
    assert len(read_jsonl(tmp_path / "run" / "passages.jsonl")) == 2


def test_turning_hdvs_show_their_turn_signal_near_the_stop_line():
    """rsu-fcfs reads an HDV's turn signal within ``turn_signal_within_m`` of its stop line and
    takes an unlit one to go straight: SUMO's drivers must signal every turn there."""
    within = FCFSConfig().turn_signal_within_m
    cosim = CoSimulation(RunConfig(site="fukuoka", controller="rule", passages=10**6, seed=2))
    cosim.start()
    cmap, api = conflict_map(cosim.site), cosim.sim.api
    checked = {"r": 0, "l": 0, "s": 0}
    try:
        for _ in range(2400):  # 120 s
            cosim.step()
            users = cosim.users
            for i, vid in enumerate(users.ids):
                if users.kind[i] != Kind.CAR or users.is_cav[i] or not users.lane[i].rpartition("_")[0].endswith("_in"):
                    continue
                path = cmap.path(api.vehicle.getRoute(vid), users.lane[i])
                if path is None or not path.entries or path.entries[0][0] - path.front_s(users.lane_pos[i]) > within:
                    continue
                turn_bits = int(users.signals[i]) & (SIGNAL_LEFT | SIGNAL_RIGHT)
                if path.turn in ("r", "l"):
                    assert turn_bits == (SIGNAL_RIGHT if path.turn == "r" else SIGNAL_LEFT), (vid, path.turn)
                checked[path.turn] = checked.get(path.turn, 0) + 1
    finally:
        cosim.close()
    assert checked["r"] > 50 and checked["l"] > 50 and checked["s"] > 50, checked


def test_a_scripted_repetition_that_runs_out_of_time_is_taken_out_cleanly(tmp_path):
    """A repetition shorter than the CAVs' trip: its vehicles are removed while driving, and the
    next step must not command them (it raised TraCIException 'Vehicle ... is not known')."""
    import shutil

    import yaml

    site = tmp_path / "campus"
    shutil.copytree("networks/campus", site)
    spec = yaml.safe_load((site / "site.yaml").read_text())
    spec["scenarios"]["crossing"]["duration_s"] = 12.0  # the CAVs reach the junction after ~16 s
    (site / "site.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    result = CoSimulation(RunConfig(site=str(site), controller="autoware", scenario="crossing", passages=1,
                                    seed=0, max_sim_time_s=40.0)).run()
    assert result.passages == []
    assert result.summary["aborted_passages"] >= 4  # two CAVs in each of at least two repetitions
