"""The hot path's fast code gives the same values as the plain code it replaced (issue 13, section 3):
each speed-up kept a reference beside it here, and the two must agree bit for bit, on random
scenes and on real SUMO runs, so that the same seed keeps giving the same passages."""

import dataclasses

import numpy as np
import pytest

from v2i2v.metrics import geometry
from v2i2v.metrics.passage import _unique_rows
from v2i2v.metrics.paths import polyline_path, straight_path
from v2i2v.metrics.projection import PathSet, project
from v2i2v.perception import cav_report, detect, onboard_lidar
from v2i2v.perception.blindness import hidden_foes
from v2i2v.perception.fusion import fuse_with_times
from v2i2v.sim.cosim import CoSimulation, RunConfig
from v2i2v.sim.demand import CAV_TYPE, HDV_TYPE
from v2i2v.sim.simulation import _vclass_kind
from v2i2v.twin.local import _onboard_subsets
from v2i2v.world import Kind, RoadUsers, footprints, front_to_centre, sumo_angle_to_heading, unit_vectors

FIELDS = [f.name for f in dataclasses.fields(RoadUsers)]


def assert_same_users(a: RoadUsers, b: RoadUsers) -> None:
    """Every field equal, arrays bit for bit with the same dtype and shape."""
    assert set(vars(a)) == set(vars(b)) == set(FIELDS)
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert isinstance(y, np.ndarray) and x.dtype == y.dtype and x.shape == y.shape, name
            assert np.array_equal(x, y, equal_nan=True), name
        else:
            assert x == y, name


def random_users(rng: np.random.Generator, n: int, time_s: float = 0.0, prefix: str = "v") -> RoadUsers:
    ids = tuple(f"{prefix}{i}" for i in rng.permutation(n).tolist())
    return RoadUsers(time_s=time_s, ids=ids, kind=rng.integers(0, 4, n), is_cav=rng.random(n) < 0.3,
                     xy=rng.normal(size=(n, 2)) * 50, heading=rng.uniform(-4, 4, n), speed=rng.uniform(0, 15, n),
                     accel=rng.normal(size=n), length=rng.uniform(0.3, 12, n), width=rng.uniform(0.3, 2.6, n),
                     lane=tuple(f"e{i}_0" for i in range(n)), lane_pos=rng.uniform(0, 100, n),
                     signals=rng.integers(0, 4, n))


# -- world: footprints, the SUMO conversion, subsets ---------------------------------------------------

def _footprints_stacked(xy, heading, length, width):  # the formulation before the speed-up
    c, s = np.cos(heading), np.sin(heading)
    fwd = np.stack([c, s], axis=-1) * (np.asarray(length)[:, None] / 2)
    left = np.stack([-s, c], axis=-1) * (np.asarray(width)[:, None] / 2)
    xy = np.asarray(xy, dtype=float)
    return np.stack([xy - fwd - left, xy + fwd - left, xy + fwd + left, xy - fwd + left], axis=1)


@pytest.mark.parametrize("n", [0, 1, 7, 300])
def test_footprints_and_front_to_centre_equal_the_stacked_formulas(n):
    rng = np.random.default_rng(n)
    xy, h = rng.normal(size=(n, 2)) * 1e3, rng.uniform(-7, 7, n)
    length, width = rng.uniform(0, 15, n), rng.uniform(0, 3, n)
    assert np.array_equal(footprints(xy, h, length, width), _footprints_stacked(xy, h, length, width))
    direction = np.stack([np.cos(h), np.sin(h)], axis=-1)
    assert np.array_equal(front_to_centre(xy, h, length), xy - direction * (length[..., None] / 2.0))
    assert np.array_equal(unit_vectors(h), direction)


def test_subset_and_row_ranges_equal_a_plain_gather():
    rng = np.random.default_rng(0)
    users = random_users(rng, 30)
    rows = np.sort(rng.choice(30, size=12, replace=False))
    ref = RoadUsers(time_s=users.time_s, ids=tuple(users.ids[i] for i in rows),
                    **{k: getattr(users, k)[rows] for k in FIELDS if k not in ("time_s", "ids", "lane")},
                    lane=tuple(users.lane[i] for i in rows))
    assert_same_users(users.subset(rows), ref)
    mask = np.zeros(30, dtype=bool)
    mask[rows] = True
    assert_same_users(users.subset(mask), ref)
    assert_same_users(users.rows_between(4, 17), users.subset(np.arange(4, 17)))
    bare = dataclasses.replace(users, lane=(), lane_pos=np.zeros(0), signals=np.zeros(0, dtype=int))
    assert_same_users(bare.subset(rows), dataclasses.replace(ref, lane=(), lane_pos=bare.lane_pos,
                                                             signals=bare.signals))
    assert_same_users(bare.rows_between(0, 0), bare.subset(np.zeros(0, dtype=int)))


# -- perception and the twin -----------------------------------------------------------------------

def _fuse_reference(rsu, reports):  # the fusion rule, row by row
    sources = [rsu, *reports]
    best = {}
    for s, src in enumerate(sources):
        for i, vid in enumerate(src.ids):
            if vid not in best or float(src.time_s) > best[vid][0] + 1e-6:
                best[vid] = (float(src.time_s), s, i)
    order = sorted(best)
    rows = [best[v] for v in order]
    pick = lambda name: np.array([getattr(sources[s], name)[i] for _, s, i in rows])  # noqa: E731
    return order, rows, pick


def test_fusion_picks_the_freshest_row_of_each_id_as_the_rule_says():
    rng = np.random.default_rng(1)
    for trial in range(30):
        n = int(rng.integers(0, 12))
        pool = random_users(rng, n + 6)
        parts = [pool.subset(np.sort(rng.choice(n + 6, size=int(rng.integers(0, n + 6)), replace=False)))
                 for _ in range(int(rng.integers(1, 5)))]
        parts = [dataclasses.replace(p, time_s=float(rng.choice([0.0, 0.05, 0.1]))) for p in parts]
        fused, times = fuse_with_times(parts[0], parts[1:])
        order, rows, pick = _fuse_reference(parts[0], parts[1:])
        assert fused.ids == tuple(order)
        assert np.array_equal(times, np.array([t for t, _, _ in rows], dtype=float).reshape(-1))
        if order:
            for name in ("xy", "speed", "heading", "length", "kind", "lane_pos", "signals"):
                assert np.array_equal(getattr(fused, name), pick(name)), name
            assert fused.lane == tuple(getattr(parts[s], "lane")[i] for _, s, i in rows)


def test_hidden_foes_lists_each_viewers_unseen_ids_sorted():
    rng = np.random.default_rng(2)
    for n in (0, 1, 3, 25):
        ids = tuple(rng.permutation([f"veh{i}" if i % 3 else f"ped.{i}" for i in range(n)]).tolist()) if n else ()
        users = dataclasses.replace(random_users(rng, n), ids=ids)
        viewers = rng.choice(n, size=min(n, 5), replace=False) if n else np.zeros(0, dtype=int)
        vis = rng.random((len(viewers), n)) < 0.5
        got = hidden_foes(viewers, users, vis)
        want = {ids[r]: sorted(ids[j] for j in range(n) if not vis[i, j] and j != r) for i, r in enumerate(viewers)}
        assert got == want and list(got) == list(want)


def test_batched_onboard_detections_equal_detect_and_cav_report():
    rng = np.random.default_rng(3)
    cfg = onboard_lidar(latency_s=0.0)
    assert not cfg.has_noise
    users = random_users(rng, 20)
    cav_rows = [2, 5, 11]
    seen = rng.random((3, 20)) < 0.4
    seen[np.arange(3), cav_rows] = False  # a CAV's LiDAR does not report its carrier
    seen[1] = False  # one that sees nothing
    batch = _onboard_subsets(users, seen, cav_rows)
    for k, row in enumerate(cav_rows):
        assert_same_users(batch[2 * k], detect(users, seen[k], cfg))
        assert_same_users(batch[2 * k + 1], cav_report(users, users.ids[row], seen[k], cfg, row=row))


# -- metrics -----------------------------------------------------------------------------------------

def test_batched_pair_geometry_equals_one_pair_at_a_time():
    """Each pair's TTC, gap and overlap do not depend on the others evaluated with it (the batch is
    only a faster loop), bit for bit, touching and identical boxes included."""
    rng = np.random.default_rng(4)
    k = 60
    fa = footprints(rng.normal(size=(k, 2)) * 8, rng.uniform(-4, 4, k), rng.uniform(0.3, 12, k), rng.uniform(0.3, 3, k))
    fb = footprints(rng.normal(size=(k, 2)) * 8, rng.uniform(-4, 4, k), rng.uniform(0.3, 12, k), rng.uniform(0.3, 3, k))
    box = lambda x, y: footprints(np.array([[x, y]]), np.zeros(1), np.full(1, 4.0), np.full(1, 2.0))[0]  # noqa: E731
    fa[0], fb[0] = box(0, 0), box(0, 0)  # identical
    fa[1], fb[1] = box(0, 0), box(4, 0)  # touching along an edge
    fa[2], fb[2] = box(0, 0), box(4, 2)  # touching at a corner
    va, vb = rng.normal(size=(k, 2)) * 8, rng.normal(size=(k, 2)) * 8
    va[3] = vb[3]
    va[4] = vb[4] = 0.0
    ttc, gap = geometry.pair_ttc_and_gap(fa, va, fb, vb, 10.0)
    overlap, gap2 = geometry.pair_overlap(fa, fb), geometry.pair_gap(fa, fb)
    assert overlap[:3].all() and (gap2[:3] == 0).all()
    for i in range(k):
        t1, g1 = geometry.pair_ttc_and_gap(fa[i:i + 1], va[i:i + 1], fb[i:i + 1], vb[i:i + 1], 10.0)
        assert np.array_equal(t1, ttc[i:i + 1]) and np.array_equal(g1, gap[i:i + 1])
        assert geometry.pair_overlap(fa[i:i + 1], fb[i:i + 1])[0] == overlap[i]
        assert np.array_equal(geometry.pair_gap(fa[i:i + 1], fb[i:i + 1]), gap2[i:i + 1])
    assert np.array_equal(gap, gap2)


def test_unique_rows_equals_np_unique():
    rng = np.random.default_rng(5)
    for n in (1, 5, 40):
        a, b = rng.integers(0, n, 4), rng.integers(0, n, int(rng.integers(0, 30)))
        got, want = _unique_rows(a, b, n), np.unique(np.concatenate([a, b]))
        assert got.dtype == want.dtype and np.array_equal(got, want)


def test_a_reused_path_set_projects_exactly_as_a_fresh_one():
    rng = np.random.default_rng(6)
    arc = np.stack([np.cos(np.linspace(0, 1.5, 12)), np.sin(np.linspace(0, 1.5, 12))], axis=1) * 20
    paths = [polyline_path(arc + rng.normal(size=2) * 5) for _ in range(4)] + [straight_path(np.zeros(2), 0.3)]
    n = len(paths)
    args = (rng.uniform(0, 20, n), rng.uniform(0, 12, n), rng.uniform(1, 8, n), rng.uniform(0.5, 2.5, n),
            rng.normal(size=(n, 2)) * 10, rng.uniform(-3, 3, n), 10.0)
    cached = PathSet.build(paths)
    assert cached.of(list(paths)) is cached  # the same objects: kept
    other = list(paths)
    other[2] = polyline_path(arc)
    assert cached.of(other) is not cached  # one path changed: rebuilt
    a, b = project(paths, *args), project(paths, *args, path_set=cached)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, f.name


# -- the SUMO snapshot ---------------------------------------------------------------------------

def _road_users_by_getters(sim) -> RoadUsers:
    """Simulation.road_users as it was: every getter of every road user, every step, through libsumo's
    public API."""
    v, p = sim.api.vehicle, sim.api.person
    vids, pids = v.getIDList(), p.getIDList()
    nveh = len(vids)
    xy = np.array([v.getPosition(i) for i in vids] + [p.getPosition(i) for i in pids], dtype=float)
    xy = xy.reshape(nveh + len(pids), 2)

    def col(getter_v, getter_p=None):
        return np.array([getter_v(i) for i in vids] + ([getter_p(i) for i in pids] if getter_p else [0.0] * len(pids)),
                        dtype=float)

    angle, speed, accel = col(v.getAngle, p.getAngle), col(v.getSpeed, p.getSpeed), col(v.getAcceleration)
    length, width = col(v.getLength, p.getLength), col(v.getWidth, p.getWidth)
    heading = sumo_angle_to_heading(angle)
    if nveh:
        xy[:nveh] = front_to_centre(xy[:nveh], heading[:nveh], length[:nveh])
    return RoadUsers(
        time_s=float(sim.api.simulation.getTime()), ids=tuple(vids) + tuple(pids),
        kind=np.array([_vclass_kind(v.getVehicleClass(i)) for i in vids] + [Kind.PEDESTRIAN] * len(pids), dtype=int),
        is_cav=np.array([v.getTypeID(i).partition("@")[0] == CAV_TYPE for i in vids] + [False] * len(pids), dtype=bool),
        xy=xy, heading=heading, speed=speed, accel=accel, length=length, width=width,
        lane=tuple([v.getLaneID(i) for i in vids] + [p.getLaneID(i) for i in pids]),
        lane_pos=col(v.getLanePosition, p.getLanePosition),
        signals=np.array([v.getSignals(i) for i in vids] + [0] * len(pids), dtype=int),
    )


def test_road_users_equals_every_getter_on_a_real_run_and_a_reused_id():
    """The snapshot reads lifelong attributes once per road user: on a real run (vehicles, bicycles,
    pedestrians) it equals reading everything every step, and a vehicle id that leaves and comes
    back as another type is read afresh."""
    cosim = CoSimulation(RunConfig(site="campus", controller="rule", passages=10**6, seed=0))
    cosim.start()
    sim = cosim.sim
    try:
        kinds, persons = set(), 0
        for _ in range(500):
            cosim.step()
            assert_same_users(sim.road_users(), _road_users_by_getters(sim))
            kinds |= set(cosim.users.kind.tolist())
            persons = max(persons, int((cosim.users.kind == Kind.PEDESTRIAN).sum()))
        assert Kind.CAR in kinds and persons > 0, "the run should hold cars and pedestrians"
        cav = next(cosim.users.ids[i] for i in np.flatnonzero(cosim.users.is_cav))
        sim.add_route("probe_route", sim.route_edges(cav)[sim.route_index(cav):])
        for type_id, cav_expected in ((CAV_TYPE, True), (HDV_TYPE, False)):
            sim.add_vehicle("probe", "probe_route", type_id, depart_speed="0")
            for _ in range(200):
                sim.step()
                if "probe" in sim.vehicle_ids():
                    break
            users = sim.road_users()
            assert_same_users(users, _road_users_by_getters(sim))
            assert bool(users.is_cav[users.ids.index("probe")]) is cav_expected
            sim.remove_vehicle("probe")
            sim.step()
    finally:
        cosim.close()


# -- the onboard planner, the twin's bookkeeping, the metrics' paths (second round) -----------------

def _project_stacked(line, xy):  # autoware._project before the speed-up: on (n, m, 2) stacks
    rel = xy[:, None, :] - line.a[None]
    t = np.clip((rel * line.d[None]).sum(-1) / line.length ** 2, 0.0, 1.0)
    off = rel - t[..., None] * line.d[None]
    dist = np.hypot(off[..., 0], off[..., 1])
    seg = dist.argmin(axis=1)
    c = np.arange(len(xy))
    s = line.s0[seg] + t[c, seg] * line.length[seg]
    lat = np.sign(line.d[seg, 0] * off[c, seg, 1] - line.d[seg, 1] * off[c, seg, 0]) * dist[c, seg]
    return s, lat, seg


def test_planner_projection_on_its_path_line_equals_the_stacked_formulation_bit_for_bit():
    """Signed zeros included (a point on a segment's start, a line along an axis)."""
    from v2i2v.controllers.autoware import _PathLine, _project

    rng = np.random.default_rng(7)
    for trial in range(400):
        m = int(rng.integers(2, 14))
        pts = np.cumsum(rng.normal(size=(m, 2)) * 20, axis=0)
        if trial % 4 == 0:
            pts[:, 1] = 0.0
        d = np.diff(pts, axis=0)
        length = np.hypot(d[:, 0], d[:, 1])
        a, s0 = pts[:-1], np.concatenate([[0.0], np.cumsum(length)])[:-1]
        line = _PathLine(a, d, length, s0, np.arctan2(d[:, 1], d[:, 0]), a[:, 0].copy(), a[:, 1].copy(),
                         d[:, 0].copy(), d[:, 1].copy(), length ** 2)
        n = int(rng.integers(1, 150))
        xy = pts[0] + rng.normal(size=(n, 2)) * 40
        if trial % 3 == 0:
            xy[: n // 2] = pts[rng.integers(0, m, n // 2)]
        if trial % 5 == 0:
            xy[:, 1] = 0.0
        for got, want in zip(_project(line, xy), _project_stacked(line, xy)):
            assert got.dtype == want.dtype and got.shape == want.shape
            assert np.array_equal(got.view(np.int64), want.view(np.int64))


def _fuse_rows_reference(sources):  # fuse_with_times' selection before the speed-up, row by row
    best, offset = {}, 0
    for src in sources:
        t = float(src.time_s)
        for i, vid in enumerate(src.ids, offset):
            held = best.get(vid)
            if held is None or t > held[0] + 1e-6:
                best[vid] = (t, i)
        offset += len(src)
    return [best[v] for v in sorted(best)]


def test_fusion_row_choice_equals_the_row_by_row_loop_with_repeated_ids():
    from v2i2v.perception import fusion
    from v2i2v.perception.detections import TIME_TOLERANCE_S

    assert TIME_TOLERANCE_S == 1e-6
    rng = np.random.default_rng(9)
    seen = []
    original = fusion._concat
    fusion._concat = lambda parts, time_s, rows=None, ids=None: seen.append((rows, ids)) or original(parts, time_s, rows, ids)
    try:
        for trial in range(300):
            pool = random_users(rng, 8)
            parts = [dataclasses.replace(pool.subset(np.sort(rng.choice(8, size=int(rng.integers(0, 12))))),
                                         time_s=float(rng.choice([0.0, 0.05, 0.05 + 1e-6, 0.05 + 3e-6, 0.1])))
                     for _ in range(int(rng.integers(1, 6)))]
            fused, times = fuse_with_times(parts[0], parts[1:])
            want = _fuse_rows_reference(parts)
            rows, _ = seen[-1]
            assert rows.tolist() == [i for _, i in want]
            assert times.tolist() == [t for t, _ in want]
    finally:
        fusion._concat = original


def test_first_seen_bookkeeping_equals_setdefault_in_order():
    from v2i2v.twin.local import _first_seen

    rng = np.random.default_rng(10)
    ref, got, known = {}, {}, {}
    ref_rsu, got_rsu = {}, {}
    for step in range(200):
        now = step * 0.1
        ids = [f"u{i}" for i in rng.choice(40, size=int(rng.integers(0, 20)), replace=False)]
        for cav in ("c1", "c2"):
            for u in ids:
                ref.setdefault((cav, u), now)
            _first_seen(known.setdefault(cav, set()), ids, got, now, lambda u, cav=cav: (cav, u))
        for u in ids:
            ref_rsu.setdefault(u, now)
        _first_seen(got_rsu, ids, got_rsu, now, lambda u: u)
    assert list(got.items()) == list(ref.items()) and list(got_rsu.items()) == list(ref_rsu.items())


def test_shared_route_paths_equal_a_path_built_for_each_road_user_on_a_real_run():
    """RoutePaths builds a path once per (lane, route ahead) and shares it; each one equals the path
    built afresh for that road user."""
    from v2i2v.metrics.paths import RoutePaths

    cosim = CoSimulation(RunConfig(site="tokushima", controller="rule", passages=10**6, seed=0))
    cosim.start()
    try:
        sim, net = cosim.sim, cosim.site.net
        shared = RoutePaths(net, sim)
        compared = 0
        for step in range(300):
            cosim.step()
            users = cosim.users
            persons = (users.kind == Kind.PEDESTRIAN).tolist()
            paths = shared.paths_of(list(users.ids), persons, list(users.lane), users.heading.tolist())
            if step % 10:
                continue
            for uid, person, lane, h, path in zip(users.ids, persons, users.lane, users.heading.tolist(), paths):
                fresh = RoutePaths(net, sim).path(uid, person, lane, h) if lane else None
                assert (path is None) == (fresh is None), uid
                if path is not None:
                    for f in dataclasses.fields(path):
                        x, y = getattr(path, f.name), getattr(fresh, f.name)
                        assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, (uid, f.name)
                    compared += 1
        assert compared > 100 and len(shared._built) < compared, "paths should be compared, and shared"
    finally:
        cosim.close()


def test_pet_tracker_reusing_a_standing_footprints_answers_equals_asking_shapely_again():
    """On a real run (cars standing at the lights, walkers, arrivals and departures)."""
    from v2i2v.metrics.pet import PetTracker
    from v2i2v.sites.conflicts import conflict_areas

    cosim = CoSimulation(RunConfig(site="tokushima", controller="rule", passages=10**6, seed=0))
    cosim.start()
    try:
        areas = [a.polygon for a in conflict_areas(cosim.site) if a.kind != "merging"]
        reusing, asking = PetTracker(areas, 10.0, 0.05), PetTracker(areas, 10.0, 0.05)
        pets, standing = 0, 0
        for _ in range(600):
            cosim.step()
            users = cosim.users
            fp = footprints(users.xy, users.heading, users.length, users.width)
            index = users.index()
            if reusing._last_fp is not None:  # footprints that stood still since the last step
                rows = [(index[u], k) for k, u in enumerate(reusing._last_ids) if u in index]
                standing += sum(bool((fp[r] == reusing._last_fp[k]).all()) for r, k in rows)
            asking._last_fp = None  # nothing to reuse: every footprint near an area asked of shapely
            got, want = reusing.update(users, fp, index, users.time_s), asking.update(users, fp, index, users.time_s)
            assert got == want
            assert np.array_equal(reusing._last_inside, asking._last_inside)
            pets += len(got)
        assert pets > 0 and standing > 100, "the run should give PETs, and standing road users"
    finally:
        cosim.close()


def test_pet_tracker_reuse_survives_an_empty_network_and_a_changed_footprint():
    import shapely

    from v2i2v.metrics.pet import PetTracker

    area = [shapely.box(0.0, 0.0, 10.0, 10.0)]
    reusing, asking = PetTracker(area, 10.0, 0.05), PetTracker(area, 10.0, 0.05)
    rng = np.random.default_rng(11)
    last = None
    for step in range(60):
        t = step * 0.05
        if step % 10 == 3:
            users = RoadUsers.empty(t)
        elif step % 10 in (4, 5, 6) and last is not None:  # standing still
            users = dataclasses.replace(last, time_s=t)
        else:
            moved = random_users(rng, 3, t)
            users = dataclasses.replace(moved, xy=moved.xy * 0.2 + 5.0)  # on and around the area
        last = users if len(users) else last
        fp = footprints(users.xy, users.heading, users.length, users.width)
        asking._last_fp = None
        assert reusing.update(users, fp, users.index(), t) == asking.update(users, fp, users.index(), t)
        assert np.array_equal(reusing._last_inside, asking._last_inside)


# -- the metrics' sampled TTC, the footprints, the junction unlock (third round) ----------------------

def _first_overlap_reference(proj, ia, ib, ds_of):  # projection._first_overlap before the speed-up
    from v2i2v.metrics.geometry import pair_overlap

    mask = np.zeros(len(proj.s_front0), dtype=bool)
    mask[ia] = True
    mask[ib] = True
    users = mask.nonzero()[0]
    a, b = users.searchsorted(ia), users.searchsorted(ib)
    centre, heading = proj.place_at(users, ds_of(users))
    n_t = heading.shape[1]
    radius = np.hypot(proj.length[users], proj.width[users]) / 2.0
    d = centre[a] - centre[b]
    reach = (radius[a] + radius[b])[:, None]
    near = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] <= reach * reach
    pk, tk = near.nonzero()
    first = np.full(len(ia), n_t)
    if len(pk):
        ua, ub = users[a[pk]], users[b[pk]]
        fa = footprints(centre[a[pk], tk], heading[a[pk], tk], proj.length[ua], proj.width[ua])
        fb = footprints(centre[b[pk], tk], heading[b[pk], tk], proj.length[ub], proj.width[ub])
        hit = pair_overlap(fa, fb)
        np.minimum.at(first, pk[hit], tk[hit])
    return first, n_t


def _sampled_ttc_reference(proj, ia, ib, horizon_s, sample_s, iterations, refine_below):
    """projection._sampled_ttc before the speed-up: each side's footprints in a call of its own."""
    from v2i2v.metrics.geometry import pair_overlap

    times = np.arange(0.0, horizon_s + 1e-9, sample_s)
    first, n_t = _first_overlap_reference(proj, ia, ib, lambda users: proj.speed[users, None] * times)
    out = np.full(len(ia), np.inf)
    found = first < n_t
    out[found & (first == 0)] = 0.0
    q = (found & (first > 0)).nonzero()[0]
    if len(q) and refine_below is not None:
        out[q] = times[first[q]]
        q = q[times[first[q] - 1] < refine_below[q]]
    if len(q):
        n = 2 ** iterations
        lo = times[first[q] - 1]
        sub = lo[:, None] + (np.arange(1, n + 1) / n)[None, :] * sample_s
        rows_a, rows_b = ia[q].repeat(n), ib[q].repeat(n)
        hit = pair_overlap(proj.footprints(rows_a, sub.ravel()), proj.footprints(rows_b, sub.ravel())).reshape(-1, n)
        k = np.where(hit.any(axis=1), hit.argmax(axis=1), n - 1)
        out[q] = sub[np.arange(len(q)), k]
    return np.where(out <= horizon_s, out, np.inf)


def _assert_sampled_ttc_as_reference(proj, ia, ib, refine_below) -> int:
    """The fast sampled TTC, its first overlaps and braking_contact equal the references bit for bit;
    returns the number of finite TTCs."""
    from v2i2v.metrics import projection as P

    got = P._sampled_ttc(proj, ia, ib, 10.0, 0.1, 8, refine_below)
    want = _sampled_ttc_reference(proj, ia, ib, 10.0, 0.1, 8, refine_below)
    assert got.dtype == want.dtype and np.array_equal(got.view(np.int64), want.view(np.int64))
    times = np.arange(0.0, 10.0 + 1e-9, 0.1)
    ds_of = lambda users: proj.speed[users, None] * times  # noqa: E731
    for x, y in zip(P._first_overlap(proj, ia, ib, ds_of), _first_overlap_reference(proj, ia, ib, ds_of)):
        assert np.array_equal(x, y)

    def braking(users):  # braking_contact's distances
        v, a = proj.speed[users, None], np.minimum(proj.accel[users, None], 0.0)
        t = np.minimum(times[None, :], np.where(a < 0, v / np.where(a < 0, -a, 1.0), np.inf))
        return v * t + 0.5 * a * t * t

    first, n_t = _first_overlap_reference(proj, ia, ib, braking)
    assert np.array_equal(P.braking_contact(proj, ia, ib, 10.0, 0.1), first < n_t)
    return int(np.isfinite(got).sum())


def test_stacked_pair_overlap_equals_pair_overlap():
    rng = np.random.default_rng(12)
    for k in (0, 1, 5, 80):
        box = lambda: (rng.normal(size=(k, 2)) * 4, rng.uniform(-4, 4, k), rng.uniform(0.3, 12, k),  # noqa: E731
                       rng.uniform(0.3, 3, k))
        fa, fb = footprints(*box()), footprints(*box())
        got, want = geometry.stacked_pair_overlap(np.concatenate([fa, fb])), geometry.pair_overlap(fa, fb)
        assert got.dtype == want.dtype and np.array_equal(got, want)


def test_sampled_ttc_with_both_sides_in_one_call_equals_the_two_call_formulation_on_random_scenes():
    rng = np.random.default_rng(13)
    finite = 0
    for trial in range(60):
        n = int(rng.integers(2, 12))
        paths = []
        for _ in range(n):
            arc = np.stack([np.cos(np.linspace(0, rng.uniform(0.2, 2.0), 10)),
                            np.sin(np.linspace(0, rng.uniform(0.2, 2.0), 10))], axis=1) * rng.uniform(10, 40)
            paths.append(polyline_path(arc + rng.normal(size=2) * 8) if rng.random() < 0.8
                         else straight_path(rng.normal(size=2) * 8, float(rng.uniform(-3, 3))))
        proj = project(paths, rng.uniform(0, 20, n), rng.uniform(0, 12, n), rng.uniform(1, 8, n),
                       rng.uniform(0.5, 2.5, n), rng.normal(size=(n, 2)) * 10, rng.uniform(-3, 3, n), 10.0,
                       accel=rng.normal(size=n))
        ia, ib = np.triu_indices(n, 1)
        below = rng.choice([0.5, 1.5, np.inf], size=len(ia))
        finite += _assert_sampled_ttc_as_reference(proj, ia, ib, below if trial % 2 else None)
    assert finite > 20, "the scenes should hold meeting pairs"


def test_sampled_ttc_equals_the_two_call_formulation_on_a_real_run():
    cosim = CoSimulation(RunConfig(site="tokushima", controller="rule", passages=10**6, seed=0))
    cosim.start()
    try:
        finite = 0
        for step in range(400):
            cosim.step()
            users = cosim.users
            if step % 4 or len(users) < 2:
                continue
            proj, _ = cosim.tracker._projection(users, np.arange(len(users)))
            ia, ib = np.triu_indices(len(users), 1)
            d = users.xy[ia] - users.xy[ib]
            near = np.hypot(d[:, 0], d[:, 1]) <= 50.0
            ia, ib = ia[near], ib[near]
            finite += _assert_sampled_ttc_as_reference(proj, ia, ib, np.full(len(ia), 1.5))
        assert finite > 50, "the run should hold meeting pairs"
    finally:
        cosim.close()


@pytest.mark.parametrize("n", [1, 9])
def test_footprints_with_scalar_sizes_equal_the_stacked_formula(n):
    rng = np.random.default_rng(14)
    xy, h = rng.normal(size=(n, 2)) * 100, rng.uniform(-7, 7, n)
    assert np.array_equal(footprints(xy, h, 4.5, 1.8), _footprints_stacked(xy, h, np.full(n, 4.5), np.full(n, 1.8)))
    assert np.array_equal(front_to_centre(xy[0], float(h[0]), 4.5),
                          xy[0] - np.array([np.cos(h[0]), np.sin(h[0])]) * 2.25)


def test_junction_unlock_driven_mask_equals_np_isin():
    from v2i2v.sim.unlock import _SUMO_DRIVEN, _sumo_driven

    kind = np.random.default_rng(15).integers(-1, 6, 500)
    assert np.array_equal(_sumo_driven(kind), np.isin(kind, _SUMO_DRIVEN))


def _projections_tiled(x, y, k):  # geometry._projections before the speed-up: the axes tiled to (4, 2k)
    bx, by = geometry._box_axes(x, y)
    ax, ay = np.concatenate([bx[:, :k], bx[:, k:]]), np.concatenate([by[:, :k], by[:, k:]])
    ax2, ay2 = np.concatenate([ax, ax], axis=1), np.concatenate([ay, ay], axis=1)
    on = x[None] * ax2[:, None] + y[None] * ay2[:, None]
    return ax, ay, np.minimum.reduce(on, axis=1), np.maximum.reduce(on, axis=1)


@pytest.mark.parametrize("k", [0, 1, 3, 64])
def test_pair_projections_on_broadcast_axes_equal_the_tiled_formulation(k):
    rng = np.random.default_rng(16 + k)
    fa = footprints(rng.normal(size=(k, 2)) * 5, rng.uniform(-4, 4, k), rng.uniform(0, 12, k), rng.uniform(0, 3, k))
    fb = footprints(rng.normal(size=(k, 2)) * 5, rng.uniform(-4, 4, k), rng.uniform(0, 12, k), rng.uniform(0, 3, k))
    if k:
        fb[0] = fa[0]  # identical boxes
    x, y = geometry._components(fa, fb)
    for got, want in zip(geometry._projections(x, y, k), _projections_tiled(x, y, k)):
        assert got.shape == want.shape and np.array_equal(got.view(np.int64), want.view(np.int64))
