"""The controller interface every way of driving the CAVs implements."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Callable, ClassVar, Sequence

from v2i2v.sites.site import Route, Site
from v2i2v.world import RoadUsers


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
    # time of the state it was computed from (the oldest detection of the view) [s];
    # None: the co-simulation stamps it with the view the controller decided on
    state_s: float | None = None


@dataclass
class ControlContext:
    """What a controller knows beside the road users it perceives."""

    site: Site
    step_length_s: float  # simulation step [s]
    cav_routes: dict[str, Route] = field(default_factory=dict)  # planned route of each CAV (shared over V2I)
    # Signal state char (SUMO's G g y r u o O ...) of the link entered through an internal
    # (or crossing) lane; "O" where unsignalised. None: the controller knows no signals.
    signal_state: Callable[[str], str] | None = None


class Controller(ABC):
    """Decides the commands of the CAVs the RSU controls.

    ``act`` receives the road users the deciding party perceives and the ids
    of the CAVs under RSU control, and returns a command per controlled CAV.
    A controller with ``takes_over = False`` leaves the CAVs to SUMO's own
    driver model; the RSU then only observes.
    """

    name: ClassVar[str] = ""
    takes_over: ClassVar[bool] = True

    def reset(self, ctx: ControlContext) -> None:
        """Start of a run: remember the context."""
        self.ctx = ctx

    @abstractmethod
    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        """Commands for the ``controlled`` CAVs given the perceived road users ``view``."""
