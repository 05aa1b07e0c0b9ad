"""The controller an env drives; the action mapping itself is :mod:`v2i2v.codec.actions` (its
names stay importable from here)."""

from __future__ import annotations

from typing import Mapping, Sequence

from v2i2v.codec.actions import (  # noqa: F401  (re-exported: the env's users import them here)
    LANE_THRESHOLD,
    AccelMapping,
    accel_of,
    lane_change_of,
    lateral_intent,
    lateral_of,
)
from v2i2v.controllers.base import Command, Controller
from v2i2v.controllers.lateral import is_lefthand  # noqa: F401
from v2i2v.world import RoadUsers


class ExternalController(Controller):
    """The controller an environment drives: ``act`` returns the commands the env set before
    stepping. A controlled CAV the env gave no command gets none, and the co-simulation
    falls back to its minimum-risk manoeuvre once its last command is stale."""

    name = "external"
    takes_over = True

    def __init__(self) -> None:
        self.commands: dict[str, Command] = {}

    def reset(self, ctx) -> None:
        super().reset(ctx)
        self.commands = {}

    def set(self, commands: Mapping[str, Command]) -> None:
        """The commands to send at the next decision."""
        self.commands = dict(commands)

    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        return {vid: self.commands[vid] for vid in controlled if vid in self.commands}


class SumoDrivers(ExternalController):
    """The demonstrators: no takeover (``takes_over`` False), SUMO's own driver model with the
    site's HDV driver parameters (the drivers of a recording, :mod:`v2i2v.learn.data.record`)
    drives every CAV of the episode once its approach ends. The env still makes a CAV an agent
    in the service area and scores its decisions; the actions are ignored."""

    name = "sumo-drivers"
    takes_over = False
