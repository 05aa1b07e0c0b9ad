"""The policy's safety shield: on scripted scenes over the campus net, a command that would drive
into a standing vehicle or a pedestrian stepping onto the crosswalk is replaced with the least
braking that keeps the margin (one logged intervention); on a free road, behind a leader at
speed and beside oncoming traffic, nothing changes. A short campus run with the shield
reports its interventions in summary.json."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from v2i2v.controllers.base import Command, ControlContext
from v2i2v.controllers.shield import Shield, ShieldConfig, safe_accel, stop_distance
from v2i2v.sites.conflicts import conflict_map
from v2i2v.sites.site import load_site
from v2i2v.world import Kind, RoadUsers

CFG = ShieldConfig()


@pytest.fixture(scope="module")
def site():
    return load_site("campus")


def route(site, rid):
    return next(r for r in site.config.routes if r.id == rid)


def on_lane(site, lane: str, lane_pos: float, length: float) -> tuple[np.ndarray, float]:
    """(footprint centre, heading) of a road user whose front is at ``lane_pos`` on ``lane``."""
    m = conflict_map(site)
    line = m.lane_line(lane)
    s = lane_pos * m.lane_scale(lane)
    a, b = (np.asarray(line.interpolate(x).coords[0]) for x in (s - 0.5, s + 0.5))
    heading = math.atan2(b[1] - a[1], b[0] - a[0])
    front = np.asarray(line.interpolate(s).coords[0])
    return front - length / 2 * np.array([math.cos(heading), math.sin(heading)]), heading


def scene(rows: list[dict], time_s: float = 10.0) -> RoadUsers:
    """A view from rows of id, kind, xy, heading, speed, length, width, lane, lane_pos."""
    col = lambda k, default=0.0: np.array([r.get(k, default) for r in rows], dtype=float)  # noqa: E731
    return RoadUsers(time_s=time_s, ids=tuple(r["id"] for r in rows),
                     kind=np.array([int(r.get("kind", Kind.CAR)) for r in rows]),
                     is_cav=np.array([r["id"].startswith("cav") for r in rows]),
                     xy=np.array([r["xy"] for r in rows], dtype=float), heading=col("heading"), speed=col("speed"),
                     accel=col("accel"), length=col("length", 4.5), width=col("width", 1.8),
                     lane=tuple(r.get("lane", "") for r in rows), lane_pos=col("lane_pos"))


def vehicle(site, vid: str, lane: str, lane_pos: float, speed: float) -> dict:
    xy, heading = on_lane(site, lane, lane_pos, 4.5)
    return dict(id=vid, xy=xy, heading=heading, speed=speed, lane=lane, lane_pos=lane_pos)


def shield(site, routes: dict[str, str]) -> Shield:
    ctx = ControlContext(site=site, step_length_s=0.05, cav_routes={v: route(site, r) for v, r in routes.items()})
    return Shield(ctx, CFG)


def test_the_least_braking_that_keeps_the_margin():
    v, hold, b = 10.0, 0.15, 9.0
    assert stop_distance(v, 0.0, hold, b) == pytest.approx(v * hold + v * v / (2 * b))
    assert stop_distance(2.0, -20.0, hold, b) == pytest.approx(4.0 / 40.0)  # stands within the hold
    room = 6.0
    a = safe_accel(v, 2.0, room, hold, b)
    assert -b < a < 0.0 and stop_distance(v, a, hold, b) == pytest.approx(room, abs=1e-6)
    assert safe_accel(v, 2.0, 50.0, hold, b) == 2.0  # room enough: the command stands
    assert safe_accel(v, 2.0, 1.0, hold, b) == -b  # too close to keep it: the hardest braking
    assert safe_accel(0.0, -1.0, -3.0, hold, b) == -1.0  # standing, and staying put: nothing to change
    assert safe_accel(0.0, 1.0, -3.0, hold, b) == 0.0  # standing, and not to move off


def test_a_command_into_a_standing_vehicle_is_braked_and_logged(site):
    s = shield(site, {"cav1": "w_e"})
    cav = vehicle(site, "cav1", "w_in_1", 50.0, 10.0)
    hdv = vehicle(site, "hdv1", "w_in_1", 62.5, 0.0)  # its rear 8 m ahead of the CAV's front
    out = s.check(scene([cav, hdv]), {"cav1": Command(1.5, lateral=0.2)})
    [x] = s.interventions
    assert x.vehicle_id == "cav1" and x.obstacle_id == "hdv1" and x.time_s == 10.0
    assert x.gap_m == pytest.approx(8.0, abs=0.05) and x.commanded_mps2 == 1.5
    room = x.gap_m - CFG.margin_m
    assert stop_distance(10.0, 1.5, CFG.reaction_s, 9.0) > room  # the command would not stop in time
    assert out["cav1"].accel_mps2 == x.applied_mps2 == pytest.approx(safe_accel(10.0, 1.5, room, CFG.reaction_s, 9.0))
    assert stop_distance(10.0, out["cav1"].accel_mps2, CFG.reaction_s, 9.0) == pytest.approx(room, abs=1e-3)
    assert out["cav1"].lateral == 0.2  # only the acceleration is replaced
    stats = s.stats()
    assert stats["interventions"] == 1 and stats["vehicles"] == 1 and stats["checked"] == 1
    assert stats["first"][0]["obstacle_id"] == "hdv1" and stats["min_gap_m"] == pytest.approx(8.0, abs=0.05)


def test_a_pedestrian_stepping_onto_the_crosswalk_ahead_is_braked_for(site):
    m = conflict_map(site)
    path = m.path(route(site, "w_e").edges, "w_in_1")
    k, s_in, _ = next(a for a in path.areas if m.areas[a[0]].kind == "pedestrian")  # the crosswalk before the junction
    crossing = next(c for c in m.crossings if any(kk == k for kk, _, _ in c.areas))
    c_in, c_out = next((a, b) for kk, a, b in crossing.areas if kk == k)
    kerb = crossing.start + crossing.direction * (c_in - 1.0)  # 1 m short of the CAV's band, walking onto it
    front_pos = (s_in - 4.0) / path.scales[0]  # the CAV's front 4 m before the crosswalk (6 m before the pedestrian)
    cav = vehicle(site, "cav1", "w_in_1", front_pos, 8.0)
    walking = dict(id="ped1", kind=Kind.PEDESTRIAN, xy=kerb, heading=math.atan2(*crossing.direction[::-1]), speed=1.2,
                   length=0.5, width=0.5, lane=crossing.lane)
    s = shield(site, {"cav1": "w_e"})
    out = s.check(scene([cav, walking]), {"cav1": Command(1.0)})
    [x] = s.interventions
    assert x.obstacle_id == "ped1" and 4.0 < x.gap_m < 6.0 and out["cav1"].accel_mps2 < 0.0
    # the same pedestrian standing there, or walking away from the road, is no reason to brake
    for other in (dict(walking, speed=0.0), dict(walking, heading=walking["heading"] + math.pi)):
        s = shield(site, {"cav1": "w_e"})
        assert s.check(scene([cav, other]), {"cav1": Command(1.0)}) == {"cav1": Command(1.0)}
        assert s.interventions == []


def test_on_a_free_road_behind_a_leader_at_speed_and_beside_oncoming_traffic_nothing_changes(site):
    cav = vehicle(site, "cav1", "w_in_1", 40.0, 10.0)
    others = [
        vehicle(site, "hdv_leader", "w_in_1", 49.5, 10.0),  # 5 m ahead at the same speed: it stops too
        vehicle(site, "hdv_behind", "w_in_1", 33.0, 10.0),
        vehicle(site, "hdv_oncoming", "w_out_1", 93.25 - 45.0, 10.0),  # passing on the other lane
    ]
    commands = {"cav1": Command(2.0)}
    s = shield(site, {"cav1": "w_e"})
    assert s.check(scene([cav, *others]), commands) == commands
    s2 = shield(site, {"cav1": "w_e"})
    assert s2.check(scene([cav]), commands) == commands  # nobody at all
    assert s.interventions == [] and s2.interventions == [] and s.stats()["checked"] == 1


def tiny_checkpoint(path):
    """A checkpoint of behaviour cloning a gentle constant acceleration (CAVs drive through):
    tests/learn/test_policy_controller.py's, on random tokens of the real layout."""
    from v2i2v.codec.observation import FEATURES, N_FEATURES
    from v2i2v.learn.cql_bc.config import CQLBCConfig
    from v2i2v.learn.cql_bc.trainer import save, train
    from v2i2v.learn.data.transitions import Transitions

    n, entities = 64, 32  # the default observation's 32 tokens
    rng = np.random.default_rng(0)
    tokens = rng.uniform(-1, 1, (n, entities, N_FEATURES)).astype(np.float32)
    mask = np.ones((n, entities), bool)
    data = Transitions(tokens=tokens, mask=mask, action=np.tile(np.float32([0.15, 0.0]), (n, 1)),
                       reward=np.ones(n, np.float32), next_tokens=np.roll(tokens, -1, axis=0), next_mask=mask,
                       done=np.arange(n) % 10 == 9, maneuver=np.ones(n, np.int8), track=np.arange(n) // 10,
                       meta={"site": "campus", "features": [f.name for f in FEATURES],
                             "scales": [float(f.scale) for f in FEATURES]})
    config = CQLBCConfig(hidden=8, heads=2, layers=1, batch_size=16, epochs=1, steps_per_epoch=40, threads=1,
                         alpha=0.0, lambda_bc=100.0, actor_lr=1e-2, dropout=0.0)
    return save(train(data, config), data, path)


def test_a_campus_run_with_the_shield_reports_its_interventions_and_keeps_the_cavs_apart(tmp_path):
    """campus ``crossing``: two CAVs on crossing paths under a policy that only speeds up collide
    without the shield; with it, they do not, and summary.json counts its interventions."""
    import pandas as pd
    from typer.testing import CliRunner

    from v2i2v.cli import app

    checkpoint = tiny_checkpoint(tmp_path / "tiny.pt")
    runs = {}
    for shielded in (False, True):
        out = tmp_path / ("shield" if shielded else "bare")
        args = ["simulate", "--site", "campus", "--scenario", "crossing", "--controller", "policy", "--policy",
                str(checkpoint), "--passages", "1", "--seed", "0", "--out", str(out)] + (["--shield"] if shielded else [])
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, result.output
        events = pd.read_parquet(out / "events.parquet")
        hits = events[(events["kind"] == "collision") & events["other_id"].str.startswith("cav", na=False)]
        runs[shielded] = json.loads((out / "summary.json").read_text()), len(hits)
    assert runs[False][1] > 0  # the two CAVs collide without the shield
    summary, cav_collisions = runs[True]
    stats = summary["controller_stats"]["shield"]
    assert summary["passages"] == 1 and cav_collisions == 0
    assert stats["checked"] > 0 and stats["interventions"] >= len(stats["first"]) > 0 and stats["vehicles"] >= 1
    assert len(stats["first"]) <= ShieldConfig().log_first
    for row in stats["first"]:
        assert row["applied_mps2"] < row["commanded_mps2"] and row["gap_m"] >= 0.0 and row["obstacle_id"]
    assert "shield" not in runs[False][0]["controller_stats"]


def test_the_shield_is_an_option_of_the_policy_controller_only(tmp_path):
    from typer.testing import CliRunner

    from v2i2v.cli import app
    from v2i2v.config import ConfigError
    from v2i2v.controllers import controller_config, parse_controller_options

    options = parse_controller_options("policy", ["shield=true", "shield_params.margin_m=3"])
    assert options == {"shield": True, "shield_params": {"margin_m": 3.0}}
    config = controller_config("policy", options)
    assert config.shield and config.shield_params == ShieldConfig(margin_m=3.0)
    assert not controller_config("policy").shield  # off by default: the paper's comparison
    runner = CliRunner()
    result = runner.invoke(app, ["simulate", "--site", "campus", "--controller", "rsu-fcfs", "--shield",
                                 "--passages", "1", "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and "--shield is an option of --controller policy" in result.output
    result = runner.invoke(app, ["evaluate", "--sites", "campus", "--controllers", "rule", "--shield",
                                 "--passages", "1", "--out", str(tmp_path / "e")])
    assert result.exit_code == 2 and "--shield is an option of the policy controller" in result.output
    with pytest.raises(ConfigError, match="shield_params: shield margin_m must be >= 0"):
        parse_controller_options("policy", ["shield_params.margin_m=-1"])
