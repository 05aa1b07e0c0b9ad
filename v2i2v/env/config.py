"""Configuration of the learning environments (a typed dataclass; unknown keys are rejected)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from v2i2v.channel.v2i import MIN_HOLD_S, ChannelConfig, default_hold_s
from v2i2v.codec import CodecConfig
from v2i2v.config import from_dict
from v2i2v.env.actions import AccelMapping
from v2i2v.env.observation import ObservationConfig
from v2i2v.env.reward import RewardConfig
from v2i2v.sim.cosim import RunConfig
from v2i2v.sim.simulation import steps_of
from v2i2v.twin.local import PerceptionConfig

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
    # the V2I downlink as a RunConfig has it (jitter, loss, hold), so that training can use the
    # channel evaluation uses (:meth:`from_run_config`); its delay_s must equal delay_s. None: delay_s
    # and hold_s, no jitter, no loss
    downlink: ChannelConfig | None = None
    # the CAVs' reports to the RSU as a RunConfig has them (jitter, loss); its delay_s must be 0 (the
    # env decides on its observations). None: no delay, no loss
    uplink: ChannelConfig | None = None
    # the twin's sensors and schedule as a RunConfig has them (None: the defaults); ``perception``
    # still switches it on or off, and the RSU's perception latency must be 0 (the env decides on
    # its observations)
    perception_config: PerceptionConfig | None = None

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
        if self.downlink is not None and abs(self.downlink.delay_s - self.delay_s) > 1e-9:
            raise ValueError(f"downlink.delay_s ({self.downlink.delay_s:g} s) must equal delay_s "
                             f"({self.delay_s:g} s); EnvConfig.from_run_config sets both")
        if self.uplink is not None and self.uplink.delay_s > 0:
            raise ValueError(f"uplink.delay_s must be 0: the env decides on its observations (got {self.uplink.delay_s:g} s)")
        if self.perception_config is not None and self.perception_config.rsu.latency_s > 0:
            raise ValueError("perception_config.rsu.latency_s must be 0: the env decides on its observations "
                             f"(got {self.perception_config.rsu.latency_s:g} s)")

    @property
    def downlink_hold_s(self) -> float:
        """Stale-command hold of the downlink [s]."""
        if self.downlink is not None and self.downlink.hold_s is not None:
            return self.downlink.hold_s
        if self.hold_s is not None:
            return self.hold_s
        return default_hold_s(self.delay_s, self.decision_interval_s, self.step_length_s)

    def run_config(self, site: str) -> RunConfig:
        """The co-simulation's RunConfig of an env of ``site``: this config's step, decision interval,
        links, perception, radius, SUMO options and codec; no passage tracker (the env computes
        its own reward)."""
        link = self.downlink or ChannelConfig(delay_s=self.delay_s)
        perception = dataclasses.replace(self.perception_config or PerceptionConfig(), enabled=self.perception)
        return RunConfig(
            site=site, step_length_s=self.step_length_s, decision_interval_s=self.decision_interval_s,
            radius_m=self.radius_m, downlink=dataclasses.replace(link, hold_s=self.downlink_hold_s),
            uplink=self.uplink or ChannelConfig(delay_s=0.0), perception=perception, sumo_options=list(self.sumo_options),
            codec=CodecConfig(observation=self.observation, accel_mapping=self.accel_mapping), track_passages=False,
        )

    @staticmethod
    def from_run_config(run: RunConfig, **fields: Any) -> "EnvConfig":
        """An EnvConfig with ``run``'s step, decision interval, links (delay, jitter, loss, hold),
        perception, radius, SUMO options and codec, and the other ``fields`` (EnvConfig's) as given.
        A run with an uplink delay or a perception latency is refused: the env decides on its
        observations, with no sensing delay before the decision."""
        if run.sensing_delay_s > 0:
            raise ValueError(f"the env decides on its observations: the run's uplink delay plus perception "
                             f"latency must be 0, got {run.sensing_delay_s:g} s")
        parts = dict(step_length_s=run.step_length_s, decision_interval_s=run.decision_interval_s,
                     delay_s=run.downlink.delay_s, downlink=run.downlink, uplink=run.uplink,
                     perception=run.perception.enabled,
                     perception_config=run.perception, radius_m=run.radius_m, sumo_options=list(run.sumo_options),
                     observation=run.codec.observation, accel_mapping=run.codec.accel_mapping)
        return from_dict(EnvConfig, {**parts, **fields}, source="env config")

    @staticmethod
    def from_kwargs(**config: Any) -> "EnvConfig":
        """An EnvConfig from keyword arguments (nested ``observation``/``reward`` as dicts or configs)."""
        return from_dict(EnvConfig, config, source="env config")
