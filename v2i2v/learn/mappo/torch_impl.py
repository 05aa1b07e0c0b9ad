"""The tensor math of MAPPO with self-attention (paper Algorithm 2, eqs. 17-23).

- Actor pi_psi: :class:`~v2i2v.learn.nets.GaussianActor`, the offline stage's network (token
  encoder with self-attention blocks ``h <- LN(h + MHA(h))``, eq. 22, and a Gaussian head per
  token); a controlled CAV's action is read from its own token row. The pre-squash std is
  ``sqrt(std_net^2 + min_std^2)``, ``min_std`` the curriculum phase's exploration floor, stored
  with each decision so that pi_old and pi_new use the same one.
- Critic V_phi (eq. 21): the same kind of encoder (own weights) -> attention pooling (a learned
  query over the tokens; masked mean pooling in the no-attention ablation) -> Linear -> a scalar.
- Masks (eq. 23): a key is -inf for padding and for inactive agents, a controlled CAV's row
  (``is_controlled_cav``) among the first A whose ``agent_mask`` is 0 (a CAV leaving on this
  step), so such a token changes nothing in anyone else's output.
- (17) GAE over each worker's decisions; (18-19) the clipped objective per agent, with the team's
  advantage shared by the live agents of a decision (MAPPO: a per-agent ratio rather than the
  joint one, whose product over up to 6 CAVs would make the clip meaningless); (20) the critic's
  squared error; an entropy bonus (the pre-squash Gaussian's); K epochs of minibatches, stopped
  before a step whose KL(pi_old || pi_new) estimate exceeds delta_t.

The squashed action is ``a = tanh(u)``; the buffer keeps ``u``, since the tanh Jacobian in
log pi(a) does not depend on the weights and cancels in the ratio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from v2i2v.codec.observation import COLUMN
from v2i2v.learn.mappo.config import MAPPOConfig
from v2i2v.learn.nets import GaussianActor, NetConfig, make_encoder

ACTION_DIM = 2
CONTROLLED = COLUMN["is_controlled_cav"]
"""Token column of the controlled-CAV flag."""


def key_mask(tokens: torch.Tensor, mask: torch.Tensor, agent_mask: torch.Tensor) -> torch.Tensor:
    """Which tokens may be attended to: (B, E) bool, real and not an inactive agent (eq. 23).

    ``tokens`` (B, E, F), ``mask`` (B, E) bool, ``agent_mask`` (B, A) bool."""
    A = agent_mask.shape[1]
    inactive = (tokens[:, :A, CONTROLLED] > 0.5) & ~agent_mask  # (B, A)
    keys = mask.clone()
    keys[:, :A] &= ~inactive
    return keys


class AttentionCritic(nn.Module):
    """V(o_c) = Linear(AttentionPool(SA(Encoder(o_c)))) (eq. 21)."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = make_encoder(cfg)
        if cfg.attention:
            self.query = nn.Parameter(torch.zeros(1, 1, cfg.hidden))
            nn.init.normal_(self.query, std=0.02)
            self.pool = nn.MultiheadAttention(cfg.hidden, cfg.heads, batch_first=True)
        self.head = nn.Linear(cfg.hidden, 1)

    def forward(self, tokens: torch.Tensor, keys: torch.Tensor) -> torch.Tensor:
        """(B, E, F) tokens, (B, E) bool keys -> (B,) values."""
        h = self.encoder(tokens, keys)  # (B, E, H)
        any_key = keys.any(dim=1, keepdim=True)  # (B, 1)
        if self.cfg.attention:
            pad = ~keys & any_key  # an observation with no key at all pools over every row (no NaN)
            pooled, _ = self.pool(self.query.expand(h.shape[0], -1, -1), h, h, key_padding_mask=pad,
                                  need_weights=False)
            pooled = pooled[:, 0]  # (B, H)
        else:
            w = (keys | ~any_key).unsqueeze(-1).float()  # (B, E, 1)
            pooled = (h * w).sum(1) / w.sum(1)  # (B, H)
        return self.head(pooled).squeeze(-1)


def policy_dist(actor: GaussianActor, tokens: torch.Tensor, keys: torch.Tensor, n_agents: int,
                min_std: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(mean, std) of the pre-squash Gaussian of the first ``n_agents`` rows: each (B, A, 2);
    ``min_std`` (B,) the exploration floor of each observation."""
    mu, std = actor.distribution(tokens, keys)  # (B, E, 2) each
    mu, std = mu[:, :n_agents], std[:, :n_agents]
    std = torch.sqrt(std.pow(2) + min_std.view(-1, 1, 1).pow(2))
    return mu, std


def gaussian_log_prob(u: torch.Tensor, mu: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """log N(u; mu, std) summed over the action's dimensions: (..., 2) -> (...)."""
    return (-0.5 * ((u - mu) / std).pow(2) - std.log() - 0.5 * math.log(2 * math.pi)).sum(-1)


def gaussian_entropy(std: torch.Tensor) -> torch.Tensor:
    """Entropy of N(., std) summed over the action's dimensions: (..., 2) -> (...)."""
    return (0.5 + 0.5 * math.log(2 * math.pi) + std.log()).sum(-1)


def gae(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray, ends: np.ndarray,
        terminal: np.ndarray, gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Advantages and returns of one worker's decisions in order (eq. 17), all (T,).

    ``next_values[t]``: V of the observation after decision t (used where the episode goes on, or
    was cut by the time limit or the rollout's end); ``ends[t]``: the trajectory stops after t
    (episode over or rollout cut); ``terminal[t]``: it ended for good (no bootstrap)."""
    T = len(rewards)
    adv = np.zeros(T, dtype=np.float64)
    last = 0.0
    for t in range(T - 1, -1, -1):
        boot = 0.0 if terminal[t] else next_values[t]
        delta = rewards[t] + gamma * boot - values[t]
        last = delta + (0.0 if ends[t] else gamma * lam * last)
        adv[t] = last
    return adv.astype(np.float32), (adv + values).astype(np.float32)


@dataclass(frozen=True)
class Batch:
    """A rollout's decisions as tensors (one row per decision)."""

    tokens: torch.Tensor  # (N, E, F)
    mask: torch.Tensor  # (N, E) bool, real tokens
    agent_mask: torch.Tensor  # (N, A) bool, live agents
    u: torch.Tensor  # (N, A, 2) pre-squash actions
    log_prob: torch.Tensor  # (N, A) log N(u; mu_old, std_old)
    min_std: torch.Tensor  # (N,) exploration floor the action was drawn with
    advantage: torch.Tensor  # (N,) GAE, not yet normalised
    returns: torch.Tensor  # (N,) value targets (scaled reward units)

    def __len__(self) -> int:
        return int(self.tokens.shape[0])

    def rows(self, idx: torch.Tensor) -> "Batch":
        return Batch(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))


@dataclass(frozen=True)
class MAPPOLoss:
    """Means over one update's gradient steps, by name (plain floats)."""

    policy: float  # clipped surrogate loss (eqs. 18-19), to minimise
    value: float  # critic's squared error (eq. 20)
    entropy: float  # mean entropy of the live agents' Gaussians [nats]
    kl: float  # KL(pi_old || pi_new) estimate of the last minibatch seen
    clip_fraction: float  # share of live agent-decisions whose ratio left [1 - eps, 1 + eps]
    steps: int  # gradient steps taken
    stopped_early: bool  # the KL threshold stopped the epochs


class MAPPO:
    """Actor, critic, their optimisers and the PPO update."""

    def __init__(self, config: MAPPOConfig, net: NetConfig, n_agents: int) -> None:
        self.config, self.net, self.n_agents = config, net, n_agents
        self.actor = GaussianActor(net, ACTION_DIM)
        self.critic = AttentionCritic(net)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)

    def modules(self) -> dict[str, nn.Module]:
        return {"actor": self.actor, "critic": self.critic}

    def set_lr(self, actor_lr: float, critic_lr: float) -> None:
        for group in self.actor_opt.param_groups:
            group["lr"] = actor_lr
        for group in self.critic_opt.param_groups:
            group["lr"] = critic_lr

    @torch.inference_mode()
    def act(self, tokens: np.ndarray, mask: np.ndarray, agent_mask: np.ndarray, min_std: float,
            generator: torch.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sample the workers' joint actions: (W, E, F), (W, E), (W, A) -> u (W, A, 2), log pi (W, A),
        V (W,). The networks are in eval mode (no dropout) while acting."""
        self.actor.eval()
        self.critic.eval()
        t, m, am = _tensors(tokens, mask, agent_mask)
        keys = key_mask(t, m, am)
        floor = torch.full((t.shape[0],), float(min_std))
        mu, std = policy_dist(self.actor, t, keys, self.n_agents, floor)
        u = mu + std * torch.randn(mu.shape, generator=generator)
        return u.numpy(), gaussian_log_prob(u, mu, std).numpy(), self.critic(t, keys).numpy()

    @torch.inference_mode()
    def value(self, tokens: np.ndarray, mask: np.ndarray, agent_mask: np.ndarray) -> np.ndarray:
        """V of observations (W, E, F), (W, E), (W, A) -> (W,)."""
        self.critic.eval()
        t, m, am = _tensors(tokens, mask, agent_mask)
        return self.critic(t, key_mask(t, m, am)).numpy()

    def update(self, batch: Batch, kl_threshold: float, generator: torch.Generator) -> MAPPOLoss:
        """K epochs of minibatches over ``batch``; stop before a step whose KL exceeds ``kl_threshold``."""
        cfg = self.config
        train = cfg.dropout > 0  # dropout only where the config asks for it (see MAPPOConfig.dropout)
        self.actor.train(train)
        self.critic.train(train)
        adv = batch.advantage
        adv = (adv - adv.mean()) / (adv.std() + 1e-8) if len(batch) > 1 else adv - adv
        sums = {"policy": 0.0, "value": 0.0, "entropy": 0.0, "clip_fraction": 0.0}
        steps, kl, stopped = 0, 0.0, False
        for _ in range(cfg.epochs):
            order = torch.randperm(len(batch), generator=generator)
            for start in range(0, len(batch), cfg.minibatch):
                idx = order[start:start + cfg.minibatch]
                mb, mb_adv = batch.rows(idx), adv[idx]
                keys = key_mask(mb.tokens, mb.mask, mb.agent_mask)
                mu, std = policy_dist(self.actor, mb.tokens, keys, self.n_agents, mb.min_std)
                log_ratio = gaussian_log_prob(mb.u, mu, std) - mb.log_prob  # (b, A)
                ratio = log_ratio.exp()
                live = mb.agent_mask.float()  # (b, A)
                n_live = live.sum().clamp(min=1.0)
                with torch.no_grad():
                    kl = float((((ratio - 1.0) - log_ratio) * live).sum() / n_live)  # k3 estimator, >= 0
                if kl > kl_threshold:
                    stopped = True
                    break
                a = mb_adv.unsqueeze(1)  # (b, 1): the team's advantage for every live agent
                surrogate = torch.min(ratio * a, ratio.clamp(1.0 - cfg.clip, 1.0 + cfg.clip) * a)
                policy_loss = -(surrogate * live).sum() / n_live
                entropy = (gaussian_entropy(std) * live).sum() / n_live
                value_loss = (self.critic(mb.tokens, keys) - mb.returns).pow(2).mean()
                loss = policy_loss + cfg.value_coef * value_loss - cfg.entropy_coef * entropy
                self.actor_opt.zero_grad()
                self.critic_opt.zero_grad()
                loss.backward()
                if cfg.grad_clip > 0:
                    nn.utils.clip_grad_norm_(self.actor.parameters(), cfg.grad_clip)
                    nn.utils.clip_grad_norm_(self.critic.parameters(), cfg.grad_clip)
                self.actor_opt.step()
                self.critic_opt.step()
                with torch.no_grad():
                    clipped = ((ratio - 1.0).abs() > cfg.clip).float()
                    sums["clip_fraction"] += float((clipped * live).sum() / n_live)
                sums["policy"] += policy_loss.item()
                sums["value"] += value_loss.item()
                sums["entropy"] += entropy.item()
                steps += 1
            if stopped:
                break
        self.actor.eval()
        self.critic.eval()
        means = {k: v / max(steps, 1) for k, v in sums.items()}
        return MAPPOLoss(**means, kl=kl, steps=steps, stopped_early=stopped)


def _tensors(tokens: np.ndarray, mask: np.ndarray, agent_mask: np.ndarray):
    return (torch.as_tensor(np.asarray(tokens, dtype=np.float32)),
            torch.as_tensor(np.asarray(mask).astype(bool)),
            torch.as_tensor(np.asarray(agent_mask).astype(bool)))
