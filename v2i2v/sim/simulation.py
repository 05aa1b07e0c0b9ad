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

_VEHICLE_VARS = ("VAR_POSITION", "VAR_ANGLE", "VAR_SPEED", "VAR_ACCELERATION", "VAR_LENGTH", "VAR_WIDTH",
                 "VAR_LANEPOSITION", "VAR_LANE_ID", "VAR_VEHICLECLASS", "VAR_TYPE")
"""TraCI variables each vehicle is subscribed to for :meth:`Simulation.road_users`."""
_PERSON_VARS = ("VAR_POSITION", "VAR_ANGLE", "VAR_SPEED", "VAR_LENGTH", "VAR_WIDTH", "VAR_LANEPOSITION",
                "VAR_LANE_ID")
"""TraCI variables each person is subscribed to."""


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
        """Every vehicle (and person) now in the network as one snapshot.

        The values come from libsumo subscriptions (:meth:`_subscribed`), which
        SUMO fills at the end of each step: the state after the last step, the
        same as the getters give until a setter with immediate effect (such as
        ``setLength``) is called.
        """
        tc = self.api.constants
        vids, vres = self._subscribed(self.api.vehicle, _VEHICLE_VARS)
        pids, pres = self._subscribed(self.api.person, _PERSON_VARS) if with_persons else ((), [])
        res = vres + pres
        n, nveh = len(res), len(vids)
        col = lambda var: np.array([r[var] for r in res], dtype=float).reshape(n)  # noqa: E731
        xy = np.array([r[tc.VAR_POSITION] for r in res], dtype=float).reshape(n, 2)
        angle, speed, length, width, lane_pos = (col(var) for var in (
            tc.VAR_ANGLE, tc.VAR_SPEED, tc.VAR_LENGTH, tc.VAR_WIDTH, tc.VAR_LANEPOSITION))
        accel = np.zeros(n)
        accel[:nveh] = [r[tc.VAR_ACCELERATION] for r in vres]
        kind = np.full(n, Kind.PEDESTRIAN, dtype=int)
        kind[:nveh] = [_vclass_kind(r[tc.VAR_VEHICLECLASS]) for r in vres]
        is_cav = np.zeros(n, dtype=bool)
        is_cav[:nveh] = [r[tc.VAR_TYPE] in self._cav_types for r in vres]
        lanes = [r[tc.VAR_LANE_ID] for r in res]
        heading = sumo_angle_to_heading(angle)
        # SUMO places vehicles by their front bumper and persons by their centre.
        if nveh:
            xy[:nveh] = front_to_centre(xy[:nveh], heading[:nveh], length[:nveh])
        return RoadUsers(
            time_s=self.time_s, ids=tuple(vids) + tuple(pids), kind=kind, is_cav=is_cav, xy=xy,
            heading=heading, speed=speed, accel=accel, length=length, width=width,
            lane=tuple(lanes), lane_pos=lane_pos,
        )

    def _subscribed(self, domain: Any, variables: tuple[str, ...]) -> tuple[tuple[str, ...], list[dict[int, Any]]]:
        """Ids in ``domain`` (``api.vehicle`` or ``api.person``) and each one's subscribed values.

        The simulation owns the subscriptions of its vehicles and persons: one
        not yet subscribed (departed in the last step) is subscribed here, which
        reads its values at once; SUMO drops a subscription when its object leaves.
        """
        tc = self.api.constants
        codes = [getattr(tc, v) for v in variables]
        ids = domain.getIDList()
        got = domain.getAllSubscriptionResults()
        for oid in ids:
            if oid not in got:
                domain.subscribe(oid, codes)
                got[oid] = domain.getSubscriptionResults(oid)
        return ids, [got[oid] for oid in ids]


def _vclass_kind(vclass: str) -> Kind:
    """The road-user class of a SUMO vehicle class."""
    return Kind.BICYCLE if vclass == "bicycle" else Kind.BUS if vclass in ("bus", "coach") else Kind.CAR
