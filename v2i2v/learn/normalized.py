"""The normalized return of an offline policy (paper: about 112 % of the demonstrators').

Definition (undiscounted, in the env's reward units, :mod:`v2i2v.env.reward`):

- demonstrators' return: for each recorded vehicle track of the transitions (a run of rows of
  one track id, up to its ``done``), the sum of its transitions' rewards (the env's reward of each step of the track replayed as a CAV under
  the RSU); their mean over the tracks;
- policy's return: the checkpoint's actor (deterministic action) drives the CAV of
  ``episodes`` single-CAV episodes of the env on the recorded site (``n_cavs`` 1, episode
  seeds ``seed, seed+1, ...``); the sum of the team reward over each episode; their mean;
- normalized return = policy's mean / demonstrators' mean (a share; x100 for %). It is
  undefined (None) when the demonstrators' mean is not positive.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from v2i2v.learn.data.transitions import Transitions


@dataclass(frozen=True)
class NormalizedReturn:
    """The policy's return against the demonstrators' (see the module doc)."""

    policy_mean: float  # mean episode return of the policy [reward units]
    policy_returns: tuple[float, ...]  # each episode's return
    demonstrator_mean: float  # mean track return of the recorded vehicles [reward units]
    demonstrator_tracks: int  # tracks averaged
    normalized: float | None  # policy_mean / demonstrator_mean (None if that is not positive)
    end_reasons: tuple[str, ...]  # each episode's env end reason


def demonstrator_returns(data: Transitions) -> np.ndarray:
    """The sum of the rewards of each recorded track, in row order (track ids may repeat across
    recordings: a track is a run of rows of one id that ends at its ``done`` or where the id changes)."""
    if len(data) == 0:
        return np.zeros(0)
    new = np.ones(len(data), dtype=bool)
    new[1:] = (data.track[1:] != data.track[:-1]) | data.done[:-1]
    return np.bincount(np.cumsum(new) - 1, weights=data.reward.astype(float))


def policy_returns(checkpoint: Path, site: str, episodes: int, seed: int = 0,
                   on_episode: Callable[[int], None] | None = None) -> tuple[list[float], list[str]]:
    """The checkpoint's actor driving single-CAV episodes of the env at ``site``: each episode's return."""
    import torch

    from v2i2v.env.config import EnvConfig
    from v2i2v.env.parallel import V2IParallelEnv
    from v2i2v.learn.checkpoint import load_checkpoint

    ckpt = load_checkpoint(checkpoint)
    actor = ckpt.actor()
    env = V2IParallelEnv(site, EnvConfig(n_cavs=1, observation=ckpt.observation,
                                         accel_mapping=ckpt.accel_mapping))  # type: ignore[arg-type]
    returns, reasons = [], []
    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=seed + k)
            total = 0.0
            while env.agents:
                acting = list(env.agents)
                first = obs[acting[0]]  # every agent sees the same token set
                with torch.inference_mode():
                    a = actor(torch.from_numpy(first["tokens"])[None],
                              torch.from_numpy(first["mask"].astype(bool))[None])[0].numpy()  # (E, 2)
                actions = {v: a[obs[v]["agent_index"]] for v in acting if obs[v]["agent_index"] < len(a)}
                obs, rewards, _, _, _ = env.step(actions)
                total += float(rewards.get(acting[0], 0.0))  # the team reward of the agents that acted
            returns.append(total)
            reasons.append(str(env.end_reason))
            if on_episode is not None:
                on_episode(k + 1)
    finally:
        env.close()
    return returns, reasons


def normalized_return(checkpoint: Path, data: Transitions, site: str, episodes: int, seed: int = 0,
                      on_episode: Callable[[int], None] | None = None) -> NormalizedReturn:
    """The policy's mean episode return over the demonstrators' mean track return (module doc)."""
    demo = demonstrator_returns(data)
    returns, reasons = policy_returns(checkpoint, site, episodes, seed, on_episode)
    demo_mean = float(demo.mean()) if len(demo) else float("nan")
    mean = float(np.mean(returns)) if returns else float("nan")
    return NormalizedReturn(policy_mean=mean, policy_returns=tuple(returns), demonstrator_mean=demo_mean,
                            demonstrator_tracks=len(demo),
                            normalized=mean / demo_mean if demo_mean > 0 else None, end_reasons=tuple(reasons))
