"""MAPPO's tensor math without SUMO: inactive agents are masked out of everyone's attention,
GAE matches its recursion by hand, a few updates give finite losses, a seed fixes the weights."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from v2i2v.codec.observation import COLUMN, N_FEATURES
from v2i2v.learn.mappo.config import MAPPOConfig
from v2i2v.learn.mappo.torch_impl import MAPPO, AttentionCritic, Batch, gae, key_mask, policy_dist
from v2i2v.learn.nets import GaussianActor, NetConfig

E, A = 8, 3
NET = NetConfig(n_features=N_FEATURES, max_entities=E, hidden=16, heads=2, layers=2, dropout=0.0)
TINY = MAPPOConfig(hidden=16, heads=2, layers=2, n_cavs_max=A, minibatch=16, epochs=3, actor_lr=1e-3,
                   critic_lr=1e-3)


def _scene(batch: int = 1, seed: int = 0):
    """Tokens with 3 controlled CAVs (rows 0-2), 3 other road users and 2 padding rows."""
    g = torch.Generator().manual_seed(seed)
    tokens = torch.rand((batch, E, N_FEATURES), generator=g) * 2 - 1
    tokens[:, :, COLUMN["is_controlled_cav"]] = 0.0
    tokens[:, :A, COLUMN["is_controlled_cav"]] = 1.0
    mask = torch.zeros((batch, E), dtype=torch.bool)
    mask[:, :6] = True
    agent_mask = torch.ones((batch, A), dtype=torch.bool)
    return tokens, mask, agent_mask


@pytest.mark.parametrize("attention", [True, False])
def test_inactive_agent_changes_nothing_for_the_others(attention):
    torch.manual_seed(0)
    net = NetConfig(**{**NET.__dict__, "attention": attention})
    actor, critic = GaussianActor(net).eval(), AttentionCritic(net).eval()
    tokens, mask, agent_mask = _scene()
    agent_mask[:, 1] = False  # CAV in row 1 leaves on this step
    other = tokens.clone()
    other[:, 1, 5:] = -other[:, 1, 5:] + 0.3  # its token changes, its controlled flag stays

    def outputs(t, am):
        keys = key_mask(t, mask, am)
        mu, std = policy_dist(actor, t, keys, A, torch.zeros(1))
        return mu[:, [0, 2]], std[:, [0, 2]], critic(t, keys)

    with torch.no_grad():
        for a, b in zip(outputs(tokens, agent_mask), outputs(other, agent_mask)):
            assert torch.equal(a, b)
        # the same change to a live agent's token does reach the others (the check can fail)
        live = torch.ones_like(agent_mask)
        mu_a, _, v_a = outputs(tokens, live)
        mu_b, _, v_b = outputs(other, live)
        assert not torch.allclose(mu_a, mu_b) and not torch.allclose(v_a, v_b)


def test_key_mask_keeps_other_road_users_in_agent_rows():
    tokens, mask, agent_mask = _scene()
    tokens[:, 2, COLUMN["is_controlled_cav"]] = 0.0  # row 2 holds an HDV (fewer CAVs than slots)
    agent_mask[:, 2] = False
    agent_mask[:, 1] = False  # a leaving CAV
    keys = key_mask(tokens, mask, agent_mask)[0]
    assert keys.tolist() == [True, False, True, True, True, True, False, False]


def test_gae_matches_the_recursion():
    r = np.array([1.0, 1.0, 1.0, 2.0, 0.0])
    v = np.array([0.5, 0.4, 0.3, 0.2, 0.1])
    nxt = np.array([0.4, 0.3, 0.0, 0.1, 0.7])  # step 2 ends the episode for good; step 4 is cut (bootstrap 0.7)
    ends = np.array([False, False, True, False, True])
    terminal = np.array([False, False, True, False, False])
    g, lam = 0.9, 0.5
    adv, ret = gae(r, v, nxt, ends, terminal, g, lam)
    d = [1 + g * 0.4 - 0.5, 1 + g * 0.3 - 0.4, 1 - 0.3, 2 + g * 0.1 - 0.2, 0 + g * 0.7 - 0.1]
    want = [d[0] + g * lam * (d[1] + g * lam * d[2]), d[1] + g * lam * d[2], d[2], d[3] + g * lam * d[4], d[4]]
    np.testing.assert_allclose(adv, want, rtol=1e-6)
    np.testing.assert_allclose(ret, np.array(want) + v, rtol=1e-6)


def _batch(n: int = 64, seed: int = 0) -> Batch:
    tokens, mask, agent_mask = _scene(n, seed)
    g = torch.Generator().manual_seed(seed + 1)
    agent_mask[: n // 2, 2] = False
    u = torch.randn((n, A, 2), generator=g)
    return Batch(tokens=tokens, mask=mask, agent_mask=agent_mask, u=u, log_prob=torch.full((n, A), -2.0),
                 min_std=torch.full((n,), 0.3), advantage=torch.randn(n, generator=g),
                 returns=torch.randn(n, generator=g))


def _trained(seed: int, updates: int = 3) -> MAPPO:
    torch.manual_seed(seed)
    algo = MAPPO(TINY.replace(seed=seed), NET, n_agents=A)
    batch, gen = _batch(), torch.Generator().manual_seed(seed)
    for _ in range(updates):
        loss = algo.update(batch, kl_threshold=10.0, generator=gen)
        assert all(np.isfinite([loss.policy, loss.value, loss.entropy, loss.kl]))
        assert loss.steps == TINY.epochs * 4 and not loss.stopped_early
    return algo


def test_updates_are_finite_and_seeded():
    a, b, c = _trained(0), _trained(0), _trained(1)
    for name in ("actor", "critic"):
        sa, sb, sc = (x.modules()[name].state_dict() for x in (a, b, c))
        assert all(torch.equal(sa[k], sb[k]) for k in sa)
        assert any(not torch.equal(sa[k], sc[k]) for k in sa)


def test_kl_threshold_stops_the_epochs():
    torch.manual_seed(0)
    algo = MAPPO(TINY, NET, n_agents=A)
    batch = _batch()
    # log pi_old far from the current policy: the first minibatch's KL already exceeds a tiny threshold
    loss = algo.update(batch, kl_threshold=1e-6, generator=torch.Generator().manual_seed(0))
    assert loss.stopped_early and loss.steps == 0


def test_critic_learns_the_returns():
    torch.manual_seed(0)
    algo = MAPPO(TINY.replace(epochs=10, critic_lr=3e-3), NET, n_agents=A)
    batch = _batch()
    before = algo.update(batch, kl_threshold=10.0, generator=torch.Generator().manual_seed(0)).value
    after = algo.update(batch, kl_threshold=10.0, generator=torch.Generator().manual_seed(0)).value
    assert after < 0.5 * before
