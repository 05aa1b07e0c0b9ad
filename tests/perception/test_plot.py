"""The perception picture is written."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np

from v2i2v.perception import Perception, plot_perception
from v2i2v.sites.site import Building, Route, RSUConfig, Site, SiteConfig, load_site
from v2i2v.world import Kind

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _tiny_crossroads(tmp_path: Path) -> Site:
    """A 4-arm crossroads built with netconvert, two buildings at its corners."""
    from v2i2v.sites.build import netconvert_binary

    netconvert = str(netconvert_binary())  # the pinned package's: missing is a failure, not a skip
    (tmp_path / "n.nod.xml").write_text(
        '<nodes><node id="c" x="0" y="0" type="priority"/><node id="n" x="0" y="60"/><node id="s" x="0" y="-60"/>'
        '<node id="e" x="60" y="0"/><node id="w" x="-60" y="0"/></nodes>'
    )
    edges = "".join(
        f'<edge id="{a}{b}" from="{a}" to="{b}" numLanes="1" speed="8.33" sidewalkWidth="2"/>'
        for a, b in [("n", "c"), ("c", "n"), ("s", "c"), ("c", "s"), ("e", "c"), ("c", "e"), ("w", "c"), ("c", "w")]
    )
    (tmp_path / "n.edg.xml").write_text(f"<edges>{edges}</edges>")
    subprocess.run(
        [netconvert, "--lefthand", "-n", "n.nod.xml", "-e", "n.edg.xml", "--crossings.guess",
         "--offset.disable-normalization", "-o", "n.net.xml"],
        cwd=tmp_path, check=True, capture_output=True,
    )
    cfg = SiteConfig(
        name="tiny", layout="test crossroads", net="n.net.xml", rsu=RSUConfig(position=(8.0, 8.0)),
        routes=[Route(id="ns", edges=["nc", "cs"], maneuver="straight")],
        buildings=[Building("ne", [(10, 10), (40, 10), (40, 40), (10, 40)]),
                   Building("sw", [(-40, -40), (-10, -40), (-10, -10), (-40, -10)])],
    )
    return Site(folder=tmp_path, config=cfg)


def _scene(make_users, centre):
    cx, cy = centre
    return make_users([
        ("cav1", Kind.CAR, cx - 2.0, cy + 30.0, -math.pi / 2, True),
        ("cav2", Kind.CAR, cx + 30.0, cy - 2.0, math.pi, True),
        ("hdv1", Kind.CAR, cx - 30.0, cy + 2.0, 0.0),
        ("bus1", Kind.BUS, cx + 2.0, cy - 25.0, math.pi / 2),
        ("ped1", Kind.PEDESTRIAN, cx + 5.0, cy - 12.0, 0.0),
        ("bike1", Kind.BICYCLE, cx - 12.0, cy - 5.0, 0.0),
    ], time_s=12.3)


def _plot(site: Site, users, path: Path) -> None:
    views = Perception.from_site(site).sense(users, cav_ids=["cav1", "cav2"])
    out = plot_perception(site, users, views.rsu, "cav2", views.of_cav("cav2"), path)
    assert out == path and path.stat().st_size > 10_000
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_plot_perception_on_a_tiny_crossroads(tmp_path, make_users):
    site = _tiny_crossroads(tmp_path)
    _plot(site, _scene(make_users, (0.0, 0.0)), tmp_path / "out" / "perception.png")


def test_plot_perception_on_campus(tmp_path, make_users):
    site = load_site("campus")
    centre = np.asarray(site.config.rsu.position, dtype=float)
    _plot(site, _scene(make_users, centre), tmp_path / "campus_perception.png")
