"""Batch evaluation: a matrix of (site, controller, channel setting, seed) jobs, each run in a
process of its own.

libsumo runs one simulation per process and is not thread-safe, so every job is a
spawned process (or a Ray task in a fresh worker), and a worker that dies takes
no other job with it. Each job writes the usual run files into
``out/<site>[-<scenario>]/<controller>/delay<d>-loss<p>/seed<k>/``; the batch's
tables are :mod:`v2i2v.evaluate_table`'s.

Resume: a job whose folder holds a finished run of the same config is skipped.
A job that was interrupted (its summary says so) or killed (its work folder
``.seed<k>.partial`` is left) is run again from its seed; since the same seed
gives the same passages, the rerun reproduces the journaled passages first, and
its summary records whether they matched (``resumed``). A job whose worker
dies (a signal, not a Python error) is retried once.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import signal
import tempfile
import traceback
from dataclasses import dataclass, field, replace
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any, Callable, Iterable

import yaml

from v2i2v.config import to_dict
from v2i2v.io.results import RUN_FILES, _clean, finished_run, read_jsonl, work_folder
from v2i2v.sim.cosim import EVENT_COLUMNS, PASSAGE_COLUMNS, STRING_COLUMNS, CoSimulation, RunConfig

MAX_ATTEMPTS = 2  # a job whose worker dies is run once more
STOP_GRACE_S = 10.0  # how long stopped workers get to write their finished passages [s]


@dataclass(frozen=True)
class Setting:
    """One point of the channel sweep."""

    delay_s: float  # the paper's combined V2I delay (downlink command age) [s]
    loss_prob: float  # V2I loss probability [-]

    @property
    def label(self) -> str:
        return f"delay{self.delay_s:g}-loss{self.loss_prob:g}"


@dataclass(frozen=True)
class Job:
    """One run of a batch."""

    config: RunConfig
    out: Path
    setting: Setting

    @property
    def label(self) -> str:
        c = self.config
        return f"{c.site}{'-' + c.scenario if c.scenario else ''}/{c.controller}/{self.setting.label}/seed{c.seed}"


@dataclass
class Outcome:
    """How a job's run went in this batch (what it left on disk is read from its folder)."""

    attempts: int = 0  # processes started for it [-]
    crashes: list[str] = field(default_factory=list)  # how its dead workers ended
    error: str | None = None  # the Python error it failed with
    skipped: bool = False  # a finished run of the same config was already there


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


def parse_values(text: str, option: str) -> list[float]:
    """'0.05,0.1,0.2' -> [0.05, 0.1, 0.2]; a ValueError names ``option``."""
    values = []
    for part in text.split(","):
        if not part.strip():
            continue
        try:
            value = float(part)
        except ValueError:
            raise ValueError(f"{option} takes comma-separated numbers, got {part.strip()!r}") from None
        if not math.isfinite(value):
            raise ValueError(f"{option} must be finite numbers, got {part.strip()}")
        values.append(value)
    if not values:
        raise ValueError(f"{option}: no values in {text!r}")
    return values


def settings_for(delays: Iterable[float], losses: Iterable[float]) -> list[Setting]:
    """The channel sweep: every delay with every loss probability."""
    return [Setting(d, p) for d in delays for p in losses]


def jobs_for(base: RunConfig, sites: Iterable[str], controllers: Iterable[str], seeds: Iterable[int], out: Path,
             settings: Iterable[Setting] | None = None, loss_model: str = "bernoulli",
             controller_options: dict[str, dict[str, Any]] | None = None) -> list[Job]:
    """The cross product of sites, controllers, channel settings and seeds over ``base``;
    ``controller_options``: a controller's config settings by its name (policy: its checkpoint)."""
    settings = list(settings) if settings is not None else [Setting(base.downlink.delay_s, base.downlink.loss_prob)]
    jobs = []
    for site in sites:
        for controller in controllers:
            for setting in settings:
                for seed in seeds:
                    link = replace(base.downlink, delay_s=setting.delay_s, loss_prob=setting.loss_prob,
                                   loss="none" if setting.loss_prob == 0 else loss_model)
                    options = (controller_options or {}).get(controller, base.controller_options)
                    cfg = replace(base, site=site, controller=controller, seed=seed, downlink=link,
                                  controller_options=dict(options))
                    cfg.validate()
                    folder = (Path(out) / f"{site}{'-' + base.scenario if base.scenario else ''}" / controller
                              / setting.label / f"seed{seed}")
                    jobs.append(Job(cfg, folder, setting))
    return jobs


# -- a job's state on disk ----------------------------------------------------------------------

def _plain(config: RunConfig) -> Any:
    """The config as it reads back from config.yaml."""
    return yaml.safe_load(yaml.safe_dump(to_dict(config), sort_keys=False))


def stored_config(out: Path) -> Any:
    """The ``run`` section of the config.yaml in ``out`` (None if there is none)."""
    path = Path(out) / "config.yaml"
    try:
        return (yaml.safe_load(path.read_text()) or {}).get("run")
    except (OSError, yaml.YAMLError, AttributeError):
        return None


def is_done(job: Job) -> bool:
    """Whether ``job.out`` holds a finished run of this very config (a rerun skips it)."""
    return finished_run(job.out) and stored_config(job.out) == _plain(job.config)


def conflicting_run(job: Job) -> bool:
    """Whether ``job.out`` holds a finished run of another config (only --overwrite replaces it)."""
    return finished_run(job.out) and stored_config(job.out) != _plain(job.config)


def journal_of(job: Job) -> list[dict[str, Any]]:
    """Passages an unfinished earlier run of ``job`` journaled: an interrupted run's, else a killed one's."""
    for folder in (job.out, work_folder(job.out)):
        if (folder / "passages.jsonl").is_file() and stored_config(folder) == _plain(job.config) \
                and not finished_run(folder):
            return read_jsonl(folder / "passages.jsonl")
    return []


def _same_passages(journal: list[dict[str, Any]], passages: list[dict[str, Any]]) -> bool:
    """Whether the rerun's passages begin with the journaled ones (compared as journaled)."""
    rerun = [{k: _clean(v) for k, v in row.items()} for row in passages[: len(journal)]]
    return all(all(a.get(c) == b.get(c) for c in PASSAGE_COLUMNS) for a, b in zip(journal, rerun))


# -- one job ------------------------------------------------------------------------------------

def run_job(job: Job, overwrite: bool = False, on_passage: Callable[[int], None] | None = None,
            journal: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Run one job in this process and write its files; returns its summary.

    ``journal``: passages of an unfinished earlier run of the job (default: read from
    its folder); the summary's ``resumed`` says whether the rerun reproduced them.
    """
    from v2i2v.io.results import RunWriter

    journal = journal_of(job) if journal is None else journal
    cosim = CoSimulation(job.config)
    writer = RunWriter(job.out, overwrite=overwrite, passage_columns=PASSAGE_COLUMNS, event_columns=EVENT_COLUMNS,
                       string_columns=STRING_COLUMNS)
    writer.write_config(cosim.resolved())
    try:
        result = cosim.run(writer, on_passage=on_passage)
    except BaseException:
        writer.abort(traceback.format_exc())  # the passages it finished stay in its work folder
        raise
    summary = dict(result.summary)
    if journal:
        summary["resumed"] = {"journaled_passages": len(journal),
                              "reproduced": _same_passages(journal, result.passages)}
    writer.write_summary(summary)  # before close(): close() moves the finished run into place
    writer.close()
    return summary


def _worker(job: Job, overwrite: bool, conn: Any) -> None:
    """A spawned process's body: run ``job``, sending ("passage", n) as passages finish and
    ("error", text) if it fails."""
    # the batch stops its workers with one SIGTERM each (a run takes it as Ctrl-C); a terminal's
    # Ctrl-C, which reaches the whole process group, must not reach them a second time
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        run_job(job, overwrite, on_passage=lambda n: conn.send(("passage", n)))
    except BaseException as exc:  # noqa: BLE001 - everything is reported to the batch
        conn.send(("error", f"{type(exc).__name__}: {exc}".strip(), traceback.format_exc()))
        conn.close()
        raise SystemExit(1)
    conn.close()


# -- backends -----------------------------------------------------------------------------------

Event = Callable[[str, int, Any], None]
"""on_event(kind, job index, value): kind is start, passage (count), done, crash (how), error (text)."""


class BatchTerminated(KeyboardInterrupt):
    """SIGTERM to the batch, raised where Ctrl-C's KeyboardInterrupt would be."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise BatchTerminated()


def _crash_text(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exited with code {exitcode}"


def run_processes(jobs: list[Job], todo: list[int], workers: int, overwrite: bool,
                  outcomes: dict[int, Outcome], on_event: Event) -> str | None:
    """Run the jobs ``todo`` (indices into ``jobs``), at most ``workers`` spawned processes at a time.

    Each process reports over a pipe of its own, so a killed worker leaves nothing
    half-written that another could block on. Returns None, or the signal (SIGINT,
    SIGTERM) that stopped the batch: the running jobs are then stopped as a run
    stops on Ctrl-C (their finished passages kept, their summary marked interrupted).
    """
    ctx = mp.get_context("spawn")
    queue = list(todo)
    running: dict[int, tuple[Any, Any]] = {}  # job index -> (process, connection)
    errors: dict[int, str] = {}
    # Ctrl-C raises KeyboardInterrupt even where the batch inherited SIGINT ignored (a shell script's
    # background job, `cmd &`, starts with it ignored, and Python then installs no handler of its own)
    previous = (signal.signal(signal.SIGINT, signal.default_int_handler),
                signal.signal(signal.SIGTERM, _raise_terminated))
    try:
        while queue or running:
            while queue and len(running) < max(workers, 1):
                i = queue.pop(0)
                reader, writer = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_worker, args=(jobs[i], overwrite, writer), name=f"v2i2v {jobs[i].label}")
                running[i] = (proc, reader)
                outcomes[i].attempts += 1
                proc.start()
                writer.close()  # the child holds the writing end: its death closes the pipe
                on_event("start", i, outcomes[i].attempts)
            ready = wait([c for _, c in running.values()] + [p.sentinel for p, _ in running.values()], timeout=0.5)
            for i, (proc, conn) in list(running.items()):
                if conn in ready:
                    _drain(i, conn, errors, on_event)
                if proc.exitcode is None:
                    continue
                _drain(i, conn, errors, on_event)
                conn.close()
                del running[i]
                proc.join()
                if proc.exitcode == 0:
                    on_event("done", i, None)
                elif i in errors:
                    outcomes[i].error = errors[i]
                    on_event("error", i, errors[i])
                else:
                    how = _crash_text(proc.exitcode)
                    outcomes[i].crashes.append(how)
                    retry = outcomes[i].attempts < MAX_ATTEMPTS
                    on_event("crash", i, (how, retry))
                    if retry:
                        queue.insert(0, i)
        return None
    except KeyboardInterrupt as stop:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the tables short
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        _stop(running)
        return "SIGTERM" if isinstance(stop, BatchTerminated) else "SIGINT"
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])


def _drain(i: int, conn: Any, errors: dict[int, str], on_event: Event) -> None:
    """Read what a worker has sent (a closed pipe is a worker that ended)."""
    try:
        while conn.poll():
            msg = conn.recv()
            if msg[0] == "passage":
                on_event("passage", i, msg[1])
            elif msg[0] == "error":
                errors[i] = msg[1]
    except (EOFError, OSError):
        pass


def _stop(running: dict[int, tuple[Any, Any]]) -> None:
    """SIGTERM each running worker (its run ends as on Ctrl-C and writes what it has), then wait."""
    import time

    for proc, _ in running.values():
        if proc.pid is not None and proc.exitcode is None:
            proc.terminate()
    deadline = time.monotonic() + STOP_GRACE_S
    for proc, conn in running.values():
        if proc.pid is not None:
            proc.join(max(deadline - time.monotonic(), 0.0))
            if proc.exitcode is None:
                proc.kill()
                proc.join()
        conn.close()


def _ray_task(job: Job) -> dict[str, bytes]:
    """A Ray task: run ``job`` into a folder of the worker's node and return its files' bytes
    (the driver writes them into ``job.out``, so the cluster needs no shared disk)."""
    with tempfile.TemporaryDirectory(prefix="v2i2v-ray-") as tmp:
        local = replace(job, out=Path(tmp) / "run")
        run_job(local, overwrite=True, journal=[])
        return {p.name: p.read_bytes() for p in local.out.iterdir() if p.is_file()}


def _install(out: Path, files: dict[str, bytes], journal: list[dict[str, Any]]) -> None:
    """Write a run's files (from a Ray task) into ``out``, through its work folder."""
    import json
    import os
    import shutil

    work = work_folder(out)
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    for name, data in files.items():
        (work / name).write_bytes(data)
    if journal and "summary.json" in files:  # the task ran from the seed; compare as run_job does
        summary = json.loads(files["summary.json"])
        summary["resumed"] = {"journaled_passages": len(journal),
                              "reproduced": _same_passages(journal, read_jsonl(work / "passages.jsonl"))}
        (work / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    out.mkdir(parents=True, exist_ok=True)
    for name in RUN_FILES:
        if (out / name).exists() and not (work / name).exists():
            (out / name).unlink()
    for path in work.iterdir():
        os.replace(path, out / path.name)
    work.rmdir()


def run_ray(jobs: list[Job], todo: list[int], workers: int, address: str | None,
            outcomes: dict[int, Outcome], on_event: Event) -> str | None:
    """Run the jobs ``todo`` as Ray tasks, one CPU and one fresh worker process each, on the
    cluster at ``address`` ('auto': the running one) or on a local one with ``workers`` CPUs.

    A task whose worker dies is submitted once more. Passages are counted as each task
    ends. On Ctrl-C the tasks are cancelled (what they ran is lost). Returns as
    :func:`run_processes`.
    """
    try:
        import ray
    except ImportError:
        raise ValueError("--backend ray needs Ray: pip install 'v2i2v[ray]'") from None
    from ray.exceptions import RayTaskError, WorkerCrashedError

    if address is None:
        ray.init(num_cpus=max(workers, 1), include_dashboard=False, logging_level="ERROR", log_to_driver=False)
    else:
        ray.init(address=address, logging_level="ERROR", log_to_driver=False)
    task = ray.remote(num_cpus=1, max_calls=1, max_retries=0)(_ray_task)
    journals = {i: journal_of(jobs[i]) for i in todo}
    pending: dict[Any, int] = {}

    def submit(i: int) -> None:
        outcomes[i].attempts += 1
        pending[task.remote(jobs[i])] = i
        on_event("start", i, outcomes[i].attempts)

    # Ctrl-C raises KeyboardInterrupt even where the batch inherited SIGINT ignored (a shell script's
    # background job, `cmd &`, starts with it ignored, and Python then installs no handler of its own)
    previous = (signal.signal(signal.SIGINT, signal.default_int_handler),
                signal.signal(signal.SIGTERM, _raise_terminated))
    try:
        for i in todo:
            submit(i)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
            for ref in ready:
                i = pending.pop(ref)
                try:
                    files = ray.get(ref)
                except WorkerCrashedError as exc:
                    how = str(exc).splitlines()[0]
                    outcomes[i].crashes.append(how)
                    retry = outcomes[i].attempts < MAX_ATTEMPTS
                    on_event("crash", i, (how, retry))
                    if retry:
                        submit(i)
                    continue
                except RayTaskError as exc:
                    cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                    outcomes[i].error = f"{type(cause).__name__}: {cause}".strip()
                    on_event("error", i, outcomes[i].error)
                    continue
                _install(jobs[i].out, files, journals[i])
                on_event("passage", i, len(read_jsonl(jobs[i].out / "passages.jsonl")))
                on_event("done", i, None)
        return None
    except KeyboardInterrupt as stop:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        for ref in pending:
            ray.cancel(ref, force=True)
        return "SIGTERM" if isinstance(stop, BatchTerminated) else "SIGINT"
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])
        ray.shutdown()
