"""Configuration of the learning environments (a typed dataclass; unknown keys are rejected)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from v2i2v.config import from_dict
from v2i2v.env.actions import AccelMapping
from v2i2v.env.observation import ObservationConfig
from v2i2v.env.reward import RewardConfig
from v2i2v.sim.simulation import steps_of

DEFAULT_HOLD_S = 0.3
"""Stale-command hold of the downlink unless the decision interval needs longer [s]."""


@dataclass(frozen=True)
class EnvConfig:
    """One training episode's simulation, timing, demand, observation and reward."""

    step_length_s: float = 0.05  # simulation step [s]
    decision_interval_s: float = 0.1  # time between two joint actions, a whole number of steps [s]
    delay_s: float = 0.05  # V2I downlink delay from decision to applied command, a whole number of steps [s]
    hold_s: float | None = None  # stale-command age (default: max(0.3, decision interval + delay + step)) [s]
    max_episode_s: float = 60.0  # time limit of an episode, from its start [s]
    n_cavs_max: int = 6  # N_max: most CAVs in an episode; also the joint action's slots [veh]
    n_cavs: int | None = None  # CAVs per episode (default: N ~ U{1..n_cavs_max}, drawn per episode) [veh]
    hdvs: int | None = None  # background HDVs kept in the scenario (default: the site's demand) [veh]
    vrus: bool = True  # random pedestrians and cyclists at the site's rates
    end_on_collision: bool = True  # a collision involving a CAV of the episode ends the episode
    perception: bool = True  # the RSU sees the twin's fused detections (False: ground truth, faster)
    accel_mapping: AccelMapping = "piecewise"  # a_long -> acceleration (see v2i2v.env.actions)
    radius_m: float | None = None  # override of the site's RSU service radius [m]
    sumo_options: list[str] = field(default_factory=list)  # extra SUMO options, passed through
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        if steps_of(self.decision_interval_s, self.step_length_s, "decision interval") < 1:
            raise ValueError("decision_interval_s must be at least one step")
        steps_of(self.delay_s, self.step_length_s, "V2I delay")
        if self.max_episode_s <= 0:
            raise ValueError(f"max_episode_s must be positive, got {self.max_episode_s}")
        if self.n_cavs_max < 1:
            raise ValueError(f"n_cavs_max must be at least 1, got {self.n_cavs_max}")
        if self.n_cavs is not None and not 1 <= self.n_cavs <= self.n_cavs_max:
            raise ValueError(f"n_cavs must be in 1..n_cavs_max ({self.n_cavs_max}), got {self.n_cavs}")
        if self.observation.max_entities < self.n_cavs_max:
            raise ValueError(f"observation.max_entities ({self.observation.max_entities}) must hold "
                             f"n_cavs_max ({self.n_cavs_max}) controlled CAVs")

    @property
    def downlink_hold_s(self) -> float:
        """Stale-command hold of the downlink [s]."""
        if self.hold_s is not None:
            return self.hold_s
        return max(DEFAULT_HOLD_S, self.decision_interval_s + self.delay_s + self.step_length_s)

    @staticmethod
    def from_kwargs(**config: Any) -> "EnvConfig":
        """An EnvConfig from keyword arguments (nested ``observation``/``reward`` as dicts or configs)."""
        return from_dict(EnvConfig, config, source="env config")
