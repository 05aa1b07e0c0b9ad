"""The warm-start pool: made once and reused, keyed by what shapes it, reproducible (a reset
from the cache is the episode a freshly made pool gives), and what a loaded state keeps."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest

import v2i2v
from v2i2v.env.warmstart import PoolSpec, WarmStartPool, warm_up
from v2i2v.sim.demand import Demand, write_vtypes
from v2i2v.sim.simulation import Simulation, SimulationConfig
from v2i2v.sites.site import load_site

SPEC = PoolSpec(step_length_s=0.05, hdvs=14, vrus=True, warmup_s=20.0, states=3, interval_s=5.0)


@pytest.fixture(scope="module")
def site():
    return load_site("tokushima")


def test_pool_is_made_once_and_reused(site, tmp_path):
    pool = WarmStartPool(site, SPEC, tmp_path)
    assert not pool.ready
    first = pool.state_file(2)
    assert pool.ready and first.is_file() and first.parent == pool.folder
    made = first.stat().st_mtime_ns
    again = WarmStartPool(site, SPEC, tmp_path)
    assert again.folder == pool.folder and again.state_file(2).stat().st_mtime_ns == made
    meta = again.meta()
    assert meta["key"] == pool.key and [s["time_s"] for s in meta["states"]] == [20.0, 25.0, 30.0]
    assert all(s["vehicles"] > 0 for s in meta["states"])
    with pytest.raises(IndexError):
        pool.state_file(3)


def test_pool_key_follows_demand_and_schedule(site, tmp_path):
    keys = {WarmStartPool(site, spec, tmp_path).key for spec in (
        SPEC, PoolSpec(0.05, 7, True, 20.0, 3, 5.0), PoolSpec(0.05, 14, False, 20.0, 3, 5.0),
        PoolSpec(0.05, 14, True, 30.0, 3, 5.0), PoolSpec(0.05, 14, True, 20.0, 3, 5.0, sumo_options=("--x",)))}
    assert len(keys) == 5
    assert WarmStartPool(load_site("campus"), SPEC, tmp_path).folder.name.startswith("campus-")


def run_episode(cache_dir: str, seed: int):
    env = v2i2v.make_parallel_env("tokushima", n_cavs=3, max_episode_s=6.0, cache_dir=cache_dir,
                                  warmup_s=20.0, warm_states=3)
    try:
        obs, _ = env.reset(seed=seed)
        trace = [(obs, {}, {}, {}, {})]
        while env.agents:
            trace.append(env.step({a: np.array([np.sin(env.clock_s), 0.0]) for a in env.agents}))
        return trace, env.warm_state
    finally:
        env.close()


def test_cached_reset_is_the_episode_of_a_pool_made_from_scratch(tmp_path):
    """A reset from the cache, and one from a pool made anew in another folder (the warm-up
    simulated again from an empty network), give the same episode for the same seed."""
    fresh, k1 = run_episode(str(tmp_path / "a"), 4)  # makes the pool
    cached, k2 = run_episode(str(tmp_path / "a"), 4)  # loads it
    remade, k3 = run_episode(str(tmp_path / "b"), 4)  # makes it again, from scratch
    assert k1 == k2 == k3 is not None and len(fresh) > 3
    for other in (cached, remade):
        assert len(other) == len(fresh)
        for (o1, r1, te1, tr1, _), (o2, r2, te2, tr2, _) in zip(fresh, other):
            assert o1.keys() == o2.keys() and r1 == r2 and te1 == te2 and tr1 == tr2
            for a in o1:
                np.testing.assert_array_equal(o1[a]["tokens"], o2[a]["tokens"])


def snapshot(sim):
    api = sim.api
    veh = {v: (api.vehicle.getTypeID(v), api.vehicle.getRouteID(v), api.vehicle.getLaneID(v),
               np.array(api.vehicle.getPosition(v)), api.vehicle.getSpeed(v)) for v in api.vehicle.getIDList()}
    per = {p: np.array(api.person.getPosition(p)) for p in api.person.getIDList()}
    return veh, per


def test_loaded_state_keeps_the_traffic(site, tmp_path):
    """What the module doc claims: the same vehicles (type, route, lane, speed) at the same
    positions (1e-6 m), the same persons (within 0.05 m), and the demand's bookkeeping rebuilt."""
    pool = WarmStartPool(site, SPEC, tmp_path)
    state = pool.state_file(1)
    with tempfile.TemporaryDirectory() as tmp:
        vtypes = write_vtypes(site, Path(tmp) / "vt.xml", 0.05)
        saver = Simulation(SimulationConfig(seed=SPEC.seed))  # the pool's run again, live
        saver.start(site.net_file, [vtypes])
        demand = Demand(site, saver, np.random.default_rng([SPEC.seed, 14]), cavs=0, hdvs=SPEC.hdvs,
                        refill_cavs=False)
        demand.install()
        warm_up(saver, demand, SPEC.times_s()[1])
        live, live_persons = snapshot(saver)
        alive, routes = dict(demand.alive), {v: r.id for v, r in demand.route_of.items()}
        saver.close()

        loaded = Simulation(SimulationConfig(seed=99))
        loaded.start(site.net_file, [vtypes])
        again = Demand(site, loaded, np.random.default_rng(0), cavs=0, refill_cavs=False)
        again.install(fill=False)
        loaded.api.simulation.loadState(str(state))
        again.adopt()
        veh, persons = snapshot(loaded)
        assert loaded.time_s == pytest.approx(SPEC.times_s()[1])
        assert veh.keys() == live.keys() and persons.keys() == live_persons.keys() and live_persons
        for v, (t, r, lane, xy, speed) in live.items():
            assert veh[v][:3] == (t, r, lane) and veh[v][4] == pytest.approx(speed, abs=1e-6)
            assert np.linalg.norm(veh[v][3] - xy) < 1e-6
        for p, xy in live_persons.items():
            assert np.linalg.norm(persons[p] - xy) < 0.05
        assert again.alive == alive and {v: r.id for v, r in again.route_of.items()} == routes
        new = again.add_cav(site.route("w_e"), 1, 10.0, 10.0)
        assert new not in alive and new not in persons
        loaded.close()
