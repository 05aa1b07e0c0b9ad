"""site.yaml errors: each broken copy of a site gives a ConfigError naming the file and the key."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from v2i2v.config import ConfigError
from v2i2v.sites.build import NetBuildError, build_net, main as build_main
from v2i2v.sites.site import NETWORKS_DIR, load_site


@pytest.fixture
def site_copy(tmp_path) -> Path:
    """A writable copy of the tokushima folder."""
    folder = tmp_path / "mysite"
    shutil.copytree(NETWORKS_DIR / "tokushima", folder)
    return folder


def edit_yaml(folder: Path, change) -> Path:
    path = folder / "site.yaml"
    data = yaml.safe_load(path.read_text())
    change(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_copy_of_a_bundled_site_loads(site_copy):
    site = load_site(site_copy)
    assert site.folder == site_copy.resolve()
    assert site.net_file.is_file()


def test_unknown_top_level_key(site_copy):
    path = edit_yaml(site_copy, lambda d: d.update(colour="red"))
    with pytest.raises(ConfigError, match="colour: unknown key") as err:
        load_site(site_copy)
    assert str(path) in str(err.value)


def test_unknown_nested_key(site_copy):
    path = edit_yaml(site_copy, lambda d: d["rsu"].update(radius_m=30))
    with pytest.raises(ConfigError, match=r"rsu\.radius_m: unknown key") as err:
        load_site(site_copy)
    assert str(path) in str(err.value)


def test_missing_required_key(site_copy):
    path = edit_yaml(site_copy, lambda d: d.pop("rsu"))
    with pytest.raises(ConfigError, match="rsu: required key is missing") as err:
        load_site(site_copy)
    assert str(path) in str(err.value)


def test_missing_site_yaml(site_copy):
    (site_copy / "site.yaml").unlink()
    with pytest.raises(ConfigError, match="site.yaml") as err:
        load_site(site_copy)
    assert str(site_copy) in str(err.value)


def test_missing_net_file(site_copy):
    (site_copy / "tokushima.net.xml").unlink()
    with pytest.raises(ConfigError, match=r"net: file .*tokushima\.net\.xml not found") as err:
        load_site(site_copy)
    assert str(site_copy / "site.yaml") in str(err.value)


def test_route_over_an_edge_the_net_lacks(site_copy):
    edit_yaml(site_copy, lambda d: d["routes"][1].update(edges=["w_in", "n_out"]))
    expected = r"routes\[1\] \(w_s\)\.edges: edge 'n_out' is not in tokushima\.net\.xml"
    with pytest.raises(ConfigError, match=expected):
        load_site(site_copy)


def test_route_that_does_not_connect(site_copy):
    # a U-turn: the net has no turnarounds
    edit_yaml(site_copy, lambda d: d["routes"][0].update(edges=["w_in", "w_out"]))
    with pytest.raises(ConfigError, match=r"routes\[0\] \(w_e\)\.edges: 'w_in' does not connect to 'w_out'"):
        load_site(site_copy)


def test_unknown_maneuver(site_copy):
    edit_yaml(site_copy, lambda d: d["routes"][0].update(maneuver="u-turn"))
    with pytest.raises(ConfigError, match=r"routes\[0\]\.maneuver: 'u-turn' is not one of"):
        load_site(site_copy)


def test_walk_over_an_edge_the_net_lacks(site_copy):
    edit_yaml(site_copy, lambda d: d["walks"][0].update(to_edge="nowhere"))
    with pytest.raises(ConfigError, match=r"walks\[0\]: edge 'nowhere' is not in tokushima\.net\.xml"):
        load_site(site_copy)


def test_self_intersecting_building(site_copy):
    bow_tie = [[-30.0, -10.0], [-10.0, -30.0], [-10.0, -10.0], [-30.0, -30.0]]
    path = edit_yaml(site_copy, lambda d: d["buildings"][0].update(polygon=bow_tie))
    expected = r"buildings\[0\] \(southwest corner house\)\.polygon: not a valid polygon"
    with pytest.raises(ConfigError, match=expected) as err:
        load_site(site_copy)
    assert str(path) in str(err.value)


def test_building_with_too_few_corners(site_copy):
    edit_yaml(site_copy, lambda d: d["buildings"][1].update(polygon=[[10.0, -10.0], [20.0, -10.0]]))
    expected = r"buildings\[1\] \(southeast corner shop\)\.polygon: a polygon needs at least 3"
    with pytest.raises(ConfigError, match=expected):
        load_site(site_copy)


def test_building_corner_that_is_not_a_point(site_copy):
    edit_yaml(site_copy, lambda d: d["buildings"][0].update(polygon=[[0.0, 0.0, 1.0], [1.0, 0.0], [1.0, 1.0]]))
    with pytest.raises(ConfigError, match=r"buildings\[0\]\.polygon\[0\]: expected 2 items, got 3"):
        load_site(site_copy)


def test_scenario_over_an_unknown_route(tmp_path):
    folder = tmp_path / "campus_copy"
    shutil.copytree(NETWORKS_DIR / "campus", folder)
    edit_yaml(folder, lambda d: d["scenarios"]["crossing"]["vehicles"][0].update(route="n_x"))
    with pytest.raises(ConfigError, match=r"scenarios\.crossing\.vehicles\[0\]\.route: unknown route 'n_x'"):
        load_site(folder)


def test_unknown_site_name():
    with pytest.raises(ConfigError, match="unknown site 'atlantis'") as err:
        load_site("atlantis")
    for bundled in ("campus", "fukuoka", "hyogo", "tokushima"):
        assert bundled in str(err.value)


def test_build_error_names_the_site_and_quotes_netconvert(site_copy):
    edges = site_copy / "tokushima.edg.xml"
    edges.write_text(edges.read_text().replace('from="S" to="T"', 'from="S" to="Q"'))
    with pytest.raises(NetBuildError, match="netconvert failed for site 'mysite'") as err:
        build_net(site_copy, site_copy / "out.net.xml")
    assert "Q" in str(err.value) and "Error" in str(err.value)


def test_build_entry_point_rebuilds_a_site_folder(site_copy):
    net = site_copy / "tokushima.net.xml"
    net.unlink()
    assert build_main([str(site_copy)]) == 0
    assert net.is_file()
    assert build_main(["atlantis"]) == 1


def test_truncated_net_file(site_copy):
    net = site_copy / "tokushima.net.xml"
    net.write_text(net.read_text()[: len(net.read_text()) // 2])
    with pytest.raises(ConfigError, match="not a readable SUMO net") as err:
        load_site(site_copy)
    assert str(net) in str(err.value)


@pytest.mark.parametrize("text, message", [
    ('<?xml version="1.0"?>\n<routes><vType id="x"/></routes>\n', r"not a SUMO net \(root element <routes>"),
    ("this is not xml", "not an XML file"),
])
def test_net_file_that_is_not_a_sumo_net(site_copy, text, message):
    (site_copy / "tokushima.net.xml").write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_site(site_copy)


def test_route_with_no_edges(site_copy):
    edit_yaml(site_copy, lambda d: d["routes"][0].update(edges=[]))
    with pytest.raises(ConfigError, match=r"routes\[0\] \(\w+\)\.edges: a route needs at least one edge"):
        load_site(site_copy)


@pytest.mark.parametrize("change, key", [
    (lambda d: d.setdefault("demand", {}).update(cavs=-1), r"demand\.cavs: must be >= 0"),
    (lambda d: d.setdefault("demand", {}).update(pedestrians_per_hour=-5.0), r"demand\.pedestrians_per_hour: must be >= 0"),
    (lambda d: d.setdefault("demand", {}).update(careless_pedestrian_share=1.5), r"demand\.careless_pedestrian_share"),
    (lambda d: d["routes"][1].update(weight=-0.5), r"routes\[1\] \(\w+\)\.weight: must be >= 0"),
    (lambda d: d["walks"][0].update(weight=-1.0), r"walks\[0\]\.weight: must be >= 0"),
    (lambda d: d["rsu"].update(service_radius_m=float("nan")), r"rsu\.service_radius_m: must be a finite number"),
])
def test_negative_demand_or_weights(site_copy, change, key):
    path = edit_yaml(site_copy, change)
    with pytest.raises(ConfigError, match=key) as err:
        load_site(site_copy)
    assert str(path) in str(err.value)


def test_building_on_a_lane_names_the_building_and_the_lane(site_copy):
    site = load_site(site_copy)
    lane = next(lane for e in site.net.getEdges() if e.getFunction() == "" for lane in e.getLanes()
                if lane.allows("passenger"))
    (x0, y0), (x1, y1) = lane.getShape()[0][:2], lane.getShape()[1][:2]
    mx, my = (x0 + x1) / 2, (y0 + y1) / 2
    square = [[mx - 1, my - 1], [mx + 1, my - 1], [mx + 1, my + 1], [mx - 1, my + 1]]
    edit_yaml(site_copy, lambda d: d["buildings"].append({"name": "kiosk on the road", "polygon": square}))
    with pytest.raises(ConfigError, match=rf"buildings\[\d+\] \(kiosk on the road\)\.polygon: covers lane {lane.getID()} "):
        load_site(site_copy)


def test_building_on_a_crosswalk(tmp_path):
    folder = tmp_path / "campus"
    shutil.copytree(NETWORKS_DIR / "campus", folder)
    site = load_site(folder)
    crossing = next(e for e in site.net.getEdges(withInternal=True) if e.getFunction() == "crossing")
    shape = crossing.getLanes()[0].getShape()
    mx, my = [(a + b) / 2 for a, b in zip(shape[0][:2], shape[-1][:2])]
    square = [[mx - 0.5, my - 0.5], [mx + 0.5, my - 0.5], [mx + 0.5, my + 0.5], [mx - 0.5, my + 0.5]]
    edit_yaml(folder, lambda d: d["buildings"].append({"name": "booth", "polygon": square}))
    with pytest.raises(ConfigError, match=rf"\(booth\)\.polygon: covers crosswalk {crossing.getLanes()[0].getID()} "):
        load_site(folder)


def test_bundled_sites_are_found_through_the_package():
    """The bundled sites come from networks/ of the checkout, or from the package's own copy
    once installed (tests/test_packaging.py runs that case)."""
    from v2i2v.sites.site import bundled_sites

    assert {"hyogo", "fukuoka", "tokushima", "campus"} <= set(bundled_sites())
    assert (NETWORKS_DIR / "tokushima" / "site.yaml").is_file()
