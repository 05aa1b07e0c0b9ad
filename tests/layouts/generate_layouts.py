"""A family of generated test layouts, each a site folder as a user would bring one.

Six left-hand layouts: crossroads whose minor road meets the main road at 45°, 60° and
75°, a Y-junction, a T-junction with a two-lane minor approach and a four-arm
roundabout. Each layout is written as plain XML (nodes, edges, connections with the
crosswalks), a ``.netccfg`` with ``lefthand`` set, the net built from them with the
pinned netconvert (:func:`v2i2v.sites.build.build_net`) and a ``site.yaml`` with
routes, walks, demand, the RSU and a building in each corner between two arms, set
back from the sidewalks, so every approach is blind to the next arm until close to it.

    .venv/bin/python tests/layouts/generate_layouts.py OUT [layout ...]

writes the named layouts (default: all) into ``OUT/<layout>/``.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from v2i2v.sites.build import build_net
from v2i2v.sites.site import Site, load_site

SETBACK_M = 2.0
"""Gap between a sidewalk's outer edge and a building [m]."""

BUILDING_SIDE_M = 30.0
"""Length of a corner building along each of its two arms [m]."""

STRAIGHT_DEG = 40.0
"""A route that turns less than this is "straight" [deg] (the Y-junction's main road bends by 35°)."""


@dataclass(frozen=True)
class Road:
    """One class of road: its name in ``site.yaml``'s speed limits, its priority and cross-section."""

    name: str  # road name (the edges' name attribute and the speed_limits_kmh key)
    priority: int  # netconvert edge priority: the higher has right of way
    speed_kmh: float  # speed limit [km/h]
    lane_width_m: float  # width of one lane [m]
    sidewalk_m: float  # width of the sidewalk on each side [m]


@dataclass(frozen=True)
class Arm:
    """One approach: an in-edge ``<id>_in`` towards the junction and an out-edge ``<id>_out`` away."""

    id: str  # short name (w, e, n, s, ne, ...), also the fringe node's id in upper case
    angle_deg: float  # direction from the junction centre, counter-clockwise from east [deg]
    road: Road
    length_m: float  # from the junction centre to the fringe node [m]
    lanes_in: int = 1  # lanes of the in-edge

    @property
    def unit(self) -> np.ndarray:
        a = math.radians(self.angle_deg)
        return np.array([math.cos(a), math.sin(a)])

    def half_width_m(self, lanes: int = 1) -> float:
        """Half the carriageway (one lane each way unless ``lanes`` in) plus the sidewalk [m]."""
        return (lanes + 1) * self.road.lane_width_m / 2.0 + self.road.sidewalk_m


@dataclass(frozen=True)
class Layout:
    """A generated layout: its arms around one junction at (0, 0), or around a roundabout."""

    name: str
    description: str  # the site.yaml layout line
    arms: tuple[Arm, ...]
    node_type: str = "priority"  # SUMO node type of the junction(s)
    ring: Road | None = None  # a roundabout's circulating road (None: one junction at the centre)
    ring_radius_m: float = 0.0  # radius of the ring's centreline [m]
    lane_use: tuple[tuple[str, int, str], ...] = ()  # (in-edge, lane, out-edge): an explicit lane per movement
    notes: str = ""


MAIN = Road("main", priority=2, speed_kmh=50.0, lane_width_m=3.5, sidewalk_m=2.0)
MINOR = Road("minor", priority=1, speed_kmh=40.0, lane_width_m=3.25, sidewalk_m=1.5)
ARM = Road("arm", priority=1, speed_kmh=40.0, lane_width_m=3.25, sidewalk_m=2.0)
RING = Road("ring", priority=2, speed_kmh=20.0, lane_width_m=3.5, sidewalk_m=2.0)


def crossroads(angle_deg: float) -> Layout:
    """Main road west-east, minor road through the centre at ``angle_deg`` to it."""
    return Layout(
        name=f"cross{angle_deg:g}",
        description=f"unsignalized crossroads, the minor road crossing the main road at {angle_deg:g}°; "
                    "the minor road yields",
        arms=(Arm("e", 0.0, MAIN, 200.0), Arm("n", angle_deg, MINOR, 150.0),
              Arm("w", 180.0, MAIN, 200.0), Arm("s", 180.0 + angle_deg, MINOR, 150.0)),
        notes=f"Main road west-east, minor road at {angle_deg:g}° to it (arms n and s); buildings in all four "
              "corners, so the acute corners hide the crossing traffic until the stop line.",
    )


LAYOUTS: dict[str, Layout] = {lay.name: lay for lay in (
    crossroads(45.0),
    crossroads(60.0),
    crossroads(75.0),
    Layout(
        name="yjunction",
        description="unsignalized Y-junction: the main road bends from the south stem to the north-east "
                    "branch, the north-west branch yields",
        arms=(Arm("ne", 55.0, MAIN, 200.0), Arm("nw", 125.0, MINOR, 150.0), Arm("s", 270.0, MAIN, 200.0)),
        notes="Branches 70° apart; the building in the acute corner between them hides each branch from the other.",
    ),
    Layout(
        name="tjunction2",
        description="unsignalized T-junction; the minor road from the south has a left-turn and a right-turn "
                    "lane and stops for the main road",
        arms=(Arm("e", 0.0, MAIN, 200.0), Arm("w", 180.0, MAIN, 200.0), Arm("s", 270.0, MINOR, 150.0, lanes_in=2)),
        node_type="priority_stop",
        # left-hand traffic: the kerb-side lane (1, after the sidewalk) turns left, the inner lane (2) right
        lane_use=(("s_in", 1, "w_out"), ("s_in", 2, "e_out")),
        notes="Minor approach two lanes (kerb lane left turns, inner lane right turns), one lane out; "
              "buildings in the two corners of the minor road.",
    ),
    Layout(
        name="roundabout",
        description="single-lane roundabout (27.5 m inscribed circle), four arms that yield to the ring",
        arms=(Arm("e", 0.0, ARM, 150.0), Arm("n", 90.0, ARM, 150.0), Arm("w", 180.0, ARM, 150.0),
              Arm("s", 270.0, ARM, 150.0)),
        ring=RING,
        ring_radius_m=12.0,
        notes="Clockwise circulation (left-hand traffic) at 20 km/h on a 12 m radius; arms at 40 km/h; "
              "a crosswalk on every arm at the ring; the RSU mast on the central island.",
    ),
)}


# -- geometry ---------------------------------------------------------------------------------

def _offset_corner(u1: np.ndarray, d1: float, u2: np.ndarray, d2: float) -> np.ndarray:
    """The point ``d1`` off the line along ``u1`` and ``d2`` off the line along ``u2``, inside the
    wedge from ``u1`` counter-clockwise to ``u2`` (on its bisector if the two lines are parallel)."""
    n1 = np.array([-u1[1], u1[0]])  # u1 turned left: into the wedge
    n2 = np.array([u2[1], -u2[0]])  # u2 turned right: into the wedge
    a = np.array([n1, n2])
    if abs(np.linalg.det(a)) < 1e-6:
        return n1 * d1
    return np.linalg.solve(a, np.array([d1, d2]))


def _corners(layout: Layout) -> list[tuple[Arm, Arm]]:
    """Pairs of arms next to each other counter-clockwise, the wedge between them under 179°."""
    arms = sorted(layout.arms, key=lambda a: a.angle_deg % 360.0)
    pairs = list(zip(arms, arms[1:] + arms[:1]))
    return [(a, b) for a, b in pairs if (b.angle_deg - a.angle_deg) % 360.0 < 179.0]


def _wedge_deg(a: Arm, b: Arm) -> float:
    return (b.angle_deg - a.angle_deg) % 360.0


def buildings(layout: Layout) -> list[dict]:
    """One building per corner: a parallelogram with its sides along the two arms, SETBACK_M behind
    their sidewalks; a roundabout's are cut back to clear the ring by as much."""
    from shapely.geometry import Point, Polygon

    out = []
    for a, b in _corners(layout):
        p = _offset_corner(a.unit, a.half_width_m(a.lanes_in) + SETBACK_M, b.unit, b.half_width_m(b.lanes_in) + SETBACK_M)
        pts = [p, p + BUILDING_SIDE_M * a.unit, p + BUILDING_SIDE_M * (a.unit + b.unit), p + BUILDING_SIDE_M * b.unit]
        poly = Polygon(pts)
        if layout.ring is not None:
            clear = layout.ring_radius_m + layout.ring.lane_width_m / 2 + layout.ring.sidewalk_m + SETBACK_M
            poly = poly.difference(Point(0.0, 0.0).buffer(clear, quad_segs=8)).simplify(0.05)
        corner = f"{a.id}-{b.id}"
        out.append({"name": f"{corner} corner building ({_wedge_deg(a, b):.0f}° corner)",
                    "polygon": [[round(x, 2), round(y, 2)] for x, y in list(poly.exterior.coords)[:-1]],
                    "height_m": 10.0})
    return out


def rsu_position(layout: Layout) -> list[float]:
    """A roundabout's central island; else the widest corner, halfway between sidewalk and building line."""
    if layout.ring is not None:
        return [0.0, 0.0]
    arms = sorted(layout.arms, key=lambda a: a.angle_deg % 360.0)
    a, b = max(zip(arms, arms[1:] + arms[:1]), key=lambda ab: _wedge_deg(*ab))
    p = _offset_corner(a.unit, a.half_width_m(a.lanes_in) + SETBACK_M / 2, b.unit, b.half_width_m(b.lanes_in) + SETBACK_M / 2)
    return [round(float(p[0]), 2), round(float(p[1]), 2)]


# -- routes -----------------------------------------------------------------------------------

def _ring_order(layout: Layout) -> list[Arm]:
    """Arms in clockwise order (the circulation of left-hand traffic)."""
    return sorted(layout.arms, key=lambda a: -(a.angle_deg % 360.0))


def _ring_edge(a: Arm, b: Arm) -> str:
    return f"r_{a.id}{b.id}"


def _maneuver(a: Arm, b: Arm) -> str:
    """From arm ``a`` into arm ``b``: turning counter-clockwise is a left turn."""
    turn = (b.angle_deg - (a.angle_deg + 180.0) + 180.0) % 360.0 - 180.0
    if abs(turn) < STRAIGHT_DEG:
        return "straight"
    return "left" if turn > 0 else "right"


def routes(layout: Layout) -> list[dict]:
    """Every origin-destination pair of arms (no U-turns); main-road through traffic weighs 3, the rest 1.
    Cyclists ride the straight and left (short) turns."""
    ring = _ring_order(layout)
    out = []
    for a in layout.arms:
        for b in layout.arms:
            if a is b:
                continue
            edges = [f"{a.id}_in"]
            if layout.ring is not None:  # clockwise from a's ring node to b's
                i = ring.index(a)
                while ring[i % len(ring)] is not b:
                    edges.append(_ring_edge(ring[i % len(ring)], ring[(i + 1) % len(ring)]))
                    i += 1
            edges.append(f"{b.id}_out")
            maneuver = _maneuver(a, b)
            main = a.road is MAIN and b.road is MAIN
            out.append({"id": f"{a.id}_{b.id}", "edges": edges, "maneuver": maneuver,
                        "weight": 3.0 if main else 1.0, "bike": maneuver != "right"})
    return out


def walks(layout: Layout) -> list[dict]:
    """From each arm's in-edge sidewalk over the next arm clockwise to the one after it: each walk
    crosses one crosswalk (an in-edge's sidewalk is on its arm's clockwise side, an out-edge's on
    the counter-clockwise side)."""
    ring = _ring_order(layout)
    n = len(ring)
    return [{"from_edge": f"{ring[i].id}_in", "to_edge": f"{ring[(i + 2) % n].id}_out", "weight": 1.0}
            for i in range(n)]


# -- files ------------------------------------------------------------------------------------

def _node_id(arm: Arm) -> str:
    return arm.id.upper()


def _junction_of(layout: Layout, arm: Arm) -> str:
    return f"R{_node_id(arm)}" if layout.ring is not None else "C"


def _edge(eid: str, a: str, b: str, road: Road, lanes: int = 1, shape: str = "") -> str:
    shape_attr = f' shape="{shape}"' if shape else ""
    return (f'    <edge id="{eid}" from="{a}" to="{b}" name="{road.name}" priority="{road.priority}" '
            f'numLanes="{lanes}" speed="{road.speed_kmh:g}" width="{road.lane_width_m:.2f}" '
            f'sidewalkWidth="{road.sidewalk_m:.2f}"{shape_attr}/>')


def _xml(root: str, lines: list[str], comment: str) -> str:
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<!-- {comment} -->\n<{root}>\n' + "\n".join(lines)
            + f"\n</{root}>\n")


def plain_xml(layout: Layout) -> dict[str, str]:
    """The nod, edg and con files of ``layout`` by suffix."""
    nodes, edges, cons = [], [], []
    if layout.ring is None:
        nodes.append(f'    <node id="C" x="0.00" y="0.00" type="{layout.node_type}"/>')
    for arm in layout.arms:
        x, y = arm.length_m * arm.unit
        nodes.append(f'    <node id="{_node_id(arm)}" x="{x:.2f}" y="{y:.2f}" type="dead_end"/>')
        j = _junction_of(layout, arm)
        if layout.ring is not None:
            rx, ry = layout.ring_radius_m * arm.unit
            nodes.append(f'    <node id="{j}" x="{rx:.2f}" y="{ry:.2f}" type="{layout.node_type}"/>')
        edges.append(_edge(f"{arm.id}_in", _node_id(arm), j, arm.road, arm.lanes_in))
        edges.append(_edge(f"{arm.id}_out", j, _node_id(arm), arm.road))
        cons.append(f'    <crossing node="{j}" edges="{arm.id}_in {arm.id}_out" priority="1"/>')
    if layout.ring is not None:
        ring = _ring_order(layout)
        ring_edges = []
        for a, b in zip(ring, ring[1:] + ring[:1]):
            start, sweep = a.angle_deg, -((a.angle_deg - b.angle_deg) % 360.0)  # clockwise
            steps = max(2, int(abs(sweep) // 10))
            shape = " ".join(f"{layout.ring_radius_m * math.cos(math.radians(start + sweep * k / steps)):.2f},"
                             f"{layout.ring_radius_m * math.sin(math.radians(start + sweep * k / steps)):.2f}"
                             for k in range(1, steps))
            ring_edges.append(_ring_edge(a, b))
            edges.append(_edge(_ring_edge(a, b), _junction_of(layout, a), _junction_of(layout, b), layout.ring,
                               shape=shape))
        edges.append(f'    <roundabout nodes="{" ".join(_junction_of(layout, a) for a in ring)}" '
                     f'edges="{" ".join(ring_edges)}"/>')
    for from_edge, lane, to_edge in layout.lane_use:
        cons.append(f'    <connection from="{from_edge}" to="{to_edge}" fromLane="{lane}" toLane="1"/>')
    return {
        "nod.xml": _xml("nodes", nodes, f"{layout.name}: {layout.description}"),
        "edg.xml": _xml("edges", edges, "Speeds in km/h. Left-hand traffic: lane 0 of every edge is its sidewalk."),
        "con.xml": _xml("connections", cons, "Zebra crosswalks on every arm with pedestrian priority; lane use."),
    }


NETCCFG = """<?xml version="1.0" encoding="UTF-8"?>
<netconvertConfiguration>
    <input>
        <node-files value="{name}.nod.xml"/>
        <edge-files value="{name}.edg.xml"/>
        <connection-files value="{name}.con.xml"/>
    </input>
    <output>
        <output-file value="{name}.net.xml"/>
    </output>
    <processing>
        <speed-in-kmh value="true"/>
        <offset.disable-normalization value="true"/>
        <lefthand value="true"/>
    </processing>
    <junctions>
        <no-turnarounds value="true"/>
    </junctions>
    <pedestrian>
        <walkingareas value="true"/>
    </pedestrian>
</netconvertConfiguration>
"""


def site_yaml(layout: Layout) -> dict:
    """The site.yaml contents of ``layout`` (the paper's demand: 6 CAVs and 14 HDVs at all times)."""
    limits = {arm.road.name: arm.road.speed_kmh for arm in layout.arms}
    if layout.ring is not None:
        limits[layout.ring.name] = layout.ring.speed_kmh
    arm_text = ", ".join(f"{a.id} {a.road.name} {a.length_m:g} m at {a.angle_deg:g}°" for a in layout.arms)
    return {
        "name": layout.name,
        "layout": layout.description,
        "net": f"{layout.name}.net.xml",
        "rsu": {"position": rsu_position(layout), "service_radius_m": 25.0, "observe_ring_m": 40.0,
                "lidar_range_m": 200.0},
        "speed_limits_kmh": limits,
        "buildings": buildings(layout),
        "routes": routes(layout),
        "walks": walks(layout),
        "demand": {"cavs": 6, "hdvs": 14, "pedestrians_per_hour": 200.0, "cyclists_per_hour": 60.0,
                   "careless_pedestrian_share": 0.1},
        "cav": {"sigma": 0.0, "tau_s": 1.0, "reaction_time_s": 0.0, "speed_factor": 1.0, "speed_dev": 0.0},
        "hdv": {"sigma": 0.5, "tau_s": 1.0, "reaction_time_s": 0.75, "impatience": 0.3, "speed_factor": 1.05,
                "speed_dev": 0.1, "jm_timegap_minor_s": 1.0},
        "notes": f"Generated by tests/layouts/generate_layouts.py. Arms: {arm_text}. {layout.notes} "
                 f"Buildings {SETBACK_M:g} m behind the sidewalks; crosswalks on every arm.",
    }


def write_layout(name: str, root: Path) -> Site:
    """Write layout ``name`` into ``root/<name>/``, build its net with netconvert and load the site
    (which validates it: routes on the net, buildings off the lanes and crosswalks)."""
    layout = LAYOUTS[name]
    folder = Path(root) / name
    folder.mkdir(parents=True, exist_ok=True)
    for suffix, text in plain_xml(layout).items():
        (folder / f"{name}.{suffix}").write_text(text)
    (folder / f"{name}.netccfg").write_text(NETCCFG.format(name=name))
    build_net(folder)
    (folder / "site.yaml").write_text(f"# {name}: {layout.description}\n"
                                      + yaml.safe_dump(site_yaml(layout), sort_keys=False, allow_unicode=True,
                                                     default_flow_style=None, width=120))
    return load_site(folder)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="folder to write the layouts into")
    parser.add_argument("layouts", nargs="*", help=f"layouts (default: all of {', '.join(LAYOUTS)})")
    args = parser.parse_args(argv)
    for name in args.layouts or LAYOUTS:
        site = write_layout(name, args.out)
        print(f"wrote {site.folder}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
