"""The offline-data commands of the ``v2i2v`` CLI: ``record``, ``transitions`` and ``demonstrate``.

``register(app)`` adds them to the main Typer app (:mod:`v2i2v.cli`). ``record`` writes an inD
recording and, by default, the transitions the trainer reads (``transitions.npz``) into
``--out``; ``transitions`` (re)builds them for any folder of inD recordings, a real one
included (``--site`` with a net that covers it, ``--mirror`` for right-hand traffic);
``demonstrate`` writes transitions of a baseline controller driving the env's episodes
(:mod:`v2i2v.learn.data.demonstrate`).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Optional

import typer


def _summary_table(transitions: Any, title: str, times: dict[str, float]):
    from rich.markup import escape
    from rich.table import Table

    rep = transitions.meta.get("replay", {})
    table = Table(title=title)
    table.add_column("")
    for m in ("left", "straight", "right", "all"):
        table.add_column(m, justify="right")
    egos, rows = rep.get("egos", {}), rep.get("transitions", {})
    table.add_row("vehicle tracks replayed", *[str(egos.get(m, 0)) for m in ("left", "straight", "right")],
                  str(sum(egos.values())))
    table.add_row("transitions", *[str(rows.get(m, 0)) for m in ("left", "straight", "right")], str(len(transitions)))
    out = Table(title="action reconstruction", show_header=True)
    out.add_column("measure")
    out.add_column("value", justify="right")
    agree = rep.get("route_agreement", {})
    for label, value in (
        ("accel RMS, applied vs recorded mean [m/s^2]", f"{rep.get('accel_rms_mps2', 0):.3g}"),
        ("accel RMS, applied vs lonAcceleration [m/s^2]", f"{rep.get('accel_vs_column_rms_mps2', 0):.3g}"),
        ("lateral speed RMS [m/s]", f"{rep.get('lateral_speed_rms_mps', 0):.3g}"),
        ("open-loop position RMS [m]", f"{rep.get('position_rms_m', 0):.3g}"),
        ("open-loop position max [m]", f"{rep.get('position_max_m', 0):.3g}"),
        ("action components clipped", f"{100 * rep.get('clipped_share', 0):.1f} %"),
        ("manoeuvre = route's manoeuvre", f"{agree.get('agree', 0)} of {agree.get('agree', 0) + agree.get('disagree', 0)}"),
        ("footprint overlaps (collisions)", str(rep.get("collisions", 0))),
        *[(f"wall time: {k} [s]", f"{v:.1f}") for k, v in times.items()],
    ):
        out.add_row(escape(label), value)
    return table, out


MULTI_CAV = typer.Option(False, "--multi-cav/--single-cav", help="Every replayed vehicle in the RSU zone is a "
                         "controlled CAV with its own label (default: the ego alone).")
"""``--multi-cav`` of ``record`` and ``transitions`` (ReplayConfig.multi_cav)."""


def _build(data: Path, site: Any, mapping: Any, rebuild: bool, console: Any, times: dict[str, float],
           multi_cav: bool = False):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from v2i2v.learn.data.dataset import transitions_for
    from v2i2v.learn.data.replay import ReplayConfig

    start = time.perf_counter()
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("vehicle tracks"), TimeElapsedColumn(), TimeRemainingColumn(),
                  console=console) as progress:
        tasks: dict[str, Any] = {}

        def update(prefix: str, done: int, total: int) -> None:
            if prefix not in tasks:
                tasks[prefix] = progress.add_task(f"replay {prefix}", total=total)
            progress.update(tasks[prefix], completed=done, total=total)

        transitions = transitions_for(data, site, mapping, config=ReplayConfig(multi_cav=multi_cav),
                                      rebuild=rebuild, on_progress=update)
    times["transitions"] = time.perf_counter() - start
    return transitions


def register(app: typer.Typer) -> None:
    """Add ``record``, ``transitions`` and ``demonstrate`` to ``app``."""

    @app.command()
    def demonstrate(
        ctx: typer.Context,
        site: str = typer.Option("campus", "--site", help="Bundled site name or a site folder."),
        controller: str = typer.Option("rsu-fcfs", "--controller", help="The demonstrator: a controller that "
                                       "takes over the CAVs in the RSU zone."),
        episodes: int = typer.Option(150, "--episodes", help="Env episodes it drives (N CAVs ~ U{1..N_max} each)."),
        seed: int = typer.Option(1000, "--seed", help="Seed of the first episode (then seed+1, ...); the "
                                 "default keeps clear of evaluation episodes seeded from 0."),
        out: Optional[Path] = typer.Option(None, "--out", help="Data folder (default data/<site>-<controller>); "
                                           "its transitions.npz is what `v2i2v train offline --data` reads."),
        learner: Optional[Path] = typer.Option(None, "--learner", help="DAgger: this checkpoint's actor drives "
                                               "(its mean action) and the controller only labels each decision."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace transitions.npz already in --out."),
    ) -> None:
        """Let a baseline controller drive the learning env's episodes and write its commands as offline transitions."""
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        from v2i2v.cli import check_numbers, fail
        from v2i2v.config import ConfigError
        from v2i2v.controllers import controller_class
        from v2i2v.learn.data.dataset import TRANSITIONS_FILE
        from v2i2v.learn.data.demonstrate import demonstrate as run_demonstrations
        from v2i2v.sim.simulation import MAX_SEED
        from v2i2v.sites.site import load_site

        console = Console()
        check_numbers(ctx)
        try:
            loaded = load_site(site)
            controller_class(controller)
            if episodes < 1:
                raise ValueError(f"--episodes must be at least 1, got {episodes}")
            if not 0 <= seed <= MAX_SEED - episodes:
                raise ValueError(f"--seed must be in 0..{MAX_SEED - episodes}, got {seed}")
            act, env_config = None, None
            if learner is not None:
                import dataclasses

                import torch

                from v2i2v.learn.normalized import actor_driver

                torch.set_num_threads(1)  # one episode at a time: more threads only contend
                act, needs = actor_driver(learner)
                env_config = dataclasses.replace(needs, n_cavs=None)  # the checkpoint's codec, N ~ U{1..N_max}
        except (ConfigError, ValueError, FileNotFoundError) as exc:
            fail(str(exc))
            return
        out = out if out is not None else Path("data") / f"{loaded.name}-{controller}"
        target = out / TRANSITIONS_FILE
        if out.exists() and not out.is_dir():
            fail(f"--out {out} is a file, not a folder")
        if target.exists() and not overwrite:
            fail(f"{target} exists: pass --overwrite to replace it")
        start = time.perf_counter()
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("episodes"),
                      TextColumn("{task.fields[transitions]} transitions, success {task.fields[success]}"),
                      TimeElapsedColumn(), TimeRemainingColumn(), console=console) as progress:
            task = progress.add_task(f"{controller} on {loaded.name}", total=episodes, transitions=0, success="-")

            def on_episode(k: int, report: Any) -> None:
                progress.update(task, completed=k + 1, transitions=report.transitions,
                                success=f"{report.successes / report.episodes:.2f}")

            try:
                transitions, report = run_demonstrations(str(loaded.folder), controller, episodes, seed,
                                                         env_config=env_config, on_episode=on_episode, learner=act)
            except (ConfigError, ValueError) as exc:
                fail(str(exc))
                return
        transitions.save(target)
        s = report.summary()
        console.print(f"{s['transitions']} transitions ({s['labelled_rows'] / max(s['transitions'], 1):.1f} labelled "
                      f"CAVs each) from {s['episodes']} episodes (mean {s['mean_cavs']:.1f} CAVs; the "
                      f"{'learner' if learner else 'demonstrator'} got every CAV through in {100 * s['success_rate']:.0f} %); "
                      f"{s['unlabelled_decisions']} agent "
                      f"decisions without a command; {time.perf_counter() - start:.0f} s")
        console.print(f"transitions: {target}")

    @app.command()
    def record(
        ctx: typer.Context,
        site: str = typer.Option(..., "--site", help="Bundled site name or a site folder."),
        minutes: float = typer.Option(10.0, "--minutes", help="Recorded time after the warm-up [min]."),
        seed: int = typer.Option(0, "--seed", help="Seed of SUMO and the demand."),
        out: Optional[Path] = typer.Option(None, "--out", help="Data folder (default data/<site>)."),
        warmup: float = typer.Option(30.0, "--warmup", help="Simulated before the first frame [s]."),
        recording_id: int = typer.Option(0, "--recording-id", help="inD recordingId and file prefix (00_tracks.csv)."),
        action_step: Optional[float] = typer.Option(
            None, "--action-step", help="The drivers' reaction time, SUMO's actionStepLength: how often they "
            "change their acceleration, a multiple of the 0.05 s step (0.1: every decision of the env) [s]; "
            "default: the site's."),
        multi_cav: bool = MULTI_CAV,
        transitions: bool = typer.Option(True, "--transitions/--no-transitions",
                                         help="Also build transitions.npz for the offline trainer."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace a recording of that id already in --out."),
    ) -> None:
        """Drive a site with SUMO's human drivers and write a 25 Hz drone's-eye recording in the inD format."""
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        from v2i2v.cli import check_numbers, fail
        from v2i2v.config import ConfigError
        from v2i2v.learn.data.ind import recording_files
        from v2i2v.learn.data.record import RecordConfig
        from v2i2v.learn.data.record import record as make_recording
        from v2i2v.sim.simulation import MAX_SEED
        from v2i2v.sites.site import load_site

        console = Console()
        check_numbers(ctx)
        try:
            loaded = load_site(site)
            if not 0 <= seed <= MAX_SEED:
                raise ValueError(f"--seed must be in 0..{MAX_SEED}, got {seed}")
            config = RecordConfig(site=str(loaded.folder), minutes=minutes, seed=seed, warmup_s=warmup,
                                  recording_id=recording_id, action_step_s=action_step)
        except (ConfigError, ValueError, FileNotFoundError) as exc:
            fail(str(exc).replace("minutes must", "--minutes must").replace("warmup_s must", "--warmup must")
                 .replace("recording_id must", "--recording-id must")
                 .replace("action_step_s must", "--action-step must"))
            return
        out = out if out is not None else Path("data") / loaded.name
        if out.exists() and not out.is_dir():
            fail(f"--out {out} is a file, not a folder")
        existing = recording_files(out, config.prefix)["tracks"]
        if existing.exists() and not overwrite:
            fail(f"{existing} exists: pass --overwrite to replace recording {config.prefix}, or another --recording-id")
        times: dict[str, float] = {}
        total = config.minutes * 60.0
        start = time.perf_counter()
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                      TextColumn("{task.completed:.0f}/{task.total:.0f} s recorded"),
                      TextColumn("{task.fields[tracks]} road users"), TimeElapsedColumn(), TimeRemainingColumn(),
                      console=console) as progress:
            task = progress.add_task(f"record {loaded.name} (seed {seed})", total=total, tracks=0)
            try:
                files = make_recording(config, out, on_progress=lambda s, n: progress.update(
                    task, completed=min(s, total), tracks=n))
            except (RuntimeError, ValueError) as exc:
                fail(str(exc))
                return
            progress.update(task, completed=total)
        times["record"] = time.perf_counter() - start
        console.print(f"recording: {', '.join(str(files[k]) for k in ('recordingMeta', 'tracksMeta', 'tracks'))}")
        if not transitions:
            return
        try:
            result = _build(out, loaded, None, False, console, times, multi_cav)
        except (ConfigError, ValueError, FileNotFoundError) as exc:
            fail(str(exc))
            return
        for table in _summary_table(result, f"{loaded.name}: offline transitions", times):
            console.print(table)
        console.print(f"transitions: {out / 'transitions.npz'}")

    @app.command("transitions")
    def transitions_command(
        ctx: typer.Context,
        data: Path = typer.Option(..., "--data", help="Folder of inD recordings (XX_tracks.csv, ...)."),
        site: Optional[str] = typer.Option(None, "--site", help="Site whose net covers the recorded area "
                                           "(default: the one v2i2v record used)."),
        mirror: bool = typer.Option(False, "--mirror", help="Mirror x (right-hand recording onto a left-hand site)."),
        mirror_axis: float = typer.Option(0.0, "--mirror-axis", help="x of the mirror line, net coordinates [m]."),
        offset: str = typer.Option("0,0", "--offset", help="X,Y added to the recording's coordinates [m]."),
        rebuild: bool = typer.Option(False, "--rebuild", help="Rebuild transitions.npz even if it is up to date."),
        multi_cav: bool = MULTI_CAV,
    ) -> None:
        """Replay every vehicle track of a folder of inD recordings as a CAV: write transitions.npz."""
        from rich.console import Console

        from v2i2v.cli import check_numbers, fail
        from v2i2v.config import ConfigError
        from v2i2v.learn.data.dataset import mapping_of, save_mapping, site_of
        from v2i2v.learn.data.ind import InDFormatError
        from v2i2v.learn.data.mapping import MapConfig
        from v2i2v.sites.site import load_site

        console = Console()
        check_numbers(ctx)
        try:
            parts = [float(v) for v in offset.split(",")]
            if len(parts) != 2:
                raise ValueError
        except ValueError:
            fail(f"--offset must be X,Y in metres, got {offset!r}")
            return
        try:
            if not data.is_dir():
                raise FileNotFoundError(f"--data {data}: no such folder")
            loaded = load_site(site if site is not None else site_of(data))
            given = mirror or parts != [0.0, 0.0] or mirror_axis != 0.0 or site is not None
            mapping = (MapConfig(offset_xy=(parts[0], parts[1]), mirror=mirror, mirror_axis_x=mirror_axis)
                       if given else mapping_of(data))
            if given:
                save_mapping(data, loaded, mapping)
            times: dict[str, float] = {}
            result = _build(data, loaded, mapping, rebuild, console, times, multi_cav)
        except (ConfigError, InDFormatError, ValueError, FileNotFoundError) as exc:
            fail(str(exc))
            return
        for table in _summary_table(result, f"{loaded.name}: offline transitions", times):
            console.print(table)
        console.print(f"transitions: {data / 'transitions.npz'}")
