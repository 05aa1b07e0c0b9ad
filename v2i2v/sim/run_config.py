"""The configuration of one co-simulation run (``v2i2v simulate``, an env's episodes, an evaluation
cell): :class:`RunConfig`, its validation and the latencies it implies (command age and hold)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from v2i2v.channel.v2i import ChannelConfig, default_hold_s
from v2i2v.codec import CodecConfig
from v2i2v.config import ConfigError
from v2i2v.controllers import CONTROLLERS, controller_class, controller_config
from v2i2v.metrics.passage import MetricsConfig
from v2i2v.sim.simulation import SimulationConfig, steps_of
from v2i2v.twin.local import PerceptionConfig


@dataclass(frozen=True)
class RunConfig:
    """Everything one ``v2i2v simulate`` run needs; the resolved copy goes to config.yaml."""

    site: str  # bundled site name or path to a site folder
    controller: str = "rsu-fcfs"  # who drives the CAVs in the zone
    # settings of the controller's typed config (v2i2v.controllers.make_controller), as plain data:
    # ``--controller-option key=value``; dotted keys are nested, e.g. {"planner": {"min_gap_m": 3.0}}
    controller_options: dict[str, Any] = field(default_factory=dict)
    codec: CodecConfig = field(default_factory=CodecConfig)  # observation tokens and action mapping (v2i2v.codec)
    passages: int = 200  # CAV passages to complete
    seed: int = 0  # seed of SUMO and of every random stream of the run
    scenario: str | None = None  # scripted scenario of the site (campus: crossing, merging)
    scenario_pedestrian: bool = True  # include the scenario's scripted pedestrian
    step_length_s: float = 0.05  # simulation step [s]
    decision_interval_s: float = 0.1  # how often the controller decides [s]
    warmup_s: float = 0.0  # CAVs departing before this time are not logged [s]
    radius_m: float | None = None  # override of the site's service radius [m]
    # RSU -> CAV commands (and broadcast detections); its delay_s is the paper's combined delay: the
    # age of the state a command was computed from when it takes effect, with no uplink delay or
    # perception latency (those add to it)
    downlink: ChannelConfig = field(default_factory=ChannelConfig)
    uplink: ChannelConfig = field(default_factory=lambda: ChannelConfig(delay_s=0.0))  # CAV -> RSU reports
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    perception_picture: str | None = None  # PNG path: one moment of what the RSU and a CAV see
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    sumo_options: list[str] = field(default_factory=list)  # extra SUMO options, passed through
    gui: bool = False  # run sumo-gui
    max_sim_time_s: float | None = None  # stop after this much simulated time [s] (default 300 s per passage)
    fallback_decel_mps2: float | None = None  # braking of a CAV with a stale command (default: its comfortable decel) [m/s^2]
    gridlock_s: float = 300.0  # stop the run when no passage has finished for this long while CAVs are in the net [s]
    # SUMO's drivers locked inside a junction (each standing for a standing foe): after standing this long,
    # one whose way is clear goes past them (v2i2v.sim.unlock); None: never. 30 s: a tenth of the gridlock
    # check, and only standing foes are ever passed, so a driver yielding to moving traffic is not affected [s]
    junction_unlock_s: float | None = 30.0
    # measure every CAV passage (PassageTracker: TTC, PET, DRAC, ...); False logs only the collisions
    # of CAVs, as "collision" events (the learning env, which computes its own reward)
    track_passages: bool = True

    def validate(self) -> None:
        """Raise ValueError naming the first bad setting."""
        for f in dataclasses.fields(self):  # NaN slips through every comparison below
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"{f.name} must be a finite number, got {value}")
        if self.gridlock_s <= 0:
            raise ValueError(f"gridlock_s must be positive, got {self.gridlock_s:g} s")
        if self.junction_unlock_s is not None and self.junction_unlock_s <= 0:
            raise ValueError(f"junction_unlock_s must be positive (or null: never), got {self.junction_unlock_s:g} s")
        if self.passages < 1:
            raise ValueError(f"passages must be at least 1, got {self.passages}")
        if self.radius_m is not None and self.radius_m <= 0:
            raise ValueError(f"radius must be positive, got {self.radius_m:g} m")
        if self.step_length_s <= 0:
            raise ValueError(f"step length must be positive, got {self.step_length_s:g} s")
        if self.downlink.delay_s < 0:
            raise ValueError(f"delay must be >= 0, got {self.downlink.delay_s:g} s")
        steps_of(self.downlink.delay_s, self.step_length_s, "V2I delay")
        steps_of(self.uplink.delay_s, self.step_length_s, "uplink delay")
        steps_of(self.perception.rsu.latency_s, self.step_length_s, "perception latency")
        if steps_of(self.perception.interval_s, self.step_length_s, "perception interval") < 1:
            raise ValueError("perception interval must be at least one step")
        if steps_of(self.decision_interval_s, self.step_length_s, "decision interval") < 1:
            raise ValueError("decision interval must be at least one step")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.controller!r} (controllers: {', '.join(CONTROLLERS)})")
        controller_config(self.controller, self.controller_options)  # a ConfigError names a bad option
        # the seed's range and the extra SUMO options, checked before anything starts
        SimulationConfig(step_length_s=self.step_length_s, seed=self.seed, extra_options=list(self.sumo_options))

    @staticmethod
    def from_file(path: Path | str) -> "RunConfig":
        """The run config in YAML file ``path``: a run's own ``config.yaml`` (its ``run`` section)
        or a mapping of RunConfig fields; a ConfigError names the file and the key."""
        from v2i2v.config import from_dict, load_yaml

        data = load_yaml(Path(path))
        if isinstance(data.get("run"), dict):
            data = data["run"]  # a config.yaml written by a run (RunConfig has no "run" field)
        config = from_dict(RunConfig, data, source=str(path))
        try:
            config.validate()
        except ValueError as exc:
            raise ConfigError(f"{path}: {exc}") from None
        return config

    @property
    def sensing_delay_s(self) -> float:
        """From sensing to the RSU's decision: the uplink delay plus the perception latency [s] (0 without perception)."""
        return self.uplink.delay_s + self.perception.rsu.latency_s if self.perception.enabled else 0.0

    @property
    def command_age_s(self) -> float:
        """Configured age of a command's state when it takes effect (jitter and loss aside) [s]."""
        return self.downlink.delay_s + self.sensing_delay_s

    @property
    def command_hold_s(self) -> float:
        """Stale-command hold: the downlink's, or by default one that scales with the delay [s]."""
        if self.downlink.hold_s is not None:
            return self.downlink.hold_s
        return default_hold_s(self.command_age_s, self.decision_interval_s, self.step_length_s)

    def warnings(self) -> list[str]:
        """One line per setting that works against itself (a hold the delay runs out)."""
        age, hold, every = self.command_age_s, self.command_hold_s, self.decision_interval_s
        if self.controller in CONTROLLERS and not controller_class(self.controller).takes_over:
            return []  # the RSU sends no commands
        if age >= hold - 1e-9:
            return [f"command age {age:g} s (delay + uplink + perception latency) reaches the {hold:g} s hold: "
                    "every command is stale on arrival and every CAV falls back (brakes); raise --hold or leave it unset"]
        if age + every > hold + 1e-9:
            return [f"command age {age:g} s plus the {every:g} s decision interval exceeds the {hold:g} s hold: "
                    "CAVs fall back (brake) between commands; raise --hold or leave it unset"]
        return []
