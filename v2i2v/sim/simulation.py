"""The one owner of the libsumo simulation.

:class:`Simulation` starts, steps and closes SUMO, holds the random seed and
the step length, and reads the world into :class:`~v2i2v.world.RoadUsers`
snapshots. It is the only code that calls libsumo: everything else receives it
and asks it by name (take over, hand back, set acceleration, move laterally,
signal states, add and remove road users, set ignored foes, save/load state, ...;
``tests/sim/test_seam.py`` checks that no other module touches the raw handle,
``Simulation.api``, which is left for tests and diagnostics).
libsumo runs one simulation per process: parallel work uses processes.
"""

from __future__ import annotations

import functools
import gc
import math
import os
import re
import shlex
import subprocess
import sys
import tempfile
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from v2i2v.world import Kind, RoadUsers, front_to_centre, sumo_angle_to_heading

STEP_TOLERANCE_S = 1e-9
MAX_SEED = 2**31 - 1  # SUMO's --seed is a 32-bit signed integer (and numpy's seeds are >= 0)
SEVERAL_SIMULATIONS = ("run each simulation in a process of its own "
                       "(v2i2v.env.vector.make_vector_env for envs, v2i2v evaluate --workers for runs)")

# Options the testbed sets on every SUMO command line (short aliases included), with the
# v2i2v setting to use instead where there is one. SUMO rejects an option given twice.
TESTBED_OPTIONS = {
    "net-file": "--site", "n": "--site", "step-length": "--step-length", "seed": "--seed",
    "additional-files": None, "a": None, "no-step-log": None, "no-warnings": None, "W": None,
    "duration-log.disable": None, "time-to-teleport": None, "collision.check-junctions": None,
    "collision.mingap-factor": None, "collision.action": None, "intermodal-collision.action": None,
    "pedestrian.model": None, "lateral-resolution": None, "default.carfollowmodel": None,
    "start": "--gui", "S": "--gui", "quit-on-end": "--gui", "Q": "--gui",
}

_live: "weakref.ref[Simulation] | None" = None  # the Simulation holding this process's libsumo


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


@functools.lru_cache(maxsize=1)
def sumo_option_names() -> frozenset[str]:
    """Every option name SUMO knows (long names and one-letter aliases), from ``sumo --help``."""
    text = subprocess.run([str(sumo_binary("sumo")), "--help"], capture_output=True, text=True, timeout=30).stdout
    names = set()
    for m in re.finditer(r"^\s+(?:-(\w), )?--([\w.\-]+)", text, re.MULTILINE):
        names.update(n for n in m.groups() if n)
    return frozenset(names)


def check_sumo_options(options: Sequence[str]) -> None:
    """Raise ValueError for an extra SUMO option SUMO does not know or the testbed already sets."""
    for opt in options:
        try:
            tokens = shlex.split(opt)
        except ValueError as exc:
            raise ValueError(f"--sumo-option {opt!r}: {exc}") from None
        for token in tokens:
            if not token.startswith("-") or _is_number(token):
                continue  # a value
            name = token.lstrip("-").split("=", 1)[0]
            dashed = f"-{name}" if len(name) == 1 else f"--{name}"
            if name in TESTBED_OPTIONS:
                instead = TESTBED_OPTIONS[name]
                hint = f"use v2i2v's {instead}" if instead else "it cannot be given again"
                raise ValueError(f"--sumo-option {opt!r}: {dashed} is set by the testbed ({hint})")
            if name not in sumo_option_names():
                raise ValueError(f"--sumo-option {opt!r}: SUMO has no option {dashed} (see sumo --help)")


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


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
        if not (self.step_length_s > 0 and math.isfinite(self.step_length_s)):
            raise ValueError(f"step_length_s must be positive, got {self.step_length_s}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed must be an integer in 0..{MAX_SEED} (SUMO's seed is 32-bit), got {self.seed}")
        check_sumo_options(self.extra_options)


class Simulation:
    """Owns one libsumo simulation: start, step, close, the seed and the clock."""

    def __init__(self, config: SimulationConfig) -> None:
        self.config = config
        self.api: Any = None
        self._cav_types: set[str] = set()
        self._get: _Getters | None = None  # the per-road-user getters of road_users(), bound at its first call
        self._static_vehicle: dict[str, tuple[float, float, int, bool]] = {}  # see _static
        self._static_person: dict[str, tuple[float, float, int, bool]] = {}
        # (vehicle ids, person ids, length, width, kind, is_cav) of the last road_users() call: the columns
        # of the lifelong attributes, kept while the same road users are in the network
        self._static_columns: tuple[Any, ...] | None = None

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
        """Start SUMO on ``net_file`` with the ``additional`` files loaded.

        Raises RuntimeError if another :class:`Simulation` of this process is running:
        libsumo holds one simulation per process, and a second start would silently
        take the first one's over.
        """
        global _live
        if self.running:
            raise RuntimeError("simulation already running; close it first")
        other = _live() if _live is not None else None
        if other is not None and other is not self and other.running:
            gc.collect()  # an owner dropped without close() (in a reference cycle) does not count
            other = _live() if _live is not None else None
            if other is not None and other is not self and other.running:
                raise RuntimeError("another simulation is running in this process (libsumo holds one per "
                                   f"process): close it first, or {SEVERAL_SIMULATIONS}")
        if self.config.gui and not os.environ.get("DISPLAY"):
            raise RuntimeError("--gui needs a display (DISPLAY is not set)")
        # XML validation in SUMO looks for the schemas under SUMO_HOME: point it at the wheel.
        os.environ["SUMO_HOME"] = str(sumo_home())
        if self.config.gui:
            import traci as api  # sumo-gui runs over TraCI
        else:
            import libsumo as api
        with _captured_stderr() as errors:
            try:
                api.start(self.command(Path(net_file), additional))
            except Exception as exc:  # libsumo's TraCIException says only "Could not parse ..."
                said = " ".join(line.strip() for line in errors.read().splitlines() if line.strip())
                raise RuntimeError(f"SUMO did not start: {said or exc}") from None
            if said := errors.read():
                sys.stderr.write(said)  # what SUMO said while starting fine
        self.api = api
        self._cav_types = set(cav_types)
        self._get = None
        self._forget()
        _live = weakref.ref(self)

    def close(self) -> None:
        """Close SUMO; safe to call twice."""
        global _live
        if self.api is not None:
            try:
                self.api.close()
            finally:
                self.api = None
                self._get = None
                self._forget()
                if _live is not None and _live() is self:
                    _live = None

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

        Each quantity is read for all vehicles in one pass and converted to an
        array once; what does not change over a road user's life (length, width,
        class, CAV or not) is read once per road user (:meth:`_static`). (libsumo
        subscriptions measured slower: SUMO then assembles every result in its
        step, and converting them costs as much as the getters.)
        """
        g = self._get if self._get is not None else self._bind_getters()
        vids = g.vehicle_ids()
        pids = g.person_ids() if with_persons else ()
        nveh, n = len(vids), len(vids) + len(pids)
        columns = self._static_columns
        if columns is None or columns[0] != vids or columns[1] != pids:  # else the same road users as the last call's
            st_v, st_p = self._static_vehicle, self._static_person
            if any(i not in st_v for i in vids) or any(i not in st_p for i in pids):
                self._static(vids, pids)
                st_v, st_p = self._static_vehicle, self._static_person  # _static may have pruned into new dicts
            statics = [st_v[i] for i in vids] + [st_p[i] for i in pids]  # (length, width, kind, is_cav)
            columns = self._static_columns = (
                vids, pids, np.array([a[0] for a in statics], dtype=float), np.array([a[1] for a in statics], dtype=float),
                np.array([a[2] for a in statics], dtype=int), np.array([a[3] for a in statics], dtype=bool))
        # copies: every snapshot owns its arrays
        length, width, kind, is_cav = columns[2].copy(), columns[3].copy(), columns[4].copy(), columns[5].copy()
        xy = np.array(list(map(g.v_position, vids)) + list(map(g.p_position, pids)), dtype=float).reshape(n, 2)
        angle = np.array(list(map(g.v_angle, vids)) + list(map(g.p_angle, pids)), dtype=float)
        speed = np.array(list(map(g.v_speed, vids)) + list(map(g.p_speed, pids)), dtype=float)
        accel = np.array(list(map(g.v_accel, vids)) + [0.0] * len(pids), dtype=float)
        lane_pos = np.array(list(map(g.v_lane_pos, vids)) + list(map(g.p_lane_pos, pids)), dtype=float)
        lanes = tuple(map(g.v_lane, vids)) + tuple(map(g.p_lane, pids))
        signals = np.array(list(map(g.v_signals, vids)) + [0] * len(pids), dtype=int)
        heading = sumo_angle_to_heading(angle)
        # SUMO places vehicles by their front bumper and persons by their centre.
        if nveh:
            xy[:nveh] = front_to_centre(xy[:nveh], heading[:nveh], length[:nveh])
        return RoadUsers.made(
            time_s=g.time(), ids=tuple(vids) + tuple(pids), kind=kind, is_cav=is_cav, xy=xy,
            heading=heading, speed=speed, accel=accel, length=length, width=width,
            lane=lanes, lane_pos=lane_pos, signals=signals,
        )

    def _static(self, vids: Sequence[str], pids: Sequence[str]) -> None:
        """Read the lifelong attributes of the road users not read yet: (length, width, kind, is_cav)
        by id. The calls that could change one (adding or removing a road user, a new driver, a
        loaded state) forget it."""
        v, p, st_v, st_p = self.api.vehicle, self.api.person, self._static_vehicle, self._static_person
        if len(st_v) > 2 * len(vids) + 256 or len(st_p) > 2 * len(pids) + 256:  # drop those long gone
            keep_v, keep_p = set(vids), set(pids)
            self._static_vehicle = st_v = {k: a for k, a in st_v.items() if k in keep_v}
            self._static_person = st_p = {k: a for k, a in st_p.items() if k in keep_p}
        for i in vids:
            if i not in st_v:
                # a vehicle given parameters of its own (set_driver) has SUMO's singular type "<type>@<id>"
                st_v[i] = (float(v.getLength(i)), float(v.getWidth(i)), int(_vclass_kind(v.getVehicleClass(i))),
                           v.getTypeID(i).partition("@")[0] in self._cav_types)
        for i in pids:
            if i not in st_p:
                st_p[i] = (float(p.getLength(i)), float(p.getWidth(i)), int(Kind.PEDESTRIAN), False)

    def _forget(self, uid: str | None = None) -> None:
        """Forget the lifelong attributes read for road user ``uid`` (every one's if None)."""
        self._static_columns = None
        if uid is None:
            self._static_vehicle.clear()
            self._static_person.clear()
        else:
            self._static_vehicle.pop(uid, None)
            self._static_person.pop(uid, None)

    def _bind_getters(self) -> "_Getters":
        self._get = _Getters(self.api)
        return self._get

    # -- named calls: the only code in v2i2v that talks to libsumo -------------------------------
    # Everything else asks the Simulation by what it wants done (take over, set acceleration,
    # move laterally, ...), so that one place holds the libsumo API and its quirks.

    def vehicle_ids(self) -> tuple[str, ...]:
        """Vehicles now in the network."""
        return tuple(self.api.vehicle.getIDList())

    def person_ids(self) -> tuple[str, ...]:
        """Persons now in the network."""
        return tuple(self.api.person.getIDList())

    def pending_vehicle_ids(self) -> tuple[str, ...]:
        """Vehicles added but not yet inserted (waiting for room or their departure time)."""
        return tuple(self.api.simulation.getPendingVehicles())

    def departed_ids(self) -> tuple[str, ...]:
        """Vehicles inserted in the last step."""
        return tuple(self.api.simulation.getDepartedIDList())

    def departure_s(self, vid: str) -> float:
        """When vehicle ``vid`` was inserted [s]."""
        return float(self.api.vehicle.getDeparture(vid))

    def edge_of(self, vid: str) -> str:
        """The edge (or internal edge) vehicle ``vid`` is on."""
        return self.api.vehicle.getRoadID(vid)

    def route_id(self, vid: str) -> str:
        """Id of vehicle ``vid``'s route."""
        return self.api.vehicle.getRouteID(vid)

    def route_edges(self, vid: str) -> tuple[str, ...]:
        """Edges of vehicle ``vid``'s route."""
        return tuple(self.api.vehicle.getRoute(vid))

    def route_index(self, vid: str) -> int:
        """Index in its route of the edge vehicle ``vid`` is on (-1 before insertion)."""
        return int(self.api.vehicle.getRouteIndex(vid))

    def type_of(self, vid: str) -> str:
        """Vehicle type id of ``vid``."""
        return self.api.vehicle.getTypeID(vid)

    def lane_position_m(self, vid: str) -> float:
        """Position of vehicle ``vid``'s front bumper along its lane [m]."""
        return float(self.api.vehicle.getLanePosition(vid))

    def vehicles_on_lane(self, lane_id: str) -> tuple[str, ...]:
        """Vehicles on lane ``lane_id`` in the last step."""
        return tuple(self.api.lane.getLastStepVehicleIDs(lane_id))

    def lateral_lane_position_m(self, vid: str) -> float:
        """Offset of vehicle ``vid``'s centre from its lane's centre [m], + towards the higher lane index."""
        return float(self.api.vehicle.getLateralLanePosition(vid))

    def max_speed_lat_mps(self, vid: str) -> float:
        """Vehicle ``vid``'s lateral speed limit (``maxSpeedLat``) [m/s]."""
        return float(self.api.vehicle.getMaxSpeedLat(vid))

    def parameter(self, vid: str, key: str) -> str:
        """Vehicle parameter ``key`` of ``vid`` ("" if unset)."""
        return self.api.vehicle.getParameter(vid, key)

    def set_parameter(self, vid: str, key: str, value: str) -> None:
        """Set vehicle parameter ``key`` of ``vid`` (``laneChangeModel.*``, ``junctionModel.*``, ...)."""
        self.api.vehicle.setParameter(vid, key, value)

    def set_driving_modes(self, vid: str, speed_mode: int, lane_change_mode: int) -> None:
        """SUMO's speed mode and lane-change mode of ``vid`` (which of its own checks stay on)."""
        self.api.vehicle.setSpeedMode(vid, speed_mode)
        self.api.vehicle.setLaneChangeMode(vid, lane_change_mode)

    def take_over(self, vid: str, speed_mode: int, lane_change_mode: int) -> None:
        """Take vehicle ``vid`` from SUMO's driver: its checks set to the modes given (off under the RSU)."""
        self.set_driving_modes(vid, speed_mode, lane_change_mode)

    def hand_back(self, vid: str, speed_mode: int, lane_change_mode: int) -> None:
        """Give vehicle ``vid`` back to SUMO's driver: no speed imposed (``setSpeed(-1)``), the modes given."""
        self.api.vehicle.setSpeed(vid, -1)
        self.set_driving_modes(vid, speed_mode, lane_change_mode)

    def set_driver(self, vid: str, params: Any, speed_factor: float | None = None) -> None:
        """Give vehicle ``vid`` the driver of ``params`` (a site's
        :class:`~v2i2v.sites.site.VehicleParams`): imperfection, headway, reaction time,
        impatience, speed factor (``speed_factor``, else the mean), accelerations and gap. SUMO
        gives it a type of its own, ``"<type>@<vid>"`` (still a CAV in :meth:`road_users`); the
        junction model's parameters cannot be set per vehicle and stay its type's."""
        v = self.api.vehicle
        self._forget(vid)  # its type becomes "<type>@<vid>"
        v.setImperfection(vid, params.sigma)
        v.setTau(vid, params.tau_s)
        if params.reaction_time_s > 0:
            v.setActionStepLength(vid, params.reaction_time_s)
        v.setImpatience(vid, params.impatience)
        v.setSpeedFactor(vid, params.speed_factor if speed_factor is None else speed_factor)
        v.setAccel(vid, params.accel_mps2)
        v.setDecel(vid, params.decel_mps2)
        v.setEmergencyDecel(vid, params.emergency_decel_mps2)
        v.setMinGap(vid, params.min_gap_m)

    def set_speed(self, vid: str, speed_mps: float) -> None:
        """Impose speed ``speed_mps`` on ``vid`` until changed (-1: its driver's own again) [m/s]."""
        self.api.vehicle.setSpeed(vid, speed_mps)

    def set_acceleration(self, vid: str, accel_mps2: float, duration_s: float) -> None:
        """Apply acceleration ``accel_mps2`` to ``vid`` for ``duration_s`` [m/s^2, s]."""
        self.api.vehicle.setAcceleration(vid, accel_mps2, duration_s)

    def move_laterally(self, vid: str, offset_m: float) -> None:
        """Move ``vid`` sideways by ``offset_m`` under the sublane model (``changeSublane``; 0 calls off
        a move under way) [m], + towards the higher lane index."""
        self.api.vehicle.changeSublane(vid, offset_m)

    def set_ignored_foes(self, vid: str, foes: Sequence[str]) -> None:
        """The foes SUMO's junction model lets driver ``vid`` ignore (``junctionModel.ignoreIDs``)."""
        self.api.vehicle.setParameter(vid, "junctionModel.ignoreIDs", " ".join(sorted(foes)))

    def junction_foes(self, vid: str, range_m: float) -> tuple[str, ...]:
        """Ids of the vehicles whose ways through the junctions ahead of ``vid`` (within ``range_m``)
        cross or merge with its own, as SUMO's junction model sees them (``getJunctionFoes``)."""
        return tuple(f[0] for f in self.api.vehicle.getJunctionFoes(vid, range_m))

    def signal_states(self) -> dict[str, str]:
        """State string of every traffic light (tls id -> one char per controlled link)."""
        tl = self.api.trafficlight
        return {t: tl.getRedYellowGreenState(t) for t in tl.getIDList()}

    def signal_links(self) -> dict[str, tuple[str, int]]:
        """Internal (or crossing) lane -> (tls id, link index) of each signalised link."""
        tl = self.api.trafficlight
        link_of: dict[str, tuple[str, int]] = {}
        for tls in tl.getIDList():
            for i, links in enumerate(tl.getControlledLinks(tls)):
                for _from, to, via in links:
                    link_of[via or to] = (tls, i)  # a crossing's link has no via: key it by the crossing lane
        return link_of

    def add_route(self, route_id: str, edges: Sequence[str]) -> None:
        """Define route ``route_id`` over ``edges``."""
        self.api.route.add(route_id, list(edges))

    def walking_route(self, from_edge: str, to_edge: str) -> list[str]:
        """Edges of a pedestrian's route from ``from_edge`` to ``to_edge`` (empty if none)."""
        stages = self.api.simulation.findIntermodalRoute(from_edge, to_edge, modes="")
        return [e for s in stages for e in s.edges]

    def add_vehicle(self, vid: str, route_id: str, type_id: str, depart: str = "now", depart_lane: str = "best",
                    depart_pos: str = "base", depart_speed: str = "max") -> None:
        """Add vehicle ``vid`` on route ``route_id`` (SUMO's depart attributes, as strings)."""
        self._forget(vid)
        self.api.vehicle.add(vid, route_id, typeID=type_id, depart=depart, departLane=depart_lane,
                             departPos=depart_pos, departSpeed=depart_speed)

    def add_person(self, pid: str, edges: Sequence[str], type_id: str, depart: float, depart_pos_m: float = 0.0,
                   speed_mps: float | None = None) -> None:
        """Add a walker ``pid`` along ``edges``; ``depart`` a time [s], or -3 for now (libsumo's
        DEPARTFLAG_NOW); ``speed_mps`` None walks at its type's speed."""
        self._forget(pid)
        self.api.person.add(pid, edges[0], depart_pos_m, depart=depart, typeID=type_id)
        self.api.person.appendWalkingStage(pid, list(edges), -1, speed=-1 if speed_mps is None else speed_mps)

    def remove_vehicle(self, vid: str) -> None:
        """Take vehicle ``vid`` out of the network."""
        self._forget(vid)
        self.api.vehicle.remove(vid)

    def save_state(self, path: Path | str) -> None:
        """Write the traffic state (``simulation.saveState``; persons too with
        ``--save-state.transportables true``)."""
        self.api.simulation.saveState(str(path))

    def load_state(self, path: Path | str) -> None:
        """Replace the traffic with a saved state (``simulation.loadState``)."""
        self._forget()
        self.api.simulation.loadState(str(path))


class _Getters:
    """The getters :meth:`Simulation.road_users` calls once per road user and step. Under libsumo,
    its compiled functions themselves: each public one is a Python wrapper around them, and
    skipping that wrapper saves a third of each call (the values are the same)."""

    def __init__(self, api: Any) -> None:
        raw = getattr(api, "_libsumo", None) if getattr(api, "isLibsumo", lambda: False)() else None
        v, p = api.vehicle, api.person

        def pick(name: str, public: Any) -> Any:
            return getattr(raw, name, public) if raw is not None else public

        self.vehicle_ids = pick("vehicle_getIDList", v.getIDList)
        self.person_ids = pick("person_getIDList", p.getIDList)
        self.time = pick("simulation_getTime", api.simulation.getTime)
        self.v_position, self.p_position = pick("vehicle_getPosition", v.getPosition), pick("person_getPosition", p.getPosition)
        self.v_angle, self.p_angle = pick("vehicle_getAngle", v.getAngle), pick("person_getAngle", p.getAngle)
        self.v_speed, self.p_speed = pick("vehicle_getSpeed", v.getSpeed), pick("person_getSpeed", p.getSpeed)
        self.v_accel = pick("vehicle_getAcceleration", v.getAcceleration)
        self.v_lane_pos = pick("vehicle_getLanePosition", v.getLanePosition)
        self.p_lane_pos = pick("person_getLanePosition", p.getLanePosition)
        self.v_lane, self.p_lane = pick("vehicle_getLaneID", v.getLaneID), pick("person_getLaneID", p.getLaneID)
        self.v_signals = pick("vehicle_getSignals", v.getSignals)


class _captured_stderr:
    """Collect what SUMO writes to the process's stderr (file descriptor 2) while starting,
    so its reason for refusing to start can go into the error message."""

    def __enter__(self):
        self._file = tempfile.TemporaryFile(mode="w+")
        self._saved = os.dup(2)
        os.dup2(self._file.fileno(), 2)
        return self

    def read(self) -> str:
        os.dup2(self._saved, 2)
        self._file.seek(0)
        return self._file.read()

    def __exit__(self, *exc: object) -> None:
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._file.close()


def _vclass_kind(vclass: str) -> Kind:
    """The road-user class of a SUMO vehicle class."""
    return Kind.BICYCLE if vclass == "bicycle" else Kind.BUS if vclass in ("bus", "coach") else Kind.CAR
