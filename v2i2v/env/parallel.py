"""The RSU's local digital twin as a PettingZoo ParallelEnv: one agent per CAV under RSU control.

An episode (:meth:`V2IParallelEnv.reset`) restarts SUMO from a warm traffic state of the
site (HDVs, pedestrians and cyclists in steady flow, :mod:`v2i2v.env.warmstart`), places
the episode's N CAVs just outside the RSU's observe ring so that they reach their conflict
areas together (:mod:`v2i2v.env.episodes`; N from ``options={"n_cavs": N}``, else the
config's ``n_cavs``, else N ~ U{1..N_max}), and runs on until the first CAV is taken over:
the episode clock starts at that first decision. Until its takeover each CAV of the
episode cruises at its planned speed with car following only; :attr:`planned_arrival_s`
and :attr:`arrival_at_takeover_s` (the takeover time plus the time from there to its
conflict area at its speed) hold, per CAV, the planned and the realised arrival, and
:attr:`takeover_s` when it became an agent. With a controller that does not take over
(:class:`~v2i2v.env.actions.SumoDrivers`, the demonstrators of :mod:`v2i2v.learn.normalized`)
the same episode runs with each CAV given to SUMO's own driver model, with the site's HDV
driver parameters, where its approach ends: it still becomes an agent in the service area
and its decisions are scored, but the actions are ignored. The co-simulation runs without its passage
tracker (``RunConfig.track_passages`` False): the env computes its own reward, and
SUMO's collisions still come to it as "collision" events. ``reset(options=...)`` is checked against
:class:`~v2i2v.env.episodes.EpisodeOptions` (``n_cavs``, ``arrival_spread_s``,
``movements``, ``hdv_density``, ``pedestrian_rate``, ``careless_share``).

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
  a controlled-CAV token, leaving agents included (in their final observation); the
  agents that go on observe what a controller sees at the next decision, built by the
  run's codec (:attr:`codec`) from the step result's view, the shared routes and the
  signal states, with only them as controlled CAVs: the ``policy`` controller builds
  the same observation from its own inputs (``tests/env/test_observation_identity.py``).
  :meth:`state` is the token matrix of the agents that go on, for a centralized critic.
- Reward: the team reward of :mod:`v2i2v.env.reward`, the same for every agent that
  acted in the decision (0 for an agent that only appeared in it); its terms, by
  name, are in each agent's ``info["reward_terms"]``. It is computed from the
  simulation's ground truth (progress along the route, TTCs, SUMO's collisions),
  while the observation holds what the RSU perceives (the step result's ``view``).
- The episode ends when every CAV of the episode is through (handed back or
  arrived), on a collision involving one of them (``end_on_collision``) or at
  ``max_episode_s`` after the first decision (truncation; ``max_approach_s`` bounds the
  run from the placement to the first decision). :attr:`end_reason` and, on the final
  step, every agent's ``info["end_reason"]`` say which: ``all_through``, ``collision``
  or ``time_limit``; :attr:`clock_s` is the time since the first decision.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from v2i2v.controllers.base import Command
from v2i2v.env.actions import ExternalController
from v2i2v.config import ConfigError
from v2i2v.env.config import EnvConfig
from v2i2v.env.episodes import (
    ArrivalPlanner, EpisodeOptions, Placement, movement_routes, parse_options, rows_by_lane,
)
from v2i2v.env.observation import N_FEATURES, Observation, distance_to_destination
from v2i2v.env.reward import TERMS, pair_ttcs, reward_terms
from v2i2v.env.warmstart import PoolSpec, WarmStartPool, warm_up
from v2i2v.sim.cosim import CoSimulation, StepResult
from v2i2v.twin.handover import OWN_LANE_CHANGE_MODE, OWN_SPEED_MODE
from v2i2v.sites.site import Site, load_site

TIME_EPS_S = 1e-6


class V2IParallelEnv(ParallelEnv):
    """PettingZoo ParallelEnv of the CAVs the RSU controls at one site (see the module doc)."""

    metadata = {"name": "v2i2v_parallel_v0", "render_modes": []}

    def __init__(self, site: str | Path | Site, config: EnvConfig | None = None,
                 controller: ExternalController | None = None) -> None:
        """``controller``: the controller the env's commands go through (default a plain
        :class:`ExternalController`; a subclass can record what a controller sees)."""
        self.config = cfg = config if config is not None else EnvConfig()
        site = site if isinstance(site, Site) else load_site(site)
        self.controller = controller if controller is not None else ExternalController()
        self.cosim = CoSimulation(cfg.run_config(str(site.folder)), site=site, controller=self.controller)
        self.site = self.cosim.site  # with the radius override
        self.codec = self.cosim.codec  # the run's observation/action codec, the one every controller gets
        self.geometry = self.codec.geometry
        self.last: StepResult | None = None  # what the co-simulation's last step did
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
        self.end_reason: str | None = None
        self.arrivals = ArrivalPlanner(self.site, self.geometry)
        self._pools: dict[PoolSpec, WarmStartPool] = {}
        self.t_first_decision: float | None = None
        self.t_placed = 0.0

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
        """Start an episode from a warm traffic state with the CAVs placed for overlapping arrivals;
        ``options`` are :class:`~v2i2v.env.episodes.EpisodeOptions` fields (a ConfigError names a
        bad one). The episode clock starts at the first decision, where this returns."""
        cfg = self.config
        opts = parse_options(options)
        routes = movement_routes(self.site, opts.movements)
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        episode_seed = int(self._rng.integers(2**31 - 1))
        n_cavs = opts.n_cavs if opts.n_cavs is not None else cfg.n_cavs
        if n_cavs is None:
            n_cavs = int(np.random.default_rng([episode_seed, 7]).integers(1, cfg.n_cavs_max + 1))
        if not 1 <= int(n_cavs) <= cfg.n_cavs_max:
            raise ConfigError(f"reset options: n_cavs must be in 1..{cfg.n_cavs_max}, got {n_cavs}")
        self.options = opts
        self.episode_seed = episode_seed
        rng = np.random.default_rng([episode_seed, 14])  # warm state, movements and placement
        pool = self._pool(opts)
        k = int(rng.integers(pool.spec.states))
        self.cosim.close()  # libsumo: one simulation per process, and making a pool runs one
        state = pool.state_file(k) if cfg.warm_start else None  # made once, then read from the cache
        self.cosim.demand_options = {"cavs": 0, "hdvs": pool.spec.hdvs, "vrus": cfg.vrus, "refill_cavs": False,
                                     "pedestrians_per_hour": opts.pedestrian_rate,
                                     "careless_share": opts.careless_share}
        self.cosim.start(seed=episode_seed, state_file=state)
        sim, demand = self.cosim.sim, self.cosim.demand
        if state is None:
            warm_up(sim, demand, cfg.warmup_s)
        self.warm_state = k if state is not None else None
        spread = cfg.arrival_spread_s if opts.arrival_spread_s is None else opts.arrival_spread_s
        placements = self.arrivals.place(self.arrivals.movements(routes, int(n_cavs), rng, spread), spread, rng)
        self.removed_for_placement = self.arrivals.clear(sim, sim.road_users(), placements)
        self.placements: dict[str, Placement] = {
            demand.add_cav(p.route, int(p.lane.rpartition("_")[2]), p.lane_pos_m, p.speed_mps): p
            for p in placements}
        for vid, p in self.placements.items():
            self.cosim.cruise(vid, p.speed_mps)  # car following only until the RSU takes it over
        self._cruise_mps = {v: p.speed_mps for v, p in self.placements.items()}  # last speed set [m/s]
        # SUMO inserts the CAVs in the next step, where the plan's clock starts
        self.planned_arrival_s = {v: sim.time_s + cfg.step_length_s + p.arrival_s for v, p in self.placements.items()}
        self.last = self.cosim.refresh()  # the placed CAVs in the snapshot
        self.gone: set[str] = set()  # vehicles that left the network in the episode
        self.collided_ids: set[str] = set()  # road users SUMO reported in a collision in the episode
        self.episode_cavs = sorted(self.placements)
        self.possible_agents = list(self.episode_cavs)
        self.agents = []
        self.through: set[str] = set()  # CAVs of the episode done with the RSU (handed back, arrived, gone)
        self.prev_action: dict[str, np.ndarray] = {}
        self.prev_to_go: dict[str, float] = {}
        self.collided = False
        self.over = self.truncated = False
        self.end_reason = None
        self.t_placed = sim.time_s
        self.t_first_decision = None
        self.takeover_s: dict[str, float] = {}
        self.arrival_at_takeover_s: dict[str, float] = {}
        self.last_terms = dict.fromkeys(TERMS, 0.0)
        entering = self._run_until_agents()
        self.t_first_decision = sim.time_s  # the episode clock starts here
        self.agents = sorted(entering)
        self._taken_over(self.agents)
        obs = self._observe(self.agents)
        self.prev_to_go = self._to_go(self.agents)
        return obs, {a: {} for a in self.agents}

    @property
    def clock_s(self) -> float:
        """Time since the episode's first decision [s] (0 before it)."""
        if self.t_first_decision is None or self.last is None:
            return 0.0
        return self.last.time_s - self.t_first_decision

    def _pool(self, opts: EpisodeOptions) -> WarmStartPool:
        cfg = self.config
        base = cfg.hdvs if cfg.hdvs is not None else self.site.config.demand.hdvs
        density = 1.0 if opts.hdv_density is None else opts.hdv_density
        spec = PoolSpec(step_length_s=cfg.step_length_s, hdvs=int(round(base * density)), vrus=cfg.vrus,
                        warmup_s=cfg.warmup_s, states=cfg.warm_states, interval_s=cfg.warm_interval_s,
                        sumo_options=tuple(cfg.sumo_options))
        if spec not in self._pools:
            self._pools[spec] = WarmStartPool(self.site, spec, cfg.cache_dir)
        return self._pools[spec]

    def close(self) -> None:
        self.cosim.close()

    @property
    def succeeded(self) -> bool:
        """The episode is over with every CAV through, no collision and no time limit (the reward's success)."""
        return self.over and not self.truncated and not self.collided and self.through >= set(self.episode_cavs)

    # -- one decision ------------------------------------------------------------------------

    def step(self, actions: dict[str, Any]):
        """Apply the agents' actions for one decision interval."""
        acting = list(self.agents)
        if self.over or not acting:
            return {}, {}, {}, {}, {}
        view = self.last.view  # what the agents observed: the commands carry its time
        lanes = dict(zip(view.ids, view.lane)) if view.lane else {}
        state_s = self.last.view_state_s
        commands, deltas = {}, []
        for vid in acting:
            if vid not in actions or actions[vid] is None:
                continue
            a = np.asarray(actions[vid], dtype=float).reshape(2)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"action of {vid} is not finite: {a}")
            a = np.clip(a, -1.0, 1.0)
            commands[vid] = self.command(a, lanes.get(vid, ""), state_s)
            if vid in self.prev_action:
                deltas.append(a - self.prev_action[vid])
            self.prev_action[vid] = a
        self.controller.set(commands)
        collisions = self._advance()
        self.controller.set({})

        zone = self._zone_cavs()
        ended: dict[str, str] = {}
        for vid in acting:
            if vid in self.gone:
                ended[vid] = "collision" if vid in self.collided_ids else "arrived"
            elif vid not in zone:
                ended[vid] = "left"
        self.through.update(ended)
        pairs = {p for p in collisions if p & set(acting)}
        self.collided |= any(p & set(self.episode_cavs) for p in collisions)
        self._update_over()

        stay = [v for v in acting if v not in ended]
        entering = [] if self.over else sorted(self._entering(set(stay)))
        self._taken_over(entering)
        returned = sorted(set(acting) | set(entering))
        obs = self._observe(returned)  # each leaving agent's final observation holds its own token
        staying = sorted(set(stay) | set(entering))
        if ended and staying and not self.over:
            # the others observe what a controller sees at the next decision: the leavers are no longer
            # controlled CAVs there (tests/env/test_observation_identity.py)
            obs.update(self._observe(staying))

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
        success = self.succeeded
        self.last_terms = reward_terms(
            rcfg, success=success, advanced_m=advanced,
            pair_ttc=pair_ttcs(self.last.users, acting, rcfg.safety_radius_m, rcfg.eps, rcfg.relative_speed),
            collisions=len(pairs), action_deltas=np.array(deltas).reshape(-1, 2),
        )
        team = float(sum(self.last_terms.values()))
        rewards = {v: (team if v in acting else 0.0) for v in returned}
        terminations = {v: (v in ended) or (self.over and not self.truncated) for v in returned}
        truncations = {v: self.truncated and not terminations[v] for v in returned}
        if self.over:
            why = "time_limit" if self.truncated else "collision_elsewhere" if self.collided else "episode_end"
            ended.update({v: why for v in returned if v not in ended})
        infos = {v: {"reward_terms": dict(self.last_terms), **({"ended_by": ended[v]} if v in ended else {}),
                     **({"end_reason": self.end_reason} if self.over else {})}
                 for v in returned}

        if not self.over and not stay and not entering:
            # every agent left but the episode goes on: run to the next takeover; the newcomers'
            # first observation is from then, the leavers' final one from the end of this decision
            entering = sorted(self._run_until_agents())
            self._taken_over(entering)
            late = self._observe(entering)
            self.prev_to_go.update(self._to_go(entering))
            for vid in entering:
                obs[vid], rewards[vid], terminations[vid], truncations[vid] = late[vid], 0.0, False, False
                infos[vid] = {"reward_terms": dict(self.last_terms)}
        self.agents = [] if self.over else sorted(set(stay) | set(entering))
        return obs, rewards, terminations, truncations, infos

    def command(self, action: np.ndarray, lane: str, state_s: float | None = None) -> Command:
        """The command of normalised ``action`` [a_long, a_lat] for a CAV on ``lane``, computed from
        the state of time ``state_s`` [s] (the codec's mapping, :mod:`v2i2v.codec.actions`)."""
        return self.codec.command(action, lane, state_s)

    # -- internals ---------------------------------------------------------------------------

    def _zone_cavs(self) -> set[str]:
        """CAVs the zone will control from the next step (it updates from the current snapshot)."""
        return set(self.last.in_zone)

    def _entering(self, stay: set[str]) -> set[str]:
        return (self._zone_cavs() & set(self.episode_cavs)) - self.through - stay

    def _cruise(self) -> None:
        """Set the speed of each episode CAV still on its approach (car following only, see
        :mod:`v2i2v.env.episodes`); the co-simulation ends an approach at the RSU's first command."""
        cruising = self.cosim.cruising
        if not cruising:
            return
        users = self.last.users
        rows, by_lane = users.index(), rows_by_lane(users)
        for vid in sorted(cruising):
            if vid not in rows or vid not in self.placements:
                continue
            p, i = self.placements[vid], rows[vid]
            taken = vid in self.last.controlled
            if not self.controller.takes_over and taken:
                self._release(vid)  # no takeover (the demonstrators): SUMO's driver from the zone on
                continue
            if not taken and not self.arrivals.may_cruise(
                    p, users.lane[i], float(users.lane_pos[i]), float(users.speed[i])):
                cruising.discard(vid)  # short of a junction outside the zone: the onboard planner drives on
                if not self.controller.takes_over:
                    self._release(vid)  # no onboard planner without a takeover
                continue
            v = self.arrivals.cruise_speed(p, users, rows[vid], by_lane)
            if abs(v - self._cruise_mps.get(vid, -1.0)) > 1e-3:  # SUMO holds a set speed till changed
                self.cosim.cruise(vid, v)
                self._cruise_mps[vid] = v

    def _release(self, vid: str) -> None:
        """End CAV ``vid``'s approach and give it to SUMO's own driver with the site's HDV driver
        (a controller that does not take over, :class:`~v2i2v.env.actions.SumoDrivers`): its
        imperfection, reaction time and impatience, a speed factor drawn as an HDV's (seeded
        by the episode and the CAV's place in it)."""
        self.cosim.cruising.discard(vid)
        sim, hdv = self.cosim.sim, self.site.config.hdv
        sim.hand_back(vid, OWN_SPEED_MODE, OWN_LANE_CHANGE_MODE)
        rng = np.random.default_rng([self.episode_seed, 23, self.episode_cavs.index(vid)])
        factor = float(np.clip(rng.normal(hdv.speed_factor, hdv.speed_dev), 0.2, 2.0)) if hdv.speed_dev > 0 else None
        sim.set_driver(vid, hdv, factor)

    def _taken_over(self, vids: list[str]) -> None:
        """Record when each of ``vids`` became an agent and when, holding its speed (the plan's
        speed model), it would reach its conflict area: the realised arrivals the placement
        aimed at (:attr:`arrival_at_takeover_s`)."""
        users = self.last.users
        rows = users.index()
        for vid in vids:
            i = rows.get(vid)
            if i is None or vid not in self.placements:
                continue
            self.takeover_s[vid] = t = users.time_s
            left = self.arrivals.arrival_after(self.placements[vid], users.lane[i] if users.lane else "",
                                               float(users.lane_pos[i]), float(users.speed[i]))
            if left is not None:
                self.arrival_at_takeover_s[vid] = t + left

    def _advance(self) -> set[frozenset[str]]:
        """Run one decision interval; the collisions (pairs of road user ids) in it."""
        pairs: set[frozenset[str]] = set()
        for _ in range(self.decide_every):
            self._cruise()
            self.last = result = self.cosim.step()
            self.gone.update(result.left)
            for c in result.collisions:
                pairs.add(frozenset((c.collider, c.victim)))
                self.collided_ids.update((c.collider, c.victim))
        return pairs

    def _update_over(self) -> None:
        """End the episode: every CAV through, a collision (``end_on_collision``) or the time limit
        (``max_episode_s`` from the first decision; ``max_approach_s`` from the placement before it)."""
        cfg = self.config
        self.through.update(v for v in self.episode_cavs if v in self.gone)
        if self.t_first_decision is None:
            deadline = self.t_placed + cfg.max_approach_s
        else:
            deadline = self.t_first_decision + cfg.max_episode_s
        if self.collided and cfg.end_on_collision:
            self.over, self.end_reason = True, "collision"
        elif self.through >= set(self.episode_cavs):
            self.over, self.end_reason = True, "all_through"
        elif self.last.time_s >= deadline - TIME_EPS_S:
            self.over = self.truncated = True
            self.end_reason = "time_limit"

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
        # what a controller gets at the next decision: the view, the shared routes, the signal states
        routes = {v: self.placements[v].route for v in agents if v in self.placements}
        o = self.codec.observe(self.last.view, agents, routes, self.last.signals)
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
        """Each agent's distance to its destination [m], from the ground truth (as
        :func:`~v2i2v.env.observation.distance_to_destination`, which it calls only for a CAV
        off its path's lanes: on them the lane position gives it without the lateral offset)."""
        users = self.last.users
        routes = {v: p.route for v, p in self.placements.items()}
        rows = users.index()
        out = {}
        for vid in agents:
            i = rows.get(vid)
            if i is None or vid not in routes:
                continue
            lane = users.lane[i] if users.lane else ""
            path = self.geometry.path(routes[vid], lane or None)
            s = path.lane_s(lane, float(users.lane_pos[i])) if path is not None and lane else None
            d = max(path.length_m - s, 0.0) if s is not None else distance_to_destination(
                users, vid, routes[vid], self.geometry)
            if d is not None:
                out[vid] = d
        return out
