"""The curriculum, the adaptive KL threshold and the adaptive learning rate (paper eqs. 24-26).

- (24) phase of episode t: exploration (eta_1) for t < T_1, guided (eta_2) for T_1 <= t < T_2,
  autonomous (eta_3) after; t counts the episodes started, so an episode's phase is fixed at its reset.
- (25) KL threshold delta_t: 5 delta_0 (exploration), 2 delta_0 (guided), delta_0 f(rho)
  (autonomous), with f(rho) = 2 - rho: it starts where the guided phase ends (2 delta_0 at rho 0)
  and settles to delta_0 as the success rate rho reaches 1, the "stable convergence" of the paper.
- (26) learning rate lambda_t = lambda_0 (1 + kappa SR_t).

SR_t, rho: the share of successful episodes (every CAV through, no collision) among the last
``success_window`` finished ones (0 before any).
"""

from __future__ import annotations

from collections import deque

from v2i2v.learn.mappo.config import MAPPOConfig, PhaseParams

PHASES = ("exploration", "guided", "autonomous")
"""Phase names, in order."""
KL_FACTOR = (5.0, 2.0)
"""delta_t / delta_0 in the exploration and guided phases (eq. 25)."""


def kl_factor(success_rate: float) -> float:
    """f(rho) of the autonomous phase's KL threshold delta_0 f(rho) (eq. 25)."""
    return 2.0 - success_rate


class Curriculum:
    """Phase, KL threshold and learning-rate schedule of one training run."""

    def __init__(self, config: MAPPOConfig) -> None:
        self.config = config
        self.window: deque[bool] = deque(maxlen=config.success_window)

    def phase(self, episode: int) -> int:
        """Index into :data:`PHASES` of episode ``episode`` (0-based count of episodes started)."""
        if episode < self.config.t1_episodes:
            return 0
        return 1 if episode < self.config.t2_episodes else 2

    def params(self, episode: int) -> PhaseParams:
        """eta of episode ``episode``'s phase."""
        return self.config.phases[self.phase(episode)]

    def record(self, success: bool) -> None:
        """Add a finished episode to the sliding success window."""
        self.window.append(bool(success))

    @property
    def success_rate(self) -> float:
        """SR_t over the window [-]."""
        return sum(self.window) / len(self.window) if self.window else 0.0

    def kl_threshold(self, episode: int) -> float:
        """delta_t at episode ``episode`` (eq. 25)."""
        phase = self.phase(episode)
        factor = KL_FACTOR[phase] if phase < 2 else kl_factor(self.success_rate)
        return self.config.delta_0 * factor

    def lr(self, lr_0: float) -> float:
        """lambda_0 (1 + kappa SR_t) (eq. 26)."""
        return lr_0 * (1.0 + self.config.kappa * self.success_rate)
