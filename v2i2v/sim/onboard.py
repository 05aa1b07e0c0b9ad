"""The CAVs' onboard stack in the co-simulation: who the onboard planner drives each step, its
commands applied through the :class:`~v2i2v.sim.simulation.Simulation`, the lane changes it
carries out, and the cruise of a learning episode's CAVs on their approach.

The :class:`~v2i2v.sim.cosim.CoSimulation` owns one :class:`OnboardStack` per run (built in
``start``) and calls :meth:`OnboardStack.drive` once a step, before SUMO's step; the stack is
given the Simulation and what it needs of the RSU side (the zone's controlled CAVs, the
delivered commands) explicitly.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

import numpy as np

from v2i2v.controllers.autoware import (
    ONBOARD_LANE_CHANGE_MODE, ONBOARD_LATERAL_LIMITS, ONBOARD_SPEED_MODE, OnboardPlanner,
)
from v2i2v.controllers.base import Command, Controller
from v2i2v.sim.simulation import Simulation
from v2i2v.sites.site import Route, Site
from v2i2v.twin.local import LocalTwin
from v2i2v.world import RoadUsers

CRUISE_SPEED_MODE = 0b00110
"""SUMO speed mode of a CAV on its approach (:meth:`OnboardStack.cruise`): its acceleration and
deceleration limits only; the speed it is given already follows its leader, and SUMO's safe
speed would also brake it for a stop sign or a red light inside the zone, which is the RSU's."""


class OnboardStack:
    """The onboard planner drives every CAV the RSU does not: all of them under ``autoware`` and
    ``coop-perception``, those outside the zone under an RSU controller; under ``rule`` SUMO does
    (:attr:`planner` is None).

    ``sim`` is the run's Simulation, ``controller`` the run's controller (its class attributes say
    who drives where), ``command_hold_s`` the stale-command hold after which a taken-over CAV
    without a command is the RSU's (it falls back), ``twin`` the RSU's local twin (None without
    perception: the planner sees the ground truth) and ``signal_state`` the planner's reading of
    a lane's signal.
    """

    def __init__(self, sim: Simulation, site: Site, controller: Controller, step_length_s: float,
                 command_hold_s: float, twin: LocalTwin | None, signal_state: Callable[[str], str]) -> None:
        self.sim = sim
        self.site = site
        self.step_length_s = step_length_s
        self.command_hold_s = command_hold_s
        self.twin = twin
        self.rsu_takes_over = controller.takes_over
        self.planner: OnboardPlanner | None = None
        if controller.takes_over or controller.onboard_everywhere:
            self.planner = OnboardPlanner(site, step_length_s, controller.planner_params, signal_state=signal_state)
        self.rsu_fused = controller.with_rsu_detections  # the planner also gets the RSU's broadcast detections
        self.cmd: dict[str, Command] = {}  # CAV -> its planner's latest command
        self.driven: set[str] = set()  # CAVs the planner drives (speed mode 32, lane-change mode 0)
        self.lane_changes: dict[str, tuple[str, int]] = {}  # CAV -> (edge, target lane index) of its lane change
        self._rsu_driven: set[str] = set()  # CAVs the RSU actuated in the last step
        self.cruising: set[str] = set()  # CAVs on their approach, driven by :meth:`cruise`

    # -- approach of a learning episode's CAVs (v2i2v.env.episodes) --

    def cruise(self, vid: str, speed_mps: float) -> None:
        """Drive CAV ``vid`` on its approach at ``speed_mps``, which the caller sets each step (the
        env's car following, :meth:`v2i2v.env.episodes.ArrivalPlanner.cruise_speed`), under speed mode
        :data:`CRUISE_SPEED_MODE` with lane changes off, until the RSU actuates it (then it leaves
        :attr:`cruising`); the onboard planner does not drive it till then: its junction gap
        acceptance is for the junction, not for the approach outside the zone."""
        if vid not in self.cruising:
            self.sim.set_driving_modes(vid, CRUISE_SPEED_MODE, 0)
            self.cruising.add(vid)
        self.sim.set_speed(vid, speed_mps)

    # -- end approach --

    def drive(self, users: RoadUsers, now: float, tick: bool, controlled: Mapping[str, float],
              delivered: Mapping[str, Any], routes: Mapping[str, Route]) -> None:
        """Plan (on a decision ``tick``, or for a CAV it just got) and apply each onboard-driven CAV's command.

        ``controlled`` maps the zone's controlled CAVs to when the RSU took them over [s],
        ``delivered`` holds the CAVs with a delivered RSU command, ``routes`` every vehicle's route.
        The planner acts on the CAV's own detections (plus the RSU's broadcast under
        ``coop-perception``), with no V2I delay. A CAV the RSU has just handed back keeps
        SUMO's driver for that one step (the hand-back restored it) and is taken over at
        the next; one the RSU has just taken over stays with the planner until the RSU's
        first command arrives.
        """
        sim, dt, hold = self.sim, self.step_length_s, self.command_hold_s
        rsu: set[str] = set()
        if self.rsu_takes_over:  # the RSU actuates a CAV once its first command is in, or it falls back
            rsu = {v for v, since in controlled.items() if v in delivered or now - since > hold + 1e-9}
        handed_back = self._rsu_driven - rsu
        self._rsu_driven = rsu
        self.cruising -= rsu  # a cruising CAV's approach ends with the RSU's first command (or fallback)
        cavs = [users.ids[i] for i in np.flatnonzero(users.is_cav)]
        driven = [v for v in cavs if v not in rsu and v not in handed_back and v not in self.cruising]
        for vid in self.driven - set(driven):
            self.driven.discard(vid)
            self.cmd.pop(vid, None)
            self.lane_changes.pop(vid, None)
            self.planner.forget(vid)
        rows = users.index()
        for vid in driven:
            if vid not in self.driven:
                sim.set_driving_modes(vid, ONBOARD_SPEED_MODE, ONBOARD_LANE_CHANGE_MODE)
                for key, value in ONBOARD_LATERAL_LIMITS.items():
                    sim.set_parameter(vid, key, value)
                self.driven.add(vid)
            if tick or vid not in self.cmd:
                if self.twin is not None:
                    view = self.twin.onboard_view(vid, with_rsu=self.rsu_fused)
                else:
                    view = users
                self.cmd[vid] = self.planner.plan(vid, users, view, routes[vid])
            cmd = self.cmd[vid]
            sim.set_acceleration(vid, cmd.accel_mps2, dt)
            lane = users.lane[rows[vid]] if users.lane else ""
            edge, _, index = lane.rpartition("_")
            if edge and not lane.startswith(":"):
                if cmd.lane_change and vid not in self.lane_changes:
                    self.lane_changes[vid] = (edge, int(index) + int(cmd.lane_change))
                elif not cmd.lane_change and vid in self.lane_changes and self.lane_changes[vid][1] != int(index):
                    self.lane_changes[vid] = (edge, int(index))  # called off: back to the middle of its lane
                elif tick and vid not in self.lane_changes and cmd.offset_m is None \
                        and abs(sim.lateral_lane_position_m(vid)) > 0.1:
                    self.lane_changes[vid] = (edge, int(index))  # off its lane's centre (after an RSU-driven change)
            if vid in self.lane_changes:
                self._lane_change(vid, edge, index)
            elif cmd.offset_m is not None and edge and not lane.startswith(":"):
                off = cmd.offset_m - sim.lateral_lane_position_m(vid)  # a move sideways in its lane
                if abs(off) > 0.01:
                    sim.move_laterally(vid, off)

    def _lane_change(self, vid: str, edge: str, index: str) -> None:
        """Carry a commanded lane change through, as a lateral move to the target lane's centre
        (``changeSublane``: a standing car that ``changeLane`` leaves stuck still moves), then
        centre the car in its new lane (the sublane model leaves it where the move ended)."""
        sim = self.sim
        target_edge, target = self.lane_changes[vid]
        if edge != target_edge:
            del self.lane_changes[vid]
            return
        lat = sim.lateral_lane_position_m(vid)
        here = int(index)
        if here != target:  # lateral offsets grow towards the higher lane index
            net = self.site.net
            half = (net.getLane(f"{edge}_{here}").getWidth() + net.getLane(f"{edge}_{target}").getWidth()) / 2.0
            sim.move_laterally(vid, math.copysign(half, target - here) - lat)
        elif abs(lat) > 0.05:
            sim.move_laterally(vid, -lat)
        else:
            del self.lane_changes[vid]
