"""Warm starts: a pool of warmed-up traffic states per site, made once with SUMO's own state
files and loaded by :meth:`~v2i2v.env.parallel.V2IParallelEnv.reset` instead of simulating
the warm-up.

A pool is made by one SUMO run without CAVs: the site's background demand (HDVs at a
constant population, pedestrians and cyclists as Poisson arrivals) from an empty network,
``warmup_s`` of simulated time, then ``states`` snapshots ``interval_s`` apart
(``simulation.saveState``, persons included with ``--save-state.transportables``). The
run uses bare SUMO and the demand only (no twin, no metrics): there is no CAV to control.

The pool lives in ``<cache_dir>/warmstart/<site>-<key>/``, ``key`` a hash of everything
that shapes it (the site's net and ``site.yaml``, the vehicle types, the HDV population,
the pedestrian switch, the step length, the SUMO options, the warm-up schedule, the SUMO
version and :data:`POOL_VERSION`): a change to any of them makes a new pool, never a
stale one. It is written to a temporary folder and renamed into place, so processes
that make the same pool at once do not see each other's half-written files.

What a loaded state keeps and what it does not (``tests/env/test_warmstart.py``): the
same vehicles (ids, types, routes, lanes) and persons, at the same positions to within
the state file's precision (``--save-state.precision 8``: vehicles to 1e-6 m, persons to
about 0.02 m); SUMO's random streams are not restored, they restart from the episode's
seed, so the HDVs' imperfect driving (sigma, impatience) draws differently from then on
than in the run that saved the state, and trajectories drift apart over seconds.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from v2i2v.sim.demand import Demand, write_vtypes
from v2i2v.sim.simulation import Simulation, SimulationConfig, sumo_version
from v2i2v.sites.site import Site

POOL_VERSION = 1
"""Bumped when the way a pool is made changes, so that older caches are not used."""

SAVE_OPTIONS = ("--save-state.transportables true", "--save-state.precision 8")
"""SUMO options of the run that saves a pool: persons in the states, positions to 1e-8 m."""


def default_cache_dir() -> Path:
    """``~/.cache/v2i2v``: where pools live unless the env config names a folder."""
    return Path.home() / ".cache" / "v2i2v"


@dataclass(frozen=True)
class PoolSpec:
    """Everything that shapes one pool of warm states."""

    step_length_s: float  # simulation step [s]
    hdvs: int  # background HDVs kept in the network [veh]
    vrus: bool  # random pedestrians and cyclists at the site's rates
    warmup_s: float  # simulated time before the first saved state [s]
    states: int  # states in the pool [-]
    interval_s: float  # simulated time between two saved states [s]
    seed: int = 0  # seed of the run that makes the pool
    sumo_options: tuple[str, ...] = ()  # extra SUMO options of the episodes (they can change the traffic)

    def __post_init__(self) -> None:
        if self.states < 1:
            raise ValueError(f"warm_states must be at least 1, got {self.states}")
        if self.warmup_s < 0 or self.interval_s <= 0:
            raise ValueError(f"warmup_s must be >= 0 and warm_interval_s > 0, got {self.warmup_s:g} "
                             f"and {self.interval_s:g} s")

    def times_s(self) -> list[float]:
        """Simulated times of the saved states [s]."""
        return [self.warmup_s + k * self.interval_s for k in range(self.states)]


class WarmStartPool:
    """The warm states of one site and :class:`PoolSpec`, made on first use and cached on disk."""

    def __init__(self, site: Site, spec: PoolSpec, cache_dir: Path | str | None = None) -> None:
        self.site = site
        self.spec = spec
        root = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
        self.key = self._key()
        self.folder = root / "warmstart" / f"{site.name}-{self.key[:16]}"

    def _key(self) -> str:
        """Hash of the site files, the vehicle types, the spec, the SUMO version and POOL_VERSION."""
        h = hashlib.sha256()
        with tempfile.TemporaryDirectory(prefix="v2i2v-key-") as tmp:
            vtypes = write_vtypes(self.site, Path(tmp) / "vtypes.add.xml", self.spec.step_length_s).read_bytes()
        yaml_file = self.site.folder / "site.yaml"
        for part in (str(POOL_VERSION).encode(), sumo_version().encode(), Path(self.site.net_file).read_bytes(),
                     yaml_file.read_bytes() if yaml_file.is_file() else b"", vtypes,
                     json.dumps(self.spec.__dict__, sort_keys=True, default=list).encode()):
            h.update(hashlib.sha256(part).digest())
        return h.hexdigest()

    def state_file(self, k: int) -> Path:
        """The path of state ``k`` (0 <= k < states); makes the pool first if it is not cached."""
        if not 0 <= k < self.spec.states:
            raise IndexError(f"warm state {k} out of range 0..{self.spec.states - 1}")
        if not self.ready:
            self.make()
        return self.folder / f"state_{k}.xml"

    @property
    def ready(self) -> bool:
        return (self.folder / "pool.json").is_file()

    def make(self) -> None:
        """Run the warm-up once and save the pool (needs no libsumo simulation running in this process)."""
        self.folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{self.folder.name}-", dir=self.folder.parent))
        try:
            counts = make_states(self.site, self.spec, tmp)
            meta = {"site": self.site.name, "key": self.key, "sumo_version": sumo_version(),
                    "pool_version": POOL_VERSION, "spec": self.spec.__dict__, "states": counts}
            (tmp / "pool.json").write_text(json.dumps(meta, indent=2, default=list))
            try:
                os.replace(tmp, self.folder)
            except OSError:
                if not self.ready:  # not another process's complete pool in the way
                    raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def meta(self) -> dict[str, Any]:
        """The pool's ``pool.json``: its key, spec and the road users in each state."""
        if not self.ready:
            self.make()
        return json.loads((self.folder / "pool.json").read_text())


def warm_up(sim: Simulation, demand: Demand, until_s: float) -> None:
    """Step bare SUMO and the demand (no twin, no controller) until ``until_s`` [s]."""
    while sim.time_s < until_s - 1e-6:
        sim.step()
        present = set(sim.vehicle_ids()) | set(sim.pending_vehicle_ids())
        demand.update([v for v in demand.alive if v not in present])


def make_states(site: Site, spec: PoolSpec, folder: Path) -> list[dict[str, Any]]:
    """Run the pool's warm-up and save its states as ``folder/state_<k>.xml``; the road users of each."""
    vtypes = write_vtypes(site, folder / "vtypes.add.xml", spec.step_length_s)
    sim = Simulation(SimulationConfig(step_length_s=spec.step_length_s, seed=spec.seed,
                                      extra_options=[*spec.sumo_options, *SAVE_OPTIONS]))
    sim.start(site.net_file, [vtypes])
    counts = []
    try:
        demand = Demand(site, sim, np.random.default_rng([spec.seed, 14]), cavs=0, hdvs=spec.hdvs,
                        vrus=spec.vrus, refill_cavs=False)
        demand.install()
        for k, t in enumerate(spec.times_s()):
            warm_up(sim, demand, t)
            sim.save_state(folder / f"state_{k}.xml")
            counts.append({"time_s": sim.time_s, "vehicles": len(sim.vehicle_ids()), "persons": len(sim.person_ids())})
    finally:
        sim.close()
    return counts
