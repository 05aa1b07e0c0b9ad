"""Each reward term on constructed situations (pure functions)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from env_scenes import U, pedestrian, view_of

from v2i2v.env.reward import TERMS, RewardConfig, pair_ttcs, reward_terms, safety_penalty, smoothness_penalty


def terms(**kw):
    args = dict(success=False, advanced_m=[], pair_ttc=np.zeros(0), collisions=0, action_deltas=np.zeros((0, 2)))
    args.update(kw)
    return reward_terms(RewardConfig(), **args)


def test_defaults_are_the_papers():
    c = RewardConfig()
    assert (c.alpha_succ, c.alpha_p, c.alpha_s, c.beta, c.alpha_c, c.alpha_sm) == (100.0, 0.5, 2.0, 3.0, 50.0, 0.1)


def test_terms_by_name_and_zero_when_nothing_happens():
    t = terms()
    assert tuple(t) == TERMS
    assert all(v == 0.0 for v in t.values())


def test_success():
    assert terms(success=True)["success"] == 100.0


def test_progress():
    assert terms(advanced_m=[1.2, 0.8])["progress"] == pytest.approx(0.5 * 2.0)


def test_collision():
    assert terms(collisions=2)["collision"] == -100.0


def test_smoothness():
    deltas = np.array([[0.5, 0.0], [0.0, -1.0]])
    assert smoothness_penalty(deltas) == pytest.approx(1.25)
    assert terms(action_deltas=deltas)["smooth"] == pytest.approx(-0.1 * 1.25)


def test_safety_pairs():
    # cav.a at 8 m/s; an HDV 5 m ahead at 6 m/s: d 5 m, |dv| 2 m/s -> TTC 2.5 s
    view = view_of([
        U("cav.a", 0.0, 0.0, 0.0, 8.0, cav=True),
        U("hdv.1", 5.0, 0.0, 0.0, 6.0),
        U("hdv.far", 30.0, 0.0, 0.0, 0.0),  # beyond the 10 m safety radius
        pedestrian("ped.1", 0.0, 6.0, speed=0.0),  # 6 m aside, standing: TTC 6 / 8
    ])
    ttc = np.sort(pair_ttcs(view, ["cav.a"], radius_m=10.0, eps=0.1))
    np.testing.assert_allclose(ttc, [6.0 / 8.0, 2.5])
    penalty = terms(pair_ttc=ttc)["safety"]
    assert penalty == pytest.approx(-2.0 * (math.exp(-2.5 / 3.0) + math.exp(-0.75 / 3.0)))
    assert safety_penalty(np.array([np.inf]), 3.0) == 0.0


def test_safety_pair_of_two_agents_counts_once_and_eps_floors_speed():
    view = view_of([U("cav.a", 0.0, 0.0, 0.0, 5.0, cav=True), U("cav.b", 4.0, 0.0, 0.0, 5.0, cav=True)])
    ttc = pair_ttcs(view, ["cav.a", "cav.b"], radius_m=10.0, eps=0.1)
    np.testing.assert_allclose(ttc, [4.0 / 0.1])


def test_safety_relative_speed_vector_or_scalar():
    # an oncoming car passing 3 m aside at the same speed
    view = view_of([U("cav.a", 0.0, 0.0, 0.0, 10.0, cav=True), U("hdv.1", 4.0, 3.0, math.pi, 10.0)])
    np.testing.assert_allclose(pair_ttcs(view, ["cav.a"], 10.0, 0.1), [5.0 / 20.0])
    np.testing.assert_allclose(pair_ttcs(view, ["cav.a"], 10.0, 0.1, relative_speed="scalar"), [5.0 / 0.1])


def test_weights_come_from_config():
    cfg = RewardConfig(alpha_succ=1.0, alpha_p=2.0, alpha_s=0.0, alpha_c=3.0, alpha_sm=0.0)
    t = reward_terms(cfg, success=True, advanced_m=[1.0], pair_ttc=np.array([0.0]), collisions=1,
                     action_deltas=np.ones((1, 2)))
    assert t == {"success": 1.0, "progress": 2.0, "safety": -0.0, "collision": -3.0, "smooth": -0.0}


def test_invalid_config():
    with pytest.raises(ValueError):
        RewardConfig(beta=0.0)
