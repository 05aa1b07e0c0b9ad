"""``rule``: SUMO's own driver and junction model drives the CAVs (the reference
rule-based local control). The RSU only observes."""

from __future__ import annotations

from typing import Sequence

from v2i2v.controllers.base import Command, Controller
from v2i2v.world import RoadUsers


class RuleController(Controller):
    """No takeover: CAVs keep SUMO's car-following, lane-change and right-of-way rules."""

    name = "rule"
    takes_over = False

    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        return {}
