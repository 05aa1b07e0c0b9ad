"""Site schema: what ``networks/<site>/site.yaml`` holds, as typed dataclasses.

A site is any folder with a SUMO net and a ``site.yaml`` in this schema, so a
user can bring an intersection of their own with ``--site path/to/folder``.
Coordinates are metres in the net's own (x, y) frame.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Literal

from v2i2v.config import ConfigError, from_dict, load_yaml

def _networks_dir() -> Path:
    # an installed package carries the sites inside it (v2i2v/networks, see setup.py);
    # a source checkout has them at its top, networks/
    package = Path(__file__).resolve().parents[1]
    installed = package / "networks"
    return installed if installed.is_dir() else package.parent / "networks"


NETWORKS_DIR = _networks_dir()
"""Folder holding the bundled sites (one sub-folder per site)."""

Maneuver = Literal["left", "straight", "right"]


@dataclass(frozen=True)
class RSUConfig:
    """The roadside unit's mast and service area."""

    position: tuple[float, float]  # RSU mast position in net coordinates [m]
    service_radius_m: float = 25.0  # CAVs inside this radius are driven by the RSU [m]
    observe_ring_m: float = 25.0  # width of the observe-only ring beyond the radius [m]
    lidar_range_m: float = 200.0  # range of the RSU's LiDAR [m]

    def __post_init__(self) -> None:
        if self.service_radius_m <= 0:
            raise ValueError(f"service_radius_m must be positive, got {self.service_radius_m}")
        if self.observe_ring_m < 0:
            raise ValueError(f"observe_ring_m must be >= 0, got {self.observe_ring_m}")


@dataclass(frozen=True)
class Building:
    """A building footprint that blocks line of sight."""

    name: str  # label used in figures and errors
    polygon: list[tuple[float, float]]  # footprint corners in net coordinates [m]
    height_m: float = 10.0  # building height [m] (informational; sight is 2-D)


@dataclass(frozen=True)
class Route:
    """A vehicle route through the site with its manoeuvre at the conflict zone."""

    id: str  # route id, unique within the site
    edges: list[str]  # edge ids from origin to destination
    maneuver: Maneuver  # manoeuvre through the junction: left, straight or right
    weight: float = 1.0  # relative weight in the site's route mix [-]
    cav: bool = True  # whether CAVs draw this route
    hdv: bool = True  # whether HDVs draw this route
    bike: bool = False  # whether cyclists draw this route


@dataclass(frozen=True)
class Walk:
    """An origin/destination pair of pedestrian edges (sidewalks) for random walkers."""

    from_edge: str  # edge the pedestrian starts on
    to_edge: str  # edge the pedestrian ends on
    weight: float = 1.0  # relative weight in the pedestrian mix [-]


@dataclass(frozen=True)
class Demand:
    """Background demand: a constant population of CAVs and HDVs, plus random VRUs."""

    cavs: int = 6  # CAVs kept in the scenario at all times [veh]
    hdvs: int = 14  # HDVs kept in the scenario at all times [veh]
    pedestrians_per_hour: float = 300.0  # mean pedestrian arrival rate (Poisson) [1/h]
    cyclists_per_hour: float = 60.0  # mean cyclist arrival rate (Poisson) [1/h]
    careless_pedestrian_share: float = 0.1  # share of pedestrians that ignore vehicles [-]


@dataclass(frozen=True)
class VehicleParams:
    """A SUMO vehicle type's physical and driver parameters."""

    length_m: float = 4.5  # vehicle length [m]
    width_m: float = 1.8  # vehicle width [m]
    min_gap_m: float = 2.5  # standstill gap to the leader [m]
    max_speed_mps: float = 20.0  # vehicle's own top speed [m/s]
    accel_mps2: float = 2.6  # maximum acceleration [m/s^2]
    decel_mps2: float = 4.5  # comfortable deceleration [m/s^2]
    emergency_decel_mps2: float = 9.0  # emergency (physical) deceleration [m/s^2]
    sigma: float = 0.0  # Krauss driver imperfection [0..1]
    tau_s: float = 1.0  # desired time headway [s]
    reaction_time_s: float = 0.0  # action step length: how often the driver reacts (0 = every step) [s]
    impatience: float = 0.0  # willingness to force its way at junctions [0..1]
    speed_factor: float = 1.0  # mean multiplier on the speed limit [-]
    speed_dev: float = 0.1  # standard deviation of the speed factor [-]
    jm_ignore_foe_prob: float = 0.0  # probability to ignore a foe's right of way [0..1]
    jm_timegap_minor_s: float = 1.0  # gap a minor-road driver accepts [s]


@dataclass(frozen=True)
class ScriptedVehicle:
    """One vehicle of a scripted scenario."""

    id: str  # vehicle id in the simulation (e.g. cav1)
    route: str  # id of a route of the site
    depart_s: float  # nominal departure after the repetition starts [s]
    depart_jitter_s: float = 0.0  # uniform jitter on the departure time [s]
    cav: bool = True  # CAV (True) or HDV (False)
    depart_speed_mps: float = 0.0  # speed at departure [m/s]


@dataclass(frozen=True)
class ScriptedPedestrian:
    """A pedestrian of a scripted scenario, who steps out at a chosen time."""

    id: str  # person id
    edges: list[str]  # walking route (sidewalk and crossing edges)
    depart_s: float  # nominal departure after the repetition starts [s]
    depart_jitter_s: float = 0.0  # uniform jitter on the departure time [s]
    depart_pos_m: float = 0.0  # position on the first edge [m]
    speed_mps: float = 1.2  # walking speed [m/s]
    careless: bool = True  # ignores approaching vehicles


@dataclass(frozen=True)
class Scenario:
    """A scripted scenario repeated with seed-derived variations."""

    vehicles: list[ScriptedVehicle]
    pedestrians: list[ScriptedPedestrian] = field(default_factory=list)
    duration_s: float = 40.0  # time limit of one repetition [s]
    background_hdvs: int = 0  # HDVs kept in the scenario during a repetition [veh]


@dataclass(frozen=True)
class SiteConfig:
    """Everything ``site.yaml`` holds."""

    name: str  # short site name
    layout: str  # one-line description of the layout
    net: str  # net file name, relative to the site folder
    rsu: RSUConfig
    routes: list[Route]
    speed_limits_kmh: dict[str, float] = field(default_factory=dict)  # per road name [km/h]
    buildings: list[Building] = field(default_factory=list)
    walks: list[Walk] = field(default_factory=list)
    demand: Demand = field(default_factory=Demand)
    cav: VehicleParams = field(default_factory=VehicleParams)
    hdv: VehicleParams = field(
        default_factory=lambda: VehicleParams(sigma=0.5, reaction_time_s=0.5, impatience=0.3)
    )
    bike: VehicleParams = field(
        default_factory=lambda: VehicleParams(
            length_m=1.6, width_m=0.65, min_gap_m=0.5, max_speed_mps=5.5, accel_mps2=1.2,
            decel_mps2=3.0, emergency_decel_mps2=7.0, sigma=0.5,
        )
    )
    scenarios: dict[str, Scenario] = field(default_factory=dict)
    notes: str = ""  # free text: where figures come from


@dataclass(frozen=True)
class Site:
    """A loaded site: its folder and validated config."""

    folder: Path
    config: SiteConfig

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def net_file(self) -> Path:
        return self.folder / self.config.net

    @cached_property
    def net(self):
        """The net read with sumolib (internal lanes and pedestrian crossings included)."""
        import sumolib

        return sumolib.net.readNet(str(self.net_file), withInternal=True, withPedestrianConnections=True)

    def route(self, route_id: str) -> Route:
        for r in self.config.routes:
            if r.id == route_id:
                return r
        raise KeyError(route_id)


def resolve_site_dir(site: str | Path) -> Path:
    """A bundled site name (``tokushima``) or a folder path, as a folder."""
    candidate = Path(site)
    if candidate.is_dir() and (candidate / "site.yaml").is_file():
        return candidate.resolve()
    bundled = NETWORKS_DIR / str(site)
    if bundled.is_dir():
        return bundled
    known = ", ".join(bundled_sites())
    raise ConfigError(f"unknown site {str(site)!r}: not a bundled site ({known}) nor a folder with a site.yaml")


def bundled_sites() -> list[str]:
    """Names of the sites shipped under ``networks/``."""
    if not NETWORKS_DIR.is_dir():
        return []
    return sorted(p.name for p in NETWORKS_DIR.iterdir() if (p / "site.yaml").is_file())


def load_site(site: str | Path) -> Site:
    """Load and validate a site by name or folder."""
    folder = resolve_site_dir(site)
    yaml_path = folder / "site.yaml"
    config = from_dict(SiteConfig, load_yaml(yaml_path), source=str(yaml_path))
    loaded = Site(folder=folder, config=config)
    _validate(loaded, yaml_path)
    return loaded


def _non_finite(obj: object, key: str = ""):
    """Dotted keys of the NaN or infinite numbers in a (nested) config."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from _non_finite(getattr(obj, f.name), f"{key}.{f.name}" if key else f.name)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from _non_finite(v, f"{key}[{i}]")
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from _non_finite(v, f"{key}.{k}")
    elif isinstance(obj, float) and not math.isfinite(obj):
        yield key


def _read_net(site: Site, yaml_path: Path):
    """The site's net; a ConfigError naming the file if it is not a complete SUMO net."""
    path = site.net_file
    if not path.is_file():
        raise ConfigError(f"{yaml_path}: net: file {path} not found")
    try:
        _, root = next(ET.iterparse(path, events=("start",)))
    except (ET.ParseError, StopIteration) as exc:
        raise ConfigError(f"{path}: not an XML file ({exc})") from None
    if root.tag != "net":
        raise ConfigError(f"{path}: not a SUMO net (root element <{root.tag}>, not <net>)")
    try:
        net = site.net
    except Exception as exc:  # sumolib's SAX parser: a truncated or malformed file
        raise ConfigError(f"{path}: not a readable SUMO net ({exc})") from None
    if not net.getEdges():
        raise ConfigError(f"{path}: the net has no edges")
    return net


def _check_buildings_off_the_road(site: Site, net, yaml_path: Path) -> None:
    """A building polygon must not cover a lane or crosswalk: it would blind every sensor there."""
    import shapely
    from shapely.geometry import LineString, Polygon

    lanes, shapes = [], []
    for edge in net.getEdges(withInternal=True):
        if edge.getFunction() == "walkingarea":  # its shape is an outline around the corner, not a lane
            continue
        for lane in edge.getLanes():
            lanes.append((lane.getID(), edge.getFunction()))
            shapes.append(LineString([p[:2] for p in lane.getShape()]).buffer(lane.getWidth() / 2.0, cap_style="flat"))
    shapes = shapely.STRtree(shapes)
    for i, b in enumerate(site.config.buildings):
        poly = Polygon(b.polygon)
        hits = shapes.query(poly, predicate="intersects")  # a crosswalk first: it lies over road lanes
        for k in sorted(hits, key=lambda k: (lanes[k][1] != "crossing", k)):
            if poly.intersection(shapes.geometries[k]).area > 0.01:  # m^2: more than touching
                lane, function = lanes[k]
                what = "crosswalk" if function == "crossing" else "lane"
                raise ConfigError(f"{yaml_path}: buildings[{i}] ({b.name}).polygon: covers {what} {lane} "
                                  f"of {site.config.net} (a building on the road blinds every sensor)")


def _validate(site: Site, yaml_path: Path) -> None:
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity

    cfg = site.config
    bad = next(_non_finite(cfg), None)
    if bad is not None:
        raise ConfigError(f"{yaml_path}: {bad}: must be a finite number")
    for i, b in enumerate(cfg.buildings):
        where = f"{yaml_path}: buildings[{i}] ({b.name})"
        if len(b.polygon) < 3:
            raise ConfigError(f"{where}.polygon: a polygon needs at least 3 corners")
        poly = Polygon(b.polygon)
        if not poly.is_valid or poly.area <= 0:
            raise ConfigError(f"{where}.polygon: not a valid polygon ({explain_validity(poly)})")
    for key in ("cavs", "hdvs", "pedestrians_per_hour", "cyclists_per_hour"):
        if getattr(cfg.demand, key) < 0:
            raise ConfigError(f"{yaml_path}: demand.{key}: must be >= 0, got {getattr(cfg.demand, key)}")
    if not 0.0 <= cfg.demand.careless_pedestrian_share <= 1.0:
        raise ConfigError(f"{yaml_path}: demand.careless_pedestrian_share: must be in [0, 1], "
                          f"got {cfg.demand.careless_pedestrian_share}")
    for what, items in (("routes", cfg.routes), ("walks", cfg.walks)):
        for i, item in enumerate(items):
            if item.weight < 0:
                name = f" ({item.id})" if what == "routes" else ""
                raise ConfigError(f"{yaml_path}: {what}[{i}]{name}.weight: must be >= 0, got {item.weight}")
    net = _read_net(site, yaml_path)
    _check_buildings_off_the_road(site, net, yaml_path)
    ids = [r.id for r in cfg.routes]
    if len(set(ids)) != len(ids):
        raise ConfigError(f"{yaml_path}: routes: duplicate route ids")
    if not cfg.routes:
        raise ConfigError(f"{yaml_path}: routes: at least one route is required")
    for i, r in enumerate(cfg.routes):
        if not r.edges:
            raise ConfigError(f"{yaml_path}: routes[{i}] ({r.id}).edges: a route needs at least one edge")
        for e in r.edges:
            if not net.hasEdge(e):
                raise ConfigError(f"{yaml_path}: routes[{i}] ({r.id}).edges: edge {e!r} is not in {cfg.net}")
        for a, b in zip(r.edges, r.edges[1:]):
            if net.getEdge(b) not in net.getEdge(a).getOutgoing():
                raise ConfigError(f"{yaml_path}: routes[{i}] ({r.id}).edges: {a!r} does not connect to {b!r}")
    for i, w in enumerate(cfg.walks):
        for e in (w.from_edge, w.to_edge):
            if not net.hasEdge(e):
                raise ConfigError(f"{yaml_path}: walks[{i}]: edge {e!r} is not in {cfg.net}")
    for name, sc in cfg.scenarios.items():
        for j, v in enumerate(sc.vehicles):
            if v.route not in ids:
                raise ConfigError(f"{yaml_path}: scenarios.{name}.vehicles[{j}].route: unknown route {v.route!r}")
        for j, p in enumerate(sc.pedestrians):
            for e in p.edges:
                if not net.hasEdge(e):
                    raise ConfigError(f"{yaml_path}: scenarios.{name}.pedestrians[{j}].edges: edge {e!r} is not in {cfg.net}")
