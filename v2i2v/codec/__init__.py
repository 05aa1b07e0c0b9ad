"""The observation/action codec: the paper's entity tokens, their scales, and the mapping from
a policy's action ``[a_long, a_lat]`` to the :class:`~v2i2v.controllers.base.Command` a CAV
receives (DESIGN.md, "Observation, action, reward").

One object, built from a :class:`CodecConfig` and a site, used everywhere the tokens or the
actions appear, so that training and deployment cannot drift apart:

- the learning env (:class:`~v2i2v.env.parallel.V2IParallelEnv`) encodes its observations and
  decodes its actions with the co-simulation's codec (:attr:`CoSimulation.codec`);
- every controller finds the run's codec in its context (``ctx.codec``): the ``policy``
  controller encodes its view with it (``codec.observe_context(view, controlled, ctx)``: the
  same inputs as the env's, signal states from ``ctx.signals``) and decodes its actor's
  actions; ``rsu-fcfs`` takes its lateral actions from it (:meth:`Codec.centring_lateral`).

Modules: :mod:`v2i2v.codec.observation` (the token layout :data:`FEATURES` and
:func:`observe`), :mod:`v2i2v.codec.geometry` (route centrelines, conflict areas, right of
way), :mod:`v2i2v.codec.actions` (the action mapping); the lateral speed SUMO carries out
is :mod:`v2i2v.controllers.lateral`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from v2i2v.codec.actions import AccelMapping, accel_of, lane_change_of, lateral_intent, lateral_of
from v2i2v.codec.geometry import SiteGeometry
from v2i2v.codec.observation import FEATURES, Observation, ObservationConfig, feature_table, observe
from v2i2v.controllers.base import Command
from v2i2v.controllers.lateral import centring_action, is_lefthand, lane_offset_m
from v2i2v.sites.site import Route, Site
from v2i2v.world import RoadUsers

if TYPE_CHECKING:
    from v2i2v.controllers.base import ControlContext


@dataclass(frozen=True)
class CodecConfig:
    """How observations are encoded and actions decoded (a checkpoint carries the one it was trained with)."""

    observation: ObservationConfig = field(default_factory=ObservationConfig)  # the token set
    accel_mapping: AccelMapping = "piecewise"  # a_long -> acceleration (see v2i2v.codec.actions)


class Codec:
    """The observation/action codec of one site (see the module doc)."""

    features = FEATURES

    def __init__(self, site: Site, config: CodecConfig | None = None) -> None:
        self.site = site
        self.config = config or CodecConfig()
        self.geometry = SiteGeometry(site)
        self.lefthand = is_lefthand(site.net_file)

    # -- observation ---------------------------------------------------------------------------

    def observe(self, view: RoadUsers, controlled: Sequence[str], routes: Mapping[str, Route],
                signals: Mapping[str, str] | None = None) -> Observation:
        """The centralized observation of ``view`` with the ``controlled`` CAVs' tokens filled from
        their shared ``routes`` and the traffic-light states ``signals`` (tls id -> state string)."""
        routes = {v: routes[v] for v in controlled if v in routes}
        return observe(view, controlled, routes, self.geometry, self.config.observation, signals or {})

    def observe_context(self, view: RoadUsers, controlled: Sequence[str], ctx: "ControlContext") -> Observation:
        """:meth:`observe` from what a controller has: its view and its context's routes and signals."""
        return self.observe(view, controlled, ctx.cav_routes, ctx.signals)

    # -- action --------------------------------------------------------------------------------

    def command(self, action: np.ndarray | Sequence[float], lane: str, state_s: float | None = None) -> Command:
        """The command of normalised ``action`` [a_long, a_lat] for a CAV on ``lane``, computed from
        the state of time ``state_s`` [s] (the mapping: :mod:`v2i2v.codec.actions`)."""
        cav = self.site.config.cav
        accel = accel_of(float(action[0]), cav.accel_mps2, cav.emergency_decel_mps2, self.config.accel_mapping)
        a_lat = float(action[1])
        return Command(accel, lane_change_of(lateral_intent(a_lat), lane, self.site.net, self.lefthand),
                       lateral=lateral_of(a_lat, self.lefthand), state_s=state_s)

    def centring_lateral(self, lane: str, xy: np.ndarray) -> float:
        """:attr:`Command.lateral` that brings a car at ``xy`` on ``lane`` back to the lane's centre."""
        return centring_action(lane_offset_m(self.site.net, lane, xy, self.lefthand))


__all__ = ["FEATURES", "Codec", "CodecConfig", "Observation", "ObservationConfig", "feature_table"]
