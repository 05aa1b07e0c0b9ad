"""The normalized return (D4RL's score): the formula with negative returns, the references, and
a real env episode of a tiny checkpoint against the reference on the same episode."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from synthetic_data import synthetic

from v2i2v.learn.cql_bc.config import CQLBCConfig
from v2i2v.learn.cql_bc.trainer import save, train
from v2i2v.learn.normalized import demonstrator_returns, normalized_return, normalized_score, reference_driver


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


def test_the_policy_and_the_reference_drive_the_same_env_episode(tmp_path):
    data = synthetic(n=64, entities=32)
    data = dataclasses.replace(data, action=np.tile(np.float32([0.15, 0.0]), (len(data), 1)))
    cfg = CQLBCConfig(hidden=8, heads=2, layers=1, batch_size=16, epochs=1, steps_per_epoch=5, threads=1)
    ckpt = save(train(data, cfg), data, tmp_path / "tiny.pt")
    result = normalized_return(ckpt, data, "campus", episodes=1, seed=0, reference="zero")
    assert len(result.policy_returns) == len(result.reference_returns) == 1
    demo = demonstrator_returns(data)
    assert result.demonstrator_mean == pytest.approx(demo.mean()) and result.demonstrator_tracks == len(demo)
    expected = 100.0 * (result.policy_mean - result.reference_mean) / (demo.mean() - result.reference_mean)
    assert result.normalized == pytest.approx(expected)
    assert "not the env episodes" in result.demonstrator_source
