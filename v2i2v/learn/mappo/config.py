"""Configuration of online fine-tuning with MAPPO (paper Algorithm 2, eqs. 16-26). Kept apart from
the torch code (:mod:`.torch_impl`) so the CLI, YAML files, checkpoints and tests build the trainer
the same way.

Where the paper gives a number it is used (gamma 0.99, lambda 0.95, clip 0.1, the paper preset's
8 heads, 3 layers, hidden 256, dropout 0.1); every other value is a choice, and its comment says
why. The whole config is stored in the checkpoint.

Two named sizes: :data:`PAPER` (the paper's encoder) and :data:`CPU` (the default, the offline
stage's cpu encoder: hidden 64, 4 heads, 2 layers), so that the CPU preset fine-tunes the CPU
offline checkpoint and the paper preset the paper one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from v2i2v.config import ConfigError, from_dict, load_preset
from v2i2v.env.reward import RewardConfig


@dataclass(frozen=True)
class PhaseParams:
    """eta_k, what one curriculum phase sets for its episodes (eq. 24)."""

    # floor of the pre-squash Gaussian's std, sqrt(std_net^2 + min_std^2), so the offline actor's
    # narrow std (behaviour cloning shrinks it) still explores [-]
    min_std: float
    arrival_spread_s: float  # the CAVs' planned arrivals at their conflict areas fall within this span [s]
    hdv_density: float  # background HDVs as a multiple of the site's population [-]
    careless_share: float | None = None  # share of pedestrians who cross whatever comes (None: the site's) [-]

    def __post_init__(self) -> None:
        if self.min_std < 0:
            raise ConfigError(f"phase min_std must be >= 0, got {self.min_std}")
        if self.arrival_spread_s < 0:
            raise ConfigError(f"phase arrival_spread_s must be >= 0, got {self.arrival_spread_s}")
        if not 0 <= self.hdv_density <= 5:
            raise ConfigError(f"phase hdv_density must be in [0, 5], got {self.hdv_density}")
        if self.careless_share is not None and not 0 <= self.careless_share <= 1:
            raise ConfigError(f"phase careless_share must be in [0, 1], got {self.careless_share}")


# The phases go from easy to the evaluation's conditions: arrivals spread wider apart (fewer
# simultaneous conflicts) and half the background traffic first, the env's defaults (3 s, the
# site's density and pedestrians) last; exploration narrows from a std of 0.5 (tanh(0.5) ~ 0.46 of
# the action range) to 0.1.
EXPLORATION = PhaseParams(min_std=0.5, arrival_spread_s=6.0, hdv_density=0.5, careless_share=0.0)
GUIDED = PhaseParams(min_std=0.25, arrival_spread_s=4.5, hdv_density=0.75, careless_share=0.0)
AUTONOMOUS = PhaseParams(min_std=0.1, arrival_spread_s=3.0, hdv_density=1.0, careless_share=None)


# The training reward: the paper's terms and coefficients except alpha_s. The safety term is summed every
# decision (0.1 s here, the paper gives no decision rate) over every pair within 10 m, so at alpha_s 2 it
# outweighs the once-per-episode success bonus and collision penalty: on campus, autonomous-phase
# episodes (42 a driver, 7 seeds for each N), SUMO's drivers get every CAV through with no
# collision at 1-6 CAVs and still return -1004 at 6 CAVs (safety -1246) and -381 at 4, while the
# offline actor's episodes that end in a collision after ~5 s return -170: the reward ranks crashing
# early above yielding, and MAPPO learnt accordingly (success 0.36 -> 0.32 over 2,337 episodes).
# alpha_s 0.1 (1/20) puts the demonstrators' safety total at -3 (1 CAV) to -62 (6 CAVs), under the
# success bonus, so success + progress - safety ranks yielding first (6 CAVs: +180 against about -5
# for a crash at 5 s) while a near miss still costs more than a clear passage.
TRAINING_REWARD = RewardConfig(alpha_s=0.1)


@dataclass(frozen=True)
class MAPPOConfig:
    """Every coefficient of MAPPO fine-tuning, with its unit and default."""

    gamma: float = 0.99  # discount per decision (paper) [-]
    gae_lambda: float = 0.95  # GAE lambda (paper, eq. 17) [-]
    clip: float = 0.1  # PPO clip epsilon (paper, eqs. 18-19) [-]
    # weight of the critic loss (eq. 20) in the total; actor and critic are separate networks with
    # separate optimisers, so it only scales the critic's gradient: 0.5 as in PPO's reference code [-]
    value_coef: float = 0.5
    # weight of the entropy bonus; small, since the curriculum's std floor already explores [-]
    entropy_coef: float = 0.001
    epochs: int = 4  # K passes over a rollout batch (PPO's usual 3-10) [-]
    minibatch: int = 256  # decisions per gradient step [-]
    # decisions collected per update (all workers together): ~8 campus episodes of ~10 s at 0.1 s [-]
    rollout_steps: int = 1024
    # delta_0 of the KL early stop (eq. 25); 0.01 is the usual PPO target KL [-]
    delta_0: float = 0.01
    kappa: float = 0.5  # kappa of the learning rate lambda_0 (1 + kappa SR) (eq. 26); at SR 1 the rate is 1.5 lambda_0 [-]
    actor_lr: float = 1e-4  # lambda_0 of the actor; low, to keep the offline policy's skill [-]
    critic_lr: float = 5e-4  # lambda_0 of the critic, which starts from scratch [-]
    grad_clip: float = 0.5  # max global norm of each network's gradient (0: none), PPO's usual [-]
    reward_scale: float = 0.1  # rewards times this for the critic (success 100 -> 10) [-]
    reward: RewardConfig = TRAINING_REWARD  # the episodes' reward weights (see TRAINING_REWARD for why)
    # curriculum (eq. 24), in episodes: exploration before T_1, guided before T_2, then autonomous
    t1_episodes: int = 100  # T_1 [episodes]
    t2_episodes: int = 250  # T_2, near the paper's ~250 episodes to convergence [episodes]
    exploration: PhaseParams = EXPLORATION  # eta_1
    guided: PhaseParams = GUIDED  # eta_2
    autonomous: PhaseParams = AUTONOMOUS  # eta_3
    success_window: int = 20  # episodes of the sliding success rate SR_t (eqs. 25-26) [episodes]
    n_cavs_max: int = 6  # N_max, N_t ~ U{1..N_max} per episode (the paper's 6 CAVs) [veh]
    max_episode_s: float = 60.0  # time limit of an episode [s]
    workers: int = 1  # rollout worker processes, one libsumo each (0: the env in this process) [-]
    threads: int = 1  # torch CPU threads per process; 1: two threads contend on a loaded 2-core machine [-]
    hidden: int = 64  # encoder width (must match the offline checkpoint's) [-]
    heads: int = 4  # attention heads [-]
    layers: int = 2  # self-attention blocks [-]
    # attention dropout; 0 by default: dropout in the update makes pi/pi_old != 1 on the first
    # minibatch, and the KL early stop reads that noise as a policy change [-]
    dropout: float = 0.0
    attention: bool = True  # False: the no-attention ablation (per-token MLP + mean pooling)
    seed: int = 0  # seed of initialisation, action sampling, N_t and the episodes' seeds [-]

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma < 1.0 or not 0.0 <= self.gae_lambda <= 1.0:
            raise ConfigError(f"mappo.gamma must be in [0, 1) and mappo.gae_lambda in [0, 1], "
                              f"got {self.gamma} and {self.gae_lambda}")
        if not 0.0 < self.clip < 1.0:
            raise ConfigError(f"mappo.clip must be in (0, 1), got {self.clip}")
        for name in ("value_coef", "entropy_coef", "kappa", "grad_clip", "dropout"):
            if getattr(self, name) < 0:
                raise ConfigError(f"mappo.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("delta_0", "actor_lr", "critic_lr", "reward_scale", "max_episode_s"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"mappo.{name} must be positive, got {getattr(self, name)}")
        for name in ("epochs", "minibatch", "rollout_steps", "success_window", "n_cavs_max", "threads",
                     "hidden", "heads", "layers"):
            if getattr(self, name) < 1:
                raise ConfigError(f"mappo.{name} must be at least 1, got {getattr(self, name)}")
        if self.workers < 0:
            raise ConfigError(f"mappo.workers must be >= 0, got {self.workers}")
        if not 0 <= self.t1_episodes <= self.t2_episodes:
            raise ConfigError(f"mappo.t1_episodes ({self.t1_episodes}) must be in 0..t2_episodes "
                              f"({self.t2_episodes})")
        if self.hidden % self.heads:
            raise ConfigError(f"mappo.hidden ({self.hidden}) must be a multiple of mappo.heads ({self.heads})")

    @property
    def phases(self) -> tuple[PhaseParams, PhaseParams, PhaseParams]:
        """eta_1, eta_2, eta_3."""
        return self.exploration, self.guided, self.autonomous

    def replace(self, **changes: Any) -> "MAPPOConfig":
        """A copy with ``changes`` (None values are ignored, so CLI options can pass through)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


CPU = MAPPOConfig()
"""The default: the offline cpu encoder (hidden 64, 4 heads, 2 layers), 1024 decisions per update."""
PAPER = MAPPOConfig(hidden=256, heads=8, layers=3, dropout=0.1)
"""The paper's encoder (8 heads, 3 layers, hidden 256, dropout 0.1)."""
PRESETS = {"cpu": CPU, "paper": PAPER}
"""Named configurations (``--preset``)."""


def load_config(path: Path | None = None, preset: str = "cpu") -> MAPPOConfig:
    """The ``preset``'s config, overridden by the YAML file ``path`` (unknown keys rejected)."""
    return load_preset(MAPPOConfig, PRESETS, path, preset)


def config_from_dict(data: dict[str, Any], source: str = "checkpoint") -> MAPPOConfig:
    """A MAPPOConfig from its plain-dict form (a checkpoint's ``config``)."""
    return from_dict(MAPPOConfig, data, source=source)
