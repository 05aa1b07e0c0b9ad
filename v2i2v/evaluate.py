"""Batch evaluation: many (site, controller, seed) runs in parallel processes.

libsumo runs one simulation per process and is not thread-safe, so each run
is a process of its own (spawn). Every run writes the usual files into
``out/<site>[-<scenario>]/<controller>/seed<k>/``, and the batch writes
``runs.csv`` (one row per run) and ``table.csv`` (mean and std over seeds per
site and controller).
"""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
import pandas as pd

from v2i2v.sim.cosim import EVENT_COLUMNS, PASSAGE_COLUMNS, CoSimulation, RunConfig


@dataclass(frozen=True)
class Job:
    """One run of a batch."""

    config: RunConfig
    out: Path

    @property
    def label(self) -> str:
        c = self.config
        return f"{c.site}{'-' + c.scenario if c.scenario else ''}/{c.controller}/seed{c.seed}"


def jobs_for(base: RunConfig, sites: Iterable[str], controllers: Iterable[str], seeds: Iterable[int],
             out: Path) -> list[Job]:
    """The cross product of sites, controllers and seeds over ``base``."""
    jobs = []
    for site in sites:
        for controller in controllers:
            for seed in seeds:
                cfg = replace(base, site=site, controller=controller, seed=seed)
                cfg.validate()
                folder = Path(out) / f"{site}{'-' + base.scenario if base.scenario else ''}" / controller / f"seed{seed}"
                jobs.append(Job(cfg, folder))
    return jobs


def run_job(job: Job, overwrite: bool = False) -> dict[str, Any]:
    """Run one job in this process and write its files; returns its summary."""
    from v2i2v.io.results import RunWriter

    cosim = CoSimulation(job.config)
    writer = RunWriter(job.out, overwrite=overwrite, passage_columns=PASSAGE_COLUMNS, event_columns=EVENT_COLUMNS)
    writer.write_config(cosim.resolved())
    try:
        result = cosim.run(writer)
    finally:
        writer.close()
    writer.write_summary(result.summary)
    passages = pd.DataFrame(result.passages)
    extra = {}
    for col in ("ped_stop_distance_m", "stop_time_s", "zone_time_s", "first_seen_onboard_s", "first_seen_rsu_s"):
        if col in passages:
            extra[f"{col}_mean"] = float(passages[col].mean()) if len(passages) else float("nan")
    return {"label": job.label, "site": job.config.site, "scenario": job.config.scenario,
            "controller": job.config.controller, "seed": job.config.seed, "out": str(job.out),
            **{k: v for k, v in result.summary.items() if not isinstance(v, dict)}, **extra}


def run_batch(jobs: list[Job], workers: int = 2, overwrite: bool = False,
              on_done: Callable[[dict[str, Any]], None] | None = None) -> pd.DataFrame:
    """Run ``jobs`` in ``workers`` spawned processes; one summary row per job, in job order."""
    rows: dict[int, dict[str, Any]] = {}
    if workers <= 1:
        for i, job in enumerate(jobs):
            rows[i] = run_job(job, overwrite)
            if on_done:
                on_done(rows[i])
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
            futures = {pool.submit(run_job, job, overwrite): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                rows[futures[fut]] = fut.result()
                if on_done:
                    on_done(rows[futures[fut]])
    return pd.DataFrame([rows[i] for i in range(len(jobs))])


def aggregate(runs: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard deviation over seeds per (site, scenario, controller)."""
    metrics = [c for c in ("passages", "conflict_rate", "collisions", "travel_time_mean_s", "drac_mean", "drac_var",
                           "stop_time_mean_s", "zone_time_mean_s", "ped_stop_distance_m_mean", "fallbacks",
                           "wall_time_s") if c in runs]
    keys = ["site", "scenario", "controller"]
    frame = runs.copy()
    frame["scenario"] = frame["scenario"].fillna("-")
    grouped = frame.groupby(keys, sort=False)[metrics]
    mean = grouped.mean().add_suffix("_mean" if len(frame) > len(grouped) else "")
    if len(frame) > len(grouped):
        std = grouped.std(ddof=1).add_suffix("_std")
        return pd.concat([mean, std], axis=1).reset_index()
    return mean.reset_index()


def parse_seeds(text: str) -> list[int]:
    """'0-19' or '0,3,5' or '7' -> seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            seeds += list(range(int(a), int(b) + 1))
        elif part:
            seeds.append(int(part))
    if not seeds:
        raise ValueError(f"no seeds in {text!r}")
    return seeds


def nanmean_std(values: Iterable[float]) -> tuple[float, float]:
    v = np.asarray(list(values), dtype=float)
    v = v[np.isfinite(v)]
    return (float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0) if len(v) else (float("nan"), float("nan"))
