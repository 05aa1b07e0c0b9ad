"""Online fine-tuning loop (paper Algorithm 2): rollouts in the workers, GAE, the PPO update, then
the KL threshold and the learning rates from the curriculum; per-episode rows, curves, checkpoint.

:func:`train` is what ``v2i2v train online`` and the tests call. With ``init`` (an offline
checkpoint of :mod:`v2i2v.learn.cql_bc`), the actor starts from its weights (encoder and head;
sizes that differ from the MAPPO config's are a :class:`CheckpointError`), and the envs use the
checkpoint's observation/action codec. :func:`write_curves` writes the per-episode CSV and the
paper's curves (average reward and success rate against episodes) as a PNG.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import torch

from v2i2v.codec.observation import N_FEATURES, ObservationConfig
from v2i2v.config import to_dict
from v2i2v.env.config import EnvConfig
from v2i2v.learn.checkpoint import CheckpointError, Checkpoint, load_checkpoint, load_module, save_checkpoint
from v2i2v.learn.curves import save_figure, write_log
from v2i2v.learn.mappo.config import MAPPOConfig, config_from_dict
from v2i2v.learn.mappo.curriculum import PHASES, Curriculum
from v2i2v.learn.mappo.runner import Episode, EpisodePlan, Runner
from v2i2v.learn.mappo.torch_impl import MAPPO, MAPPOLoss
from v2i2v.learn.nets import NetConfig

SEED_STRIDE = 100_003
"""Episode k of a run with seed s resets its env with seed s * SEED_STRIDE + k."""


@dataclass
class TrainResult:
    """A finished training run."""

    algo: MAPPO
    env: EnvConfig  # the episodes' env config (its codec: observation and accel mapping)
    sites: list[str]
    episodes: list[dict[str, Any]]  # one row per finished episode (see :func:`train`)
    updates: list[dict[str, Any]]  # one row per PPO update: losses, KL, lrs and where the time went
    init: str | None  # the offline checkpoint the actor started from
    data_fingerprint: str | None  # its data's fingerprint


def net_config(config: MAPPOConfig, observation: ObservationConfig) -> NetConfig:
    """The encoder sizes of ``config`` over ``observation``'s tokens."""
    return NetConfig(n_features=N_FEATURES, max_entities=observation.max_entities, hidden=config.hidden,
                     heads=config.heads, layers=config.layers, dropout=config.dropout, attention=config.attention)


def check_init(ckpt: Checkpoint, config: MAPPOConfig) -> None:
    """CheckpointError when the offline encoder's sizes are not the MAPPO config's."""
    theirs = (ckpt.net.hidden, ckpt.net.heads, ckpt.net.layers, ckpt.net.attention)
    ours = (config.hidden, config.heads, config.layers, config.attention)
    if theirs != ours:
        raise CheckpointError(f"{ckpt.path}: the offline actor has hidden {theirs[0]}, {theirs[1]} heads, "
                              f"{theirs[2]} layers, attention {theirs[3]}; the MAPPO config asks for hidden "
                              f"{ours[0]}, {ours[1]} heads, {ours[2]} layers, attention {ours[3]} "
                              "(pick the matching --preset)")


def make_algo(config: MAPPOConfig, observation: ObservationConfig, init: Checkpoint | None = None) -> MAPPO:
    """Actor and critic seeded by ``config.seed``; with ``init``, the actor holds its weights."""
    torch.manual_seed(config.seed)
    algo = MAPPO(config, net_config(config, observation), n_agents=config.n_cavs_max)
    if init is not None:
        check_init(init, config)
        load_module(algo.actor, init, "actor")
    return algo


def train(config: MAPPOConfig, sites: Sequence[str], episodes: int, init: Path | None = None,
          env: dict[str, Any] | None = None,
          on_episode: Callable[[dict[str, Any]], None] | None = None,
          on_update: Callable[[dict[str, Any]], None] | None = None,
          snapshot: Callable[["TrainResult"], None] | None = None, snapshot_every: int = 10,
          time_budget_s: float | None = None) -> TrainResult:
    """Fine-tune for ``episodes`` finished episodes on ``sites`` (worker i runs sites[i % len]).

    ``env``: EnvConfig overrides (the config's n_cavs_max and max_episode_s, and the init
    checkpoint's codec, are set here; its ``reward`` is ``config.reward`` unless ``env`` gives one). ``on_episode(row)`` after each episode, ``on_update(row)``
    after each update, ``snapshot(result so far)`` after every ``snapshot_every`` updates (so a long
    run that is stopped keeps its last snapshot). With ``time_budget_s``, training also ends at the
    first update after that much wall time."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    torch.set_num_threads(config.threads)
    ckpt = load_checkpoint(init) if init is not None else None
    if ckpt is not None:
        check_init(ckpt, config)
    env_kwargs = dict(env or {})
    env_kwargs.setdefault("reward", config.reward)  # the training reward, unless ``env`` names its own
    if ckpt is not None:
        env_kwargs.update(observation=ckpt.observation, accel_mapping=ckpt.accel_mapping)
    env_cfg = EnvConfig.from_kwargs(**{**env_kwargs, "n_cavs_max": config.n_cavs_max,
                                       "max_episode_s": config.max_episode_s})
    algo = make_algo(config, env_cfg.observation, ckpt)
    sample_gen = torch.Generator().manual_seed(config.seed + 1)
    update_gen = torch.Generator().manual_seed(config.seed + 2)
    rng = np.random.default_rng([config.seed, 7])
    curriculum = Curriculum(config)

    def plan(index: int) -> EpisodePlan:
        params = curriculum.params(index)
        options = {"n_cavs": int(rng.integers(1, config.n_cavs_max + 1)), "arrival_spread_s": params.arrival_spread_s,
                   "hdv_density": params.hdv_density, "careless_share": params.careless_share}
        return EpisodePlan(index=index, seed=(config.seed * SEED_STRIDE + index) % 2**31,
                           options={k: v for k, v in options.items() if v is not None},
                           min_std=params.min_std, phase=curriculum.phase(index))

    rows: list[dict[str, Any]] = []
    updates: list[dict[str, Any]] = []
    state = {"kl": 0.0, "delta": curriculum.kl_threshold(0), "lr_actor": config.actor_lr,
             "lr_critic": config.critic_lr}
    start = time.perf_counter()

    def finished(ep: Episode) -> None:
        curriculum.record(ep.success)
        row = {"episode": len(rows) + 1, "site": ep.site, "seed": ep.plan.seed, "n_cavs": ep.plan.options["n_cavs"],
               "phase": PHASES[ep.plan.phase], "decisions": ep.decisions, "return": ep.ret,
               "end_reason": ep.end_reason, "success": ep.success, "success_rate": curriculum.success_rate,
               **state, **{f"reward/{k}": v for k, v in sorted(ep.terms.items())},
               "wall_s": time.perf_counter() - start}
        rows.append(row)
        if on_episode is not None:
            on_episode(row)

    def result() -> TrainResult:
        return TrainResult(algo=algo, env=env_cfg, sites=list(sites), episodes=list(rows), updates=list(updates),
                           init=str(init) if init is not None else None,
                           data_fingerprint=ckpt.data_fingerprint if ckpt is not None else None)

    def done() -> bool:
        return len(rows) >= episodes or (time_budget_s is not None and time.perf_counter() - start >= time_budget_s)

    runner = Runner(list(sites), env_cfg, config.workers, plan)
    try:
        while not done():
            phase, delta = curriculum.phase(len(rows)), curriculum.kl_threshold(len(rows))
            t0 = time.perf_counter()
            batch, stats = runner.collect(algo, config.rollout_steps, sample_gen, config.reward_scale, config.gamma,
                                          config.gae_lambda, stop=done, on_episode=finished)
            t1 = time.perf_counter()
            loss: MAPPOLoss = algo.update(batch, delta, update_gen)
            t2 = time.perf_counter()
            lr_actor, lr_critic = curriculum.lr(config.actor_lr), curriculum.lr(config.critic_lr)
            algo.set_lr(lr_actor, lr_critic)
            state.update(kl=loss.kl, delta=delta, lr_actor=lr_actor, lr_critic=lr_critic)
            row = {"update": len(updates) + 1, "episodes": len(rows), "decisions": len(batch),
                   "phase": PHASES[phase], "delta": delta, "success_rate": curriculum.success_rate,
                   "lr_actor": lr_actor, "lr_critic": lr_critic, **{f"loss/{k}": v for k, v in
                                                                     dataclasses.asdict(loss).items()},
                   "rollout_s": t1 - t0, "rollout_env_s": stats.env_s, "rollout_policy_s": stats.policy_s,
                   "update_s": t2 - t1, "wall_s": t2 - start}
            updates.append(row)
            if on_update is not None:
                on_update(row)
            if snapshot is not None and len(updates) % snapshot_every == 0:
                snapshot(result())
    finally:
        runner.close()
    return result()


def save(result: TrainResult, path: Path) -> Path:
    """The actor and critic as a ``mappo`` checkpoint (the ``policy`` controller runs its actor)."""
    algo = result.algo
    return save_checkpoint(
        path, algorithm="mappo", config=algo.config, net=algo.net, modules=algo.modules(),
        observation=result.env.observation, accel_mapping=result.env.accel_mapping,
        data_fingerprint=result.data_fingerprint, seed=algo.config.seed,
        extra={"episodes": _plain(result.episodes), "updates": _plain(result.updates), "sites": result.sites,
               "init": result.init, "env": to_dict(result.env)},
    )


def load(path: Path) -> MAPPO:
    """A ``mappo`` checkpoint's actor and critic, with its config (CheckpointError otherwise)."""
    ckpt = load_checkpoint(path)
    if ckpt.algorithm != "mappo":
        raise CheckpointError(f"{path}: a {ckpt.algorithm} checkpoint, not a mappo one")
    config = config_from_dict(ckpt.config, source=f"{path}: config")
    algo = MAPPO(config, ckpt.net, n_agents=config.n_cavs_max)
    load_module(algo.actor, ckpt, "actor")
    load_module(algo.critic, ckpt, "critic")
    algo.actor.eval()
    algo.critic.eval()
    return algo


def _plain(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows of plain Python scalars (a checkpoint loads with ``weights_only``)."""
    return [{k: (v.item() if isinstance(v, np.generic) else v) for k, v in r.items()} for r in rows]


def write_curves(rows: list[dict[str, Any]], csv_path: Path, png_path: Path | None = None,
                 window: int = 20) -> None:
    """Per-episode rows as CSV and, with ``png_path``, the average reward and the success rate
    (both over a sliding ``window`` of episodes) against episodes, phase changes marked."""
    frame, plt = write_log(rows, csv_path, png_path)
    if plt is None:
        return

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    x = frame["episode"]
    axes[0].plot(x, frame["return"], alpha=0.3, label="episode return")
    axes[0].plot(x, frame["return"].rolling(window, min_periods=1).mean(), label=f"mean of {window}")
    axes[0].set_title("average reward")
    axes[1].plot(x, frame["success"].astype(float).rolling(window, min_periods=1).mean(), label=f"over {window}")
    axes[1].set_ylim(-0.05, 1.05)
    axes[1].set_title("success rate")
    changes = x[frame["phase"] != frame["phase"].shift()].iloc[1:]
    for ax in axes:
        for e in changes:
            ax.axvline(e, color="grey", linestyle=":", linewidth=1)
    save_figure(fig, axes, png_path, "episode")
