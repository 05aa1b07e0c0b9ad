"""``v2i2v train online``: fine-tune the RSU's joint policy with MAPPO (paper Algorithm 2).

``v2i2v train online --init checkpoints/offline.pt --sites campus --episodes E --out
checkpoints/online.pt --workers W`` (the paper's ablations: ``--no-pretrain``, from scratch and
no ``--init``; ``--no-attention``, the MLP + mean pooling encoder) writes the checkpoint
(algorithm ``mappo``; the ``policy`` controller runs its actor), ``<stem>.episodes.csv`` (one row per episode: return, end, success
rate, phase, KL, learning rates, reward terms), ``<stem>.updates.csv`` (losses and where the time
went, per update) and ``<stem>.curves.png`` (average reward and success rate against episodes).
The command function is registered on the ``train`` sub-app by :mod:`v2i2v.learn.train_cli`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def _fail(message: str) -> None:
    typer.secho(f"error: {' '.join(str(message).split())}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code=2)


def online(
    init: Optional[Path] = typer.Option(None, "--init", help="Offline checkpoint the actor starts from (none: online only)."),
    sites: str = typer.Option("campus", "--sites", help="Training sites, comma-separated (worker i runs site i mod n)."),
    episodes: int = typer.Option(300, "--episodes", help="Episodes to train for."),
    out: Path = typer.Option(Path("checkpoints/online.pt"), "--out", help="Checkpoint to write."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Rollout worker processes, one SUMO each (0: in this process; default: the config's, 1)."),
    preset: str = typer.Option("cpu", "--preset", help="Named config: cpu (default, the offline cpu encoder) or paper."),
    config: Optional[Path] = typer.Option(None, "--config", help="YAML overrides of the MAPPO config."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of initialisation, sampling and episodes."),
    threads: Optional[int] = typer.Option(None, "--threads", help="Torch CPU threads per process (default: the config's, 1)."),
    rollout_steps: Optional[int] = typer.Option(None, "--rollout-steps", help="Decisions collected per update."),
    max_episode_s: Optional[float] = typer.Option(None, "--max-episode-s", help="Time limit of an episode [s]."),
    minutes: Optional[float] = typer.Option(None, "--minutes", help="Wall-time budget: stop at the first update after this many minutes (default: none)."),
    no_pretrain: bool = typer.Option(False, "--no-pretrain", help="Online only: the actor starts from scratch (the paper's ablation; no --init)."),
    no_attention: bool = typer.Option(False, "--no-attention", help="The per-token MLP + mean pooling encoder (the paper's ablation); an --init checkpoint must be a no-attention one."),
) -> None:
    """Online fine-tuning with attention MAPPO, the curriculum, the adaptive KL threshold and learning rate."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from v2i2v.config import ConfigError
    from v2i2v.learn.checkpoint import CheckpointError
    from v2i2v.learn.mappo.config import load_config
    from v2i2v.learn.mappo.trainer import save, train, write_curves

    console = Console()
    site_list = [s.strip() for s in sites.split(",") if s.strip()]
    try:
        if no_pretrain and init is not None:
            raise ValueError(f"--no-pretrain trains the actor from scratch, --init {init} would start it from "
                             "an offline checkpoint: give one of them")
        cfg = load_config(config, preset).replace(seed=seed, threads=threads, workers=workers,
                                                   rollout_steps=rollout_steps, max_episode_s=max_episode_s,
                                                   attention=False if no_attention else None)
        if not site_list:
            raise ValueError("--sites names no site")
        if episodes < 1:
            raise ValueError(f"--episodes must be at least 1, got {episodes}")
        if minutes is not None and not (minutes > 0 and minutes < float("inf")):
            raise ValueError(f"--minutes must be a positive finite number, got {minutes}")
        if out.exists() and out.is_dir():
            raise ValueError(f"--out {out} is a folder, not a checkpoint file")
    except (ValueError, ConfigError) as exc:
        _fail(str(exc))
        return
    console.print(f"MAPPO on {', '.join(site_list)}: {episodes} episodes, {cfg.workers} worker(s); encoder hidden "
                  f"{cfg.hidden}, {cfg.heads} heads, {cfg.layers} layers{'' if cfg.attention else ', no attention'}; "
                  f"{cfg.rollout_steps} decisions per update; "
                  f"init {init if init is not None else 'none (online only)'}")
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TimeRemainingColumn(), console=console) as progress:
        task = progress.add_task("MAPPO: episodes", total=episodes)

        def on_episode(row: dict) -> None:
            progress.update(task, completed=row["episode"],
                            description=f"ep {row['episode']} return {row['return']:.1f} SR {row['success_rate']:.2f} "
                                        f"{row['phase']} KL {row['kl']:.2g} lr {row['lr_actor']:.2g}")

        def snapshot(partial) -> None:  # an interrupted run keeps its last snapshot
            save(partial, out)
            write_curves(partial.episodes, out.with_suffix(".episodes.csv"), None, window=cfg.success_window)

        try:
            result = train(cfg, site_list, episodes, init=init, on_episode=on_episode, snapshot=snapshot,
                           time_budget_s=minutes * 60 if minutes is not None else None)
        except (ValueError, CheckpointError, FileNotFoundError) as exc:
            _fail(str(exc))
            return
    save(result, out)
    episodes_csv, updates_csv, png = (out.with_suffix(".episodes.csv"), out.with_suffix(".updates.csv"),
                                      out.with_suffix(".curves.png"))
    write_curves(result.episodes, episodes_csv, png, window=cfg.success_window)
    import pandas as pd

    pd.DataFrame(result.updates).to_csv(updates_csv, index=False)
    ups = result.updates
    roll, upd = sum(u["rollout_s"] for u in ups), sum(u["update_s"] for u in ups)
    last = result.episodes[-1]
    console.print(f"{len(result.episodes)} episodes, {len(ups)} updates in {last['wall_s']:.0f} s "
                  f"(rollout {roll:.0f} s, update {upd:.0f} s); final success rate {last['success_rate']:.2f}")
    console.print(f"checkpoint {out}; episodes {episodes_csv}; updates {updates_csv}; curves {png}")
