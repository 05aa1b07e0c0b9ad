"""Batch figures of ``make bench`` (:mod:`v2i2v.bench`): the speed-up of 2 workers over 1 on
a small ``evaluate`` matrix, and the wall time of N passages per site and controller."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any


def _matrix_wall(sites: list[str], controllers: list[str], seeds: list[int], passages: int, workers: int,
                 folder: Path) -> tuple[float, list[Any]]:
    """Wall time of one fresh batch run by :func:`v2i2v.evaluate.run_processes`, and its jobs."""
    from v2i2v.evaluate import Outcome, jobs_for, run_processes
    from v2i2v.sim.cosim import RunConfig

    jobs = jobs_for(RunConfig(site=sites[0], passages=passages), sites, controllers, seeds, folder)
    outcomes = {i: Outcome() for i in range(len(jobs))}
    t0 = time.perf_counter()
    stopped = run_processes(jobs, list(range(len(jobs))), workers, False, outcomes, lambda *_: None)
    wall = time.perf_counter() - t0
    if stopped or any(o.error or o.crashes for o in outcomes.values()):
        raise RuntimeError(f"the benchmark batch did not complete ({stopped or 'a job failed'})")
    return wall, jobs


def worker_speedup(sites: list[str], controllers: list[str], seeds: list[int], passages: int) -> dict[str, Any]:
    """The same matrix with 1 and with 2 workers (spawned processes): wall times and their ratio."""
    with tempfile.TemporaryDirectory(prefix="v2i2v-bench-") as tmp:
        one, jobs = _matrix_wall(sites, controllers, seeds, passages, 1, Path(tmp) / "w1")
        two, _ = _matrix_wall(sites, controllers, seeds, passages, 2, Path(tmp) / "w2")
    return {"sites": sites, "controllers": controllers, "seeds": seeds, "passages": passages, "jobs": len(jobs),
            "wall_1_worker_s": one, "wall_2_workers_s": two, "speedup": one / two if two > 0 else float("nan")}


def passage_walls(sites: list[str], controllers: list[str], passages: int, seed: int = 0) -> list[dict[str, Any]]:
    """Wall time of a ``passages``-passage run per site and controller, one at a time (the run's own
    ``wall_time_s``: SUMO's start included, the process start not)."""
    from v2i2v.sim.cosim import CoSimulation, RunConfig

    rows = []
    for site in sites:
        for controller in controllers:
            summary = CoSimulation(RunConfig(site=site, controller=controller, passages=passages, seed=seed)).run().summary
            rows.append({"site": site, "controller": controller, "passages": summary["passages"],
                         "wall_s": summary["wall_time_s"], "sim_time_s": summary["sim_time_s"],
                         "ended_by": summary.get("ended_by")})
    return rows
