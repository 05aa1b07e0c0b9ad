"""Offline transitions from a baseline controller driving the learning env's own episodes.

``v2i2v record`` labels each decision with what a SUMO driver did, and those labels barely
depend on the scene: a driver holds its acceleration for its reaction time, and each track
is one CAV among HDVs (``v2i2v/policies/default.md``). Here a controller of the testbed (by
default ``rsu-fcfs``, the RSU's reservation baseline) is the demonstrator instead: it drives
every agent of :class:`~v2i2v.env.parallel.V2IParallelEnv`'s episodes (N CAVs arriving
together, N ~ U{1..N_max}, the env's conditions), through the same V2I channel, and every
command it sends becomes a label.

For each decision and each agent the env has (the *ego*), one transition:

- x: the agent's observation (the env's, what the policy would get), its token moved to row
  0; every controlled row labelled with the action of its CAV (``Transitions.labels``);
- a: the normalised ``[a_long, a_lat]`` of the demonstrator's command, through the inverse of
  the codec's mapping (:func:`action_of`; the command's acceleration clipped to what an action
  can ask for);
- r: the env's team reward of that step (its smoothness term from the labels, since the env
  only sees the actions it is given);
- x': the agent's next observation; done when the agent's episode ends (it left the area,
  arrived or collided, or the episode ended).

A decision where the demonstrator sent an agent no command (rare: the controller had not
reached it yet) gives no transition, and is counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from v2i2v.codec.observation import FEATURES, Observation
from v2i2v.controllers.base import Command, Controller
from v2i2v.env.actions import ExternalController
from v2i2v.env.reward import reward_terms
from v2i2v.learn.data.replay import inverse_accel
from v2i2v.learn.data.transitions import ALL_ARRAYS, MANEUVERS, Transitions, stacked
from v2i2v.world import RoadUsers


class Demonstrator(ExternalController):
    """The env's controller that asks another controller for its commands and keeps the ones of
    the current env step (``issued``; the caller clears it before each step). ``drive``: the
    CAVs get them; False: they get the env's (a learner's) commands, and the other controller's
    are only labels (DAgger's expert)."""

    takes_over = True

    def __init__(self, inner: Controller, drive: bool = True) -> None:
        super().__init__()
        if not inner.takes_over:
            raise ValueError(f"controller {inner.name!r} does not take over the CAVs in the zone, so it "
                             "sends no commands to learn from (use rsu-fcfs)")
        self.inner = inner
        self.drive = drive
        self.name = f"demonstrator:{inner.name}"
        self.issued: dict[str, Command] = {}

    def reset(self, ctx) -> None:
        super().reset(ctx)
        self.inner.reset(ctx)

    @property
    def planner_params(self):
        return self.inner.planner_params

    def stats(self) -> dict[str, Any]:
        return self.inner.stats()

    def act(self, view: RoadUsers, controlled: Sequence[str]) -> dict[str, Command]:
        commands = self.inner.act(view, controlled)
        for vid, cmd in commands.items():
            self.issued.setdefault(vid, cmd)  # the first decision of the env step: the one on its observation
        return commands if self.drive else super().act(view, controlled)


def action_of(cmd: Command, accel_mps2: float, emergency_decel_mps2: float, lefthand: bool,
              mapping: str = "piecewise") -> np.ndarray:
    """The normalised ``[a_long, a_lat]`` whose command (:meth:`v2i2v.codec.Codec.command`) is ``cmd``."""
    a_long = float(inverse_accel(cmd.accel_mps2, accel_mps2, emergency_decel_mps2, mapping))
    a_lat = float(np.clip(cmd.lateral if lefthand else -cmd.lateral, -1.0, 1.0))
    return np.array([a_long, a_lat], dtype=np.float32)


@dataclass
class DemoReport:
    """What a demonstration run gave."""

    episodes: int = 0
    transitions: int = 0
    labelled_rows: int = 0
    unlabelled: int = 0  # agent decisions the demonstrator sent no command for (no transition)
    end_reasons: dict[str, int] = field(default_factory=dict)  # episode end reason -> count
    cavs: list[int] = field(default_factory=list)  # N of each episode
    successes: int = 0  # episodes every CAV went through without a collision

    def summary(self) -> dict[str, Any]:
        return {"episodes": self.episodes, "transitions": self.transitions, "labelled_rows": self.labelled_rows,
                "unlabelled_decisions": self.unlabelled, "end_reasons": dict(self.end_reasons),
                "success_rate": self.successes / self.episodes if self.episodes else None,
                "mean_cavs": float(np.mean(self.cavs)) if self.cavs else None}


def _ego_first(obs: dict[str, Any], labels: dict[int, tuple[np.ndarray, int]]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(tokens, mask, row labels, row tracks) of an agent's env observation with its row first
    (the other rows in their order); ``labels``: row -> (action, track id)."""
    tokens, mask, r = obs["tokens"], obs["mask"].astype(bool), int(obs["agent_index"])
    rows = np.arange(len(mask))
    order = np.r_[r, np.delete(rows, r)] if r < len(mask) else rows  # E: the agent is not in it
    out = np.zeros((len(order), 2), dtype=np.float32)
    track = np.full(len(order), -1, dtype=np.int64)
    for new, old in enumerate(order):
        if int(old) in labels:
            out[new], track[new] = labels[int(old)]
    return tokens[order], mask[order], out, track


def demonstrate(site: str | Path, controller: str = "rsu-fcfs", episodes: int = 50, seed: int = 0,
                env_config=None, controller_config: Any = None,
                on_episode: Callable[[int, DemoReport], None] | None = None,
                learner: Callable[[dict], np.ndarray] | None = None) -> tuple[Transitions, DemoReport]:
    """``controller`` driving ``episodes`` env episodes (seeds ``seed``, ``seed+1``, ...) at ``site``.

    ``learner`` (an agent's observation -> its action): DAgger's data instead. The learner drives
    the agents, and ``controller`` labels each decision with the command it would have sent
    from that state (it plans as if in charge; its commands are not sent). The reward and next
    observation are then those of the learner's action, not of the label."""
    from v2i2v.controllers import make_controller
    from v2i2v.env.config import EnvConfig
    from v2i2v.env.parallel import V2IParallelEnv

    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    demo = Demonstrator(make_controller(controller, controller_config), drive=learner is None)
    cfg = env_config if env_config is not None else EnvConfig()
    env = V2IParallelEnv(site, cfg, controller=demo)
    cav, lefthand, mapping = env.site.config.cav, env.codec.lefthand, cfg.accel_mapping
    rcfg = cfg.reward
    report = DemoReport()
    out: dict[str, list] = {k: [] for k in ALL_ARRAYS}
    ids: dict[tuple[int, str], int] = {}
    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=seed + k)
            report.cavs.append(len(env.episode_cavs))
            prev: dict[str, np.ndarray] = {}
            while env.agents:
                acting = list(env.agents)
                before: Observation = env.last_observation  # what the acting agents observed
                demo.issued = {}
                nxt, rewards, terminations, truncations, _ = env.step(
                    {v: (None if learner is None else learner(obs[v])) for v in acting})
                actions = {v: action_of(demo.issued[v], cav.accel_mps2, cav.emergency_decel_mps2, lefthand, mapping)
                           for v in acting if v in demo.issued}
                deltas = [actions[v] - prev[v] for v in actions if v in prev]
                prev.update(actions)
                smooth = 0.0 if learner is not None else reward_terms(  # the env scores a learner's own
                    rcfg, success=False, advanced_m=[], pair_ttc=np.zeros(0), collisions=0,
                    action_deltas=np.array(deltas).reshape(-1, 2))["smooth"]
                track = {v: ids.setdefault((k, v), len(ids)) for v in acting}
                labels = {r: (actions[v], track[v]) for r, v in enumerate(before.ids[:before.n_controlled])
                          if v in actions}
                for v in acting:
                    if v not in actions:
                        report.unlabelled += 1
                        continue
                    tokens, mask, row_labels, row_tracks = _ego_first(obs[v], labels)
                    tokens2, mask2, _, _ = _ego_first(nxt[v], {})
                    for name, value in (("tokens", tokens), ("mask", mask), ("action", actions[v]),
                                        ("reward", rewards[v] + smooth), ("next_tokens", tokens2),
                                        ("next_mask", mask2), ("done", terminations[v] or truncations[v]),
                                        ("maneuver", MANEUVERS.index(env.placements[v].route.maneuver)),
                                        ("track", track[v]), ("labels", row_labels), ("label_track", row_tracks)):
                        out[name].append(value)
                    report.labelled_rows += int((row_tracks >= 0).sum())
                    report.transitions += 1
                obs = {**obs, **nxt}
            report.episodes += 1
            reason = str(env.end_reason)
            report.end_reasons[reason] = report.end_reasons.get(reason, 0) + 1
            report.successes += int(env.succeeded)
            if on_episode is not None:
                on_episode(k, report)
    finally:
        env.close()
    meta = {"features": [f.name for f in FEATURES], "scales": [float(f.scale) for f in FEATURES],
            "site": env.site.name,
            "source": f"v2i2v demonstrate --site {env.site.name} --controller {controller} "
                      f"--episodes {episodes} --seed {seed}" + (" (DAgger: a learner drove)" if learner else ""),
            "dagger": learner is not None, "demonstrations": report.summary()}
    return stacked(out, cfg.observation.max_entities, len(FEATURES), meta, row_labels=True), report
