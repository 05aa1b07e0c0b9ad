"""The ``v2i2v`` command line (Typer)."""

from __future__ import annotations

import dataclasses
import math
import os
import re
import sys
import traceback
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
    site: Optional[str] = typer.Option(None, "--site", help="Bundled site name (hyogo, fukuoka, tokushima, campus) or a site folder (required without --config)."),
    controller: str = typer.Option("rsu-fcfs", "--controller", help="Who drives the CAVs in the RSU zone."),
    controller_option: list[str] = typer.Option([], "--controller-option", help="A setting of the controller's config, key=value (repeatable; nested keys dotted: planner.min_gap_m=3)."),
    policy: Optional[Path] = typer.Option(None, "--policy", help="Checkpoint of --controller policy (the same as --controller-option checkpoint=PATH; default: the shipped policy)."),
    shield: bool = typer.Option(False, "--shield", help="--controller policy: check every command against the stopping distance to the road users on the CAV's path, braking where it must (the same as --controller-option shield=true)."),
    config_file: Optional[Path] = typer.Option(None, "--config", help="Run from this config file (a run's config.yaml reruns it); only --out, --overwrite and --show-perception may be added."),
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

    from v2i2v.config import ConfigError
    from v2i2v.io.results import OutputError, RunWriter
    from v2i2v.sim.cosim import EVENT_COLUMNS, PASSAGE_COLUMNS, STRING_COLUMNS, CoSimulation

    check_numbers(ctx)
    if gui and not os.environ.get("DISPLAY"):
        fail("--gui needs a display (DISPLAY is not set)")
    try:
        if config_file is not None:
            config = _config_from_file(ctx, config_file, out, show_perception)
        elif site is None:
            raise ValueError("--site is required (or --config FILE)")
        else:
            config = _config_from_options(ctx.params)
        cosim = CoSimulation(config)
        writer = RunWriter(out, overwrite=overwrite, passage_columns=PASSAGE_COLUMNS, event_columns=EVENT_COLUMNS,
                           string_columns=STRING_COLUMNS)
    except (ConfigError, OutputError, ValueError) as exc:
        fail(str(exc))
        return
    _run(Console(), cosim, writer, config, out, show_perception)


def _config_from_file(ctx: typer.Context, path: Path, out: Path, show_perception: bool):
    """The RunConfig of ``--config``; an error if a run option is given beside it (edit the file)."""
    from v2i2v.sim.cosim import RunConfig

    allowed = {"config_file", "out", "overwrite", "show_perception"}
    for param in ctx.command.params:
        source = ctx.get_parameter_source(param.name)
        if param.name not in allowed and source is not None and source.name == "COMMANDLINE":
            raise ValueError(f"--config {path}: {param.opts[0]} cannot be combined with it (set it in the file)")
    config = RunConfig.from_file(path)
    picture = str(out / "perception.png") if show_perception or config.perception_picture else None
    return dataclasses.replace(config, perception_picture=picture)


def _config_from_options(p: dict[str, Any]):
    """The RunConfig of ``simulate``'s options ``p`` (typer's parameters by name)."""
    from v2i2v.channel.v2i import ChannelConfig
    from v2i2v.controllers import parse_controller_options
    from v2i2v.metrics.passage import MetricsConfig
    from v2i2v.perception import rsu_lidar
    from v2i2v.sim.cosim import RunConfig
    from v2i2v.twin.local import PerceptionConfig

    if p["loss_model"] not in ("bernoulli", "bursty"):
        raise ValueError(f"--loss-model must be bernoulli or bursty, got {p['loss_model']!r}")
    delay = p["delay"]
    if delay is not None and delay < 0:
        raise ValueError(f"--delay must be >= 0, got {delay:g} s")
    link = ChannelConfig(delay_s=0.05 if delay is None else delay, jitter_s=p["jitter"],
                         loss="none" if p["loss"] == 0 else p["loss_model"], loss_prob=p["loss"], hold_s=p["hold"])
    step = p["step_length"]
    interval = p["decision_interval"] if p["decision_interval"] is not None else max(0.1, step)
    controller = p["controller"]
    options = parse_controller_options(controller, p["controller_option"]) if p["controller_option"] else {}
    if p["policy"] is not None:  # --policy PATH: the policy controller's checkpoint
        if controller != "policy":
            raise ValueError(f"--policy is the checkpoint of --controller policy, not of {controller!r}")
        options = {**options, "checkpoint": str(p["policy"])}
    if p["shield"]:
        if controller != "policy":
            raise ValueError(f"--shield is an option of --controller policy, not of {controller!r}")
        options = {**options, "shield": True}
    if controller == "policy" and options.get("checkpoint") is None:  # the shipped policy, named in config.yaml
        from v2i2v.policies import default_policy

        options = {**options, "checkpoint": str(default_policy())}
    return RunConfig(site=p["site"], controller=controller, controller_options=options, passages=p["passages"],
                     seed=p["seed"], scenario=p["scenario"], scenario_pedestrian=p["pedestrian"], step_length_s=step,
                     decision_interval_s=interval, warmup_s=p["warmup"], radius_m=p["radius"], downlink=link,
                     uplink=ChannelConfig(delay_s=p["uplink_delay"]),
                     perception=PerceptionConfig(interval_s=p["perception_interval"],
                                                 rsu=rsu_lidar(latency_s=p["perception_latency"])),
                     max_sim_time_s=p["max_sim_time"], gridlock_s=p["gridlock_time"],
                     metrics=MetricsConfig(scope_radius_m=p["metrics_radius"]),
                     sumo_options=list(p["sumo_option"]), gui=p["gui"],
                     perception_picture=str(p["out"] / "perception.png") if p["show_perception"] else None)


def _run(console, cosim, writer, config, out: Path, show_perception: bool) -> None:
    """Run ``cosim`` into ``writer`` with a progress bar; the summary table, and the exit code of how it ended."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    controller, scenario, passages = config.controller, config.scenario, config.passages
    for line in config.warnings():
        console.print(f"[yellow]warning: {line}[/]")
    writer.write_config(cosim.resolved())
    title = f"{cosim.site.name} / {controller}" + (f" / {scenario}" if scenario else "")
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console, transient=False) as progress:
        task = progress.add_task(f"{title}: passages", total=passages)
        try:
            result = cosim.run(writer, on_passage=lambda n: progress.update(task, completed=n))
        except Exception as exc:  # no run is left in --out; what it finished stays in the work folder
            if writer.abort(traceback.format_exc()):
                fail(f"{exc} (its {len(writer.passages)} finished passages and the traceback are in "
                     f"{writer.folder}/)")
            else:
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
    delay: str = typer.Option("0.05", "--delay", help="V2I delay sweep [s], comma-separated (e.g. 0.05,0.1,0.2,0.5); each a whole number of steps."),
    loss: str = typer.Option("0", "--loss", help="V2I loss probability sweep [0..1), comma-separated."),
    loss_model: str = typer.Option("bernoulli", "--loss-model", help="bernoulli or bursty (Gilbert-Elliott)."),
    workers: int = typer.Option(2, "--workers", help="Parallel jobs (processes, or CPUs of a local Ray)."),
    backend: str = typer.Option("process", "--backend", help="process (spawned processes) or ray (Ray tasks; pip install 'v2i2v\\[ray]')."),
    address: Optional[str] = typer.Option(None, "--address", help="--backend ray: the cluster ('auto': the running one; default: a local one for the batch)."),
    policy: Optional[Path] = typer.Option(None, "--policy", help="Checkpoint of the policy controller's jobs (default: the shipped policy)."),
    shield: bool = typer.Option(False, "--shield", help="The policy controller's jobs run with the safety shield."),
    max_sim_time: Optional[float] = typer.Option(None, "--max-sim-time", help="Stop a run after this much simulated time [s] (default 300 s per passage)."),
    out: Path = typer.Option(Path("runs/eval"), "--out", help="Output folder."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Run every job again, replacing finished runs in --out."),
) -> None:
    """Batch evaluation: every site x controller x channel setting x seed, one process per job;
    a rerun skips finished jobs. Writes runs.csv, table.csv, passages.parquet, evaluate.json."""
    from rich.console import Console

    from v2i2v.config import ConfigError
    from v2i2v.evaluate import jobs_for, parse_seeds, parse_values, settings_for
    from v2i2v.evaluate_batch import plan, run_matrix
    from v2i2v.io.results import OutputError, check_output
    from v2i2v.sim.cosim import RunConfig
    from v2i2v.sites.site import load_site

    console = Console()
    check_numbers(ctx)
    try:
        if backend not in ("process", "ray"):
            raise ValueError(f"--backend must be process or ray, got {backend!r}")
        if address is not None and backend != "ray":
            raise ValueError("--address is for --backend ray")
        if loss_model not in ("bernoulli", "bursty"):
            raise ValueError(f"--loss-model must be bernoulli or bursty, got {loss_model!r}")
        if workers < 1:
            raise ValueError(f"--workers must be at least 1, got {workers}")
        check_output(out, overwrite=True)  # the batch folder itself: not below a file
        site_list = [s.strip() for s in sites_.split(",") if s.strip()]
        for s in site_list:
            load_site(s)
        base = RunConfig(site=site_list[0], passages=passages, scenario=scenario, scenario_pedestrian=pedestrian,
                         max_sim_time_s=max_sim_time)
        settings = settings_for(parse_values(delay, "--delay"), parse_values(loss, "--loss"))
        controller_list = [c.strip() for c in controllers.split(",") if c.strip()]
        if policy is not None and "policy" not in controller_list:
            raise ValueError("--policy is the checkpoint of the policy controller, which --controllers does not name")
        if shield and "policy" not in controller_list:
            raise ValueError("--shield is an option of the policy controller, which --controllers does not name")
        options = None
        if "policy" in controller_list:  # the checkpoint named in every job's config (default: the shipped one)
            from v2i2v.policies import default_policy

            options = {"policy": {"checkpoint": str(policy if policy is not None else default_policy()),
                                  **({"shield": True} if shield else {})}}
        jobs = jobs_for(base, site_list, controller_list, parse_seeds(seeds), out, settings, loss_model, options)
        todo, outcomes = plan(jobs, overwrite)
    except (ConfigError, OutputError, ValueError) as exc:
        fail(str(exc))
        return
    meta = {"command": sys.argv, "matrix": {"sites": site_list, "controllers": sorted({j.config.controller for j in jobs}),
                                            "seeds": parse_seeds(seeds), "delays_s": parse_values(delay, "--delay"),
                                            "losses": parse_values(loss, "--loss"), "loss_model": loss_model,
                                            "passages": passages}, "backend": backend, "workers": workers}
    try:
        code = run_matrix(console, jobs, todo, outcomes, out, meta, workers=workers, overwrite=overwrite,
                          backend=backend, address=address)
    except ValueError as exc:  # Ray not installed, or its cluster not reachable
        fail(str(exc))
        return
    if code:
        raise typer.Exit(code=code)


from v2i2v.learn.train_cli import app as _train_app  # noqa: E402  (torch is imported by its commands only)
app.add_typer(_train_app, name="train")

from v2i2v.learn.cli import register as _register_data  # noqa: E402  (record, transitions)
_register_data(app)

from v2i2v.report import register as _register_report  # noqa: E402  (matplotlib is imported when it runs)
_register_report(app)


def main() -> None:  # pragma: no cover - entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
