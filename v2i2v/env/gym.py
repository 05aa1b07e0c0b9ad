"""The centralized view for the joint policy pi_c(a | o_c): a Gymnasium env over the ParallelEnv.

One source of truth: :class:`V2ICentralEnv` drives a :class:`V2IParallelEnv` and only
changes the shape of what goes in and out.

- Observation: ``{"tokens": (E, F) float32, "mask": (E,) int8, "agent_mask": (A,) int8}``,
  the centralized token set and its padding mask, plus which of the first A rows
  (the controlled CAVs, by id) are live agents this step (``A = n_cavs_max``).
- Action: a (A, 2) Box in [-1, 1]; row i is the action of the CAV in token row i, and
  rows that are not live agents (padding, a CAV leaving on this step) are ignored.
- Reward: the team reward; ``info["reward_terms"]`` holds its terms by name, and
  ``info["site"]`` the site's name.
- An action of another shape, a step before :meth:`reset` or after :meth:`close`
  is an error (libsumo holds one simulation per process: several envs side by side
  run in processes, :func:`v2i2v.env.vector.make_vector_env`).
- ``terminated`` when every CAV of the episode is through or on a collision
  (``end_on_collision``), ``truncated`` at ``max_episode_s``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from v2i2v.env.config import EnvConfig
from v2i2v.env.observation import N_FEATURES
from v2i2v.env.parallel import V2IParallelEnv
from v2i2v.sites.site import Site


class V2ICentralEnv(gym.Env):
    """Gymnasium env of the RSU's joint decision over all the CAVs it controls."""

    metadata = {"render_modes": []}

    def __init__(self, site: str | Path | Site, config: EnvConfig | None = None) -> None:
        self.parallel = V2IParallelEnv(site, config)
        self.config = cfg = self.parallel.config
        E, A = cfg.observation.max_entities, cfg.n_cavs_max
        self.max_agents = A
        self.observation_space = spaces.Dict({
            "tokens": spaces.Box(-1.0, 1.0, (E, N_FEATURES), dtype=np.float32),
            "mask": spaces.MultiBinary(E),
            "agent_mask": spaces.MultiBinary(A),
        })
        self.action_space = spaces.Box(-1.0, 1.0, (A, 2), dtype=np.float32)
        self._state = "new"  # new -> running -> closed

    def _require_running(self, what: str) -> None:
        if self._state == "closed":
            raise RuntimeError(f"{what} after close(): make a new env")
        if self._state == "new":
            raise RuntimeError(f"{what} before reset(): call reset() first")

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if self._state == "closed":
            raise RuntimeError("reset() after close(): make a new env")
        super().reset(seed=seed)
        self.parallel.reset(seed=int(self.np_random.integers(2**31 - 1)), options=options)
        self._state = "running"
        return self._obs(), self._info()

    def step(self, action: np.ndarray):
        self._require_running("step()")
        par = self.parallel
        action = np.asarray(action, dtype=np.float32)
        if action.shape != self.action_space.shape:  # a reshape would hand rows to the wrong CAVs
            raise ValueError(f"action must have shape {self.action_space.shape} (n_cavs_max, [a_long, a_lat]), "
                             f"got {action.shape}")
        o = par.last_observation
        live = set(par.agents)
        actions = {vid: action[r] for r, vid in enumerate(o.ids[: min(o.n_controlled, self.max_agents)])
                   if vid in live}
        par.step(actions)
        reward = float(sum(par.last_terms.values())) if live else 0.0
        terminated = bool(par.over and not par.truncated)
        truncated = bool(par.truncated)
        return self._obs(), reward, terminated, truncated, self._info()

    def close(self) -> None:
        self.parallel.close()
        self._state = "closed"

    def _obs(self) -> dict[str, np.ndarray]:
        par = self.parallel
        o = par.last_observation
        live = set(par.agents)
        agent_mask = np.zeros(self.max_agents, dtype=np.int8)
        for r, vid in enumerate(o.ids[: min(o.n_controlled, self.max_agents)]):
            agent_mask[r] = vid in live
        return {"tokens": o.tokens.copy(), "mask": o.mask.astype(np.int8), "agent_mask": agent_mask}

    def _info(self) -> dict[str, Any]:
        par = self.parallel
        return {"reward_terms": dict(par.last_terms), "agents": list(par.agents), "time_s": par.cosim.sim.time_s,
                "site": par.site.name, "episode_s": par.clock_s, "end_reason": par.end_reason}
