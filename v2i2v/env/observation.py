"""The centralized observation: moved to :mod:`v2i2v.codec.observation` (one codec for the env,
the controllers and the trained policy); these names stay importable from here."""

from v2i2v.codec.observation import (  # noqa: F401
    CAV_ONLY,
    COLUMN,
    FEATURES,
    N_FEATURES,
    SCALES,
    FeatureSpec,
    Observation,
    ObservationConfig,
    distance_to_destination,
    feature_table,
    leader_ttc,
    observe,
    paper_ttc,
)
