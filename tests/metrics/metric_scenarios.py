"""Scripted SUMO scenarios with known answers: nets built with the pinned netconvert, constant speeds."""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from shapely.geometry import LineString, Polygon

from v2i2v.sim.simulation import Simulation, SimulationConfig, sumo_binary

LANE_WIDTH_M = 2.0  # lane width = vehicle width, so lane-overlap conflict areas match SSM's (see test_ssm)
VEH_LENGTH_M = 5.0
VEH_WIDTH_M = 2.0

VTYPES = "".join(
    f'<vType id="{t}" length="{VEH_LENGTH_M}" width="{VEH_WIDTH_M}" minGap="2.5" sigma="0" maxSpeed="30" '
    'accel="3" decel="6" emergencyDecel="9"/>'
    for t in ("cav", "hdv")
)

SSM_OPTIONS = [
    "--device.ssm.probability 1",
    "--device.ssm.measures 'TTC DRAC PET'",
    "--device.ssm.thresholds '3.0 1.0 2.0'",
    "--device.ssm.range 50",
    "--device.ssm.trajectories true",
    "--precision 6",
]


def netconvert(folder: Path, nodes: str, edges: str) -> Path:
    """Build ``folder/net.net.xml`` from plain node and edge XML with the pinned netconvert."""
    (folder / "n.nod.xml").write_text(f"<nodes>{nodes}</nodes>")
    (folder / "n.edg.xml").write_text(f"<edges>{edges}</edges>")
    net = folder / "net.net.xml"
    subprocess.run(
        [str(sumo_binary("netconvert")), "--node-files", str(folder / "n.nod.xml"),
         "--edge-files", str(folder / "n.edg.xml"), "--lefthand", "true", "--no-turnarounds", "true",
         "--offset.disable-normalization", "true", "-o", str(net)],
        check=True, capture_output=True,
    )
    return net


def straight_net(folder: Path) -> Path:
    """A 400 m one-lane road A -> B along +x, from x=0."""
    return netconvert(
        folder,
        '<node id="A" x="0" y="0"/><node id="B" x="400" y="0"/>',
        f'<edge id="AB" from="A" to="B" numLanes="1" speed="30" width="{LANE_WIDTH_M}"/>',
    )


def crossroads_net(folder: Path) -> Path:
    """A 4-arm priority junction C at the origin with 100 m arms; edges WC, CE (west-east) and SC, CN."""
    nodes = ('<node id="C" x="0" y="0" type="priority"/><node id="W" x="-100" y="0"/>'
             '<node id="E" x="100" y="0"/><node id="S" x="0" y="-100"/><node id="N" x="0" y="100"/>')
    edges = "".join(
        f'<edge id="{a}{b}" from="{a}" to="{b}" numLanes="1" speed="30" width="{LANE_WIDTH_M}"/>'
        for a, b in (("W", "C"), ("C", "E"), ("S", "C"), ("C", "N"))
    )
    return netconvert(folder, nodes, edges)


def read_net(net_file: Path):
    """The sumolib network, internal lanes included."""
    import sumolib

    return sumolib.net.readNet(str(net_file), withInternal=True)


def lane_polygon(net, lane_id: str) -> Polygon:
    """Area of a lane: its shape buffered by half its width, flat ends."""
    lane = net.getLane(lane_id)
    return LineString(lane.getShape()).buffer(lane.getWidth() / 2.0, cap_style="flat")


def conflict_area(net, lane_a: str, lane_b: str) -> Polygon:
    """Overlap of two lanes' areas."""
    return lane_polygon(net, lane_a).intersection(lane_polygon(net, lane_b))


def straight_lanes(net) -> tuple[str, str]:
    """Internal lanes of the straight west-east and south-north connections at C."""
    def via(a, b):
        return net.getEdge(a).getOutgoing()[net.getEdge(b)][0].getViaLaneID()

    return via("WC", "CE"), via("SC", "CN")


def write_routes(folder: Path, vehicles: str) -> Path:
    path = folder / "routes.rou.xml"
    path.write_text(f"<routes>{VTYPES}{vehicles}</routes>")
    return path


@dataclass
class Run:
    """What a scripted run recorded."""

    snapshots: list = field(default_factory=list)  # RoadUsers after every step
    collisions: list = field(default_factory=list)  # list[Collision] of every step
    ssm_file: Path | None = None


def run(net: Path, routes: Path, steps: int, speeds: dict[str, float], ssm_file: Path | None = None,
        speed_changes: dict[float, dict[str, float]] | None = None, step_length_s: float = 0.05,
        on_step=None) -> Run:
    """Run ``steps`` steps; each vehicle in ``speeds`` drives at that constant speed, speed mode 0.

    ``speed_changes`` maps a time [s] to new speeds set once the snapshot time reaches it;
    ``on_step(sim, users, collisions)`` is called after every step.
    """
    extra = list(SSM_OPTIONS) + [f"--device.ssm.file {ssm_file}"] if ssm_file else []
    sim = Simulation(SimulationConfig(step_length_s=step_length_s, extra_options=extra))
    out = Run(ssm_file=ssm_file)
    pending = dict(sorted((speed_changes or {}).items()))
    configured: set[str] = set()
    try:
        sim.start(net, additional=[routes], cav_types=("cav",))
        for _ in range(steps):
            sim.step()
            v = sim.api.vehicle
            for vid in v.getIDList():
                if vid in speeds and vid not in configured:
                    v.setSpeedMode(vid, 0)
                    v.setSpeed(vid, speeds[vid])
                    configured.add(vid)
            users = sim.road_users()
            for t in [t for t in pending if users.time_s >= t - 1e-9]:
                for vid, s in pending.pop(t).items():
                    v.setSpeed(vid, s)
            collisions = sim.collisions()
            out.snapshots.append(users)
            out.collisions.append(collisions)
            if on_step is not None:
                on_step(sim, users, collisions)
    finally:
        sim.close()
    return out


def parse_ssm(path: Path) -> list[dict]:
    """Conflicts of an SSM output file: ego, foe, minTTC, maxDRAC, PET (None where absent)."""
    out = []
    for c in ET.parse(path).getroot().iter("conflict"):
        rec = {"ego": c.get("ego"), "foe": c.get("foe"), "begin": float(c.get("begin"))}
        for tag, key in (("minTTC", "ttc"), ("maxDRAC", "drac"), ("PET", "pet")):
            el = c.find(tag)
            val = el.get("value") if el is not None else None
            rec[key] = float(val) if val not in (None, "NA") else None
            when = el.get("time") if el is not None else None
            rec[key + "_time"] = float(when) if when not in (None, "NA") else None
        out.append(rec)
    return out
