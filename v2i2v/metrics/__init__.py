"""Safety and efficiency metrics: footprint geometry, road users' paths and the path-aware TTC, per-passage
tracking (conflicts by type, TTC, DRAC, PET, pedestrian yielding) and the comparison with SUMO's SSM device."""

from v2i2v.metrics.geometry import (
    closing_speed,
    drac,
    pairwise_gap,
    pairwise_overlap,
    pairwise_ttc,
    pairwise_ttc_and_gap,
)
from v2i2v.metrics.passage import (
    MetricEvent,
    MetricsConfig,
    PassageMetrics,
    PassageTracker,
    cumulative_conflict_rate,
)
from v2i2v.metrics.paths import Path, RoutePaths
from v2i2v.metrics.projection import CONFLICT_TYPES

__all__ = [
    "CONFLICT_TYPES",
    "Path",
    "RoutePaths",
    "MetricEvent",
    "MetricsConfig",
    "PassageMetrics",
    "PassageTracker",
    "closing_speed",
    "cumulative_conflict_rate",
    "drac",
    "pairwise_gap",
    "pairwise_overlap",
    "pairwise_ttc",
    "pairwise_ttc_and_gap",
]
