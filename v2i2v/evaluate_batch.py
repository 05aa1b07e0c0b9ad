"""A whole ``v2i2v evaluate`` batch: which jobs to run, one progress display for the matrix,
and the tables written over what finished (also after Ctrl-C or SIGTERM)."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Any

from v2i2v.config import to_dict
from v2i2v.evaluate import Job, Outcome, conflicting_run, is_done, run_processes, run_ray
from v2i2v.io.results import OutputError

EXIT_JOBS_FAILED = 1  # some jobs failed or crashed twice (the others' results are written)
EXIT_SIGINT, EXIT_SIGTERM = 130, 143  # stopped (128 + the signal's number, as the shell reports it)


def plan(jobs: list[Job], overwrite: bool = False) -> tuple[list[int], dict[int, Outcome]]:
    """(indices of the jobs to run, an outcome per job): a finished run of the same config is
    skipped; a finished run of another config is an OutputError unless ``overwrite``."""
    from v2i2v.sim.cosim import CoSimulation

    labels = [j.label for j in jobs]
    if len(set(labels)) != len(labels):
        raise ValueError("the matrix names a job twice (a site, controller, setting or seed given twice)")
    checked: set[tuple[str, str]] = set()
    for job in jobs:  # the scenario against the site, the controller's config: before anything runs
        key = (job.config.site, job.config.controller)
        if key not in checked:
            CoSimulation(job.config)
            checked.add(key)
    outcomes = {i: Outcome() for i in range(len(jobs))}
    todo = []
    for i, job in enumerate(jobs):
        if not overwrite and is_done(job):
            outcomes[i].skipped = True
        elif not overwrite and conflicting_run(job):
            raise OutputError(f"{job.out} holds a finished run of another config; pass --overwrite "
                              "or choose another --out")
        else:
            todo.append(i)
    return todo, outcomes


def batch_meta(jobs: list[Job], meta: dict[str, Any]) -> dict[str, Any]:
    """What evaluate.json records beside the jobs: the matrix, the base config, SUMO and git."""
    from v2i2v import __version__
    from v2i2v.io.results import git_commit
    from v2i2v.sim.simulation import sumo_version

    base = to_dict(jobs[0].config) if jobs else {}
    for k in ("site", "controller", "seed"):
        base.pop(k, None)
    return {**meta, "config": base, "sumo_version": sumo_version(), "git_commit": git_commit(),
            "v2i2v_version": __version__}


def run_matrix(console: Any, jobs: list[Job], todo: list[int], outcomes: dict[int, Outcome], out: Path,
               meta: dict[str, Any], workers: int = 2, overwrite: bool = False, backend: str = "process",
               address: str | None = None) -> int:
    """Run ``todo`` with a progress display, write the tables and print the console table;
    returns the exit code (0, EXIT_JOBS_FAILED, EXIT_SIGINT or EXIT_SIGTERM)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from v2i2v.evaluate_table import console_table, write_batch

    skipped = [i for i in range(len(jobs)) if outcomes[i].skipped]
    console.print(f"{len(jobs)} jobs: {len(skipped)} finished before (skipped), {len(todo)} to run "
                  f"on {workers} {'Ray CPUs' if backend == 'ray' and address is None else 'workers'}"
                  + (" (Ray cluster)" if address else ""))
    requested = {i: j.config.passages for i, j in enumerate(jobs)}
    counts = {i: requested[i] for i in skipped}
    done_jobs = len(skipped)
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed:.0f}/{task.total:.0f} passages"),
               TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn())
    with Progress(*columns, console=console) as progress:
        def describe() -> str:
            return f"jobs {done_jobs}/{len(jobs)}"

        task = progress.add_task(describe(), total=sum(requested.values()), completed=sum(counts.values()), rate="")

        def on_event(kind: str, i: int, value: Any) -> None:
            nonlocal done_jobs
            label = jobs[i].label
            if kind == "passage":
                counts[i] = value
            elif kind == "start" and value > 1:
                counts[i] = 0
                progress.console.print(f"[yellow]retrying {label} (attempt {value})[/]")
            elif kind == "done":
                counts[i] = requested[i]  # it ended (a gridlock ends it short)
                done_jobs += 1
            elif kind == "error":
                done_jobs += 1
                progress.console.print(f"[red]failed: {label}: {value}[/]")
            elif kind == "crash":
                how, retry = value
                if not retry:
                    done_jobs += 1
                progress.console.print(f"[yellow]the worker of {label} died ({how})"
                                       + ("; running it once more" if retry else "; not retried again") + "[/]")
            speed = progress.tasks[0].speed
            progress.update(task, completed=sum(counts.values()), description=describe(),
                            rate=f"{speed:.2f} passages/s" if speed else "")

        if backend == "ray":
            stopped = run_ray(jobs, todo, workers, address, outcomes, on_event)
        else:
            stopped = run_processes(jobs, todo, workers, overwrite, outcomes, on_event)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN), signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:  # the tables are written whatever happens now
        runs, table = write_batch(out, jobs, outcomes, {**batch_meta(jobs, meta), "stopped_by": stopped})
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])
    console.print(console_table(table, runs), soft_wrap=True, highlight=False, markup=False)
    for _, r in runs[runs["resume_reproduced"] == False].iterrows() if "resume_reproduced" in runs else ():  # noqa: E712
        console.print(f"[yellow]warning: {r['label']}: the rerun did not reproduce its journaled passages[/]")
    console.print(f"results in {out}/ (table.csv, runs.csv, passages.parquet, evaluate.json)")
    if stopped:
        unfinished = int((~runs["complete"]).sum())
        console.print(f"[yellow]stopped by {stopped}: {unfinished} jobs not complete; rerun the same command "
                      "to finish them[/]")
        return EXIT_SIGTERM if stopped == "SIGTERM" else EXIT_SIGINT
    bad = runs[runs["status"].isin(["failed", "crashed"])]
    return EXIT_JOBS_FAILED if len(bad) else 0
