"""A safety shield for the RSU's commands: no command may leave a CAV unable to stop before a
road user on its path.

Before the commands of a decision are sent, each controlled CAV's acceleration is checked
against every road user the RSU perceives on the CAV's *corridor*: the centreline of the lanes
its route takes from its current lane on (:meth:`ConflictMap.path`), widened by a vehicle's
half width (:data:`~v2i2v.sites.conflicts.VEHICLE_HALF_WIDTH_M`, as the conflict areas' spans
are measured), up to a lookahead. A road user is *on* it where its footprint, swept along its
velocity for ``predict_s`` (on it, or about to enter it), overlaps the corridor ahead of the
CAV's front; its gap is the path distance from the CAV's front to the nearest point of that
overlap. The corridor holds the conflict areas of the CAV's path, so vehicles crossing or
merging there and pedestrians on (or stepping onto) its crosswalks are on it, as are vehicles
ahead on its lanes; one geometric test covers them all.

The check: the command held for ``reaction_s`` (until the next one can take over), then an
emergency stop at the CAV's emergency deceleration, must end ``margin_m`` short of the gap,
plus, for a road user moving along the path (a leader), the distance it needs to stop itself
at ``leader_decel_mps2``. A command that fails it is replaced with the largest acceleration
that passes (the least braking), no harder than the emergency deceleration; where even that
fails, the CAV brakes at the emergency deceleration. Road users whose centre is beside or behind
the CAV's front are left out: braking does not keep clear of them.

Each replacement is an *intervention*, counted and logged (:class:`Intervention`; the run's
summary holds the counts and the first ``log_first``). The shield is a last resort, not a
planner: it stops a CAV wherever the check fails (on a crosswalk, say), and two CAVs that stand
in each other's corridor wait for each other.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping

import numpy as np
import shapely
from shapely.geometry import LineString

from v2i2v.controllers.base import Command, ControlContext
from v2i2v.controllers.kinematics import stopping_distance
from v2i2v.sites.conflicts import VEHICLE_HALF_WIDTH_M, LanePath
from v2i2v.world import RoadUsers, footprints


@dataclass(frozen=True)
class ShieldConfig:
    """Settings of the safety shield (:class:`Shield`)."""

    margin_m: float = 2.0  # gap kept to the nearest road user on the path after an emergency stop [m]
    # how long a command holds before the next can brake: the decision interval (0.1 s) plus the
    # V2I delay (0.05 s) of the default run [s]
    reaction_s: float = 0.15
    # road users further along the path are not checked: more than the stopping distance from the
    # CAVs' top speed (20 m/s: 22 m at 9 m/s^2) plus a standing queue's length [m]
    lookahead_m: float = 60.0
    predict_s: float = 1.0  # a road user's footprint swept this long along its velocity: "about to enter" [s]
    half_width_m: float = VEHICLE_HALF_WIDTH_M  # half width of the corridor around the path's centreline [m]
    # a road user ahead moving along the path is assumed to stop at this deceleration; None: the
    # site's HDV emergency deceleration [m/s^2]
    leader_decel_mps2: float | None = None
    log_first: int = 20  # interventions listed in the run's summary (all of them are counted) [-]

    def __post_init__(self) -> None:
        for name in ("margin_m", "reaction_s", "lookahead_m", "predict_s", "half_width_m"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"shield {name} must be >= 0, got {getattr(self, name)}")
        if self.leader_decel_mps2 is not None and not self.leader_decel_mps2 > 0.0:
            raise ValueError(f"shield leader_decel_mps2 must be > 0, got {self.leader_decel_mps2}")
        if self.log_first < 0:
            raise ValueError(f"shield log_first must be >= 0, got {self.log_first}")


@dataclass(frozen=True)
class Intervention:
    """One command the shield replaced."""

    time_s: float  # time of the view the command was decided on [s]
    vehicle_id: str  # the CAV
    commanded_mps2: float  # the controller's acceleration [m/s^2]
    applied_mps2: float  # what the shield sent instead [m/s^2]
    obstacle_id: str  # the road user it braked for
    gap_m: float  # path distance from the CAV's front to it [m]


@dataclass(frozen=True)
class _Corridor:
    line: LineString  # the path's centreline [m]
    area: Any  # the centreline widened by the corridor's half width (a prepared shapely polygon)


def stop_distance(v: float, a: float, hold_s: float, b_max: float) -> float:
    """Distance [m] a vehicle at ``v`` [m/s] covers holding ``a`` [m/s^2] for ``hold_s`` [s] (or
    until it stands), then braking at ``b_max`` [m/s^2, > 0] to a stop."""
    v = max(v, 0.0)
    v1 = v + a * hold_s
    if v1 <= 0.0:  # stands within the hold
        return v * v / (2.0 * -a) if a < 0.0 else 0.0
    return v * hold_s + 0.5 * a * hold_s * hold_s + stopping_distance(v1, b_max)


def safe_accel(v: float, a_cmd: float, room: float, hold_s: float, b_max: float) -> float:
    """The largest acceleration in [-b_max, a_cmd] whose :func:`stop_distance` fits in ``room``
    [m]; where none does, whatever comes shortest (-b_max, or ``a_cmd`` if that stands as short)."""
    need = lambda a: stop_distance(v, a, hold_s, b_max)  # noqa: E731  (nondecreasing in a)
    room = max(room, need(-b_max))  # what cannot be kept: the shortest stop there is
    if need(a_cmd) <= room + 1e-9:
        return a_cmd
    lo, hi = -b_max, a_cmd  # need(lo) <= room < need(hi)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if need(mid) <= room else (lo, mid)
    return lo if lo < -1e-9 else 0.0  # a standing CAV kept standing: 0, not the bisection's -1e-12


class Shield:
    """Checks a decision's commands against the road users on each CAV's path (see the module doc)."""

    def __init__(self, ctx: ControlContext, config: ShieldConfig | None = None) -> None:
        self.config = config or ShieldConfig()
        self.ctx = ctx
        self.map = ctx.conflicts
        site = ctx.site.config
        self.b_max = site.cav.emergency_decel_mps2
        self.b_leader = self.config.leader_decel_mps2 or site.hdv.emergency_decel_mps2
        self._corridors: dict[tuple[str, ...], _Corridor | None] = {}
        self.interventions: list[Intervention] = []
        self.checked = 0  # commands checked

    def _corridor(self, path: LanePath) -> _Corridor | None:
        if path.lanes not in self._corridors:
            points: list[tuple[float, float]] = []
            for lane in path.lanes:
                line = self.map.lane_line(lane)
                if line is not None:
                    points.extend(c for c in line.coords if not points or c != points[-1])
            corridor = None
            if len(points) >= 2:
                line = LineString(points)
                area = shapely.buffer(line, self.config.half_width_m, cap_style="flat")
                shapely.prepare(area)
                corridor = _Corridor(line, area)
            self._corridors[path.lanes] = corridor
        return self._corridors[path.lanes]

    def check(self, view: RoadUsers, commands: Mapping[str, Command]) -> dict[str, Command]:
        """``commands`` with each one that fails the check replaced (and logged)."""
        if not commands or not len(view):
            return dict(commands)
        cfg = self.config
        rows = view.index()
        # footprints now and ``predict_s`` on, as one hull per road user: on the path or about to enter it
        now = footprints(view.xy, view.heading, view.length, view.width)  # (n, 4, 2)
        ahead = now + (view.velocity * cfg.predict_s)[:, None, :]
        swept = shapely.convex_hull(shapely.multipoints(np.concatenate([now, ahead], axis=1)))  # (n,)
        direction = np.stack([np.cos(view.heading), np.sin(view.heading)], axis=1)  # (n, 2)
        fronts = view.xy + direction * (view.length[:, None] / 2.0)  # (n, 2)
        out = dict(commands)
        for vid, cmd in commands.items():
            i = rows.get(vid)
            route = self.ctx.cav_routes.get(vid)
            lane = view.lane[i] if i is not None and view.lane else ""
            path = self.map.path(route.edges, lane) if route is not None and lane else None
            corridor = self._corridor(path) if path is not None else None
            if corridor is None:  # not perceived, or off the net: nothing to check it against
                continue
            self.checked += 1
            hit = self._nearest(view, i, corridor, swept, fronts[i])
            if hit is None:
                continue
            j, gap, credit = hit
            v = float(view.speed[i])
            applied = safe_accel(v, cmd.accel_mps2, gap - cfg.margin_m + credit, cfg.reaction_s, self.b_max)
            if applied < cmd.accel_mps2 - 1e-6:
                out[vid] = Command(applied, lane_change=cmd.lane_change, lateral=cmd.lateral, state_s=cmd.state_s)
                self.interventions.append(Intervention(float(view.time_s), vid, float(cmd.accel_mps2), applied,
                                                       view.ids[j], gap))
        return out

    def _nearest(self, view: RoadUsers, i: int, corridor: _Corridor, swept: np.ndarray,
                 front: np.ndarray) -> tuple[int, float, float] | None:
        """(row, gap [m], its own stopping distance along the path [m]) of the road user on the
        corridor ahead of CAV row ``i`` that leaves the least room; None if there is none."""
        cfg = self.config
        reach = cfg.lookahead_m + float(view.length.max(initial=0.0)) + float(view.speed.max(initial=0.0)) * cfg.predict_s
        near = np.linalg.norm(view.xy - front, axis=1) <= reach
        near[i] = False
        candidates = np.flatnonzero(near)
        if not len(candidates):
            return None
        candidates = candidates[shapely.intersects(corridor.area, swept[candidates])]
        if not len(candidates):
            return None
        line = corridor.line
        s_front = float(shapely.line_locate_point(line, shapely.points(front)))
        s_centre = shapely.line_locate_point(line, shapely.points(view.xy[candidates]))
        best = None
        for j, s_c in zip(candidates.tolist(), s_centre.tolist()):
            if s_c <= s_front:  # beside or behind the CAV: braking does not keep clear of it
                continue
            overlap = shapely.get_coordinates(shapely.intersection(corridor.area, swept[j]))
            if not len(overlap):
                continue
            s_near = float(shapely.line_locate_point(line, shapely.points(overlap)).min())
            gap = max(0.0, s_near - s_front)
            if gap > cfg.lookahead_m:
                continue
            # a road user moving along the path stops within its own stopping distance too
            p0, p1 = (np.asarray(line.interpolate(s).coords[0]) for s in (s_c - 0.5, s_c + 0.5))
            tangent = (p1 - p0) / max(float(np.linalg.norm(p1 - p0)), 1e-9)
            cos = float(tangent @ [math.cos(view.heading[j]), math.sin(view.heading[j])])
            credit = stopping_distance(float(view.speed[j]) * cos, self.b_leader) if cos >= 0.7 else 0.0
            if best is None or gap + credit < best[1] + best[2]:
                best = (j, gap, credit)
        return best

    def stats(self) -> dict[str, Any]:
        """Intervention counts and the first ``log_first`` interventions, for the run's summary."""
        first = [{k: round(v, 3) if isinstance(v, float) else v for k, v in asdict(x).items()}
                 for x in self.interventions[:self.config.log_first]]
        return {"checked": self.checked, "interventions": len(self.interventions),
                "vehicles": len({x.vehicle_id for x in self.interventions}),
                "min_gap_m": round(min(x.gap_m for x in self.interventions), 3) if self.interventions else None,
                "first": first}
