"""The tensor math of CQL + BC (paper Algorithm 1, eqs. 12-15): networks, losses, one update.

Per batch (x, a, r, x', done), for each critic i in {1, 2}:

- (12) TD target ``y = s r + gamma (1 - done) min(Qbar_1, Qbar_2)(x', a')``, ``a' ~ pi(x')``,
  with ``s`` the config's ``reward_scale``;
- (13) ``L_Qi = E[(Q_i(x, a) - y)^2] + alpha E_x[logmeanexp_j Q_i(x, a_j) - Q_i(x, a)]``, the
  a_j being ``n_actions`` uniform random actions and ``n_actions`` current-policy actions at x
  (log-mean rather than log-sum: the constant log(2n) shifts the logged term to 0 for a flat Q
  and changes no gradient);
- (14) ``L_pi = -E[min(Q_1, Q_2)(x, a~pi(x))] + lambda_bc E[||mean_pi(x) - a||^2]``: the value
  of a reparameterised sample, and behaviour cloning of the policy's deterministic action on
  every labelled row (each controlled CAV's action is read from its own row), the mean over a
  transition's labelled rows (single-CAV data: the ego's row alone);
- (15) ``L = L_Q1 + L_Q2 + L_pi``; the targets follow softly, ``Qbar <- tau Q + (1 - tau) Qbar``.

The critics and the actor's value term read the ego's row (row 0): the reward and the next
state are the ego's. Behaviour cloning reads every labelled row (multi-CAV data labels every
controlled CAV of the observation).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import torch

from v2i2v.learn.cql_bc.config import CQLBCConfig
from v2i2v.learn.nets import GaussianActor, NetConfig, QCritic, squashed_sample

ACTION_DIM = 2


@dataclass(frozen=True)
class Batch:
    """One batch of transitions as tensors."""

    tokens: torch.Tensor  # (B, E, F)
    mask: torch.Tensor  # (B, E) bool
    action: torch.Tensor  # (B, 2)
    reward: torch.Tensor  # (B,)
    next_tokens: torch.Tensor  # (B, E, F)
    next_mask: torch.Tensor  # (B, E) bool
    done: torch.Tensor  # (B,) float, 1 where the ego's track ended
    labels: torch.Tensor  # (B, E, 2) each controlled row's action
    label_mask: torch.Tensor  # (B, E) bool, the rows with a label (row 0, the ego's, always)


@dataclass(frozen=True)
class CQLBCLoss:
    """The losses of one update, by name (plain floats)."""

    q1: float  # critic 1's loss: TD + alpha * conservative
    q2: float  # critic 2's loss
    td1: float  # critic 1's mean squared TD error
    td2: float  # critic 2's
    conservative1: float  # critic 1's logmeanexp_j Q(x, a_j) - Q(x, a_data)
    conservative2: float  # critic 2's
    actor: float  # the actor's loss (eq. 14)
    bc: float  # E ||mean_pi(x) - a||^2 over the labelled rows (mean per transition, then over the batch)
    actor_value: float  # E min(Q1, Q2)(x, a ~ pi(x))
    q_data: float  # E min(Q1, Q2)(x, a_data)


def bc_loss(action: torch.Tensor, labels: torch.Tensor, label_mask: torch.Tensor) -> torch.Tensor:
    """E ||action - label||^2: (B, E, A) actions and labels, (B, E) bool mask; the mean over each
    transition's labelled rows, then over the batch (so every recorded decision weighs the same,
    however many egos share its scene)."""
    w = label_mask.float()  # (B, E)
    err = (action - labels).pow(2).sum(-1)  # (B, E)
    return ((err * w).sum(1) / w.sum(1).clamp(min=1.0)).mean()


class CQLBC:
    """Actor, twin critics, their targets and optimizers, with :meth:`update` doing one step of Algorithm 1."""

    def __init__(self, config: CQLBCConfig, n_features: int, max_entities: int) -> None:
        self.config = config
        torch.manual_seed(config.seed)
        self.net = NetConfig(n_features=n_features, max_entities=max_entities, hidden=config.hidden,
                             heads=config.heads, layers=config.layers, dropout=config.dropout,
                             attention=config.attention)
        self.actor = GaussianActor(self.net, ACTION_DIM)
        self.q1, self.q2 = QCritic(self.net, ACTION_DIM), QCritic(self.net, ACTION_DIM)
        self.q1_target, self.q2_target = copy.deepcopy(self.q1).eval(), copy.deepcopy(self.q2).eval()
        for p in (*self.q1_target.parameters(), *self.q2_target.parameters()):
            p.requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam([*self.q1.parameters(), *self.q2.parameters()], lr=config.critic_lr)
        self.generator = torch.Generator().manual_seed(config.seed)

    def modules(self) -> dict[str, torch.nn.Module]:
        """Every network by name (what a checkpoint saves)."""
        return {"actor": self.actor, "q1": self.q1, "q2": self.q2, "q1_target": self.q1_target,
                "q2_target": self.q2_target}

    def train(self, mode: bool = True) -> None:
        """Dropout on (training) or off; the targets always evaluate without it."""
        for m in (self.actor, self.q1, self.q2):
            m.train(mode)

    def update(self, b: Batch) -> CQLBCLoss:
        """One gradient step of the critics, one of the actor, and the soft target update."""
        cfg, g = self.config, self.generator
        n = cfg.n_actions
        B = b.action.shape[0]

        # (12) the TD target, with a' ~ pi(x')
        with torch.no_grad():
            mu_n, std_n = self.actor.distribution(b.next_tokens, b.next_mask)
            a_next, _ = squashed_sample(mu_n[:, 0], std_n[:, 0], generator=g)
            q_next = torch.min(self.q1_target(b.next_tokens, b.next_mask, a_next),
                               self.q2_target(b.next_tokens, b.next_mask, a_next))
            y = cfg.reward_scale * b.reward + cfg.gamma * (1.0 - b.done) * q_next  # (B,)

        # actor at x: the policy's sample for eq. 14, and detached samples for the conservative term
        mu, std = self.actor.distribution(b.tokens, b.mask)
        mu0, std0 = mu[:, 0], std[:, 0]  # (B, A)
        a_pi, _ = squashed_sample(mu0, std0, generator=g)
        with torch.no_grad():
            a_uniform = torch.rand((B, n, ACTION_DIM), generator=g) * 2.0 - 1.0  # (B, n, A)
            a_policy, _ = squashed_sample(mu0.detach(), std0.detach(), n=n, generator=g)  # (B, n, A)
            sampled = torch.cat([a_uniform, a_policy], dim=1)  # (B, 2n, A)

        # (13) each critic: TD + alpha * (logmeanexp over the sampled actions - Q(x, a_data))
        losses, parts, embeds = [], [], []
        for q in (self.q1, self.q2):
            h = q.embed(b.tokens, b.mask)  # (B, H)
            q_data = q.value(h, b.action)  # (B,)
            td = (q_data - y).pow(2).mean()
            lme = torch.logsumexp(q.value(h, sampled), dim=1) - math.log(sampled.shape[1])  # (B,)
            conservative = (lme - q_data).mean()
            losses.append(td + cfg.alpha * conservative)
            parts.append((td.item(), conservative.item(), q_data.detach()))
            embeds.append(h.detach())
        self.critic_opt.zero_grad(set_to_none=True)
        (losses[0] + losses[1]).backward()
        self._clip([*self.q1.parameters(), *self.q2.parameters()])
        self.critic_opt.step()

        # (14) the actor against the updated critics (their embeddings of x from above, held fixed)
        value = torch.min(self.q1.value(embeds[0], a_pi), self.q2.value(embeds[1], a_pi))  # (B,)
        bc = bc_loss(torch.tanh(mu), b.labels, b.label_mask)
        actor_loss = -value.mean() + cfg.lambda_bc * bc
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward()
        self._clip(list(self.actor.parameters()))
        self.actor_opt.step()

        # (15) soft target updates
        with torch.no_grad():
            for q, target in ((self.q1, self.q1_target), (self.q2, self.q2_target)):
                for p, pt in zip(q.parameters(), target.parameters()):
                    pt.lerp_(p, cfg.tau)
        return CQLBCLoss(
            q1=losses[0].item(), q2=losses[1].item(), td1=parts[0][0], td2=parts[1][0],
            conservative1=parts[0][1], conservative2=parts[1][1], actor=actor_loss.item(), bc=bc.item(),
            actor_value=value.mean().item(), q_data=torch.min(parts[0][2], parts[1][2]).mean().item(),
        )

    def _clip(self, params: list[torch.nn.Parameter]) -> None:
        if self.config.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(params, self.config.grad_clip)

    @torch.inference_mode()
    def q_values(self, tokens: torch.Tensor, mask: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """min(Q1, Q2)(x, a) without dropout: (B,) for (B, A) actions, (B, n) for (B, n, A)."""
        was = self.q1.training
        self.q1.eval(), self.q2.eval()
        try:
            return torch.min(self.q1.value(self.q1.embed(tokens, mask), action),
                             self.q2.value(self.q2.embed(tokens, mask), action))
        finally:
            self.q1.train(was), self.q2.train(was)
