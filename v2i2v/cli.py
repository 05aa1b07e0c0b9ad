"""The ``v2i2v`` command line (Typer)."""

from __future__ import annotations

import dataclasses
import math
import os
import re
import sys
from pathlib import Path
from typing import Any, Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="v2i2v: RSU-centric cooperative driving at intersections, on SUMO.")

EXIT_ERROR = 2  # bad input: nothing was run
EXIT_GRIDLOCK = 3  # the run stopped on a gridlock (its finished passages are kept)
EXIT_SIGINT, EXIT_SIGTERM = 130, 143  # interrupted (128 + the signal's number, as the shell reports it)

# Config fields (as the configs' own errors name them) and the options a user types for them.
OPTION_OF = {
    "loss_prob": "--loss", "jitter_s": "--jitter", "hold_s": "--hold", "delay_s": "--delay", "V2I delay": "--delay",
    "delay": "--delay",
    "radius_m": "--radius", "radius": "--radius", "step_length_s": "--step-length", "step length": "--step-length",
    "decision_interval_s": "--decision-interval", "decision interval": "--decision-interval",
    "passages": "--passages", "seed": "--seed", "warmup_s": "--warmup", "max_sim_time_s": "--max-sim-time",
    "gridlock_s": "--gridlock-time",
}
_FIELD = re.compile(r"^(" + "|".join(sorted(map(re.escape, OPTION_OF), key=len, reverse=True)) + r")\b")


def fail(message: str, code: int = EXIT_ERROR) -> None:
    """One-line error (config fields named by their options) and a non-zero exit."""
    message = _FIELD.sub(lambda m: OPTION_OF[m.group(1)], " ".join(str(message).split()))
    typer.secho(f"error: {message}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code=code)


def check_numbers(ctx: typer.Context) -> None:
    """Fail on a NaN or infinite value of any numeric option of the command (a NaN passes
    every range check: ``--radius nan`` ran a run with no takeover at all)."""
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if isinstance(value, float) and not math.isfinite(value):
            fail(f"{param.opts[0]} must be a finite number, got {value}")


def _version(value: bool) -> None:
    if value:
        from v2i2v import __version__

        typer.echo(f"v2i2v {__version__}")
        raise typer.Exit()


@app.callback()
def options(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                         help="Print the version and exit.")) -> None:
    """v2i2v: RSU-centric cooperative driving at intersections, on SUMO."""


def summary_table(summary: dict[str, Any], title: str):
    from rich.table import Table

    table = Table(title=title, show_header=True)
    table.add_column("metric")
    table.add_column("value", justify="right")
    keys = ["passages", "conflict_rate", "passages_with_conflict", "collisions", "travel_time_mean_s",
            "travel_time_std_s", "zone_time_mean_s", "stop_time_mean_s", "drac_mean", "drac_var",
            "fallbacks", "aborted_passages", "sim_time_s", "wall_time_s"]
    for k in keys:
        if k in summary:
            v = summary[k]
            table.add_row(k, "-" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v))
    return table


def gridlock_message(where: dict[str, Any], kept: int, out: Path) -> str:
    """One line on where a gridlocked run's CAVs stand."""
    edges = ", ".join(f"{n} on {e}" for e, n in list(where["cavs_by_edge"].items())[:4])
    old = where["oldest_passage"]
    return (f"gridlock: no passage finished for {where['time_s'] - where['since_s']:.0f} s (since t={where['since_s']:.1f} s) "
            f"with {where['cavs']} CAVs in the network ({edges}); the oldest passage, {old['vehicle_id']} "
            f"(departed at {old['depart_s']:.1f} s), stands on {old['lane']} at {old['lane_pos_m']:.1f} m; "
            f"kept {kept} finished passages in {out} (--gridlock-time sets the limit)")


@app.command()
def sites() -> None:
    """List the bundled sites with their layout and RSU."""
    from rich.console import Console
    from rich.table import Table

    from v2i2v.sites.site import bundled_sites, load_site

    table = Table(title="v2i2v sites")
    for col in ("site", "layout", "RSU (x, y) [m]", "radius [m]", "routes", "buildings", "scenarios"):
        table.add_column(col)
    for name in bundled_sites():
        s = load_site(name).config
        table.add_row(name, s.layout, f"({s.rsu.position[0]:.1f}, {s.rsu.position[1]:.1f})",
                      f"{s.rsu.service_radius_m:g}", str(len(s.routes)), str(len(s.buildings)),
                      ", ".join(s.scenarios) or "-")
    Console().print(table)


@app.command()
def simulate(
    ctx: typer.Context,
    site: str = typer.Option(..., "--site", help="Bundled site name (hyogo, fukuoka, tokushima, campus) or a site folder."),
    controller: str = typer.Option("rsu-fcfs", "--controller", help="Who drives the CAVs in the RSU zone."),
    passages: int = typer.Option(200, "--passages", help="CAV passages to complete."),
    seed: int = typer.Option(0, "--seed", help="Seed of SUMO and every random stream."),
    out: Path = typer.Option(Path("runs/latest"), "--out", help="Output folder."),
    scenario: Optional[str] = typer.Option(None, "--scenario", help="Scripted scenario (campus: crossing, merging)."),
    pedestrian: bool = typer.Option(True, "--pedestrian/--no-pedestrian", help="Include the scenario's scripted pedestrian."),
    delay: Optional[float] = typer.Option(None, "--delay", help="The paper's combined delay: age of the state a command was computed from when it takes effect at the CAV [s], a whole number of steps (default 0.05)."),
    uplink_delay: float = typer.Option(0.0, "--uplink-delay", help="CAV -> RSU report delay, added to --delay [s], a whole number of steps."),
    perception_latency: float = typer.Option(0.0, "--perception-latency", help="RSU perception latency, added to --delay [s], a whole number of steps (the paper measured 0.0288)."),
    perception_interval: float = typer.Option(0.1, "--perception-interval", help="RSU perception period [s]; decisions follow its ticks."),
    radius: Optional[float] = typer.Option(None, "--radius", help="RSU service radius [m] (default: the site's)."),
    metrics_radius: Optional[float] = typer.Option(None, "--metrics-radius", help="Conflicts, TTC and DRAC count with the CAV this close to the RSU [m] (default: service radius + observe ring)."),
    step_length: float = typer.Option(0.05, "--step-length", help="Simulation step [s]."),
    decision_interval: Optional[float] = typer.Option(None, "--decision-interval", help="Controller period [s] (default 0.1, or the step if longer)."),
    jitter: float = typer.Option(0.0, "--jitter", help="V2I delay jitter, std of a half-normal extra delay [s]."),
    loss: float = typer.Option(0.0, "--loss", help="V2I loss probability [0..1)."),
    loss_model: str = typer.Option("bernoulli", "--loss-model", help="bernoulli or bursty (Gilbert-Elliott)."),
    hold: Optional[float] = typer.Option(None, "--hold", help="Command age before the CAV falls back [s] (default max(0.3, command age + decision interval + step))."),
    warmup: float = typer.Option(0.0, "--warmup", help="CAVs departing before this time are not logged [s]."),
    max_sim_time: Optional[float] = typer.Option(None, "--max-sim-time", help="Stop after this much simulated time [s] (default 300 s per passage)."),
    gridlock_time: float = typer.Option(300.0, "--gridlock-time", help="Stop (ended_by: gridlock) when no passage has finished for this long while CAVs are in the network [s]."),
    sumo_option: list[str] = typer.Option([], "--sumo-option", help='Extra SUMO options, e.g. "--fcd-output fcd.xml" (repeatable).'),
    gui: bool = typer.Option(False, "--gui", help="Open sumo-gui (needs a display)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace a run already in --out."),
    show_perception: bool = typer.Option(False, "--show-perception", help="Write perception.png: what the RSU and one CAV see at a blind-spot moment."),
) -> None:
    """Run a site until PASSAGES CAV passages are done; write config, passages, events and summary."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from v2i2v.channel.v2i import ChannelConfig
    from v2i2v.config import ConfigError
    from v2i2v.io.results import OutputError, RunWriter
    from v2i2v.metrics.passage import MetricsConfig
    from v2i2v.perception import rsu_lidar
    from v2i2v.sim.cosim import EVENT_COLUMNS, PASSAGE_COLUMNS, STRING_COLUMNS, CoSimulation, RunConfig
    from v2i2v.twin.local import PerceptionConfig

    console = Console()
    check_numbers(ctx)
    if gui and not os.environ.get("DISPLAY"):
        fail("--gui needs a display (DISPLAY is not set)")
    try:
        if loss_model not in ("bernoulli", "bursty"):
            raise ValueError(f"--loss-model must be bernoulli or bursty, got {loss_model!r}")
        if delay is not None and delay < 0:
            raise ValueError(f"--delay must be >= 0, got {delay:g} s")
        link = ChannelConfig(delay_s=0.05 if delay is None else delay, jitter_s=jitter,
                             loss="none" if loss == 0 else loss_model, loss_prob=loss, hold_s=hold)
        interval = decision_interval if decision_interval is not None else max(0.1, step_length)
        config = RunConfig(site=site, controller=controller, passages=passages, seed=seed, scenario=scenario,
                           scenario_pedestrian=pedestrian, step_length_s=step_length,
                           decision_interval_s=interval, warmup_s=warmup, radius_m=radius, downlink=link,
                           uplink=ChannelConfig(delay_s=uplink_delay),
                           perception=PerceptionConfig(interval_s=perception_interval,
                                                       rsu=rsu_lidar(latency_s=perception_latency)),
                           max_sim_time_s=max_sim_time, gridlock_s=gridlock_time,
                           metrics=MetricsConfig(scope_radius_m=metrics_radius),
                           sumo_options=list(sumo_option), gui=gui,
                           perception_picture=str(out / "perception.png") if show_perception else None)
        cosim = CoSimulation(config)
        writer = RunWriter(out, overwrite=overwrite, passage_columns=PASSAGE_COLUMNS, event_columns=EVENT_COLUMNS,
                           string_columns=STRING_COLUMNS)
    except (ConfigError, OutputError, ValueError) as exc:
        fail(str(exc))
        return
    for line in config.warnings():
        console.print(f"[yellow]warning: {line}[/]")
    writer.write_config(cosim.resolved())
    title = f"{cosim.site.name} / {controller}" + (f" / {scenario}" if scenario else "")
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console, transient=False) as progress:
        task = progress.add_task(f"{title}: passages", total=passages)
        try:
            result = cosim.run(writer, on_passage=lambda n: progress.update(task, completed=n))
        except Exception as exc:  # the run failed before it produced anything: leave no run behind
            writer.abort()
            fail(str(exc))
            return
    writer.write_summary(result.summary)
    writer.close()
    console.print(summary_table(result.summary, title))
    if result.interrupted:
        by = result.summary.get("interrupted_by")
        console.print(f"[yellow]interrupted ({by}): kept {len(result.passages)} finished passages in {out}[/]")
        raise typer.Exit(code=EXIT_SIGTERM if by == "SIGTERM" else EXIT_SIGINT)
    if result.summary.get("ended_by") == "gridlock":
        fail(gridlock_message(result.summary["gridlock"], len(result.passages), out), code=EXIT_GRIDLOCK)
    if result.summary.get("stopped_by"):
        console.print(f"[yellow]stopped by {result.summary['stopped_by']} after {len(result.passages)} passages[/]")
    if show_perception and (out / "perception.png").exists():
        console.print(f"perception picture: {out / 'perception.png'}")
    console.print(f"results in {out}/")


@app.command()
def evaluate(
    ctx: typer.Context,
    sites_: str = typer.Option("hyogo,fukuoka,tokushima", "--sites", help="Comma-separated sites."),
    controllers: str = typer.Option("rule,rsu-fcfs", "--controllers", help="Comma-separated controllers."),
    seeds: str = typer.Option("0", "--seeds", help="Seeds: '0-19', '0,3,5' or '7'."),
    passages: int = typer.Option(200, "--passages", help="CAV passages per run."),
    scenario: Optional[str] = typer.Option(None, "--scenario", help="Scripted scenario (campus)."),
    pedestrian: bool = typer.Option(True, "--pedestrian/--no-pedestrian", help="Include the scenario's pedestrian."),
    workers: int = typer.Option(2, "--workers", help="Parallel processes (libsumo: one simulation per process)."),
    max_sim_time: Optional[float] = typer.Option(None, "--max-sim-time", help="Stop a run after this much simulated time [s] (default 300 s per passage)."),
    out: Path = typer.Option(Path("runs/eval"), "--out", help="Output folder."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace runs already in --out."),
) -> None:
    """Batch evaluation: every site x controller x seed, in parallel processes; writes runs.csv and table.csv."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from v2i2v.config import ConfigError
    from v2i2v.evaluate import aggregate, jobs_for, parse_seeds, run_batch
    from v2i2v.io.results import OutputError, check_output, finished_run
    from v2i2v.sim.cosim import CoSimulation, RunConfig
    from v2i2v.sites.site import load_site

    console = Console()
    check_numbers(ctx)
    try:
        check_output(out, overwrite=True)  # the batch folder itself: not below a file
        site_list = [s.strip() for s in sites_.split(",") if s.strip()]
        for s in site_list:
            load_site(s)
        base = RunConfig(site=site_list[0], passages=passages, scenario=scenario, scenario_pedestrian=pedestrian,
                         max_sim_time_s=max_sim_time)
        jobs = jobs_for(base, site_list, [c.strip() for c in controllers.split(",") if c.strip()],
                        parse_seeds(seeds), out)
        for job in jobs:
            CoSimulation(job.config)  # validates the scenario against the site
            if not overwrite and finished_run(job.out):
                raise OutputError(f"{job.out} holds another run; pass --overwrite")
    except (ConfigError, OutputError, ValueError) as exc:
        fail(str(exc))
        return
    out.mkdir(parents=True, exist_ok=True)
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console) as progress:
        task = progress.add_task("runs", total=len(jobs))
        runs = run_batch(jobs, workers=workers, overwrite=overwrite,
                         on_done=lambda row: progress.advance(task))
    runs.to_csv(out / "runs.csv", index=False)
    table = aggregate(runs)
    table.to_csv(out / "table.csv", index=False)
    view = Table(title=f"v2i2v evaluate ({len(jobs)} runs)")
    for col in table.columns:
        view.add_column(str(col))
    for _, row in table.iterrows():
        view.add_row(*[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row])
    console.print(view)
    console.print(f"results in {out}/ (runs.csv, table.csv)")


def main() -> None:  # pragma: no cover - entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
