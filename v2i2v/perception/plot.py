"""A picture of occluded perception: what the RSU sees next to what one CAV sees."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from v2i2v.world import Kind, RoadUsers, footprints

_KIND_COLOUR = {
    "CAV": "tab:blue",
    "HDV": "tab:orange",
    Kind.BUS: "tab:purple",
    Kind.PEDESTRIAN: "tab:red",
    Kind.BICYCLE: "tab:green",
}
_ROAD, _WALK, _JUNCTION, _BUILDING = "#b0b0b0", "#dcdcdc", "#c4c4c4", "#8c6d4f"


def _colour(kind: int, is_cav: bool) -> str:
    if kind == Kind.CAR:
        return _KIND_COLOUR["CAV" if is_cav else "HDV"]
    return _KIND_COLOUR[Kind(kind)]


def _draw_net(ax, net) -> None:
    from matplotlib.patches import Polygon as PolygonPatch
    from shapely.geometry import LineString

    for node in net.getNodes():
        shape = node.getShape()
        if len(shape) >= 3:
            ax.add_patch(PolygonPatch(np.asarray(shape)[:, :2], closed=True, fc=_JUNCTION, ec="none", zorder=1))
    for edge in net.getEdges(withInternal=True):
        for lane in edge.getLanes():
            shape = np.asarray(lane.getShape())[:, :2]
            if len(shape) < 2:
                continue
            if edge.getFunction() == "walkingarea":  # its shape is the area's outline
                if len(shape) >= 3:
                    ax.add_patch(PolygonPatch(shape, closed=True, fc=_WALK, ec="none", zorder=1.5))
                continue
            crossing = edge.getFunction() == "crossing"
            walk = crossing or (lane.allows("pedestrian") and not lane.allows("passenger"))
            style = dict(fc=_WALK, ec="white", hatch="||", lw=0, zorder=2.5) if crossing else (
                dict(fc=_WALK if walk else _ROAD, ec="none", zorder=1.5 if walk else 2)
            )
            area = LineString(shape).buffer(lane.getWidth() / 2, cap_style="flat")
            for part in getattr(area, "geoms", [area]):
                if not part.is_empty:
                    ax.add_patch(PolygonPatch(np.asarray(part.exterior.coords), closed=True, **style))


def _draw_view(ax, site, users: RoadUsers, visible: np.ndarray, sensor_xy: np.ndarray, ego_row: int | None) -> None:
    from matplotlib.patches import Circle
    from matplotlib.patches import Polygon as PolygonPatch

    _draw_net(ax, site.net)
    for b in site.config.buildings:
        ax.add_patch(PolygonPatch(np.asarray(b.polygon), closed=True, fc=_BUILDING, ec="black", lw=0.6, zorder=3))
    rsu = np.asarray(site.config.rsu.position, dtype=float)
    ax.add_patch(Circle(rsu, site.config.rsu.service_radius_m, fill=False, ec="tab:cyan", ls="--", lw=1.2, zorder=4))
    ax.plot(*rsu, marker="^", ms=11, mfc="tab:cyan", mec="black", ls="none", zorder=8)

    corners = footprints(users.xy, users.heading, users.length, users.width)
    for i in range(len(users)):
        colour = _colour(int(users.kind[i]), bool(users.is_cav[i]))
        if i == ego_row:
            ax.add_patch(PolygonPatch(corners[i], closed=True, fc=colour, ec="black", lw=2.0, zorder=6))
        elif visible[i]:
            ax.plot(*np.stack([sensor_xy, users.xy[i]]).T, color=colour, lw=0.5, alpha=0.35, zorder=4.5)
            ax.add_patch(PolygonPatch(corners[i], closed=True, fc=colour, ec="black", lw=0.5, zorder=6))
        else:
            ax.add_patch(PolygonPatch(corners[i], closed=True, fill=False, ec=colour, ls=":", lw=1.4, zorder=6))
    if ego_row is not None:
        ax.plot(*sensor_xy, marker="x", ms=7, mec="black", ls="none", zorder=7)


def plot_perception(
    site, users: RoadUsers, rsu_visible: np.ndarray, cav_id: str, cav_visible: np.ndarray, path: str | Path,
) -> Path:
    """Write a PNG of the RSU's view (left) and the CAV ``cav_id``'s view (right) to ``path``.

    Both panels show the site's lanes, its buildings, the RSU mast and service
    circle, and every road user's footprint coloured by class: filled with a
    sight line when the panel's sensor sees it, dotted outline when it is hidden.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    rsu_visible = np.asarray(rsu_visible, dtype=bool)
    cav_visible = np.asarray(cav_visible, dtype=bool)
    ego = users.index()[cav_id]
    rsu_xy = np.asarray(site.config.rsu.position, dtype=float)

    fig = Figure(figsize=(13, 6.8), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    n = len(users)
    seen_by_cav = int(cav_visible.sum() - cav_visible[ego])
    panels = (
        (rsu_visible, rsu_xy, None, f"RSU LiDAR: sees {int(rsu_visible.sum())} of {n}"),
        (cav_visible, users.xy[ego], ego, f"{cav_id} onboard LiDAR: sees {seen_by_cav} of {n - 1}"),
    )
    for ax, (visible, sensor_xy, ego_row, title) in zip(axes, panels):
        _draw_view(ax, site, users, visible, sensor_xy, ego_row)
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")

    pts = [users.xy.reshape(-1, 2), rsu_xy[None]]
    pts += [np.asarray(b.polygon, dtype=float) for b in site.config.buildings]
    pts = np.concatenate(pts)
    r = site.config.rsu.service_radius_m
    lo = np.minimum(pts.min(axis=0), rsu_xy - r) - 10.0
    hi = np.maximum(pts.max(axis=0), rsu_xy + r) + 10.0
    axes[0].set_xlim(lo[0], hi[0])
    axes[0].set_ylim(lo[1], hi[1])

    handles = [
        Patch(fc=_KIND_COLOUR["CAV"], ec="black", label="CAV"),
        Patch(fc=_KIND_COLOUR["HDV"], ec="black", label="HDV car"),
        Patch(fc=_KIND_COLOUR[Kind.BUS], ec="black", label="bus"),
        Patch(fc=_KIND_COLOUR[Kind.PEDESTRIAN], ec="black", label="pedestrian"),
        Patch(fc=_KIND_COLOUR[Kind.BICYCLE], ec="black", label="cyclist"),
        Patch(fc="white", ec="black", ls=":", label="hidden from the sensor"),
        Patch(fc=_BUILDING, ec="black", label="building"),
        Line2D([], [], marker="^", ms=10, mfc="tab:cyan", mec="black", ls="none", label="RSU mast"),
        Line2D([], [], color="tab:cyan", ls="--", label=f"RSU service radius ({r:g} m)"),
        Line2D([], [], marker="x", mec="black", ls="none", label=f"{cav_id} (ego) sensor"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=5, frameon=False)
    fig.suptitle(f"{site.name}: RSU view vs {cav_id} view at t = {users.time_s:.2f} s")
    fig.tight_layout(rect=(0, 0.11, 1, 0.96))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
