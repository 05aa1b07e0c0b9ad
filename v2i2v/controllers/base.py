"""The controller interface every way of driving the CAVs implements.

A controller receives everything it may use through its view: the road users the
deciding party perceives (``act``'s ``view``) and the :class:`ControlContext` (the
site and its conflict map, the CAVs' shared routes, the signal states, the
observation/action codec). It says what it needs from the co-simulation as class
attributes (:attr:`Controller.takes_over`, :attr:`Controller.onboard_everywhere`,
:attr:`Controller.with_rsu_detections`), and it is built from a typed config
(:attr:`Controller.config_type`) by :func:`v2i2v.controllers.make_controller`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Mapping, Sequence

from v2i2v.sites.site import Route, Site
from v2i2v.world import RoadUsers

if TYPE_CHECKING:
    from v2i2v.codec import Codec
    from v2i2v.controllers.autoware import AutowareParams
    from v2i2v.sites.conflicts import ConflictMap


@dataclass(frozen=True)
class Command:
    """What the RSU tells one CAV to do for the next step(s)."""

    accel_mps2: float  # longitudinal acceleration to apply [m/s^2]
    # the lane it is heading for: +1 the next lane towards the higher index (the median), -1 towards
    # the kerb, 0 its own. The RSU's commands move the car by ``lateral``; this names the intent
    # (the lane changes whose completion is logged). The onboard planner carries it out itself.
    lane_change: int = 0
    # lateral action in [-1, 1]: the share of the car's lateral speed limit, + towards the higher
    # lane index (v2i2v.controllers.lateral maps it to a lateral speed) [-]
    lateral: float = 0.0
    # the onboard planner's only: the offset from the centre of its lane it keeps for now (a move
    # sideways past a standing car that reaches into its lane) [m, + towards the higher lane index];
    # None: the centre
    offset_m: float | None = None
    # time of the state it was computed from (the oldest detection of the view) [s];
    # None: the co-simulation stamps it with the view the controller decided on
    state_s: float | None = None


@dataclass
class ControlContext:
    """What a controller knows beside the road users it perceives; the co-simulation keeps
    ``cav_routes`` and ``signals`` current at every decision."""

    site: Site
    step_length_s: float  # simulation step [s]
    cav_routes: dict[str, Route] = field(default_factory=dict)  # planned route of each CAV (shared over V2I)
    # traffic-light state strings (tls id -> SUMO's "GrGy..." string, one char per link) as the RSU's
    # own signal controller has them at the decision; empty at an unsignalised site
    signals: dict[str, str] = field(default_factory=dict)
    # internal (or crossing) lane -> (tls id, link index) of the signalised link it belongs to
    signal_links: Mapping[str, tuple[str, int]] = field(default_factory=dict)
    # override of :meth:`signal_state` (tests: a fixed state for every lane); None reads ``signals``
    signal_override: Callable[[str], str] | None = None
    codec: "Codec | None" = None  # the observation/action codec of the run (v2i2v.codec)

    def signal_state(self, lane_id: str) -> str:
        """Signal state char (SUMO's G g y r u o O ...) of the link entered through internal (or
        crossing) lane ``lane_id``; "O" where unsignalised."""
        if self.signal_override is not None:
            return self.signal_override(lane_id)
        link = self.signal_links.get(lane_id)
        if link is None:
            return "O"
        state = self.signals.get(link[0], "")
        return state[link[1]] if link[1] < len(state) else "O"

    @property
    def conflicts(self) -> "ConflictMap":
        """The site's conflict map (movements, conflict areas, lane paths), built once per net."""
        from v2i2v.sites.conflicts import conflict_map

        return conflict_map(self.site)


class Controller(ABC):
    """Decides the commands of the CAVs the RSU controls.

    ``act`` receives the road users the deciding party perceives and the ids
    of the CAVs under RSU control, and returns a command per controlled CAV.

    What it needs from the co-simulation is data on its class, read (never probed) by
    :class:`~v2i2v.sim.cosim.CoSimulation`:

    - ``takes_over``: the RSU takes over the CAVs in its zone and sends them this
      controller's commands; False leaves them to SUMO's driver (``rule``) or to their
      onboard planner (``autoware``); the RSU then only observes.
    - ``onboard_everywhere``: the onboard planner drives every CAV, in the zone too.
      (The planner always drives the CAVs outside the zone of a controller that takes over.)
    - ``with_rsu_detections``: the onboard planner also gets the RSU's fused detections
      over the downlink (cooperative perception).
    - ``config_type``: the typed config :func:`~v2i2v.controllers.make_controller`
      builds it from (``--controller-option key=value``, ``controller_options`` in a run's
      config.yaml); its constructor takes one instance of it.
    """

    name: ClassVar[str] = ""
    config_type: ClassVar[type | None] = None
    takes_over: ClassVar[bool] = True
    onboard_everywhere: ClassVar[bool] = False
    with_rsu_detections: ClassVar[bool] = False

    def reset(self, ctx: ControlContext) -> None:
        """Start of a run: remember the context."""
        self.ctx = ctx

    @property
    def planner_params(self) -> "AutowareParams | None":
        """Settings of the CAVs' onboard planner under this controller (None: the planner's defaults)."""
        return None

    def stats(self) -> dict[str, Any]:
        """Figures of the run for its summary (e.g. decision latency), merged under ``controller``."""
        return {}

    @abstractmethod
    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        """Commands for the ``controlled`` CAVs given the perceived road users ``view``."""
