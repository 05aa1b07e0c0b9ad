"""Episodes: the reset options' schema, the overlapping-arrival placement, the episode clock
and the end reasons, on short real runs of tokushima."""

from __future__ import annotations

import numpy as np
import pytest

import v2i2v
from v2i2v.config import ConfigError
from v2i2v.env.episodes import ArrivalPlanner, EpisodeOptions, movement_routes, parse_options
from v2i2v.env.paths import SiteGeometry
from v2i2v.sites.site import load_site


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return str(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def site():
    return load_site("tokushima")


# -- the options' schema ------------------------------------------------------------------------

def test_options_default_and_typed():
    assert parse_options(None) == EpisodeOptions()
    opts = parse_options({"n_cavs": np.int64(3), "arrival_spread_s": 2, "movements": "left",
                          "hdv_density": 0.5, "pedestrian_rate": 100.0, "careless_share": 0.2})
    assert opts == EpisodeOptions(3, 2.0, ("left",), 0.5, 100.0, 0.2)


@pytest.mark.parametrize("options, words", [
    ({"n_cav": 3}, ["reset options", "n_cav", "unknown key", "n_cavs"]),
    ({"n_cavs": "3"}, ["n_cavs", "integer"]),
    ({"n_cavs": 0}, ["n_cavs", "at least 1"]),
    ({"arrival_spread_s": -1.0}, ["arrival_spread_s", ">= 0"]),
    ({"hdv_density": -0.1}, ["hdv_density"]),
    ({"pedestrian_rate": -5.0}, ["pedestrian_rate"]),
    ({"careless_share": 1.5}, ["careless_share", "[0, 1]"]),
    ({"movements": []}, ["movements"]),
])
def test_bad_options_are_named(options, words):
    with pytest.raises(ConfigError) as err:
        parse_options(options)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_movements_by_route_or_manoeuvre(site):
    assert [r.id for r in movement_routes(site, ["w_e", "left"])] == ["w_e", "e_s", "s_w"]
    with pytest.raises(ConfigError, match="'u_turn' is no CAV route or manoeuvre"):
        movement_routes(site, ["u_turn"])


def test_reset_rejects_a_bad_option_before_starting_sumo(cache):
    env = v2i2v.make_parallel_env("tokushima", cache_dir=cache)
    with pytest.raises(ConfigError, match="n_cavs must be in 1..6"):
        env.reset(seed=0, options={"n_cavs": 7})
    with pytest.raises(ConfigError, match="unknown key"):
        env.reset(seed=0, options={"spread": 1.0})
    assert env.cosim.sim is None


# -- the placement ------------------------------------------------------------------------------

def test_placement_plans_overlapping_arrivals_outside_the_ring(site):
    """Planned (free-flow) arrivals of 4-CAV episodes within the 3 s spread in most seeds; every
    CAV starts outside the observe ring, a follower a safe headway behind its leader."""
    geometry = SiteGeometry(site)
    planner = ArrivalPlanner(site, geometry)
    routes = movement_routes(site, None)
    cav = site.config.cav
    within, seeds = 0, range(40)
    for seed in seeds:
        rng = np.random.default_rng(seed)
        placements = planner.place(planner.movements(routes, 4, rng), 3.0, rng)
        t = np.array([p.arrival_s for p in placements])
        within += np.ptp(t) <= 3.0 + 1e-6
        for p in placements:
            path = geometry.path(p.route, p.lane)
            assert np.linalg.norm(path.point(p.start_s) - planner.centre) > planner.ring_m
        for a in placements:
            for b in placements:
                if a is not b and a.lane == b.lane and a.start_s >= b.start_s:
                    assert a.start_s - b.start_s >= cav.length_m + cav.min_gap_m + b.speed_mps * planner.headway_s - 1e-6
    # three approaches for four CAVs: a lane with three of them cannot fit 3 s (2 s headways)
    assert within >= 0.7 * len(seeds), f"{within}/{len(seeds)}"


@pytest.mark.parametrize("site_name", ["tokushima", "campus"])
def test_realised_arrivals_fall_within_the_spread(cache, site_name):
    """4-CAV episodes: the arrivals at the conflict areas projected at each CAV's takeover
    (its takeover time plus the time it needs from where it is taken over, holding its speed:
    what the placement controls; after the takeover the policy drives) fall within the 3 s
    spread in most seeds, and each within half a second of its plan."""
    env = v2i2v.make_parallel_env(site_name, n_cavs=4, end_on_collision=False, cache_dir=cache)
    seeds, within, on_plan, cavs = range(6), 0, 0, 0
    try:
        for seed in seeds:
            env.reset(seed=seed)
            while env.agents and len(env.arrival_at_takeover_s) < len(env.placements):
                env.step({a: np.zeros(2) for a in env.agents})  # hold speed
            real, plan = env.arrival_at_takeover_s, env.planned_arrival_s
            assert set(env.takeover_s) <= set(env.placements)
            within += len(real) == 4 and np.ptp(list(real.values())) <= 3.0 + 1e-6
            on_plan += sum(abs(real[v] - plan[v]) <= 0.5 for v in real)
            cavs += len(plan)
    finally:
        env.close()
    assert within >= 5, f"{within}/{len(seeds)}"  # measured: 6/6 on both sites (20/20 over 20 seeds)
    assert on_plan >= 0.9 * cavs, f"{on_plan}/{cavs}"


def test_movements_conflict_where_the_site_has_them(site):
    planner = ArrivalPlanner(site, SiteGeometry(site))
    routes = movement_routes(site, None)
    for seed in range(20):
        chosen = planner.movements(routes, 3, np.random.default_rng(seed))
        areas = [planner.approach(r).vehicle_areas for r in chosen]
        assert all(areas[i] & set().union(*areas[:i]) for i in range(1, 3))


def test_episode_cavs_start_where_planned_and_options_apply(cache):
    env = v2i2v.make_parallel_env("tokushima", n_cavs=3, cache_dir=cache)
    try:
        env.reset(seed=2, options={"hdv_density": 0.0, "pedestrian_rate": 0.0, "careless_share": 1.0,
                                   "movements": ["w_e", "e_w"]})
        demand = env.cosim.demand
        assert not [v for v, t in demand.alive.items() if t == "hdv"]
        assert demand.pedestrians_per_hour == 0.0 and demand.careless_share == 1.0
        assert {p.route.id for p in env.placements.values()} <= {"w_e", "e_w"}
        assert len(env.possible_agents) == 3 and set(env.agents) <= set(env.possible_agents)
        assert env.t_first_decision > env.t_placed
    finally:
        env.close()


# -- the clock and the end reasons --------------------------------------------------------------

def test_clock_starts_at_the_first_decision(cache):
    env = v2i2v.make_parallel_env("tokushima", n_cavs=3, max_episode_s=3.0, cache_dir=cache)
    try:
        env.reset(seed=1)
        assert env.agents and env.clock_s == 0.0
        while env.agents:
            *_, trunc, info = env.step({a: np.array([-1.0, 0.0]) for a in env.agents})  # brake: nobody through
        assert env.truncated and env.end_reason == "time_limit" and all(trunc.values())
        assert {i["end_reason"] for i in info.values()} == {"time_limit"}
        assert env.clock_s == pytest.approx(3.0)
        assert env.cosim.sim.time_s == pytest.approx(env.t_first_decision + 3.0)
    finally:
        env.close()


def test_end_reasons(cache):
    env = v2i2v.make_parallel_env("tokushima", n_cavs=1, max_episode_s=30.0, cache_dir=cache)
    try:
        env.reset(seed=0)
        while env.agents:
            *_, term, _, info = env.step({a: np.zeros(2) for a in env.agents})  # one CAV holds its speed
        assert env.end_reason == "all_through" and all(term.values())
        assert {i["end_reason"] for i in info.values()} == {"all_through"}
        reasons = set()
        for seed in range(4):
            env.reset(seed=seed, options={"n_cavs": 4, "movements": ["w_e", "e_s", "s_w", "s_e", "e_w"]})
            while env.agents:
                *_, info = env.step({a: np.array([1.0, 0.0]) for a in env.agents})  # full throttle
            reasons.add(env.end_reason)
            if env.end_reason == "collision":
                assert env.collided and {i["end_reason"] for i in info.values()} == {"collision"}
        assert "collision" in reasons
    finally:
        env.close()
