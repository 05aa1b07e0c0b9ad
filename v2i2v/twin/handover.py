"""The RSU's service zone: taking CAVs over when they enter it and handing them back.

Under RSU control a CAV's SUMO safety checks are off (speed mode 32, lane
change mode 0), so the RSU's commands are the only thing keeping it safe. On
hand-back the CAV gets its own driver back (``setSpeed(-1)``, speed mode 31,
lane change mode 1621).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from v2i2v.sites.site import RSUConfig
from v2i2v.world import RoadUsers

RSU_SPEED_MODE = 32
RSU_LANE_CHANGE_MODE = 0
OWN_SPEED_MODE = 31
OWN_LANE_CHANGE_MODE = 1621


@dataclass(frozen=True)
class HandoverEvent:
    """A CAV changing hands."""

    time_s: float  # simulation time [s]
    kind: str  # "takeover", "handback" (left the zone) or "released" (left the network inside it)
    vehicle_id: str
    x: float  # CAV position [m]
    y: float  # CAV position [m]


@dataclass
class ServiceZone:
    """Tracks which CAVs are inside the RSU's service radius and controls the handover.

    With ``takes_over`` false (the ``rule`` controller) CAVs are only observed:
    zone membership is tracked and logged, but SUMO keeps driving them.
    """

    rsu: RSUConfig
    takes_over: bool = True
    controlled: dict[str, float] = field(default_factory=dict)  # CAV id -> time it entered [s]

    def __post_init__(self) -> None:
        self.centre = np.asarray(self.rsu.position, dtype=float)

    def inside(self, xy: np.ndarray) -> np.ndarray:
        """(n,) bool: positions within the service radius."""
        d = np.asarray(xy) - self.centre
        # np.linalg.norm's own arithmetic (sqrt of the summed squares), without its overhead
        return np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) <= self.rsu.service_radius_m

    def update(self, users: RoadUsers, sim: Any) -> list[HandoverEvent]:
        """Take over CAVs that entered, hand back those that left (through ``sim``, the
        :class:`~v2i2v.sim.simulation.Simulation`); returns the events."""
        events = []
        now = users.time_s
        inside = self.inside(users.xy) & users.is_cav
        here = set()
        for i in inside.nonzero()[0].tolist():
            vid = users.ids[i]
            here.add(vid)
            if vid not in self.controlled:
                self.controlled[vid] = now
                if self.takes_over:
                    sim.take_over(vid, RSU_SPEED_MODE, RSU_LANE_CHANGE_MODE)
                events.append(HandoverEvent(now, "takeover", vid, *map(float, users.xy[i])))
        rows = users.index()
        for vid in sorted(set(self.controlled) - here):
            del self.controlled[vid]
            if vid in rows:
                if self.takes_over:
                    sim.hand_back(vid, OWN_SPEED_MODE, OWN_LANE_CHANGE_MODE)
                events.append(HandoverEvent(now, "handback", vid, *map(float, users.xy[rows[vid]])))
            else:
                events.append(HandoverEvent(now, "released", vid, float("nan"), float("nan")))
        return events
