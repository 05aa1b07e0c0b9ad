"""A vehicle track's manoeuvre (left / straight / right) from its heading change, entry to exit.

The heading change is counted counter-clockwise (the track's heading unwrapped, so a U-turn
is +-180 deg, not 0): beyond +threshold it is a left turn, below -threshold a right turn, in
between straight. This holds in a left-hand country too (a left turn turns counter-clockwise
everywhere; there it is the short turn). Entry and exit headings are averaged over a short
window so that a jitter at either end does not decide.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from v2i2v.learn.data.ind import Track
from v2i2v.learn.data.transitions import MANEUVERS


@dataclass(frozen=True)
class ManeuverConfig:
    """How a track's heading change becomes its manoeuvre."""

    threshold_deg: float = 45.0  # a heading change beyond +-this is a turn [deg]
    window_s: float = 0.5  # entry and exit headings averaged over this much of the track's ends [s]

    def __post_init__(self) -> None:
        if not 0 < self.threshold_deg < 180:
            raise ValueError(f"threshold_deg must be in (0, 180), got {self.threshold_deg}")
        if self.window_s < 0:
            raise ValueError(f"window_s must be >= 0, got {self.window_s}")


def heading_change_rad(track: Track, frame_rate_hz: float, window_s: float = 0.5) -> float:
    """Counter-clockwise heading change from the track's entry to its exit [rad]."""
    h = np.unwrap(track.heading)
    k = max(1, min(len(h) // 2 or 1, int(round(window_s * frame_rate_hz))))
    return float(h[-k:].mean() - h[:k].mean())


def maneuver_of(track: Track, frame_rate_hz: float, config: ManeuverConfig = ManeuverConfig()) -> str:
    """``"left"``, ``"straight"`` or ``"right"`` (see the module doc)."""
    change = np.degrees(heading_change_rad(track, frame_rate_hz, config.window_s))
    if change > config.threshold_deg:
        return "left"
    if change < -config.threshold_deg:
        return "right"
    return "straight"


def maneuver_index(name: str) -> int:
    """Index of ``name`` in :data:`~v2i2v.learn.data.transitions.MANEUVERS`."""
    return MANEUVERS.index(name)
