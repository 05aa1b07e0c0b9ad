"""The RSU's local digital twin as a PettingZoo ParallelEnv: one agent per CAV under RSU control.

An episode (:meth:`V2IParallelEnv.reset`) restarts SUMO, spawns N CAVs on the site's
CAV routes among the background HDVs, pedestrians and cyclists of the site's demand
(N from ``options={"n_cavs": N}``, else the config's ``n_cavs``, else N ~ U{1..N_max}),
and runs the simulation on until the first CAV enters the RSU's service area.

- Agents: the episode's CAVs while the RSU controls them. An agent appears in the
  decision its CAV is taken over and leaves, with termination True, when it is
  handed back (left the service area), arrives or collides; on the time limit every
  live agent gets truncation True. Agent ids are the vehicle ids. ``possible_agents``
  are the episode's CAVs, known once :meth:`reset` has spawned them (empty before).
  A CAV never becomes an agent twice: should it re-enter the area it gets no
  commands and the co-simulation's stale-command fallback (comfortable braking)
  drives it.
- Step: the actions become :class:`~v2i2v.controllers.base.Command` s that the
  co-simulation sends over the V2I downlink (``delay_s`` later they are applied with
  ``setAcceleration``), then the simulation runs one decision interval. A live
  agent without an action gets no command (the same fallback once its last command
  is stale). When no agent is left but some CAV of the episode has yet to arrive,
  the simulation runs on inside the same step until one is taken over or the
  episode ends, so an episode never has an empty agent list before its end.
- Observation of every agent: the centralized token set of the whole scene,
  ``{"tokens": (E, F) float32, "mask": (E,) int8, "agent_index": int}``, where
  ``agent_index`` is the row of the agent's own token (E if its CAV left the view, on
  its final step after an arrival or collision). Every agent returned by a step has
  a controlled-CAV token, leaving agents included.
  :meth:`state` is the same token matrix, for a centralized critic.
- Reward: the team reward of :mod:`v2i2v.env.reward`, the same for every agent that
  acted in the decision (0 for an agent that only appeared in it); its terms, by
  name, are in each agent's ``info["reward_terms"]``. It is computed from the
  simulation's ground truth (progress along the route, TTCs, SUMO's collisions),
  while the observation holds what the RSU perceives (``cosim.view()``).
- The episode ends when every CAV of the episode is through (handed back or
  arrived), on a collision involving one of them (``end_on_collision``) or at
  ``max_episode_s`` (truncation).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from v2i2v.channel.v2i import ChannelConfig
from v2i2v.controllers.base import Command
from v2i2v.env.actions import ExternalController, accel_of, is_lefthand, lane_change_of, lateral_intent
from v2i2v.env.config import EnvConfig
from v2i2v.env.observation import N_FEATURES, Observation, distance_to_destination, observe
from v2i2v.env.paths import SiteGeometry, signal_states
from v2i2v.env.reward import TERMS, pair_ttcs, reward_terms
from v2i2v.sim.cosim import CoSimulation, RunConfig
from v2i2v.sim.demand import CAV_TYPE
from v2i2v.sites.site import Site, load_site
from v2i2v.twin.local import PerceptionConfig

TIME_EPS_S = 1e-6


class V2IParallelEnv(ParallelEnv):
    """PettingZoo ParallelEnv of the CAVs the RSU controls at one site (see the module doc)."""

    metadata = {"name": "v2i2v_parallel_v0", "render_modes": []}

    def __init__(self, site: str | Path | Site, config: EnvConfig | None = None) -> None:
        self.config = cfg = config if config is not None else EnvConfig()
        site = site if isinstance(site, Site) else load_site(site)
        run = RunConfig(
            site=str(site.folder), step_length_s=cfg.step_length_s, decision_interval_s=cfg.decision_interval_s,
            radius_m=cfg.radius_m, downlink=ChannelConfig(delay_s=cfg.delay_s, hold_s=cfg.downlink_hold_s),
            perception=PerceptionConfig(enabled=cfg.perception), sumo_options=list(cfg.sumo_options),
        )
        self.controller = ExternalController()
        self.cosim = CoSimulation(run, site=site, controller=self.controller)
        self.site = self.cosim.site  # with the radius override
        self.geometry = SiteGeometry(self.site)
        self.lefthand = is_lefthand(self.site.net_file)
        self.tls_ids = [t.getID() for t in self.site.net.getTrafficLights()]
        self.decide_every = round(cfg.decision_interval_s / cfg.step_length_s)
        E = cfg.observation.max_entities
        self._observation_space = spaces.Dict({
            "tokens": spaces.Box(-1.0, 1.0, (E, N_FEATURES), dtype=np.float32),
            "mask": spaces.MultiBinary(E),
            "agent_index": spaces.Discrete(E + 1),
        })
        self._action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.state_space = spaces.Box(-1.0, 1.0, (E, N_FEATURES), dtype=np.float32)
        self.possible_agents: list[str] = []
        self.agents: list[str] = []
        self._rng: np.random.Generator | None = None
        self.last_observation: Observation | None = None
        self.last_terms: dict[str, float] = dict.fromkeys(TERMS, 0.0)
        self.over = True
        self.truncated = False

    # -- spaces ------------------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Dict:
        """The same space object for every agent (the centralized token set)."""
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Box:
        """The same space object for every agent: [a_long, a_lat] in [-1, 1]^2."""
        return self._action_space

    def state(self) -> np.ndarray:
        """The global state for a centralized critic: the current token matrix (E, F)."""
        if self.last_observation is None:
            return np.zeros(self.state_space.shape, dtype=np.float32)
        return self.last_observation.tokens.copy()

    # -- episode -----------------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode; ``options={"n_cavs": N}`` fixes its CAV count (other keys are ignored)."""
        cfg = self.config
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        episode_seed = int(self._rng.integers(2**31 - 1))
        options = options or {}
        n_cavs = options["n_cavs"] if options.get("n_cavs") is not None else cfg.n_cavs
        if n_cavs is None:
            n_cavs = int(np.random.default_rng([episode_seed, 7]).integers(1, cfg.n_cavs_max + 1))
        if not 1 <= int(n_cavs) <= cfg.n_cavs_max:
            raise ValueError(f"n_cavs must be in 1..{cfg.n_cavs_max}, got {n_cavs}")
        self.cosim.demand_options = {"cavs": int(n_cavs), "hdvs": cfg.hdvs, "vrus": cfg.vrus, "refill_cavs": False}
        self.cosim.start(seed=episode_seed)
        self.episode_seed = episode_seed
        self.episode_cavs = sorted(v for v, t in self.cosim.demand.alive.items() if t == CAV_TYPE)
        self.possible_agents = list(self.episode_cavs)
        self.agents = []
        self.through: set[str] = set()  # CAVs of the episode done with the RSU (handed back, arrived, gone)
        self.prev_action: dict[str, np.ndarray] = {}
        self.prev_to_go: dict[str, float] = {}
        self.collided = False
        self.over = self.truncated = False
        self._events_seen = 0
        self.last_terms = dict.fromkeys(TERMS, 0.0)
        entering = self._run_until_agents()
        self.agents = sorted(entering)
        obs = self._observe(self.agents)
        self.prev_to_go = self._to_go(self.agents)
        return obs, {a: {} for a in self.agents}

    def close(self) -> None:
        self.cosim.close()

    # -- one decision ------------------------------------------------------------------------

    def step(self, actions: dict[str, Any]):
        """Apply the agents' actions for one decision interval."""
        acting = list(self.agents)
        if self.over or not acting:
            return {}, {}, {}, {}, {}
        view = self.cosim.view()
        lanes = dict(zip(view.ids, view.lane)) if view.lane else {}
        commands, deltas = {}, []
        for vid in acting:
            if vid not in actions or actions[vid] is None:
                continue
            a = np.asarray(actions[vid], dtype=float).reshape(2)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"action of {vid} is not finite: {a}")
            a = np.clip(a, -1.0, 1.0)
            commands[vid] = self.command(a, lanes.get(vid, ""))
            if vid in self.prev_action:
                deltas.append(a - self.prev_action[vid])
            self.prev_action[vid] = a
        self.controller.set(commands)
        collisions = self._advance()
        self.controller.set({})

        alive = self.cosim.demand.alive
        zone = self._zone_cavs()
        ended: dict[str, str] = {}
        for vid in acting:
            if vid not in alive:
                ended[vid] = "collision" if vid in self.cosim.collided else "arrived"
            elif vid not in zone:
                ended[vid] = "left"
        self.through.update(ended)
        pairs = {p for p in collisions if p & set(acting)}
        self.collided |= any(p & set(self.episode_cavs) for p in collisions)
        self._update_over()

        stay = [v for v in acting if v not in ended]
        entering = [] if self.over else sorted(self._entering(set(stay)))
        returned = sorted(set(acting) | set(entering))
        obs = self._observe(returned)

        # the reward reads the simulation's ground truth; the observation what the RSU perceives
        to_go = self._to_go(returned)
        advanced = []
        for vid in acting:
            if vid in to_go and vid in self.prev_to_go:
                advanced.append(self.prev_to_go[vid] - to_go[vid])
            elif ended.get(vid) == "arrived":
                advanced.append(self.prev_to_go.get(vid, 0.0))
        self.prev_to_go.update(to_go)
        rcfg = self.config.reward
        success = self.over and not self.truncated and not self.collided and self.through >= set(self.episode_cavs)
        self.last_terms = reward_terms(
            rcfg, success=success, advanced_m=advanced,
            pair_ttc=pair_ttcs(self.cosim.users, acting, rcfg.safety_radius_m, rcfg.eps, rcfg.relative_speed),
            collisions=len(pairs), action_deltas=np.array(deltas).reshape(-1, 2),
        )
        team = float(sum(self.last_terms.values()))
        rewards = {v: (team if v in acting else 0.0) for v in returned}
        terminations = {v: (v in ended) or (self.over and not self.truncated) for v in returned}
        truncations = {v: self.truncated and not terminations[v] for v in returned}
        if self.over:
            why = "time_limit" if self.truncated else "collision_elsewhere" if self.collided else "episode_end"
            ended.update({v: why for v in returned if v not in ended})
        infos = {v: {"reward_terms": dict(self.last_terms), **({"ended_by": ended[v]} if v in ended else {})}
                 for v in returned}

        if not self.over and not stay and not entering:
            # every agent left but the episode goes on: run to the next takeover; the newcomers'
            # first observation is from then, the leavers' final one from the end of this decision
            entering = sorted(self._run_until_agents())
            late = self._observe(entering)
            self.prev_to_go.update(self._to_go(entering))
            for vid in entering:
                obs[vid], rewards[vid], terminations[vid], truncations[vid] = late[vid], 0.0, False, False
                infos[vid] = {"reward_terms": dict(self.last_terms)}
        self.agents = [] if self.over else sorted(set(stay) | set(entering))
        return obs, rewards, terminations, truncations, infos

    def command(self, action: np.ndarray, lane: str) -> Command:
        """The command of normalised ``action`` [a_long, a_lat] for a CAV on ``lane``."""
        cav = self.site.config.cav
        accel = accel_of(float(action[0]), cav.accel_mps2, cav.emergency_decel_mps2, self.config.accel_mapping)
        return Command(accel, lane_change_of(lateral_intent(float(action[1])), lane, self.site.net, self.lefthand))

    # -- internals ---------------------------------------------------------------------------

    def _zone_cavs(self) -> set[str]:
        """CAVs the zone will control from the next step (it updates from the current snapshot)."""
        users = self.cosim.users
        inside = self.cosim.zone.inside(users.xy) & users.is_cav if len(users) else np.zeros(0, dtype=bool)
        return {users.ids[i] for i in np.flatnonzero(inside)}

    def _entering(self, stay: set[str]) -> set[str]:
        return (self._zone_cavs() & set(self.episode_cavs)) - self.through - stay

    def _advance(self) -> set[frozenset[str]]:
        """Run one decision interval; the collisions (pairs of road user ids) in it."""
        for _ in range(self.decide_every):
            self.cosim.step()
        events = self.cosim.events
        new = events[self._events_seen:]
        self._events_seen = len(events)
        return {frozenset((e["vehicle_id"], e["other_id"])) for e in new if e["kind"] == "collision"}

    def _update_over(self) -> None:
        alive = self.cosim.demand.alive  # the co-simulation's bookkeeping: a vehicle gone is popped
        self.through.update(v for v in self.episode_cavs if v not in alive)
        if self.through >= set(self.episode_cavs) or (self.collided and self.config.end_on_collision):
            self.over = True
        elif self.cosim.sim.time_s >= self.config.max_episode_s - TIME_EPS_S:
            self.over = self.truncated = True

    def _run_until_agents(self) -> set[str]:
        """Run decisions without agents until a CAV is taken over or the episode ends."""
        self._update_over()
        entering = set() if self.over else self._entering(set())
        while not self.over and not entering:
            collisions = self._advance()
            self.collided |= any(p & set(self.episode_cavs) for p in collisions)
            self._update_over()
            entering = set() if self.over else self._entering(set())
        return entering

    def _observe(self, agents: list[str]) -> dict[str, dict[str, Any]]:
        view = self.cosim.view()
        demand = self.cosim.demand
        routes = {v: demand.route_of[v] for v in agents if v in demand.route_of}
        signals = signal_states(self.cosim.sim.api, self.tls_ids) if self.tls_ids else {}
        o = observe(view, agents, routes, self.geometry, self.config.observation, signals)
        self.last_observation = o
        mask = o.mask.astype(np.int8)
        E = self.config.observation.max_entities
        out = {}
        for vid in agents:
            row = o.row(vid)
            out[vid] = {"tokens": o.tokens.copy(), "mask": mask.copy(),
                        "agent_index": int(row) if row is not None else E}
        return out

    def _to_go(self, agents: list[str]) -> dict[str, float]:
        """Each agent's distance to its destination [m], from the ground truth."""
        users, routes = self.cosim.users, self.cosim.demand.route_of
        out = {}
        for vid in agents:
            d = distance_to_destination(users, vid, routes[vid], self.geometry) if vid in routes else None
            if d is not None:
                out[vid] = d
        return out
