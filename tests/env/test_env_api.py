"""The environments on short real runs: PettingZoo and Gymnasium API conformance on every
site, agents' life cycle, determinism, and the README example."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import v2i2v
from v2i2v.config import ConfigError
from v2i2v.env import EnvConfig

SITES = ["tokushima", "campus", "hyogo", "fukuoka"]
SHORT = dict(n_cavs=2, max_episode_s=25.0)


SITE_PARAMS = SITES


def tolerate_pettingzoo_probe(env):
    """parallel_api_test resets once with ``options={"options": 1}`` to see that reset takes
    options; the env rejects unknown reset options (tests/env/test_episodes.py), so that one
    probe is passed on as no options."""
    reset = env.reset

    def probed(seed=None, options=None):
        return reset(seed=seed, options=None if options == {"options": 1} else options)

    env.reset = probed
    return env


@pytest.mark.parametrize("site", SITE_PARAMS)
def test_parallel_api(site):
    env = tolerate_pettingzoo_probe(v2i2v.make_parallel_env(site, **SHORT))
    try:
        with warnings.catch_warnings():
            # an episode can end (collision, time limit) before every CAV of it was taken over
            warnings.filterwarnings("ignore", message="No agents present but not all possible_agents")
            parallel_api_test(env, num_cycles=150)
    finally:
        env.close()


@pytest.mark.parametrize("site", SITE_PARAMS)
def test_gym_api(site):
    env = v2i2v.make_env(site, **SHORT)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*render")
            check_env(env, skip_render_check=True)
    finally:
        env.close()


@pytest.fixture(scope="module")
def tokushima():
    env = v2i2v.make_parallel_env("tokushima", n_cavs=3, max_episode_s=30.0)
    yield env
    env.close()


def run_episode(env, seed, policy, n_cavs=None):
    obs, _ = env.reset(seed=seed, options={"n_cavs": n_cavs} if n_cavs else None)
    trace = [(dict(obs), {}, {}, {}, {})]
    while env.agents:
        trace.append(env.step({a: policy(a, env.cosim.sim.time_s) for a in env.agents}))
    return trace


def wiggle(agent, t):
    return np.array([np.sin(t), 0.0], dtype=np.float32)


def test_same_seed_same_episode(tokushima):
    first = run_episode(tokushima, 3, wiggle)
    second = run_episode(tokushima, 3, wiggle)
    assert len(first) == len(second) > 5
    for (o1, r1, te1, tr1, _), (o2, r2, te2, tr2, _) in zip(first, second):
        assert o1.keys() == o2.keys() and r1 == r2 and te1 == te2 and tr1 == tr2
        for a in o1:
            np.testing.assert_array_equal(o1[a]["tokens"], o2[a]["tokens"])
            assert o1[a]["agent_index"] == o2[a]["agent_index"]


def test_agent_life_cycle(tokushima):
    obs, _ = tokushima.reset(seed=5, options={"n_cavs": 3})
    assert tokushima.agents and set(tokushima.possible_agents) == set(tokushima.episode_cavs)
    assert len(tokushima.possible_agents) == 3
    seen, finished = set(tokushima.agents), {}
    while tokushima.agents:
        live = list(tokushima.agents)
        obs, rew, term, trunc, info = tokushima.step({a: np.zeros(2) for a in live})
        assert set(live) <= set(obs) and obs.keys() == rew.keys() == term.keys() == trunc.keys() == info.keys()
        for a, o in obs.items():
            E = tokushima.config.observation.max_entities
            i = o["agent_index"]
            assert i == E or o["tokens"][i, 0] == 1.0  # the agent's own token is a controlled CAV's
            terms = info[a]["reward_terms"]
            assert rew[a] == pytest.approx(sum(terms.values()) if a in live else 0.0)
            if term[a] or trunc[a]:
                finished[a] = info[a]["ended_by"]
                assert a not in tokushima.agents
        assert not set(tokushima.agents) & set(finished)
        seen |= set(obs)
    assert set(finished) == seen
    assert tokushima.over


def test_time_limit_truncates(tokushima):
    tokushima.close()  # libsumo: one simulation per process
    env = v2i2v.make_parallel_env("tokushima", n_cavs=3, max_episode_s=5.0)
    try:
        env.reset(seed=1)
        last = None
        while env.agents:
            last = env.step({a: np.array([-1.0, 0.0]) for a in env.agents})  # brake: nobody gets through
        _, _, term, trunc, info = last
        assert env.truncated and all(trunc.values()) and not any(term.values())
        assert {i["ended_by"] for i in info.values()} == {"time_limit"}
        assert env.clock_s == pytest.approx(5.0)  # the clock starts at the first decision
    finally:
        env.close()


def test_collision_ends_the_episode_with_its_penalty(tokushima):
    for seed in range(6):  # full throttle: some episode ends in a collision
        tokushima.reset(seed=seed, options={"n_cavs": 3})
        while tokushima.agents:
            last = tokushima.step({a: np.array([1.0, 0.0]) for a in tokushima.agents})
        if tokushima.end_reason == "collision":
            break
    _, rew, term, trunc, info = last
    crashed = [a for a, i in info.items() if i["ended_by"] == "collision"]
    assert crashed and tokushima.collided and all(term.values()) and not any(trunc.values())
    terms = info[crashed[0]]["reward_terms"]
    assert terms["collision"] == -50.0 and terms["success"] == 0.0


def test_success_when_every_cav_gets_through(tokushima):
    tokushima.reset(seed=0, options={"n_cavs": 2})
    total = {}
    while tokushima.agents:
        last = tokushima.step({a: np.zeros(2) for a in tokushima.agents})  # hold speed
        for k, v in next(iter(last[4].values()))["reward_terms"].items():
            total[k] = total.get(k, 0.0) + v
    _, _, term, _, info = last
    assert all(term.values()) and not tokushima.collided
    assert next(iter(info.values()))["reward_terms"]["success"] == 100.0
    assert total["progress"] > 0.5 * 2 * 40.0  # two CAVs across the 50 m wide service area
    assert total["smooth"] == 0.0  # a constant action never changes


def test_action_becomes_command(tokushima):
    cmd = tokushima.command(np.array([-1.0, 0.0]), "w_in_1")
    assert cmd.accel_mps2 == -tokushima.site.config.cav.emergency_decel_mps2 and cmd.lane_change == 0


def test_lane_intent_on_a_three_lane_arm():
    env = v2i2v.make_parallel_env("fukuoka")  # no SUMO until reset
    # w_in: lane 0 sidewalk, 1 kerb (left in left-hand traffic), 3 median
    assert env.command(np.array([0.0, -1.0]), "w_in_2").lane_change == -1
    assert env.command(np.array([0.0, 1.0]), "w_in_2").lane_change == +1
    assert env.command(np.array([0.0, -1.0]), "w_in_1").lane_change == 0
    assert env.command(np.array([0.0, 0.2]), "w_in_2").lane_change == 0


def test_config_is_typed():
    with pytest.raises(ConfigError):
        EnvConfig.from_kwargs(n_cav=3)  # typo
    with pytest.raises(ConfigError):
        EnvConfig.from_kwargs(decision_interval_s=0.07)  # not a whole number of steps
    cfg = EnvConfig.from_kwargs(observation={"max_entities": 16}, reward={"alpha_c": 10.0})
    assert cfg.observation.max_entities == 16 and cfg.reward.alpha_c == 10.0


README_EXAMPLE = '''
import numpy as np
import v2i2v

env = v2i2v.make_env("tokushima", max_episode_s=30)  # the RSU's joint decision, Gymnasium API
policies = {"random": lambda obs: env.action_space.sample(),
            "constant speed": lambda obs: np.zeros(env.action_space.shape, np.float32)}
for name, policy in policies.items():
    obs, info = env.reset(seed=0, options={"n_cavs": 3})
    ret, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        ret, done = ret + reward, terminated or truncated
    print(f"{name}: return {ret:.1f} after {info['time_s']:.1f} s")
env.close()
'''


def test_readme_example_runs(tokushima, capsys):
    tokushima.close()  # libsumo: one simulation per process
    exec(compile(README_EXAMPLE, "README example", "exec"), {})
    out = capsys.readouterr().out
    assert "random: return" in out and "constant speed: return" in out
