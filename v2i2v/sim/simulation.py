"""The one owner of the libsumo simulation.

:class:`Simulation` starts, steps and closes SUMO, holds the random seed and
the step length, and reads the world into :class:`~v2i2v.world.RoadUsers`
snapshots. Everything else receives it and talks to SUMO through
``sim.api`` (the libsumo module); nothing imports libsumo on its own.
libsumo runs one simulation per process: parallel work uses processes.
"""

from __future__ import annotations

import os
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from v2i2v.world import Kind, RoadUsers, front_to_centre, sumo_angle_to_heading

STEP_TOLERANCE_S = 1e-9


def sumo_home() -> Path:
    """SUMO_HOME of the pinned ``eclipse-sumo`` wheel (never a system install)."""
    import sumo

    return Path(sumo.SUMO_HOME)


def sumo_binary(name: str = "sumo") -> Path:
    """Path of a SUMO executable (``sumo``, ``sumo-gui``, ``netconvert``) from the wheel."""
    path = sumo_home() / "bin" / name
    if not path.exists():
        raise FileNotFoundError(f"{name} not found in the eclipse-sumo package at {path.parent}")
    return path


def sumo_version() -> str:
    """Version of the pinned SUMO wheel."""
    from importlib.metadata import version

    return version("eclipse-sumo")


def steps_of(duration_s: float, step_length_s: float, what: str) -> int:
    """Whole number of steps in ``duration_s``; an error if it is not a multiple of the step."""
    if duration_s < -STEP_TOLERANCE_S:
        raise ValueError(f"{what} must be >= 0, got {duration_s:g} s")
    n = round(duration_s / step_length_s)
    if abs(n * step_length_s - duration_s) > 1e-6:
        raise ValueError(
            f"{what} of {duration_s:g} s is not a whole multiple of the step length {step_length_s:g} s"
        )
    return int(n)


@dataclass(frozen=True)
class Collision:
    """A collision SUMO reported in one step."""

    time_s: float  # simulation time [s]
    collider: str  # id of the road user at fault (SUMO's view)
    victim: str  # id of the other road user
    kind: str  # SUMO's collision type (collision, frontal, junction, sharedLane, crossing, ...)
    lane: str  # lane where it happened
    lane_pos_m: float  # position along that lane [m]


@dataclass(frozen=True)
class SimulationConfig:
    """How SUMO is started."""

    step_length_s: float = 0.05  # simulation step [s]
    seed: int = 0  # SUMO's random seed
    gui: bool = False  # open sumo-gui instead of sumo (needs a display)
    extra_options: list[str] = field(default_factory=list)  # further SUMO command-line options
    collision_action: str = "remove"  # SUMO's --collision.action for vehicle collisions
    intermodal_collision_action: str = "remove"  # SUMO's action for vehicle-person collisions

    def __post_init__(self) -> None:
        if not self.step_length_s > 0:
            raise ValueError(f"step_length_s must be positive, got {self.step_length_s}")


class Simulation:
    """Owns one libsumo simulation: start, step, close, the seed and the clock."""

    def __init__(self, config: SimulationConfig) -> None:
        self.config = config
        self.api: Any = None
        self._cav_types: set[str] = set()

    @property
    def step_length_s(self) -> float:
        return self.config.step_length_s

    @property
    def running(self) -> bool:
        return self.api is not None

    def command(self, net_file: Path, additional: Sequence[Path] = ()) -> list[str]:
        """The SUMO command line for ``net_file``."""
        cfg = self.config
        binary = sumo_binary("sumo-gui" if cfg.gui else "sumo")
        cmd = [
            str(binary),
            "--net-file", str(net_file),
            "--step-length", f"{cfg.step_length_s:g}",
            "--seed", str(cfg.seed),
            "--no-step-log", "true",
            "--no-warnings", "true",
            "--duration-log.disable", "true",
            "--time-to-teleport", "-1",
            "--collision.check-junctions", "true",
            "--collision.mingap-factor", "0",
            "--collision.action", cfg.collision_action,
            "--intermodal-collision.action", cfg.intermodal_collision_action,
            "--pedestrian.model", "striping",
            "--lateral-resolution", "0.8",
            "--default.carfollowmodel", "Krauss",
        ]
        if additional:
            cmd += ["--additional-files", ",".join(str(p) for p in additional)]
        if cfg.gui:
            cmd += ["--start", "true", "--quit-on-end", "true"]
        for opt in cfg.extra_options:
            cmd += shlex.split(opt)
        return cmd

    def start(self, net_file: Path, additional: Sequence[Path] = (), cav_types: Sequence[str] = ("cav",)) -> None:
        """Start SUMO on ``net_file`` with the ``additional`` files loaded."""
        if self.running:
            raise RuntimeError("simulation already running; close it first")
        if self.config.gui and not os.environ.get("DISPLAY"):
            raise RuntimeError("--gui needs a display (DISPLAY is not set)")
        # XML validation in SUMO looks for the schemas under SUMO_HOME: point it at the wheel.
        os.environ["SUMO_HOME"] = str(sumo_home())
        if self.config.gui:
            import traci as api  # sumo-gui runs over TraCI
        else:
            import libsumo as api
        api.start(self.command(Path(net_file), additional))
        self.api = api
        self._cav_types = set(cav_types)

    def close(self) -> None:
        """Close SUMO; safe to call twice."""
        if self.api is not None:
            try:
                self.api.close()
            finally:
                self.api = None

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def time_s(self) -> float:
        return float(self.api.simulation.getTime())

    def step(self) -> None:
        """Advance one step."""
        self.api.simulationStep()

    def collisions(self) -> list[Collision]:
        """Collisions of the last step (vehicle-vehicle and vehicle-person)."""
        out = []
        for c in self.api.simulation.getCollisions():
            out.append(Collision(
                time_s=self.time_s, collider=c.collider, victim=c.victim, kind=c.type,
                lane=c.lane, lane_pos_m=float(c.pos),
            ))
        return out

    def road_users(self, with_persons: bool = True) -> RoadUsers:
        """Every vehicle (and person) now in the network as one snapshot."""
        v = self.api.vehicle
        vids = v.getIDList()
        pids = self.api.person.getIDList() if with_persons else ()
        n = len(vids) + len(pids)
        xy = np.zeros((n, 2))
        angle = np.zeros(n)
        speed = np.zeros(n)
        accel = np.zeros(n)
        length = np.zeros(n)
        width = np.zeros(n)
        lane_pos = np.zeros(n)
        kind = np.zeros(n, dtype=int)
        is_cav = np.zeros(n, dtype=bool)
        lanes: list[str] = []
        for i, vid in enumerate(vids):
            xy[i] = v.getPosition(vid)
            angle[i] = v.getAngle(vid)
            speed[i] = v.getSpeed(vid)
            accel[i] = v.getAcceleration(vid)
            length[i] = v.getLength(vid)
            width[i] = v.getWidth(vid)
            lane_pos[i] = v.getLanePosition(vid)
            lanes.append(v.getLaneID(vid))
            vclass = v.getVehicleClass(vid)
            kind[i] = Kind.BICYCLE if vclass == "bicycle" else Kind.BUS if vclass in ("bus", "coach") else Kind.CAR
            is_cav[i] = v.getTypeID(vid) in self._cav_types
        p = self.api.person
        for j, pid in enumerate(pids):
            i = len(vids) + j
            xy[i] = p.getPosition(pid)
            angle[i] = p.getAngle(pid)
            speed[i] = p.getSpeed(pid)
            length[i] = p.getLength(pid)
            width[i] = p.getWidth(pid)
            lane_pos[i] = p.getLanePosition(pid)
            lanes.append(p.getLaneID(pid))
            kind[i] = Kind.PEDESTRIAN
        heading = sumo_angle_to_heading(angle)
        nveh = len(vids)
        # SUMO places vehicles by their front bumper and persons by their centre.
        if nveh:
            xy[:nveh] = front_to_centre(xy[:nveh], heading[:nveh], length[:nveh])
        return RoadUsers(
            time_s=self.time_s, ids=tuple(vids) + tuple(pids), kind=kind, is_cav=is_cav, xy=xy,
            heading=heading, speed=speed, accel=accel, length=length, width=width,
            lane=tuple(lanes), lane_pos=lane_pos,
        )
