"""The lateral action: from a command's ``lateral`` in [-1, 1] to the sideways motion SUMO carries out.

One mapping for every RSU controller (the env's ``a_lat``, ``rsu-fcfs``'s lane changes, a
learned policy): ``Command.lateral`` is the share of the vehicle's lateral speed limit, signed
towards the higher lane index (the median, as ``Command.lane_change``). The limit is the
vehicle's ``maxSpeedLat``, scaled down at low speed as a steering car's is
(:data:`LATERAL_SPEED_FACTOR` times its speed, none at standstill). The co-simulation applies
it every step as a lateral move of ``v_lat * step`` under SUMO's sublane model
(``changeSublane``), so a sustained action changes lanes: SUMO puts the car on the next lane
once its centre crosses the lane boundary. The move is bounded so the car's body stays on the
edge's outermost lanes that admit it, and there is none on an internal junction lane.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from v2i2v.controllers.autoware import ONBOARD_LATERAL_LIMITS

LATERAL_SPEED_FACTOR = float(ONBOARD_LATERAL_LIMITS["laneChangeModel.lcMaxSpeedLatFactor"])
"""Lateral speed limit per unit of forward speed [1/s]: SUMO's ``lcMaxSpeedLatFactor`` of a CAV
(the onboard planner's), so SUMO carries out in full what the mapping asks."""
CENTRING_RANGE_M = 0.5
"""Off its lane's centre by more than this, :func:`centring_action` asks for the full lateral speed [m]."""
CENTRED_M = 0.05
"""Closer than this to its lane's centre a car counts as centred [m]."""


def is_lefthand(net_file: Path) -> bool:
    """Whether a SUMO net was built for left-hand traffic (``<net ... lefthand="true">``)."""
    with open(net_file, encoding="utf-8") as f:
        head = f.read(65536)
    match = re.search(r"<net\s[^>]*>", head)
    return bool(match and re.search(r'\blefthand="(true|1)"', match.group(0)))


def lateral_speed_limit_mps(speed_mps: float, max_speed_lat_mps: float) -> float:
    """The fastest a car moving at ``speed_mps`` moves sideways [m/s]: its ``maxSpeedLat``,
    at most :data:`LATERAL_SPEED_FACTOR` times its speed (0 standing)."""
    return max(0.0, min(max_speed_lat_mps, LATERAL_SPEED_FACTOR * max(speed_mps, 0.0)))


def lateral_speed_mps(lateral: float, speed_mps: float, max_speed_lat_mps: float) -> float:
    """Lateral speed [m/s] of the action ``lateral`` (clipped to [-1, 1]), + towards the higher lane index."""
    return float(np.clip(lateral, -1.0, 1.0)) * lateral_speed_limit_mps(speed_mps, max_speed_lat_mps)


def centring_action(offset_m: float) -> float:
    """The lateral action that brings a car ``offset_m`` off its lane's centre (+ towards the higher
    lane index) back to it: full speed beyond :data:`CENTRING_RANGE_M`, proportional closer, 0 once centred."""
    if abs(offset_m) < CENTRED_M:
        return 0.0
    return float(np.clip(-offset_m / CENTRING_RANGE_M, -1.0, 1.0))


def lane_offset_m(net: Any, lane_id: str, xy: np.ndarray, lefthand: bool) -> float:
    """Offset of point ``xy`` from the centreline of lane ``lane_id`` [m], + towards the higher
    lane index (left of the driving direction in a right-hand net, right in a left-hand one);
    0 for an internal or unknown lane."""
    if not lane_id or lane_id.startswith(":"):
        return 0.0
    try:
        shape = np.asarray(net.getLane(lane_id).getShape(), dtype=float)
    except Exception:  # sumolib raises a bare KeyError/Exception for an unknown lane
        return 0.0
    a, b = shape[:-1], shape[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", np.asarray(xy, dtype=float) - a, ab) / np.maximum((ab ** 2).sum(1), 1e-12), 0, 1)
    foot = a + t[:, None] * ab
    k = int(np.argmin(((foot - xy) ** 2).sum(1)))
    rel = np.asarray(xy, dtype=float) - foot[k]
    left = float(ab[k, 0] * rel[1] - ab[k, 1] * rel[0]) / max(math.hypot(*ab[k]), 1e-12)
    return -left if lefthand else left


def lateral_bounds_m(net: Any, lane_id: str, vehicle_width_m: float, vclass: str = "passenger") -> tuple[float, float]:
    """(lowest, highest) lateral position [m] of a car's centre relative to the centre of lane
    ``lane_id`` that keeps its body on the edge's lanes for ``vclass`` (+ towards the higher
    index). (0, 0) on an internal lane; a car on a lane it may not use is kept where it is."""
    if not lane_id or lane_id.startswith(":"):
        return 0.0, 0.0
    edge_id, _, index = lane_id.rpartition("_")
    lanes = net.getEdge(edge_id).getLanes()
    here = int(index)
    allowed = [j for j, lane in enumerate(lanes) if lane.allows(vclass)]
    if here not in allowed:
        return 0.0, 0.0
    lo = hi = here
    while lo - 1 in allowed:
        lo -= 1
    while hi + 1 in allowed:
        hi += 1
    widths = [lane.getWidth() for lane in lanes]
    starts = np.concatenate([[0.0], np.cumsum(widths)])  # side of each lane towards the lower index [m]

    def centre(j: int) -> float:  # centre of lane j relative to this lane's centre [m]
        return float(starts[j] + widths[j] / 2.0 - starts[here] - widths[here] / 2.0)

    low = centre(lo) - max(0.0, (widths[lo] - vehicle_width_m) / 2.0)
    high = centre(hi) + max(0.0, (widths[hi] - vehicle_width_m) / 2.0)
    return low, high
