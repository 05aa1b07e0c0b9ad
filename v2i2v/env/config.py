"""Configuration of the learning environments (a typed dataclass; unknown keys are rejected)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from v2i2v.channel.v2i import MIN_HOLD_S, default_hold_s
from v2i2v.config import from_dict
from v2i2v.env.actions import AccelMapping
from v2i2v.env.observation import ObservationConfig
from v2i2v.env.reward import RewardConfig
from v2i2v.sim.simulation import steps_of

DEFAULT_HOLD_S = MIN_HOLD_S
"""Stale-command hold of the downlink unless the delay and decision interval need longer [s]."""


@dataclass(frozen=True)
class EnvConfig:
    """One training episode's simulation, timing, demand, observation and reward."""

    step_length_s: float = 0.05  # simulation step [s]
    decision_interval_s: float = 0.1  # time between two joint actions, a whole number of steps [s]
    # the paper's combined delay: age of the observed state when the command computed from it takes
    # effect at the CAV, a whole number of steps (the env has no uplink delay or perception latency) [s]
    delay_s: float = 0.05
    hold_s: float | None = None  # stale-command age (default: max(0.3, delay + decision interval + step)) [s]
    max_episode_s: float = 60.0  # time limit of an episode, from its first decision [s]
    max_approach_s: float = 30.0  # limit on the run from the CAVs' placement to the first decision [s]
    n_cavs_max: int = 6  # N_max: most CAVs in an episode; also the joint action's slots [veh]
    n_cavs: int | None = None  # CAVs per episode (default: N ~ U{1..n_cavs_max}, drawn per episode) [veh]
    hdvs: int | None = None  # background HDVs kept in the scenario (default: the site's demand) [veh]
    vrus: bool = True  # random pedestrians and cyclists at the site's rates
    end_on_collision: bool = True  # a collision involving a CAV of the episode ends the episode
    arrival_spread_s: float = 3.0  # the CAVs' planned arrivals at their conflict areas fall within this span [s]
    warm_start: bool = True  # start from a cached warm traffic state (False: simulate the same warm-up)
    cache_dir: str | None = None  # folder of the warm-start pools (default: ~/.cache/v2i2v)
    warmup_s: float = 60.0  # simulated warm-up before a pool's first state [s]
    warm_states: int = 8  # warm states per pool [-]
    warm_interval_s: float = 5.0  # simulated time between two states of a pool [s]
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
        if self.max_approach_s <= 0:
            raise ValueError(f"max_approach_s must be positive, got {self.max_approach_s}")
        if self.arrival_spread_s < 0:
            raise ValueError(f"arrival_spread_s must be >= 0, got {self.arrival_spread_s}")
        if self.warm_states < 1 or self.warmup_s < 0 or self.warm_interval_s <= 0:
            raise ValueError(f"warm_states must be >= 1, warmup_s >= 0 and warm_interval_s > 0, got "
                             f"{self.warm_states}, {self.warmup_s} and {self.warm_interval_s}")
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
        return default_hold_s(self.delay_s, self.decision_interval_s, self.step_length_s)

    @staticmethod
    def from_kwargs(**config: Any) -> "EnvConfig":
        """An EnvConfig from keyword arguments (nested ``observation``/``reward`` as dicts or configs)."""
        return from_dict(EnvConfig, config, source="env config")
