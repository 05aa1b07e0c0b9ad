"""The normalized return of an offline policy (paper: about 112 % of the demonstrators').

D4RL's normalized score, which stays meaningful when returns are negative (the env's are, on
average: its safety term costs more than the progress term earns)::

    normalized = 100 * (R_policy - R_reference) / (R_demonstrators - R_reference)   [%]

0 % is the reference policy, 100 % the demonstrators; above 100 % beats them. All returns are
undiscounted sums of the env's team reward (:mod:`v2i2v.env.reward`, the paper's coefficients).

- R_policy: the checkpoint's actor (deterministic action ``tanh(mean)``, the CAV's own token
  row) drives the CAV of ``episodes`` single-CAV episodes of the env on the site (``n_cavs`` 1,
  episode seeds ``seed, seed+1, ...``); the mean of their returns.
- R_reference: the SAME episodes (the same seeds give the same warm traffic state, placement
  and draws up to the first action) driven by a reference policy: ``random`` (D4RL's: uniform
  actions in [-1, 1]^2, from ``seed``) or ``zero`` (``[0, 0]``: hold speed, keep lateral).
- R_demonstrators: the SAME episodes driven by the demonstrators, SUMO's own driver model
  with the site's HDV driver parameters (the drivers of the recording): the env runs with a
  controller that does not take over (:class:`~v2i2v.env.actions.SumoDrivers`), so each CAV
  cruises its approach as in the other two and SUMO drives it from the service area on; the
  env still scores each of its decisions with the same reward from the ground truth. They
  send no actions, so their action-smoothness term is 0.
- R_recorded (a second, labelled figure, not in the score): the recorded drivers' own return on
  the recorded traffic: for each vehicle track of the transitions (a run of rows of one track
  id, up to its ``done``) the sum of its transitions' rewards (the env's reward of each decision
  of the track replayed as a CAV under the RSU, success bonus included), their mean.

``normalized`` is None when R_demonstrators equals R_reference (no scale).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Literal

import numpy as np

from v2i2v.learn.data.transitions import Transitions

Reference = Literal["random", "zero"]
REFERENCES = ("random", "zero")
DEMONSTRATOR_SOURCE = ("the same env episodes (seeds, options) with the CAVs driven by SUMO's driver model "
                       "(the site's HDV parameters) from the service area on, no takeover")
RECORDED_SOURCE = ("replayed recorded tracks (the recording's own traffic, not the env episodes): "
                   "mean over tracks of the summed env reward from takeover to hand-back")


@dataclass(frozen=True)
class NormalizedReturn:
    """The policy's return between a reference policy's and the demonstrators' (see the module doc)."""

    normalized: float | None  # 100 (R_policy - R_reference) / (R_demonstrators - R_reference) [%]
    policy_mean: float  # R_policy, mean episode return of the policy [reward units]
    policy_returns: tuple[float, ...]  # each episode's return
    end_reasons: tuple[str, ...]  # each policy episode's env end reason
    reference: str  # the reference policy: random or zero
    reference_mean: float  # R_reference, on the same episodes [reward units]
    reference_returns: tuple[float, ...]  # each episode's return
    reference_end_reasons: tuple[str, ...]  # each reference episode's env end reason
    demonstrator_mean: float  # R_demonstrators, SUMO's drivers on the same episodes [reward units]
    demonstrator_returns: tuple[float, ...]  # each episode's return
    demonstrator_end_reasons: tuple[str, ...]  # each demonstrator episode's env end reason
    demonstrator_source: str  # what the demonstrators' return is computed on
    recorded_mean: float  # R_recorded, mean replayed return of the recorded tracks (not in the score) [reward units]
    recorded_tracks: int  # tracks averaged
    recorded_source: str  # what the recorded tracks' return is computed on
    episodes: int  # env episodes of each policy [-]
    seed: int  # seed of the first episode [-]


def normalized_score(policy: float, reference: float, demonstrators: float) -> float | None:
    """100 (policy - reference) / (demonstrators - reference) [%]; None where the last two are equal."""
    scale = demonstrators - reference
    if not np.isfinite(scale) or abs(scale) < 1e-9:
        return None
    return float(100.0 * (policy - reference) / scale)


def demonstrator_returns(data: Transitions) -> np.ndarray:
    """R_recorded's parts: the sum of the rewards of each recorded track, in row order (track ids
    may repeat across recordings: a track is a run of rows of one id that ends at its ``done`` or
    where the id changes)."""
    if len(data) == 0:
        return np.zeros(0)
    new = np.ones(len(data), dtype=bool)
    new[1:] = (data.track[1:] != data.track[:-1]) | data.done[:-1]
    return np.bincount(np.cumsum(new) - 1, weights=data.reward.astype(float))


Act = Callable[[dict], "np.ndarray | None"]
"""A driver of the env's agents: an agent's observation -> its action [a_long, a_lat] (None: none)."""


def episode_returns(site: str, act: Act | None, episodes: int, seed: int = 0, env_config=None,
                    on_episode: Callable[[int], None] | None = None) -> tuple[list[float], list[str]]:
    """``act`` driving single-CAV episodes ``seed, seed+1, ...`` of the env at ``site``: each
    episode's return and end reason. ``act`` None: the demonstrators (SUMO's drivers, no
    takeover, :class:`~v2i2v.env.actions.SumoDrivers`) drive the same episodes."""
    from v2i2v.env.actions import SumoDrivers
    from v2i2v.env.config import EnvConfig
    from v2i2v.env.parallel import V2IParallelEnv

    env = V2IParallelEnv(site, env_config if env_config is not None else EnvConfig(n_cavs=1),
                         controller=SumoDrivers() if act is None else None)
    if act is None:
        act = lambda o: None  # noqa: E731  (the env ignores actions without a takeover)
    returns, reasons = [], []
    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=seed + k)
            total = 0.0
            while env.agents:
                acting = list(env.agents)
                obs, rewards, _, _, _ = env.step({v: act(obs[v]) for v in acting})
                total += float(rewards.get(acting[0], 0.0))  # the team reward of the agents that acted
            returns.append(total)
            reasons.append(str(env.end_reason))
            if on_episode is not None:
                on_episode(k + 1)
    finally:
        env.close()
    return returns, reasons


def actor_driver(checkpoint: Path) -> tuple[Act, object]:
    """The checkpoint's deterministic actor as an :data:`Act`, and the env config it needs."""
    import torch

    from v2i2v.env.config import EnvConfig
    from v2i2v.learn.checkpoint import load_checkpoint

    ckpt = load_checkpoint(checkpoint)
    actor = ckpt.actor()

    def act(o: dict) -> np.ndarray:
        row = int(o["agent_index"])
        if row >= len(o["mask"]):
            return np.zeros(2)  # its CAV left the view (final step): nothing to decide
        with torch.inference_mode():
            out = actor(torch.from_numpy(o["tokens"])[None], torch.from_numpy(o["mask"].astype(bool))[None])
        return out[0, row].numpy()

    return act, EnvConfig(n_cavs=1, observation=ckpt.observation, accel_mapping=ckpt.accel_mapping)  # type: ignore[arg-type]


def reference_driver(kind: str, seed: int) -> Act:
    """The reference policy ``kind``: uniform random actions (seeded) or zero actions."""
    if kind not in REFERENCES:
        raise ValueError(f"reference must be one of {', '.join(REFERENCES)}, got {kind!r}")
    if kind == "zero":
        return lambda o: np.zeros(2)
    rng = np.random.default_rng([seed, 17])
    return lambda o: rng.uniform(-1.0, 1.0, size=2)


def normalized_return(checkpoint: Path, data: Transitions, site: str, episodes: int, seed: int = 0,
                      reference: str = "random",
                      on_episode: Callable[[int], None] | None = None) -> NormalizedReturn:
    """The policy's normalized return (module doc): its episodes, the reference's and the
    demonstrators' on the same episodes, and the recorded tracks' return beside them.
    ``on_episode`` is called with 1..episodes after each episode of each of the three."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    ref_act = reference_driver(reference, seed)
    recorded = demonstrator_returns(data)
    act, env_config = actor_driver(checkpoint)
    returns, reasons = episode_returns(site, act, episodes, seed, env_config, on_episode)
    ref_returns, ref_reasons = episode_returns(site, ref_act, episodes, seed, env_config, on_episode)
    demo_returns, demo_reasons = episode_returns(site, None, episodes, seed, env_config, on_episode)
    mean, ref_mean, demo_mean = float(np.mean(returns)), float(np.mean(ref_returns)), float(np.mean(demo_returns))
    return NormalizedReturn(
        normalized=normalized_score(mean, ref_mean, demo_mean), policy_mean=mean, policy_returns=tuple(returns),
        end_reasons=tuple(reasons), reference=reference, reference_mean=ref_mean,
        reference_returns=tuple(ref_returns), reference_end_reasons=tuple(ref_reasons),
        demonstrator_mean=demo_mean, demonstrator_returns=tuple(demo_returns),
        demonstrator_end_reasons=tuple(demo_reasons), demonstrator_source=DEMONSTRATOR_SOURCE,
        recorded_mean=float(recorded.mean()) if len(recorded) else float("nan"), recorded_tracks=len(recorded),
        recorded_source=RECORDED_SOURCE, episodes=episodes, seed=seed)
