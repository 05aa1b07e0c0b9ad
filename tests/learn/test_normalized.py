"""The normalized return (D4RL's score): the formula with negative returns, the references, a
real env episode of a tiny checkpoint against the reference and the demonstrators on the same
episode, and the demonstrators' episode (SUMO's drivers, no takeover) on its own."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from synthetic_data import synthetic

from v2i2v.learn.cql_bc.config import CQLBCConfig
from v2i2v.learn.cql_bc.trainer import save, train
from v2i2v.env.actions import SumoDrivers
from v2i2v.env.config import EnvConfig
from v2i2v.env.parallel import V2IParallelEnv
from v2i2v.learn.normalized import (
    demonstrator_returns, episode_returns, normalized_return, normalized_score, reference_driver,
)
from v2i2v.twin.handover import OWN_SPEED_MODE


def test_the_score_is_0_at_the_reference_100_at_the_demonstrators_even_with_negative_returns():
    assert normalized_score(-50.0, -50.0, -4.0) == 0.0
    assert normalized_score(-4.0, -50.0, -4.0) == 100.0
    assert normalized_score(-27.0, -50.0, -4.0) == pytest.approx(50.0)
    assert normalized_score(0.6, -50.0, -4.0) == pytest.approx(110.0)  # better than the demonstrators
    assert normalized_score(-60.0, -50.0, -4.0) < 0.0  # worse than the reference
    assert normalized_score(1.0, -4.0, -4.0) is None  # no scale


def test_the_references_are_zero_or_seeded_uniform_actions():
    assert np.array_equal(reference_driver("zero", 0)({}), np.zeros(2))
    a, b = reference_driver("random", 3), reference_driver("random", 3)
    draws = np.array([a({}) for _ in range(50)])
    assert np.array_equal(draws, np.array([b({}) for _ in range(50)]))
    assert draws.min() >= -1.0 and draws.max() <= 1.0 and draws.std() > 0.3
    with pytest.raises(ValueError, match="reference must be one of"):
        reference_driver("expert", 0)


def test_the_policy_the_reference_and_the_demonstrators_drive_the_same_env_episode(tmp_path):
    data = synthetic(n=64, entities=32)
    data = dataclasses.replace(data, action=np.tile(np.float32([0.15, 0.0]), (len(data), 1)))
    cfg = CQLBCConfig(hidden=8, heads=2, layers=1, batch_size=16, epochs=1, steps_per_epoch=5, threads=1)
    ckpt = save(train(data, cfg), data, tmp_path / "tiny.pt")
    result = normalized_return(ckpt, data, "campus", episodes=1, seed=0, reference="zero")
    assert len(result.policy_returns) == len(result.reference_returns) == len(result.demonstrator_returns) == 1
    assert result.demonstrator_mean == pytest.approx(result.demonstrator_returns[0])
    expected = 100.0 * (result.policy_mean - result.reference_mean) / (result.demonstrator_mean - result.reference_mean)
    assert result.normalized == pytest.approx(expected)
    assert "same env episodes" in result.demonstrator_source
    recorded = demonstrator_returns(data)  # the replayed tracks: a second figure, not in the score
    assert result.recorded_mean == pytest.approx(recorded.mean()) and result.recorded_tracks == len(recorded)
    assert "not the env episodes" in result.recorded_source


def test_the_demonstrators_episode_is_sumos_drivers_and_repeats_with_its_seed():
    env = V2IParallelEnv("campus", EnvConfig(n_cavs=1), controller=SumoDrivers())
    try:
        env.reset(seed=3)
        (cav,) = env.agents
        env.step({cav: None})
        assert cav not in env.cosim.cruising  # its approach ended at the takeover: SUMO drives it
        vehicle = env.cosim.sim.api.vehicle
        assert vehicle.getImperfection(cav) == pytest.approx(env.site.config.hdv.sigma)
        assert vehicle.getSpeedMode(cav) == OWN_SPEED_MODE
    finally:
        env.close()
    first, ends = episode_returns("campus", None, 1, seed=3)
    again, _ = episode_returns("campus", None, 1, seed=3)
    assert np.isfinite(first[0]) and ends[0] in ("all_through", "collision", "time_limit")
    assert first == again
