"""Networks over the centralized token set (DESIGN.md, Learning; paper eqs. 21-23).

- :class:`AttentionEncoder`: token embedding plus a learned position encoding, then
  ``layers`` self-attention blocks ``h <- LN(h + MHA(h, H, H))`` (eq. 22) whose keys are
  masked with -inf for padding rows (eq. 23). The online stage reuses it.
- :class:`PoolEncoder`: the no-attention ablation, a per-token MLP whose output is the
  token's own embedding plus the masked mean of all tokens.
- :class:`GaussianActor`: an encoder and a tanh-squashed Gaussian head per token; a
  controlled CAV's action is read from its own row. Its log std is bounded smoothly
  (:func:`bound_log_std`), so it keeps a gradient at its bounds.
- :class:`QCritic`: Q(x, a) of the ego (row 0): an encoder, then an MLP on the ego's
  embedding and the action. One encoding serves any number of actions per state.

Torch is imported only inside :mod:`v2i2v.learn` and the ``policy`` controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
"""Bounds of the Gaussian's log standard deviation (pre-squash) [-]."""


def bound_log_std(raw: torch.Tensor) -> torch.Tensor:
    """The head's raw log std softly bounded to about (LOG_STD_MIN, LOG_STD_MAX).

    ``LOG_STD_MAX - softplus(LOG_STD_MAX - (LOG_STD_MIN + softplus(raw - LOG_STD_MIN)))``: within
    [LOG_STD_MAX - softplus(LOG_STD_MAX - LOG_STD_MIN), LOG_STD_MAX] = [-5.0009, 2]; close to
    the identity in the middle of the range (-3 -> -2.88, -1.5 -> -1.50, 0 -> -0.12); smooth, and
    with a gradient that is never zero: 0.5 at either bound, sigmoid-shaped beyond it (0.05 at -8).
    A hard ``clamp`` passes no gradient beyond a bound, so a std that behaviour cloning drove to the
    lower bound stayed there for good:
    online PPO could not widen it (issue 12). The weights are the clamp's (same names and shapes);
    only the std of a raw value near or past a bound changes, not the mean action.
    """
    low = LOG_STD_MIN + nn.functional.softplus(raw - LOG_STD_MIN)
    return LOG_STD_MAX - nn.functional.softplus(LOG_STD_MAX - low)


@dataclass(frozen=True)
class NetConfig:
    """Sizes of the encoder every network of this stage shares."""

    n_features: int  # F, columns of a token [-]
    max_entities: int  # E, tokens per observation (the position encoding's length) [-]
    hidden: int = 256  # embedding width [-]
    heads: int = 8  # attention heads [-]
    layers: int = 3  # self-attention blocks [-]
    dropout: float = 0.1  # dropout inside attention [-]
    attention: bool = True  # False: the mean-pooling MLP of the no-attention ablation


class AttentionEncoder(nn.Module):
    """Token embedding + learned position encoding + ``layers`` blocks ``h <- LN(h + MHA(h))``."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        if cfg.hidden % cfg.heads:
            raise ValueError(f"hidden ({cfg.hidden}) must be a multiple of heads ({cfg.heads})")
        self.embed = nn.Linear(cfg.n_features, cfg.hidden)
        self.position = nn.Parameter(torch.zeros(cfg.max_entities, cfg.hidden))
        nn.init.normal_(self.position, std=0.02)
        self.attn = nn.ModuleList(nn.MultiheadAttention(cfg.hidden, cfg.heads, dropout=cfg.dropout, batch_first=True)
                                  for _ in range(cfg.layers))
        self.norm = nn.ModuleList(nn.LayerNorm(cfg.hidden) for _ in range(cfg.layers))

    def forward(self, tokens: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """(B, E, F) tokens, (B, E) bool mask (True = real) -> (B, E, H) embeddings."""
        h = self.embed(tokens) + self.position  # (B, E, H)
        # a row with no real token at all would make every key -inf (NaN softmax): let it see itself
        pad = ~mask
        pad = pad & mask.any(dim=1, keepdim=True)  # (B, E)
        for attn, norm in zip(self.attn, self.norm):
            out, _ = attn(h, h, h, key_padding_mask=pad, need_weights=False)
            h = norm(h + out)
        return h


class PoolEncoder(nn.Module):
    """No self-attention (the paper's ablation): per-token MLP, plus the masked mean of the tokens."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        layers: list[nn.Module] = [nn.Linear(cfg.n_features, cfg.hidden), nn.ReLU()]
        for _ in range(max(cfg.layers - 1, 0)):
            layers += [nn.Linear(cfg.hidden, cfg.hidden), nn.ReLU()]
        self.mlp = nn.Sequential(*layers)
        self.position = nn.Parameter(torch.zeros(cfg.max_entities, cfg.hidden))

    def forward(self, tokens: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        h = self.mlp(tokens) + self.position  # (B, E, H)
        w = mask.unsqueeze(-1).float()  # (B, E, 1)
        pooled = (h * w).sum(1, keepdim=True) / w.sum(1, keepdim=True).clamp(min=1.0)  # (B, 1, H)
        return h + pooled


def make_encoder(cfg: NetConfig) -> nn.Module:
    """The encoder ``cfg`` names (attention, or the pooling ablation)."""
    return AttentionEncoder(cfg) if cfg.attention else PoolEncoder(cfg)


class GaussianActor(nn.Module):
    """pi(a | x) per token: a tanh-squashed Gaussian over [a_long, a_lat] in [-1, 1]^2."""

    def __init__(self, cfg: NetConfig, action_dim: int = 2) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = make_encoder(cfg)
        self.head = nn.Linear(cfg.hidden, 2 * action_dim)

    def distribution(self, tokens: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mean, std) of the pre-squash Gaussian of every token: each (B, E, A)."""
        mu, log_std = self.head(self.encoder(tokens, mask)).chunk(2, dim=-1)
        return mu, bound_log_std(log_std).exp()

    def forward(self, tokens: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """The deterministic action tanh(mean) of every token: (B, E, A)."""
        mu, _ = self.distribution(tokens, mask)
        return torch.tanh(mu)


def squashed_sample(mu: torch.Tensor, std: torch.Tensor, n: int | None = None,
                    generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Reparameterised sample(s) of tanh(N(mu, std)) and their log-density.

    ``mu``, ``std``: (B, A). Returns (B, A) and (B,), or with ``n`` (B, n, A) and (B, n)."""
    if n is not None:
        mu, std = mu.unsqueeze(1).expand(-1, n, -1), std.unsqueeze(1).expand(-1, n, -1)
    eps = torch.randn(mu.shape, generator=generator, dtype=mu.dtype)
    u = mu + std * eps
    a = torch.tanh(u)
    normal = -0.5 * eps.pow(2) - std.log() - 0.5 * torch.log(torch.tensor(2.0 * torch.pi))
    log_prob = (normal - torch.log1p(-a.pow(2) + 1e-6)).sum(-1)
    return a, log_prob


class QCritic(nn.Module):
    """Q(x, a) of the ego (row 0 of the tokens): encoder, then an MLP on [h_ego, a]."""

    def __init__(self, cfg: NetConfig, action_dim: int = 2) -> None:
        super().__init__()
        self.encoder = make_encoder(cfg)
        self.head = nn.Sequential(nn.Linear(cfg.hidden + action_dim, cfg.hidden), nn.ReLU(), nn.Linear(cfg.hidden, 1))

    def embed(self, tokens: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """The ego's embedding: (B, H)."""
        return self.encoder(tokens, mask)[:, 0]

    def value(self, h: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q from the ego's embedding ``h`` (B, H) and ``action`` (B, A) -> (B,), or (B, n, A) -> (B, n)."""
        if action.dim() == 3:
            h = h.unsqueeze(1).expand(-1, action.shape[1], -1)  # (B, n, H)
        return self.head(torch.cat([h, action], dim=-1)).squeeze(-1)

    def forward(self, tokens: torch.Tensor, mask: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.value(self.embed(tokens, mask), action)
