"""``v2i2v train``: the learning commands (a Typer sub-app registered by :mod:`v2i2v.cli`).

- ``v2i2v train offline --data data/S --epochs E --out checkpoints/offline.pt``: CQL + BC on
  the transitions of a recording (``--data`` is a transitions ``.npz`` or a ``v2i2v record`` data
  folder, whose ``transitions.npz`` is built from its recordings when missing or stale); writes the checkpoint, ``<stem>.curves.csv`` (per-epoch losses) and
  ``<stem>.curves.png`` beside it; ``--eval-episodes K`` then measures the normalized return.
- ``v2i2v train ablations --data data/S --sites campus --episodes E --minutes M --out runs/ablations``:
  the paper's four variants with the same budget and seed (:mod:`v2i2v.learn.ablations`), their
  curves on one figure and a table of episodes to convergence.
- ``v2i2v train evaluate-offline --policy P --data D --site S --episodes K [--reference random|zero]``:
  the normalized return of a checkpoint, D4RL's score (:mod:`v2i2v.learn.normalized`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Train the RSU's policy (offline CQL + BC).")

def _fail(message: str) -> None:
    typer.secho(f"error: {' '.join(str(message).split())}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code=2)


def load_transitions(data: Path, site: Optional[str] = None, console=None):
    """The transitions of ``data``: a transitions file, or a data folder (``v2i2v record``'s), whose
    ``transitions.npz`` is (re)built from its recordings when missing or stale
    (:func:`v2i2v.learn.data.dataset.transitions_for`)."""
    from v2i2v.learn.data.transitions import Transitions

    if data.is_file():
        return Transitions.load(data)
    if not data.exists():
        raise FileNotFoundError(f"{data}: no such data folder or transitions file "
                                "(make one with `v2i2v record --site S --out DATA`)")
    from v2i2v.learn.data.dataset import TRANSITIONS_FILE, transitions_for
    from v2i2v.learn.data.ind import recording_prefixes

    if (data / TRANSITIONS_FILE).is_file() and not recording_prefixes(data):
        return Transitions.load(data / TRANSITIONS_FILE)  # transitions made elsewhere, without their recordings
    if console is None:
        return transitions_for(data, site)
    with console.status(f"transitions of {data} (replayed from its recordings if needed)"):
        return transitions_for(data, site)


def _site_of(data_meta: dict, site: Optional[str]) -> Optional[str]:
    return site or data_meta.get("site")


@app.command()
def offline(
    data: Path = typer.Option(..., "--data", help="Data folder of `v2i2v record` (its transitions are built when missing) or a transitions .npz."),
    out: Path = typer.Option(Path("checkpoints/offline.pt"), "--out", help="Checkpoint to write."),
    epochs: Optional[int] = typer.Option(None, "--epochs", help="Passes over the data (default: the config's)."),
    preset: str = typer.Option("cpu", "--preset", help="Named config: cpu (default, sized for 2 cores) or paper."),
    config: Optional[Path] = typer.Option(None, "--config", help="YAML overrides of the CQL + BC config."),
    batch_size: Optional[int] = typer.Option(None, "--batch-size", help="Transitions per gradient step."),
    steps_per_epoch: Optional[int] = typer.Option(None, "--steps-per-epoch", help="Gradient steps per epoch (default: len(data) / batch)."),
    mixed_buffer: bool = typer.Option(False, "--mixed-buffer", help="Pool the manoeuvre sub-buffers (the paper's ablation)."),
    no_attention: bool = typer.Option(False, "--no-attention", help="The per-token MLP + mean pooling encoder (the paper's ablation)."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of initialisation and sampling."),
    threads: Optional[int] = typer.Option(None, "--threads", help="Torch CPU threads (default: the config's, 1)."),
    eval_episodes: int = typer.Option(0, "--eval-episodes", help="Then drive K env episodes and report the normalized return."),
    site: Optional[str] = typer.Option(None, "--site", help="Site of the data's recordings and of --eval-episodes (default: the data's)."),
) -> None:
    """Offline pre-training (CQL with twin critics + behaviour cloning) on recorded transitions."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from v2i2v.learn.cql_bc.config import load_config
    from v2i2v.learn.cql_bc.trainer import save, train, write_curves

    console = Console()
    try:
        cfg = load_config(config, preset).replace(epochs=epochs, batch_size=batch_size, seed=seed, threads=threads,
                                                   steps_per_epoch=steps_per_epoch,
                                                   mixed_buffer=True if mixed_buffer else None,
                                                   attention=False if no_attention else None)
        transitions = load_transitions(data, site, console)
        if out.exists() and out.is_dir():
            raise ValueError(f"--out {out} is a folder, not a checkpoint file")
    except (ValueError, FileNotFoundError) as exc:
        _fail(str(exc))
        return
    console.print(f"{len(transitions)} transitions from {data} ({transitions.tokens.shape[1]} tokens x "
                  f"{transitions.tokens.shape[2]} features); encoder hidden {cfg.hidden}, {cfg.heads} heads, "
                  f"{cfg.layers} layers{'' if cfg.attention else ', no attention'}; batch {cfg.batch_size}; {cfg.epochs} epochs; "
                  f"{'mixed buffer' if cfg.mixed_buffer else 'balanced manoeuvre sub-buffers'}")
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TimeRemainingColumn(), console=console) as progress:
        task = progress.add_task("CQL + BC: steps", total=None)

        def on_epoch(row: dict) -> None:
            progress.update(task, description=f"CQL + BC epoch {row['epoch']}/{cfg.epochs}: Q1 {row['q1']:.3g} "
                                              f"Q2 {row['q2']:.3g} BC {row['bc']:.3g}")

        try:
            result = train(transitions, cfg, on_step=lambda n, total: progress.update(task, completed=n, total=total),
                           on_epoch=on_epoch)
        except ValueError as exc:
            _fail(str(exc))
            return
    save(result, transitions, out)
    csv, png = out.with_suffix(".curves.csv"), out.with_suffix(".curves.png")
    write_curves(result.history, csv, png)
    last = result.history[-1]
    console.print(f"final epoch: Q1 {last['q1']:.4g} (TD {last['td1']:.4g}, conservative {last['conservative1']:.4g}), "
                  f"Q2 {last['q2']:.4g}, BC {last['bc']:.4g}, actor value {last['actor_value']:.4g}; "
                  f"{last['wall_s']:.0f} s")
    if "heldout_bc" in last:
        console.print(f"actor vs the data on {len(result.heldout_tracks)} held-out tracks: BC {last['heldout_bc']:.4g}, "
                      f"RMS error a_long {last['heldout_long_rmse']:.3g}, a_lat {last['heldout_lat_rmse']:.3g}")
    console.print(f"checkpoint {out}; curves {csv}, {png}")
    if eval_episodes > 0:
        _evaluate(out, transitions, _site_of(transitions.meta, site), eval_episodes, 0, console)


@app.command("evaluate-offline")
def evaluate_offline(
    policy: Path = typer.Option(..., "--policy", help="Checkpoint to evaluate."),
    data: Path = typer.Option(..., "--data", help="The demonstrators' transitions (file or data folder)."),
    episodes: int = typer.Option(5, "--episodes", help="Single-CAV env episodes the policy, and then the reference, drive."),
    site: Optional[str] = typer.Option(None, "--site", help="Site of the episodes (default: the data's)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the first episode."),
    reference: str = typer.Option("random", "--reference", help="Reference policy (0 %): random (uniform actions, D4RL's) or zero."),
) -> None:
    """The normalized return, D4RL's score: 100 (R_policy - R_ref) / (R_demonstrators - R_ref) [%]."""
    import torch
    from rich.console import Console

    torch.set_num_threads(1)  # one episode at a time: on this 2-core machine more threads made each ~10x slower

    try:
        transitions = load_transitions(data, site)
    except (ValueError, FileNotFoundError) as exc:
        _fail(str(exc))
        return
    _evaluate(policy, transitions, _site_of(transitions.meta, site), episodes, seed, Console(), reference)


def _evaluate(policy: Path, transitions, site: Optional[str], episodes: int, seed: int, console,
              reference: str = "random") -> None:
    from v2i2v.learn.normalized import normalized_return

    if site is None:
        _fail("the data names no site: pass --site")
    try:
        with console.status(f"{episodes} episodes each of the policy, the {reference} reference and the "
                            f"demonstrators (SUMO's drivers) on {site}"):
            result = normalized_return(policy, transitions, site, episodes, seed, reference)
    except ValueError as exc:
        _fail(str(exc))
        return
    share = f"{result.normalized:.1f} %" if result.normalized is not None else "undefined (reference = demonstrators)"
    console.print(f"normalized return {share}: policy {result.policy_mean:.4g} (mean of {episodes} episodes, ends: "
                  f"{', '.join(result.end_reasons)}); {reference} reference {result.reference_mean:.4g} (same episodes, "
                  f"ends: {', '.join(result.reference_end_reasons)}); demonstrators {result.demonstrator_mean:.4g} "
                  f"(SUMO's drivers, same episodes, ends: {', '.join(result.demonstrator_end_reasons)}); "
                  f"recorded tracks {result.recorded_mean:.4g} (mean of {result.recorded_tracks} replayed recorded "
                  f"tracks, not in the score)")
    out = policy.with_suffix(".normalized.json")
    out.write_text(json.dumps({**result.__dict__, "site": site}, indent=2))
    console.print(f"written to {out}")


@app.command()
def ablations(
    data: Path = typer.Option(..., "--data", help="Data folder of `v2i2v record` or a transitions .npz (the offline stages')."),
    sites: str = typer.Option("campus", "--sites", help="Online training sites, comma-separated."),
    episodes: int = typer.Option(300, "--episodes", help="Online episodes per variant."),
    minutes: Optional[float] = typer.Option(None, "--minutes", help="Online wall-time budget per variant: stop at the first update after it (default: none)."),
    offline_epochs: Optional[int] = typer.Option(None, "--offline-epochs", help="Offline passes over the data per pretrained variant (default: the config's)."),
    offline_steps: Optional[int] = typer.Option(None, "--offline-steps", help="Offline gradient steps per epoch (default: len(data) / batch)."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of every variant, offline and online."),
    out: Path = typer.Option(Path("runs/ablations"), "--out", help="Folder: one subfolder per variant, the figure and the table."),
    preset: str = typer.Option("cpu", "--preset", help="Named size of both stages: cpu (default) or paper."),
    offline_config: Optional[Path] = typer.Option(None, "--offline-config", help="YAML overrides of the CQL + BC config."),
    online_config: Optional[Path] = typer.Option(None, "--online-config", help="YAML overrides of the MAPPO config."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Rollout worker processes (0: in this process; default: the config's, 1)."),
    threads: Optional[int] = typer.Option(None, "--threads", help="Torch CPU threads per process (default: the configs', 1)."),
    converged_at: float = typer.Option(0.8, "--converged-at", help="Success rate of convergence (moving, over the config's success_window)."),
    variants: str = typer.Option(",".join(("full", "online-only", "no-attention", "mixed-buffer")), "--variants",
                                 help="Variants to train, comma-separated."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Train every variant again, even a finished one."),
    site: Optional[str] = typer.Option(None, "--site", help="Site of the data's recordings (default: the data's)."),
) -> None:
    """The paper's ablations: full, online-only, no-attention and mixed-buffer, with the same budget and seed."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from v2i2v.config import ConfigError
    from v2i2v.learn import ablations as abl
    from v2i2v.learn.checkpoint import CheckpointError
    from v2i2v.learn.cql_bc.config import load_config as load_offline
    from v2i2v.learn.mappo.config import load_config as load_online

    console = Console()
    try:
        if out.exists() and not out.is_dir():
            raise ValueError(f"--out {out} is a file, not a folder")
        offline_cfg = load_offline(offline_config, preset).replace(
            epochs=offline_epochs, steps_per_epoch=offline_steps, seed=seed, threads=threads)
        online_cfg = load_online(online_config, preset).replace(seed=seed, threads=threads, workers=workers)
        plan = abl.Plan(offline=offline_cfg, online=online_cfg, sites=tuple(s.strip() for s in sites.split(",") if s.strip()),
                        episodes=episodes, minutes=minutes, converged_at=converged_at,
                        variants=tuple(v.strip() for v in variants.split(",") if v.strip()))
        transitions = load_transitions(data, site, console)
    except (ValueError, ConfigError, FileNotFoundError) as exc:
        _fail(str(exc).replace("minutes must", "--minutes must").replace("episodes must", "--episodes must")
              .replace("the convergence level", "--converged-at"))
        return
    pretrained = [v for v in plan.variants if abl.VARIANTS[v].pretrain]
    steps = offline_cfg.steps_per_epoch or max(1, len(transitions) // offline_cfg.batch_size)
    console.print(f"ablations {', '.join(plan.variants)} into {out}: offline {offline_cfg.epochs} epochs x ~{steps} "
                  f"steps on {len(transitions)} transitions ({len(pretrained)} variant(s)); online "
                  f"{episodes} episodes{f' or {minutes:g} min' if minutes is not None else ''} on "
                  f"{', '.join(plan.sites)} per variant; seed {online_cfg.seed}")
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console) as progress:
        tasks: dict[str, int] = {}
        reused_ones: set[str] = set()

        def start(name: str, reused: bool) -> None:
            if reused:
                reused_ones.add(name)
            tasks[name] = progress.add_task(f"{name}: {'finished before, reused' if reused else 'starting'}",
                                            total=episodes, completed=episodes if reused else 0)

        def offline_step(name: str, n: int, total: int) -> None:
            progress.update(tasks[name], description=f"{name}: offline step {n}/{total}")

        def episode(name: str, row: dict) -> None:
            progress.update(tasks[name], completed=row["episode"],
                            description=f"{name}: online ep {row['episode']} return {row['return']:.1f} "
                                        f"SR {row['success_rate']:.2f} {row['phase']}")

        def done(name: str, row: dict) -> None:
            progress.update(tasks[name], completed=row["episodes"], total=row["episodes"],
                            description=f"{name}{' (reused)' if name in reused_ones else ''}: {row['episodes']} "
                                        f"episodes, {row['wall_min']:.1f} min, final SR {row['final_success_rate']:.2f}, "
                                        f"converged {row['converged_at_episode']}")

        try:
            rows = abl.run(plan, transitions, out, overwrite, abl.Callbacks(start, offline_step, episode, done))
        except (ValueError, CheckpointError, FileNotFoundError) as exc:
            _fail(str(exc))
            return
    console.print(abl.markdown(rows, online_cfg.success_window, converged_at), markup=False, highlight=False)
    console.print(f"figure {out / 'ablations.png'}; table {out / 'ablations.csv'}, {out / 'ablations.md'}")


from v2i2v.learn.online_cli import online as _online  # noqa: E402  (typer only; torch is imported when it runs)

app.command("online")(_online)
