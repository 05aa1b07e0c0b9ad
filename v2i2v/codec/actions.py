"""From a policy's action to the command a CAV receives over the V2I downlink.

Action per controlled CAV: ``[a_long, a_lat]`` in [-1, 1]^2.

- ``a_long`` -> acceleration. ``"piecewise"`` (the default): two linear pieces meeting at
  0 -> 0 m/s^2 (hold speed), -1 -> -emergency_decel_mps2, +1 -> +accel_mps2 of the CAV
  type. ``"affine"``: one line from -emergency_decel at -1 to +accel at +1, so 0 maps to
  (accel - emergency_decel) / 2 (-3.2 m/s^2 with the default CAV). The piecewise map
  keeps "do nothing" at 0, which a learning policy starts near.
- ``a_lat`` -> lateral motion: the share of the CAV's lateral speed limit, + to the driver's
  right, - to the left, as :attr:`Command.lateral` (:func:`lateral_of`), which the
  co-simulation carries out each step as a lateral speed (:mod:`v2i2v.controllers.lateral`,
  the mapping every RSU controller shares): a sustained action changes lanes, 0 keeps the
  car where it is across its lane. ``Command.lateral`` and ``Command.lane_change`` count
  towards the higher lane index (SUMO's lane 0 is the kerb lane). In a left-hand net (every
  bundled site: Japan) the kerb is on the left, so *right* = towards the median = +; in a
  right-hand net the other way round. |a_lat| beyond 1/3 towards a lane that exists and
  admits the CAV also names it as the lane change's target (:func:`lane_change_of`), so the
  run logs whether it was reached; an internal junction lane has no neighbour.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

AccelMapping = Literal["piecewise", "affine"]
LANE_THRESHOLD = 1.0 / 3.0
"""|a_lat| beyond this asks for a lane change [-]."""


def accel_of(a_long: float, accel_mps2: float, emergency_decel_mps2: float,
             mapping: AccelMapping = "piecewise") -> float:
    """Acceleration [m/s^2] of normalised ``a_long`` (clipped to [-1, 1])."""
    a = float(np.clip(a_long, -1.0, 1.0))
    if mapping == "affine":
        return -emergency_decel_mps2 + (a + 1.0) / 2.0 * (accel_mps2 + emergency_decel_mps2)
    return a * accel_mps2 if a >= 0.0 else a * emergency_decel_mps2


def lateral_of(a_lat: float, lefthand: bool) -> float:
    """:attr:`Command.lateral` (+ towards the higher lane index) of normalised ``a_lat`` (+ right), clipped to [-1, 1]."""
    a = float(np.clip(a_lat, -1.0, 1.0))
    return a if lefthand else -a


def lateral_intent(a_lat: float) -> int:
    """-1 left, 0 keep, +1 right (driver's view) of normalised ``a_lat``."""
    if a_lat < -LANE_THRESHOLD:
        return -1
    if a_lat > LANE_THRESHOLD:
        return 1
    return 0


def lane_change_of(intent: int, lane_id: str, net, lefthand: bool, vclass: str = "passenger") -> int:
    """``Command.lane_change`` for a lateral ``intent`` (-1 left, +1 right) of a vehicle on
    ``lane_id``: 0 where there is no such lane for ``vclass``."""
    if intent == 0 or not lane_id or lane_id.startswith(":"):
        return 0
    edge_id, _, index = lane_id.rpartition("_")
    if not net.hasEdge(edge_id):
        return 0
    delta = intent if lefthand else -intent
    target = int(index) + delta
    lanes = net.getEdge(edge_id).getLanes()
    if not 0 <= target < len(lanes) or not lanes[target].allows(vclass):
        return 0
    return delta
