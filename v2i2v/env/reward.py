"""The team reward of the RSU's joint policy (paper section III), as pure functions.

    r = r_success + r_progress + r_safety + r_collision + r_smooth

- r_success = alpha_succ once, on the decision that ends the episode with every CAV of
  the episode through (handed back after leaving the service area, or arrived) and
  no collision involving one of them all episode. Leaving the service area counts:
  the RSU's task ends at its boundary, where the CAV's own stack takes over again.
- r_progress = alpha_p * sum over the acting CAVs of the distance each advanced along
  its route in this decision [m] (an arrived CAV advanced what it had left).
- r_safety = -alpha_s * sum over interacting pairs of exp(-TTC_ij / beta), a pair being
  a controlled CAV and any road user (another CAV, HDV, pedestrian, cyclist) whose
  centres are within ``safety_radius_m``, each unordered pair once, with the paper's
  TTC_ij = d_ij / max(|v_i - v_j|, eps): d_ij the centre distance, |v_i - v_j| by default
  the norm of the relative velocity (``relative_speed="vector"``; it also counts an
  oncoming car passing close by, and a crossing one at the same speed), or with
  ``relative_speed="scalar"`` the difference of the two speeds (which does not).
- r_collision = -alpha_c per collision (a distinct pair of road users, one of them a
  controlled CAV) in this decision.
- r_smooth = -alpha_sm * sum over the acting CAVs of ||a_t - a_{t-1}||^2, on the
  normalised action [a_long, a_lat] in [-1, 1]^2 (a CAV's first action has no
  predecessor and costs nothing).

Terms are returned by name, already weighted, so they sum to the reward.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from v2i2v.env.observation import paper_ttc
from v2i2v.world import RoadUsers

TERMS = ("success", "progress", "safety", "collision", "smooth")
"""Names of the reward terms, in the order of the sum."""


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward terms (defaults: the paper's coefficients)."""

    alpha_succ: float = 100.0  # bonus when every CAV of the episode got through without collision [-]
    alpha_p: float = 0.5  # reward per metre of route progress [1/m]
    alpha_s: float = 2.0  # weight of the TTC penalty [-]
    beta: float = 3.0  # TTC decay of the penalty exp(-TTC / beta) [s]
    alpha_c: float = 50.0  # penalty per collision [-]
    alpha_sm: float = 0.1  # weight of the squared change of the normalised action [-]
    safety_radius_m: float = 10.0  # pairs whose centres are closer than this interact [m]
    eps: float = 0.1  # floor of the relative speed in the paper TTC [m/s]
    relative_speed: Literal["vector", "scalar"] = "vector"  # |v_i - v_j| of velocity vectors, or of speeds

    def __post_init__(self) -> None:
        if self.beta <= 0:
            raise ValueError(f"beta must be positive, got {self.beta}")
        if self.eps <= 0:
            raise ValueError(f"eps must be positive, got {self.eps}")
        if self.safety_radius_m < 0:
            raise ValueError(f"safety_radius_m must be >= 0, got {self.safety_radius_m}")


def pair_ttcs(view: RoadUsers, agents: Sequence[str], radius_m: float, eps: float,
              relative_speed: Literal["vector", "scalar"] = "vector") -> np.ndarray:
    """Paper TTCs [s] of every unordered pair (controlled CAV in ``agents``, any road user of
    ``view``) whose centres are within ``radius_m``."""
    index = view.index()
    rows = np.array(sorted(index[a] for a in set(agents) if a in index), dtype=int)
    if not len(rows) or len(view) < 2:
        return np.zeros(0)
    d = np.linalg.norm(view.xy[rows, None] - view.xy[None], axis=-1)  # (k, n)
    if relative_speed == "scalar":
        dv = np.abs(view.speed[rows, None] - view.speed[None])  # (k, n)
    else:
        vel = view.velocity
        dv = np.linalg.norm(vel[rows, None] - vel[None], axis=-1)  # (k, n)
    pair = d <= radius_m
    pair[np.arange(len(rows)), rows] = False  # not with itself
    # a pair of two agents appears twice (row of each): keep it where the first is the lower row
    is_agent = np.zeros(len(view), dtype=bool)
    is_agent[rows] = True
    pair &= ~(is_agent[None] & (np.arange(len(view))[None] < rows[:, None]))
    return paper_ttc(d[pair], dv[pair], eps)


def safety_penalty(ttc: np.ndarray, beta: float) -> float:
    """Sum of exp(-TTC / beta) over the pairs [-] (before the weight and sign)."""
    return float(np.exp(-np.asarray(ttc, dtype=float) / beta).sum())


def smoothness_penalty(deltas: np.ndarray) -> float:
    """Sum of squared norms of the action changes ``deltas`` (k, 2) [-]."""
    deltas = np.asarray(deltas, dtype=float).reshape(-1, 2)
    return float((deltas**2).sum())


def reward_terms(config: RewardConfig, *, success: bool, advanced_m: Sequence[float], pair_ttc: np.ndarray,
                 collisions: int, action_deltas: np.ndarray) -> dict[str, float]:
    """The weighted reward terms of one decision, by name (they sum to the reward)."""
    return {
        "success": config.alpha_succ * float(bool(success)),
        "progress": config.alpha_p * float(np.sum(advanced_m)),
        "safety": -config.alpha_s * safety_penalty(pair_ttc, config.beta),
        "collision": -config.alpha_c * float(collisions),
        "smooth": -config.alpha_sm * smoothness_penalty(action_deltas),
    }
