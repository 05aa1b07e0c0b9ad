"""``rule``: SUMO's own driver and junction model drives the CAVs (the reference
rule-based local control). The RSU only observes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from v2i2v.controllers.base import Command, Controller
from v2i2v.world import RoadUsers


@dataclass(frozen=True)
class RuleConfig:
    """``rule`` has no settings of its own: SUMO's vehicle types (site.yaml) set its driving."""


class RuleController(Controller):
    """No takeover: CAVs keep SUMO's car-following, lane-change and right-of-way rules."""

    name = "rule"
    config_type = RuleConfig
    takes_over = False

    def __init__(self, config: RuleConfig | None = None) -> None:
        self.config = config or RuleConfig()

    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        return {}
