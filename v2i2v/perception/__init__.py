"""Occluded perception: sensors with line of sight blocked by buildings and large
vehicles, noisy delayed detections, RSU-side fusion, HDV blindness, and a picture.

Nothing here touches SUMO; everything works on :class:`~v2i2v.world.RoadUsers`.
"""

from v2i2v.perception.blindness import IGNORE_IDS_PARAM, IgnoreIdsCache, apply_ignore_ids, hidden_foes
from v2i2v.perception.detections import Detections, LatencyBuffer, cav_report, detect
from v2i2v.perception.fusion import fuse, fuse_with_times
from v2i2v.perception.plot import plot_perception
from v2i2v.perception.sensors import (
    PAPER_PERCEPTION_LATENCY_S,
    SIGHT_TOLERANCE_M,
    Perception,
    SensorConfig,
    Views,
    driver_eyes,
    effective_latency_s,
    footprint_distance,
    latency_steps,
    mount_pose,
    onboard_lidar,
    rsu_lidar,
    sight_points,
    visibility,
)

__all__ = [
    "IGNORE_IDS_PARAM",
    "PAPER_PERCEPTION_LATENCY_S",
    "SIGHT_TOLERANCE_M",
    "Detections",
    "IgnoreIdsCache",
    "LatencyBuffer",
    "Perception",
    "SensorConfig",
    "Views",
    "apply_ignore_ids",
    "cav_report",
    "detect",
    "driver_eyes",
    "effective_latency_s",
    "footprint_distance",
    "fuse",
    "fuse_with_times",
    "hidden_foes",
    "latency_steps",
    "mount_pose",
    "onboard_lidar",
    "plot_perception",
    "rsu_lidar",
    "sight_points",
    "visibility",
]
