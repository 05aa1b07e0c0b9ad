"""At the CAV: applying the RSU's delivered commands, step by step.

Each step a CAV under RSU control applies the newest command it has received:
its acceleration (``setAcceleration``) and its lateral action, as a lateral move of
``v_lat * step`` under SUMO's sublane model (:mod:`v2i2v.controllers.lateral` maps the
action to ``v_lat``). A command whose state is older than the hold time is stale: the
CAV brakes comfortably (its minimum-risk manoeuvre), and the fallback is logged.

Measured here, for the run's summary: the age of every command when it first takes
effect (now minus the time of the state it was computed from), and whether each
commanded lane change completed under RSU control (the car's centre in the target lane).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from v2i2v.channel.v2i import Message
from v2i2v.controllers.base import Command
from v2i2v.controllers.lateral import lateral_bounds_m, lateral_speed_mps
from v2i2v.world import RoadUsers

TIME_EPS_S = 1e-9
RSU_LATERAL_PARAMETERS = {
    "laneChangeModel.lcMaxSpeedLatStanding": "0",
    "laneChangeModel.lcMaxSpeedLatFactor": "0.3",
    # SUMO otherwise ramps a lateral move up and down at 1 m/s^2 and carries out a one-step
    # move at a fraction of the asked speed; the lateral action is a speed, taken up at once
    "laneChangeModel.lcAccelLat": "100",
}
"""SUMO sublane parameters of a CAV the RSU drives; lcAccelLat is restored on hand-back."""


@dataclass(frozen=True)
class FallbackEvent:
    """A CAV whose last command went stale started braking."""

    time_s: float
    kind: str
    vehicle_id: str
    other_id: str | None
    x: float
    y: float
    command_age_s: float  # age of the stale command (or time since takeover without one) [s]


@dataclass(frozen=True)
class LaneChangeEvent:
    """A lane change the RSU commanded ended: completed, or not (left the edge or RSU control)."""

    time_s: float
    kind: str
    vehicle_id: str
    other_id: str | None
    x: float
    y: float
    target_lane: str
    completed: bool
    duration_s: float  # from the first command that asked for it [s]


class Actuation:
    """The CAV side of the downlink for one run (see the module doc)."""

    def __init__(self, sim: Any, net: Any, step_length_s: float, hold_s: float, fallback_decel_mps2: float) -> None:
        self.sim, self.net, self.dt = sim, net, step_length_s  # sim: the Simulation, every SUMO call goes through it
        self.hold_s = hold_s
        self.fallback_decel = fallback_decel_mps2
        self.latest: dict[str, Message[Command]] = {}  # CAV id -> newest delivered command message
        self.falling_back: set[str] = set()
        self.ages: list[float] = []  # age of each command when it first took effect [s]
        self._applied: dict[str, Message[Command]] = {}  # CAV id -> message applied in the last step
        self._moving: set[str] = set()  # CAVs with a lateral move asked in the last step
        self._lateral: dict[str, tuple[float, str]] = {}  # CAV id -> (maxSpeedLat [m/s], its own lcAccelLat)
        self._lane_change: dict[str, tuple[str, str, float]] = {}  # CAV id -> (target lane, its edge, since [s])
        self._lanes: dict[str, deque[tuple[float, str]]] = {}  # CAV id -> its recent (time [s], lane)
        self.lane_changes_commanded = 0
        self.lane_changes_completed = 0

    # -- the link ------------------------------------------------------------------------------

    def receive(self, messages: list[Message[Command]]) -> None:
        """Keep each CAV's newest command (by the time of its state; a late, older one is dropped)."""
        for msg in messages:
            held = self.latest.get(msg.receiver)
            if held is None or (_state_s(msg), msg.sent_s) >= (_state_s(held), held.sent_s):
                self.latest[msg.receiver] = msg

    # -- one step ------------------------------------------------------------------------------

    def apply(self, users: RoadUsers, controlled: dict[str, float], now: float) -> list[Any]:
        """Apply each controlled CAV's latest command, or brake if it is stale; returns the events
        (fallbacks and finished lane changes). ``controlled`` maps CAV id -> takeover time [s]."""
        events: list[Any] = []
        rows = users.index()
        for vid in [v for v in self._lateral if v not in controlled]:
            self._release(vid, users, now, events)
        for vid in sorted(controlled):
            msg = self.latest.get(vid)
            age = now - (_state_s(msg) if msg is not None else controlled[vid])
            if vid in rows:
                lanes = self._lanes.setdefault(vid, deque(maxlen=max(2, int(round(self.hold_s / self.dt)) + 2)))
                lanes.append((now, users.lane[rows[vid]] if users.lane else ""))
                self._track_lane_change(vid, users, rows[vid], now, events)
            if msg is None and age <= self.hold_s + TIME_EPS_S:
                continue  # first command still on its way: the CAV keeps its own driving
            if vid not in self._lateral:
                self._take_lateral_control(vid)
            if age > self.hold_s + TIME_EPS_S:
                if vid not in self.falling_back:
                    self.falling_back.add(vid)
                    x, y = map(float, users.xy[rows[vid]]) if vid in rows else (math.nan, math.nan)
                    events.append(FallbackEvent(now, "fallback", vid, None, x, y, age))
                self.sim.set_acceleration(vid, -self.fallback_decel, self.dt)
                self._move_sideways(vid, users, rows.get(vid), 0.0, -self.fallback_decel)
                continue
            self.falling_back.discard(vid)
            cmd = msg.payload
            if self._applied.get(vid) is not msg:
                self._applied[vid] = msg
                self.ages.append(age)
                if cmd.lane_change and vid in rows:
                    self._start_lane_change(vid, self._lane_at(vid, _state_s(msg)), cmd.lane_change, now)
            self.sim.set_acceleration(vid, cmd.accel_mps2, self.dt)
            self._move_sideways(vid, users, rows.get(vid), cmd.lateral, cmd.accel_mps2)
        return events

    def forget(self, vid: str) -> None:
        """A CAV left the network: drop its state (a lane change under way counts as not completed)."""
        self.latest.pop(vid, None)
        self._applied.pop(vid, None)
        self.falling_back.discard(vid)
        self._moving.discard(vid)
        self._lateral.pop(vid, None)
        self._lane_change.pop(vid, None)
        self._lanes.pop(vid, None)

    def stats(self) -> dict[str, Any]:
        """Command ages and lane-change completion, for the run's summary."""
        ages = np.asarray(self.ages, dtype=float)
        pct = (lambda q: float(np.percentile(ages, q)) if len(ages) else None)  # noqa: E731
        n = self.lane_changes_commanded
        return {
            "commands_applied": int(len(ages)),
            "command_age_p50_s": pct(50), "command_age_p99_s": pct(99),
            "command_age_max_s": float(ages.max()) if len(ages) else None,
            "lane_changes_commanded": n, "lane_changes_completed": self.lane_changes_completed,
            "lane_change_completion_share": self.lane_changes_completed / n if n else None,
        }

    # -- lateral motion ------------------------------------------------------------------------

    def _take_lateral_control(self, vid: str) -> None:
        sim = self.sim
        own = sim.parameter(vid, "laneChangeModel.lcAccelLat")
        self._lateral[vid] = (sim.max_speed_lat_mps(vid), own)
        for key, value in RSU_LATERAL_PARAMETERS.items():
            sim.set_parameter(vid, key, value)

    def _release(self, vid: str, users: RoadUsers, now: float, events: list[Any]) -> None:
        """Hand-back: end a lane change under way, stop a lateral move, restore SUMO's lateral ramp."""
        _, own = self._lateral.pop(vid)
        rec = self._lane_change.pop(vid, None)
        if vid not in users.index():
            return
        if rec is not None:
            self._end_lane_change(vid, rec, False, users, users.index()[vid], now, events)
        if vid in self._moving:
            self.sim.move_laterally(vid, 0.0)
            self._moving.discard(vid)
        self.sim.set_parameter(vid, "laneChangeModel.lcAccelLat", own or "1.0")

    def _move_sideways(self, vid: str, users: RoadUsers, row: int | None, lateral: float, accel: float) -> None:
        """Move the CAV ``v_lat * step`` sideways (none on an internal lane, none off the edge's lanes)."""
        lane = users.lane[row] if row is not None and users.lane else ""
        step = 0.0
        if lateral and lane and not lane.startswith(":"):
            speed = max(0.0, float(users.speed[row]) + accel * self.dt)  # SUMO limits by the speed it reaches
            v_lat = lateral_speed_mps(lateral, speed, self._lateral[vid][0])
            lat = self.sim.lateral_lane_position_m(vid)
            low, high = lateral_bounds_m(self.net, lane, float(users.width[row]))
            step = float(np.clip(lat + v_lat * self.dt, min(low, lat), max(high, lat))) - lat
        if abs(step) > 1e-9:
            self.sim.move_laterally(vid, step)
            self._moving.add(vid)
        elif vid in self._moving:  # call off what is left of the last step's move
            self.sim.move_laterally(vid, 0.0)
            self._moving.discard(vid)

    # -- lane-change bookkeeping ---------------------------------------------------------------

    def _lane_at(self, vid: str, time_s: float) -> str:
        """The CAV's lane at ``time_s`` [s] (a command's lane change is relative to the lane of its state)."""
        lanes = self._lanes.get(vid)
        if not lanes:
            return ""
        before = [lane for t, lane in lanes if t <= time_s + TIME_EPS_S]
        return before[-1] if before else lanes[0][1]

    def _start_lane_change(self, vid: str, lane: str, direction: int, now: float) -> None:
        """Count a commanded lane change from ``lane`` (once; not one the car has already made)."""
        if vid in self._lane_change or not lane or lane.startswith(":"):
            return
        edge, _, index = lane.rpartition("_")
        target = f"{edge}_{int(index) + int(direction)}"
        if not self.net.hasEdge(edge) or not 0 <= int(index) + int(direction) < len(self.net.getEdge(edge).getLanes()):
            return
        here = self._lanes[vid][-1][1] if self._lanes.get(vid) else ""
        if here.rpartition("_")[0] != edge or here == target:
            return  # it has left that edge, or made this lane change already
        self._lane_change[vid] = (target, edge, now)
        self.lane_changes_commanded += 1

    def _track_lane_change(self, vid: str, users: RoadUsers, row: int, now: float, events: list[Any]) -> None:
        rec = self._lane_change.get(vid)
        if rec is None or not users.lane:
            return
        lane = users.lane[row]
        if lane == rec[0]:
            self._end_lane_change(vid, rec, True, users, row, now, events)
        elif lane.rpartition("_")[0] != rec[1]:
            self._end_lane_change(vid, rec, False, users, row, now, events)

    def _end_lane_change(self, vid: str, rec: tuple[str, str, float], completed: bool, users: RoadUsers,
                         row: int, now: float, events: list[Any]) -> None:
        self._lane_change.pop(vid, None)
        self.lane_changes_completed += int(completed)
        x, y = map(float, users.xy[row])
        events.append(LaneChangeEvent(now, "lane_change", vid, None, x, y, rec[0], completed, now - rec[2]))


def _state_s(msg: Message[Command]) -> float:
    """Time of the state a command message was computed from [s] (its send time if unstamped)."""
    return msg.payload.state_s if msg.payload.state_s is not None else msg.sent_s
