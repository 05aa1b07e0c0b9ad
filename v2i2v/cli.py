"""The ``v2i2v`` command line (Typer)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any, Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="v2i2v: RSU-centric cooperative driving at intersections, on SUMO.")


def fail(message: str) -> None:
    """One-line error and a non-zero exit."""
    typer.secho(f"error: {message}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code=2)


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
    site: str = typer.Option(..., "--site", help="Bundled site name (hyogo, fukuoka, tokushima, campus) or a site folder."),
    controller: str = typer.Option("rsu-fcfs", "--controller", help="Who drives the CAVs in the RSU zone."),
    passages: int = typer.Option(200, "--passages", help="CAV passages to complete."),
    seed: int = typer.Option(0, "--seed", help="Seed of SUMO and every random stream."),
    out: Path = typer.Option(Path("runs/latest"), "--out", help="Output folder."),
    scenario: Optional[str] = typer.Option(None, "--scenario", help="Scripted scenario (campus: crossing, merging)."),
    pedestrian: bool = typer.Option(True, "--pedestrian/--no-pedestrian", help="Include the scenario's scripted pedestrian."),
    delay: Optional[float] = typer.Option(None, "--delay", help="V2I delay [s], a whole number of steps (default 0.05)."),
    radius: Optional[float] = typer.Option(None, "--radius", help="RSU service radius [m] (default: the site's)."),
    step_length: float = typer.Option(0.05, "--step-length", help="Simulation step [s]."),
    decision_interval: Optional[float] = typer.Option(None, "--decision-interval", help="Controller period [s] (default 0.1, or the step if longer)."),
    jitter: float = typer.Option(0.0, "--jitter", help="V2I delay jitter, std of a half-normal extra delay [s]."),
    loss: float = typer.Option(0.0, "--loss", help="V2I loss probability [0..1)."),
    loss_model: str = typer.Option("bernoulli", "--loss-model", help="bernoulli or bursty (Gilbert-Elliott)."),
    hold: float = typer.Option(0.3, "--hold", help="Command hold time before the CAV falls back [s]."),
    warmup: float = typer.Option(0.0, "--warmup", help="CAVs departing before this time are not logged [s]."),
    max_sim_time: Optional[float] = typer.Option(None, "--max-sim-time", help="Stop after this much simulated time [s] (default 300 s per passage)."),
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
    from v2i2v.sim.cosim import EVENT_COLUMNS, PASSAGE_COLUMNS, CoSimulation, RunConfig

    console = Console()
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
                           max_sim_time_s=max_sim_time,
                           sumo_options=list(sumo_option), gui=gui,
                           perception_picture=str(out / "perception.png") if show_perception else None)
        cosim = CoSimulation(config)
        writer = RunWriter(out, overwrite=overwrite, passage_columns=PASSAGE_COLUMNS, event_columns=EVENT_COLUMNS)
    except (ConfigError, OutputError, ValueError) as exc:
        fail(str(exc))
        return
    writer.write_config(cosim.resolved())
    title = f"{cosim.site.name} / {controller}" + (f" / {scenario}" if scenario else "")
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console, transient=False) as progress:
        task = progress.add_task(f"{title}: passages", total=passages)
        try:
            result = cosim.run(writer, on_passage=lambda n: progress.update(task, completed=n))
        except (RuntimeError, ValueError) as exc:
            writer.close()
            fail(str(exc))
            return
    writer.close()
    writer.write_summary(result.summary)
    console.print(summary_table(result.summary, title))
    if result.interrupted:
        console.print(f"[yellow]interrupted: kept {len(result.passages)} finished passages in {out}[/]")
        raise typer.Exit(code=130)
    if result.summary.get("stopped_by"):
        console.print(f"[yellow]stopped by {result.summary['stopped_by']} after {len(result.passages)} passages[/]")
    if show_perception and (out / "perception.png").exists():
        console.print(f"perception picture: {out / 'perception.png'}")
    console.print(f"results in {out}/")


@app.command()
def evaluate(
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
    from v2i2v.io.results import OutputError
    from v2i2v.sim.cosim import CoSimulation, RunConfig
    from v2i2v.sites.site import load_site

    console = Console()
    try:
        site_list = [s.strip() for s in sites_.split(",") if s.strip()]
        for s in site_list:
            load_site(s)
        base = RunConfig(site=site_list[0], passages=passages, scenario=scenario, scenario_pedestrian=pedestrian,
                         max_sim_time_s=max_sim_time)
        jobs = jobs_for(base, site_list, [c.strip() for c in controllers.split(",") if c.strip()],
                        parse_seeds(seeds), out)
        for job in jobs:
            CoSimulation(job.config)  # validates the scenario against the site
            if not overwrite and (job.out / "summary.json").exists():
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
