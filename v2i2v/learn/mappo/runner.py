"""Rollouts: the workers' envs stepped in lockstep, one batched forward pass of the actor per
decision for all of them, and the decisions each worker collected.

Each worker is one :class:`~v2i2v.env.gym.V2ICentralEnv` in a spawned process (libsumo holds one
simulation per process, see :mod:`v2i2v.env.vector`), under gymnasium's
:class:`~gymnasium.vector.AsyncVectorEnv` with autoreset off: when a worker's episode ends, that
worker alone is reset with the next episode's options (the curriculum's phase, N_t) and seed.
``workers=0`` runs one env in this process (``SyncVectorEnv``), the same code path without the
process. Episodes are numbered in the order they start; since every worker steps in lockstep,
that order, and hence the whole run, is a function of the seed, whatever the number of workers.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
import torch
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

from v2i2v.env.config import EnvConfig
from v2i2v.env.gym import V2ICentralEnv
from v2i2v.learn.mappo.torch_impl import MAPPO, Batch, gae


@dataclass(frozen=True)
class EpisodePlan:
    """What one episode is started with."""

    index: int  # 0-based, in the order episodes start
    seed: int  # the env's reset seed
    options: dict[str, Any]  # reset options (EpisodeOptions fields)
    min_std: float  # the phase's exploration floor of the actions' std [-]
    phase: int  # curriculum phase index


@dataclass
class Episode:
    """A finished episode."""

    plan: EpisodePlan
    site: str
    decisions: int = 0
    ret: float = 0.0  # undiscounted sum of the team reward (unscaled)
    terms: dict[str, float] = field(default_factory=dict)  # summed reward terms by name
    end_reason: str = ""

    @property
    def success(self) -> bool:
        """Every CAV of the episode through, no collision, before the time limit."""
        return self.end_reason == "all_through"


@dataclass
class _Track:
    """One worker's decisions since the last update."""

    tokens: list = field(default_factory=list)
    mask: list = field(default_factory=list)
    agent_mask: list = field(default_factory=list)
    u: list = field(default_factory=list)
    log_prob: list = field(default_factory=list)
    min_std: list = field(default_factory=list)
    value: list = field(default_factory=list)
    reward: list = field(default_factory=list)
    next_value: list = field(default_factory=list)
    end: list = field(default_factory=list)
    terminal: list = field(default_factory=list)


@dataclass
class RolloutStats:
    """Where a rollout's time went [s]."""

    env_s: float = 0.0  # stepping and resetting the envs (the workers' simulation and the IPC)
    policy_s: float = 0.0  # the actor's and critic's forward passes
    decisions: int = 0  # decisions collected (all workers)


def _env(site: str, config: EnvConfig) -> V2ICentralEnv:
    return V2ICentralEnv(site, config)


class Runner:
    """The workers' envs and their episodes in progress (see the module doc)."""

    def __init__(self, sites: Sequence[str], config: EnvConfig, workers: int,
                 plan: Callable[[int], EpisodePlan]) -> None:
        if not sites:
            raise ValueError("training needs at least one site")
        n = max(workers, 1)
        self.sites = [str(sites[i % len(sites)]) for i in range(n)]
        fns = [functools.partial(_env, s, config) for s in self.sites]
        if workers == 0:
            self.venv = SyncVectorEnv(fns, autoreset_mode=AutoresetMode.DISABLED)
        else:
            self.venv = AsyncVectorEnv(fns, context="spawn", autoreset_mode=AutoresetMode.DISABLED)
        self.n = n
        self.plan = plan
        self.next_index = 0
        self.episodes: list[Episode | None] = [None] * n
        self.obs: dict[str, np.ndarray] | None = None

    def close(self) -> None:
        self.venv.close()

    def _start(self, w: int) -> None:
        """Reset worker ``w`` with the next episode's plan."""
        plan = self.plan(self.next_index)
        self.next_index += 1
        seeds: list[int | None] = [None] * self.n
        seeds[w] = plan.seed
        mask = np.zeros(self.n, dtype=bool)
        mask[w] = True
        obs, _ = self.venv.reset(seed=seeds, options={**plan.options, "reset_mask": mask})
        if self.obs is None:
            self.obs = {k: np.array(v) for k, v in obs.items()}
        for k, v in obs.items():
            self.obs[k][w] = v[w]
        self.episodes[w] = Episode(plan=plan, site=self.sites[w])

    def collect(self, algo: MAPPO, steps: int, generator: torch.Generator, reward_scale: float,
                gamma: float, lam: float, stop: Callable[[], bool] | None = None,
                on_episode: Callable[[Episode], None] | None = None) -> tuple[Batch, RolloutStats]:
        """Step every worker ``ceil(steps / workers)`` decisions (or until ``stop()``, checked after
        each finished episode), then GAE per worker; ``on_episode`` gets each finished episode."""
        stats = RolloutStats()
        t0 = time.perf_counter()
        for w in range(self.n):
            if self.episodes[w] is None:
                self._start(w)
        stats.env_s += time.perf_counter() - t0
        tracks = [_Track() for _ in range(self.n)]
        per_worker = -(-steps // self.n)
        for _ in range(per_worker):
            obs = self.obs
            floors = np.array([ep.plan.min_std for ep in self.episodes], dtype=np.float32)
            t0 = time.perf_counter()
            u, logp, value = _act(algo, obs, floors, generator)  # (W, A, 2), (W, A), (W,)
            t1 = time.perf_counter()
            next_obs, reward, term, trunc, info = self.venv.step(np.tanh(u).astype(np.float32))
            t2 = time.perf_counter()
            stats.env_s += t2 - t1
            stats.policy_s += t1 - t0
            self.obs = {k: np.array(v) for k, v in next_obs.items()}
            done = np.logical_or(term, trunc)
            cut_values = algo.value(self.obs["tokens"], self.obs["mask"], self.obs["agent_mask"]) \
                if np.any(trunc & ~term) else None
            stats.policy_s += time.perf_counter() - t2
            for w in range(self.n):
                tr, ep = tracks[w], self.episodes[w]
                tr.tokens.append(obs["tokens"][w])
                tr.mask.append(obs["mask"][w])
                tr.agent_mask.append(obs["agent_mask"][w])
                tr.u.append(u[w])
                tr.log_prob.append(logp[w])
                tr.min_std.append(floors[w])
                tr.value.append(value[w])
                tr.reward.append(float(reward[w]) * reward_scale)
                tr.end.append(bool(done[w]))
                tr.terminal.append(bool(term[w]))
                tr.next_value.append(float(cut_values[w]) if cut_values is not None and trunc[w] else 0.0)
                ep.decisions += 1
                ep.ret += float(reward[w])
                for name, values in info.get("reward_terms", {}).items():
                    if not name.startswith("_"):
                        ep.terms[name] = ep.terms.get(name, 0.0) + float(values[w])
            stats.decisions += self.n
            stopping = False
            for w in np.flatnonzero(done):
                ep = self.episodes[w]
                ep.end_reason = str(info["end_reason"][w])
                self.episodes[w] = None
                if on_episode is not None:
                    on_episode(ep)
                stopping = stop is not None and stop()
                if not stopping:
                    t0 = time.perf_counter()
                    self._start(int(w))
                    stats.env_s += time.perf_counter() - t0
            if stopping:
                break
        # bootstrap where a worker's trajectory is cut by the rollout's end
        live = [w for w in range(self.n) if self.episodes[w] is not None and tracks[w].reward and not tracks[w].end[-1]]
        if live:
            t0 = time.perf_counter()
            v = algo.value(self.obs["tokens"], self.obs["mask"], self.obs["agent_mask"])
            stats.policy_s += time.perf_counter() - t0
            for w in live:
                tracks[w].end[-1] = True
                tracks[w].next_value[-1] = float(v[w])
        return _batch(tracks, gamma, lam), stats


def _act(algo: MAPPO, obs: dict[str, np.ndarray], floors: np.ndarray, generator: torch.Generator):
    """Sample each worker's action with its own exploration floor (one forward pass when they agree)."""
    if np.all(floors == floors[0]):
        return algo.act(obs["tokens"], obs["mask"], obs["agent_mask"], float(floors[0]), generator)
    parts = [algo.act(obs["tokens"][w:w + 1], obs["mask"][w:w + 1], obs["agent_mask"][w:w + 1], float(floors[w]),
                      generator) for w in range(len(floors))]
    return tuple(np.concatenate(p) for p in zip(*parts))


def _batch(tracks: list[_Track], gamma: float, lam: float) -> Batch:
    """The workers' decisions with their GAE advantages and returns, as one :class:`Batch`."""
    cols: dict[str, list[np.ndarray]] = {k: [] for k in ("tokens", "mask", "agent_mask", "u", "log_prob", "min_std",
                                                         "advantage", "returns")}
    for tr in tracks:
        if not tr.reward:
            continue
        values = np.asarray(tr.value, dtype=np.float64)
        nxt = np.asarray(tr.next_value, dtype=np.float64)
        ends = np.asarray(tr.end)
        nxt[:-1] = np.where(ends[:-1], nxt[:-1], values[1:])  # within an episode: V of the next decision
        adv, ret = gae(np.asarray(tr.reward), values, nxt, ends, np.asarray(tr.terminal), gamma, lam)
        for k in ("tokens", "mask", "agent_mask", "u", "log_prob", "min_std"):
            cols[k].append(np.asarray(getattr(tr, k)))
        cols["advantage"].append(adv)
        cols["returns"].append(ret)
    if not cols["tokens"]:
        raise ValueError("the rollout collected no decision")
    cat = {k: np.concatenate(v) for k, v in cols.items()}
    return Batch(
        tokens=torch.from_numpy(cat["tokens"].astype(np.float32)),
        mask=torch.from_numpy(cat["mask"].astype(bool)),
        agent_mask=torch.from_numpy(cat["agent_mask"].astype(bool)),
        u=torch.from_numpy(cat["u"].astype(np.float32)),
        log_prob=torch.from_numpy(cat["log_prob"].astype(np.float32)),
        min_std=torch.from_numpy(cat["min_std"].astype(np.float32)),
        advantage=torch.from_numpy(cat["advantage"].astype(np.float32)),
        returns=torch.from_numpy(cat["returns"].astype(np.float32)),
    )
