"""``v2i2v train``: the learning commands (a Typer sub-app registered by :mod:`v2i2v.cli`).

- ``v2i2v train offline --data data/S --epochs E --out checkpoints/offline.pt``: CQL + BC on
  the transitions of a recording (``--data`` is a transitions ``.npz`` or a ``v2i2v record`` data
  folder, whose ``transitions.npz`` is built from its recordings when missing or stale); writes the checkpoint, ``<stem>.curves.csv`` (per-epoch losses) and
  ``<stem>.curves.png`` beside it; ``--eval-episodes K`` then measures the normalized return.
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
                                                   mixed_buffer=True if mixed_buffer else None)
        transitions = load_transitions(data, site, console)
        if out.exists() and out.is_dir():
            raise ValueError(f"--out {out} is a folder, not a checkpoint file")
    except (ValueError, FileNotFoundError) as exc:
        _fail(str(exc))
        return
    console.print(f"{len(transitions)} transitions from {data} ({transitions.tokens.shape[1]} tokens x "
                  f"{transitions.tokens.shape[2]} features); encoder hidden {cfg.hidden}, {cfg.heads} heads, "
                  f"{cfg.layers} layers; batch {cfg.batch_size}; {cfg.epochs} epochs; "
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
    from rich.console import Console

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


from v2i2v.learn.online_cli import online as _online  # noqa: E402  (typer only; torch is imported when it runs)

app.command("online")(_online)
