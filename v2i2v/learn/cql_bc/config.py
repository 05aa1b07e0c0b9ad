"""Configuration of offline pre-training: CQL with twin critics plus behaviour cloning (paper
Algorithm 1, eqs. 12-15). Kept apart from the torch code (:mod:`.torch_impl`) so the CLI, YAML
files and tests build the trainer the same way.

Two named sizes: :data:`PAPER` (the paper's encoder: 8 heads, 3 layers, hidden 256) and
:data:`CPU` (the default: a smaller encoder and batch that train on a 2-core machine within the
budget of ``v2i2v record`` + ``v2i2v train offline`` in 20 minutes; see the README for both costs).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from v2i2v.config import ConfigError, load_preset


@dataclass(frozen=True)
class CQLBCConfig:
    """Every coefficient of CQL + BC, with its unit and default."""

    gamma: float = 0.99  # discount per decision [-]
    tau: float = 0.005  # soft target update, Qbar <- tau Q + (1 - tau) Qbar, per gradient step [-]
    alpha: float = 1.0  # CQL weight of the conservative term (eq. 13), > 0 [-]
    lambda_bc: float = 2.5  # behaviour-cloning weight of the actor (eq. 14) [-]
    n_actions: int = 10  # sampled actions per state in the logsumexp, of each kind (uniform, policy) [-]
    reward_scale: float = 0.1  # rewards are multiplied by this before the TD target (Q in scaled units) [-]
    actor_lr: float = 1e-4  # Adam learning rate of the actor [-]
    critic_lr: float = 3e-4  # Adam learning rate of each critic [-]
    grad_clip: float = 10.0  # max global norm of each network's gradient (0: none) [-]
    batch_size: int = 128  # transitions per gradient step [-]
    epochs: int = 20  # passes over the data (an epoch: len(data) / batch_size gradient steps) [-]
    steps_per_epoch: int | None = None  # gradient steps per epoch (default: len(data) // batch_size) [-]
    hidden: int = 64  # encoder width [-]
    heads: int = 4  # attention heads [-]
    layers: int = 2  # self-attention blocks [-]
    dropout: float = 0.1  # attention dropout [-]
    attention: bool = True  # False: the no-attention ablation (per-token MLP + mean pooling)
    holdout_share: float = 0.1  # share of the recorded tracks held out of training to measure the actor's action error on [-]
    mixed_buffer: bool = False  # True: one pooled buffer (the paper's ablation); False: balanced manoeuvre sub-buffers
    # torch CPU threads while training [-]; 1 by default: on a loaded 2-core machine two threads
    # contend and ran a step ~6x slower (1.8 s vs 0.29 s with the cpu preset)
    threads: int = 1
    seed: int = 0  # seed of the networks' initialisation and of the sampling [-]

    def __post_init__(self) -> None:
        for name in ("alpha", "lambda_bc", "grad_clip"):
            if getattr(self, name) < 0:
                raise ConfigError(f"cql_bc.{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.holdout_share < 1.0:
            raise ConfigError(f"cql_bc.holdout_share must be in [0, 1), got {self.holdout_share}")
        if not 0.0 <= self.gamma < 1.0:
            raise ConfigError(f"cql_bc.gamma must be in [0, 1), got {self.gamma}")
        if not 0.0 < self.tau <= 1.0:
            raise ConfigError(f"cql_bc.tau must be in (0, 1], got {self.tau}")
        for name in ("n_actions", "batch_size", "epochs", "hidden", "heads", "layers", "threads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"cql_bc.{name} must be at least 1, got {getattr(self, name)}")
        if self.steps_per_epoch is not None and self.steps_per_epoch < 1:
            raise ConfigError(f"cql_bc.steps_per_epoch must be at least 1, got {self.steps_per_epoch}")
        if self.hidden % self.heads:
            raise ConfigError(f"cql_bc.hidden ({self.hidden}) must be a multiple of cql_bc.heads ({self.heads})")
        if self.actor_lr <= 0 or self.critic_lr <= 0:
            raise ConfigError("cql_bc.actor_lr and cql_bc.critic_lr must be positive")

    def replace(self, **changes: Any) -> "CQLBCConfig":
        """A copy with ``changes`` (None values are ignored, so CLI options can pass through)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


CPU = CQLBCConfig()
"""The default: sized for a 2-core CPU (hidden 64, 4 heads, 2 layers, batch 128)."""
PAPER = CQLBCConfig(hidden=256, heads=8, layers=3, batch_size=256)
"""The paper's encoder (8 heads, 3 layers, hidden 256, dropout 0.1)."""
PRESETS = {"cpu": CPU, "paper": PAPER}
"""Named configurations (``--preset``)."""


def load_config(path: Path | None = None, preset: str = "cpu") -> CQLBCConfig:
    """The ``preset``'s config, overridden by the YAML file ``path`` (unknown keys rejected)."""
    return load_preset(CQLBCConfig, PRESETS, path, preset)