"""One simulation per process: a second live simulation in one process is an error, several
envs run side by side in spawned worker processes, and the Gym env's misuse errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import v2i2v
from v2i2v.env.vector import make_vector_env
from v2i2v.sim.cosim import CoSimulation, RunConfig

SHORT = dict(n_cavs=2, max_episode_s=10.0)
ONE_PER_PROCESS = "another simulation is running in this process .* in a process of its own"


def test_a_second_cosimulation_in_one_process_is_an_error():
    first = CoSimulation(RunConfig(site="hyogo", controller="rule"))
    second = CoSimulation(RunConfig(site="tokushima", controller="rule"))
    first.start()
    try:
        with pytest.raises(RuntimeError, match=ONE_PER_PROCESS):
            second.start()
        for _ in range(40):  # the first one still owns its SUMO: its vehicles drive on hyogo's edges
            first.step()
        roads = {first.sim.api.vehicle.getRoadID(v) for v in first.sim.api.vehicle.getIDList()}
        assert roads and all(first.site.net.hasEdge(r) for r in roads)
    finally:
        first.close()
        second.close()
    second.start()  # once the first is closed, the process is free again
    second.close()


def test_reset_of_a_second_env_and_a_sync_vector_env_are_errors():
    a, b = v2i2v.make_env("tokushima", **SHORT), v2i2v.make_env("hyogo", **SHORT)
    try:
        a.reset(seed=0)
        with pytest.raises(RuntimeError, match=ONE_PER_PROCESS):
            b.reset(seed=0)
    finally:
        a.close()
        b.close()
    sync = gym.vector.SyncVectorEnv([lambda: v2i2v.make_env("tokushima", **SHORT),
                                     lambda: v2i2v.make_env("hyogo", **SHORT)])
    try:
        with pytest.raises(RuntimeError, match=ONE_PER_PROCESS):
            sync.reset(seed=0)
    finally:
        sync.close()


def reference(site: str, seed: int, steps: int) -> list[np.ndarray]:
    """Token matrices of ``steps`` zero-action steps of one env in this process."""
    env = v2i2v.make_env(site, **SHORT)
    try:
        obs, _ = env.reset(seed=seed)
        tokens = [obs["tokens"]]
        for _ in range(steps):
            obs, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
            tokens.append(obs["tokens"])
        return tokens
    finally:
        env.close()


def test_vector_env_steps_two_sites_side_by_side_in_processes():
    steps = 4
    envs = make_vector_env(["tokushima", "hyogo"], **SHORT)
    try:
        obs, info = envs.reset(seed=10)
        tokens = [obs["tokens"]]
        assert list(info["site"]) == ["tokushima", "hyogo"]
        for _ in range(steps):
            obs, reward, terminated, truncated, info = envs.step(np.zeros(envs.action_space.shape, np.float32))
            assert reward.shape == (2,)
            tokens.append(obs["tokens"])
        assert list(info["site"]) == ["tokushima", "hyogo"]
    finally:
        envs.close()
    # each worker's observations are its own site's: those of the same env run alone (env i has seed 10 + i)
    for i, (site, seed) in enumerate([("tokushima", 10), ("hyogo", 11)]):
        alone = reference(site, seed, steps)
        for k in range(steps + 1):
            np.testing.assert_array_equal(tokens[k][i], alone[k], err_msg=f"{site}, step {k}")
    assert not np.array_equal(tokens[0][0], tokens[0][1])


@pytest.fixture(scope="module")
def env():
    env = v2i2v.make_env("tokushima", **SHORT)
    yield env
    env.close()


def test_step_before_reset_is_an_error():
    env = v2i2v.make_env("tokushima", **SHORT)
    with pytest.raises(RuntimeError, match=r"step\(\) before reset\(\)"):
        env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()
    with pytest.raises(RuntimeError, match=r"step\(\) after close\(\)"):
        env.step(np.zeros(env.action_space.shape, np.float32))
    with pytest.raises(RuntimeError, match=r"reset\(\) after close\(\)"):
        env.reset(seed=0)


@pytest.mark.parametrize("shape", [(2, 6), (12,), (6, 3), (5, 2)])
def test_an_action_of_the_wrong_shape_is_an_error(env, shape):
    env.reset(seed=0)
    assert env.action_space.shape == (6, 2)
    with pytest.raises(ValueError, match=rf"action must have shape \(6, 2\).*got \({shape[0]},"):
        env.step(np.zeros(shape, np.float32))
    env.step(np.zeros((6, 2), np.float32))  # the env is still usable
