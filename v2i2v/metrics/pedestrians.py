"""A CAV's stopping for and yielding to pedestrians, the two pedestrian measures of a passage
(:class:`~v2i2v.metrics.passage.PassageTracker` keeps the first stop and the lowest yield speed).

- Pedestrian stopping distance: the first time in the passage that the CAV
  comes to a stop (speed below ``stop_speed_mps``) with a pedestrian ahead of
  it (centre between 0 and ``ped_stop_search_m`` in front of the front bumper,
  within ``ped_stop_lateral_m`` of its centre line), the distance from the
  front bumper (the footprint's front edge) to the nearest such pedestrian
  (:func:`pedestrian_ahead_distance`).
- Pedestrian yielding: over the steps at which a crosswalk on the CAV's path
  lies 0 to ``ped_stop_search_m`` ahead of its front bumper (along the path)
  with a pedestrian on it, or on a walking area within ``ped_yield_approach_m``
  of it (about to enter) (:func:`occupied_crosswalk_ahead`), the CAV's lowest
  speed (``ped_yield_speed_mps``, first step of the lowest) and the distance
  along its path from the front bumper to that crosswalk's edge then
  (``ped_yield_distance_m``). It measures a CAV that yields by slowing as well
  as one that stops; it needs the paths (NaN without them).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import shapely

from v2i2v.metrics.geometry import pairwise_gap
from v2i2v.metrics.paths import Crosswalk, Path
from v2i2v.world import RoadUsers, footprints


def pedestrian_ahead_distance(users: RoadUsers, row: int, peds: np.ndarray, search_m: float,
                              lateral_m: float) -> float:
    """Front bumper of ``row`` to the nearest pedestrian (of rows ``peds``) ahead of it: centre 0 to
    ``search_m`` in front of the bumper, within ``lateral_m`` of its centre line [m]; NaN if none is."""
    h = np.array([math.cos(users.heading[row]), math.sin(users.heading[row])])
    left = np.array([-h[1], h[0]])
    front = users.xy[row] + h * users.length[row] / 2
    rel = users.xy[peds] - front  # (p, 2)
    along, lateral = rel @ h, rel @ left
    ahead = peds[(along >= 0) & (along <= search_m) & (np.abs(lateral) <= lateral_m)]
    if not ahead.size:
        return math.nan
    # the front edge as a zero-length box: its distance to a footprint is the bumper's distance
    bumper = footprints(front[None], users.heading[row:row + 1], np.zeros(1), users.width[row:row + 1])
    ped_fp = footprints(users.xy[ahead], users.heading[ahead], users.length[ahead], users.width[ahead])
    return float(pairwise_gap(bumper, ped_fp).min())


def occupied_crosswalk_ahead(users: RoadUsers, path: Path, s_front: float, peds: np.ndarray,
                             crosswalks: Sequence[Crosswalk], search_m: float, approach_m: float) -> float | None:
    """Along ``path`` from the front bumper (at arc length ``s_front``), the distance to the first
    crosswalk 0 to ``search_m`` ahead with a pedestrian (of rows ``peds``) on it, or on a walking
    area within ``approach_m`` of it [m]; None if there is none."""
    lanes = polys = None  # looked up only once a crosswalk is in reach (most steps none is)
    for lane_id, s_entry in path.crosswalks:
        ahead = s_entry - s_front
        if ahead < 0 or ahead > search_m:
            continue
        if lanes is None:
            lanes = [users.lane[j] if users.lane else "" for j in peds.tolist()]
            polys = {c.lane_id: c.polygon for c in crosswalks}
        on = [j for j, lane in zip(peds.tolist(), lanes) if lane == lane_id]
        near = [j for j, lane in zip(peds.tolist(), lanes) if lane.startswith(":") and "_w" in lane]
        if not on and near:
            d = shapely.distance(polys[lane_id], shapely.points(users.xy[near]))
            on = [j for j, dj in zip(near, d.tolist()) if dj <= approach_m]
        if on:
            return float(ahead)
    return None
