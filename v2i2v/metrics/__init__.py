"""Safety and efficiency metrics: pairwise TTC / gap / DRAC geometry and per-passage tracking (TTC, DRAC, PET, ...)."""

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

__all__ = [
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
