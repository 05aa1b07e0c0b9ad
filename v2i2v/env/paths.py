"""Route geometry of the observation: moved to :mod:`v2i2v.codec.geometry` (the codec is
used outside the env too); these names stay importable from here."""

from v2i2v.codec.geometry import (  # noqa: F401
    PathGeometry,
    PathMovement,
    SiteGeometry,
    right_of_way,
    wrap_angle,
)

