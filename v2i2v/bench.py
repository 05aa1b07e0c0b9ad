"""Wall-time benchmark of the co-simulation loop, stage by stage (``make bench``).

For each site and controller the benchmark steps a :class:`~v2i2v.sim.cosim.CoSimulation`
(seed 0, an unreachable passage target) through a fixed number of simulated
seconds and reports the wall time per simulated second and per step, the
real-time factor (simulated seconds per wall second), and where the time goes:
SUMO's step, the road-user snapshot, perception (the local twin's tick, and
the onboard views it serves), the controller (the RSU controller's ``act``,
and the CAVs' onboard planner where there is one) and the passage metrics'
``update``. The stages are timed by wrapping those bound methods on the run's
own instances (exclusive times: a stage called inside another counts in its own only);
CPU time is reported beside wall time, as it is steadier on a shared machine. Each
case's CPU per step is also given as a ratio to SUMO's own step in the same run
(``x_sumo``: ``simulationStep`` alone, the same traffic, no queries) beside issue 13's
target (:data:`TARGET_X_SUMO`), and the twin's perception as CPU per decision
interval. Each case is run a second time with perception off, to give
perception's cost per simulated second. Prints a table and writes
``runs/bench/bench.json``.

The learning environment's costs follow (:func:`run_env_case`): per agent count (1, 3
and 6 CAVs among 14 HDVs, tokushima by default) the reset's wall time (warm state loaded,
CAVs placed, run to the first decision; with SUMO's share: its start, the state load and its
steps) and each decision's wall time, split into SUMO's own step, the rest of the
co-simulation step (the twin's perception, the zone, actuation, the onboard planner; the env
runs without the passage metrics) and the env's own code (observation, reward, the approach's
car following, bookkeeping), with decisions per wall second.

    python -m v2i2v.bench --sim-seconds 60 --sites fukuoka campus --controllers rule
    python -m v2i2v.bench --env-only --env-episodes 5
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable

STAGES = ("sumo_step", "road_users", "perception", "controller", "metrics")
"""The timed stages, in loop order; the rest of the step is reported as ``other``."""

DEFAULT_CONTROLLERS = ("rule", "rsu-fcfs", "autoware", "coop-perception")
"""Controllers benchmarked by default, those the build has."""

TARGET_X_SUMO = {"rule": 1.5, "policy": 5.0}
"""Issue 13's targets: CPU per step at most this many times SUMO's own step; the CAV controllers 3x."""
CAV_CONTROLLER_TARGET_X = 3.0


def target_x_sumo(controller: str) -> float:
    """The target ratio of ``controller``'s CPU per step to SUMO's own step (:data:`TARGET_X_SUMO`)."""
    return TARGET_X_SUMO.get(controller, CAV_CONTROLLER_TARGET_X)


@dataclasses.dataclass(frozen=True)
class BenchResult:
    """Timings of one (site, controller, perception) case."""

    site: str
    controller: str
    perception: bool  # perception (the local twin) on
    sim_seconds: float  # simulated time stepped [s]
    steps: int  # simulation steps [-]
    wall_s: float  # wall time of the stepping loop [s]
    cpu_s: float  # CPU time of this process in the loop [s] (steadier than wall time on a shared machine)
    stage_s: dict[str, float]  # wall time per stage, STAGES plus "other" [s]
    stage_cpu_s: dict[str, float]  # CPU time per stage, STAGES plus "other" [s] (steadier on a shared machine)
    road_users_mean: float  # mean snapshot size [-]
    decision_interval_s: float = 0.1  # the controllers' (and the CAVs' planners') decision interval [s]

    @property
    def ms_per_step(self) -> float:
        return 1e3 * self.wall_s / max(self.steps, 1)

    @property
    def cpu_ms_per_step(self) -> float:
        return 1e3 * self.cpu_s / max(self.steps, 1)

    @property
    def x_sumo(self) -> float:
        """CPU per step over SUMO's own ``simulationStep`` in the same run (the same traffic, no
        queries): what the testbed costs around SUMO, as issue 13's targets count it."""
        sumo = self.stage_cpu_s.get("sumo_step", 0.0)
        return self.cpu_s / sumo if sumo > 0 else float("nan")

    @property
    def perception_ms_per_decision(self) -> float:
        """CPU of the twin's perception (ticks and onboard views) per decision interval [ms]."""
        decisions = self.sim_seconds / self.decision_interval_s
        return 1e3 * self.stage_cpu_s.get("perception", 0.0) / decisions if decisions > 0 else float("nan")

    @property
    def wall_per_sim_s(self) -> float:
        return self.wall_s / self.sim_seconds

    @property
    def real_time_factor(self) -> float:
        return self.sim_seconds / self.wall_s if self.wall_s > 0 else float("inf")

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d.update(ms_per_step=self.ms_per_step, cpu_ms_per_step=self.cpu_ms_per_step, wall_per_sim_s=self.wall_per_sim_s,
                 real_time_factor=self.real_time_factor, x_sumo=self.x_sumo,
                 target_x_sumo=target_x_sumo(self.controller), meets_target=bool(self.x_sumo <= target_x_sumo(self.controller)),
                 perception_ms_per_decision=self.perception_ms_per_decision,
                 stage_ms_per_step={k: 1e3 * v / max(self.steps, 1) for k, v in self.stage_s.items()},
                 stage_cpu_ms_per_step={k: 1e3 * v / max(self.steps, 1) for k, v in self.stage_cpu_s.items()})
        return d


def _timed(fn: Callable[..., Any], acc: dict[str, float], stage: str, exclusive: bool = False) -> Callable[..., Any]:
    """``fn`` adding its wall time to ``acc[stage]`` and its CPU time to ``acc[stage + "@cpu"]``.

    ``exclusive``: a timed call made inside another exclusive one (the onboard planner asking the
    twin for its view) counts in its own stage and is taken out of the caller's, so the stages add up.
    """
    stack = acc.setdefault("@stack", [])  # type: ignore[arg-type]  # the open timed calls' stages

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0, c0 = time.perf_counter(), time.process_time()
        stack.append(stage)
        try:
            return fn(*args, **kwargs)
        finally:
            stack.pop()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            acc[stage] += wall
            acc[stage + "@cpu"] += cpu
            if exclusive and stack:
                acc[stack[-1]] -= wall
                acc[stack[-1] + "@cpu"] -= cpu

    return wrapper


def run_case(site: str, controller: str, sim_seconds: float, perception: bool = True, seed: int = 0) -> BenchResult:
    """Step one co-simulation through ``sim_seconds`` of simulated time and time its stages."""
    from v2i2v.sim.cosim import CoSimulation, RunConfig
    from v2i2v.twin.local import PerceptionConfig

    cfg = RunConfig(site=site, controller=controller, passages=10**6, seed=seed,
                    perception=PerceptionConfig(enabled=perception))
    cosim = CoSimulation(cfg)
    acc: dict[str, float] = defaultdict(float)
    cosim.start()
    try:
        sim = cosim.sim
        sim.step = _timed(sim.step, acc, "sumo_step", exclusive=True)
        sim.road_users = _timed(sim.road_users, acc, "road_users", exclusive=True)
        if cosim.twin is not None:
            cosim.twin.tick = _timed(cosim.twin.tick, acc, "perception", exclusive=True)
            cosim.twin.onboard_view = _timed(cosim.twin.onboard_view, acc, "perception", exclusive=True)
        cosim.controller.act = _timed(cosim.controller.act, acc, "controller", exclusive=True)
        planner = cosim.onboard.planner  # the CAVs' own planner; None under rule
        if planner is not None:
            planner.plan = _timed(planner.plan, acc, "controller", exclusive=True)
        cosim.tracker.update = _timed(cosim.tracker.update, acc, "metrics", exclusive=True)
        steps = round(sim_seconds / cfg.step_length_s)
        users = 0
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            cosim.step()
            users += len(cosim.users)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        cosim.close()
    stage_s = {k: acc[k] for k in STAGES}
    stage_s["other"] = max(wall - sum(stage_s.values()), 0.0)
    stage_cpu_s = {k: acc[k + "@cpu"] for k in STAGES}
    stage_cpu_s["other"] = max(cpu - sum(stage_cpu_s.values()), 0.0)
    return BenchResult(site=cosim.site.name, controller=controller, perception=perception,
                       sim_seconds=steps * cfg.step_length_s, steps=steps, wall_s=wall, cpu_s=cpu, stage_s=stage_s,
                       stage_cpu_s=stage_cpu_s, road_users_mean=users / max(steps, 1),
                       decision_interval_s=cfg.decision_interval_s)


@dataclasses.dataclass(frozen=True)
class EnvBenchResult:
    """Costs of the learning environment with ``agents`` CAVs per episode."""

    site: str
    agents: int  # CAVs per episode (N_t) [-]
    hdvs: int  # background HDVs [-]
    episodes: int  # episodes timed [-]
    reset_ms: float  # mean wall time of reset() [ms]
    reset_sumo_ms: float  # of which SUMO: its start, the warm state's load and its steps [ms]
    reset_steps: float  # mean simulation steps from the placement to the first decision [-]
    decisions: int  # decisions timed (steps that ran exactly one decision interval) [-]
    step_ms: float  # mean wall time of one decision, step() as a whole [ms]
    sumo_ms: float  # of which SUMO's own step (simulationStep) [ms]
    cosim_ms: float  # of which the rest of the co-simulation step (twin, zone, actuation, onboard planner) [ms]
    env_ms: float  # of which the env's own code (actions, observation, reward, bookkeeping) [ms]
    mean_agents: float  # mean controlled CAVs per decision [-]

    @property
    def decisions_per_s(self) -> float:
        return 1e3 / self.step_ms if self.step_ms > 0 else float("inf")

    def as_dict(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "decisions_per_s": self.decisions_per_s}


def run_env_case(site: str, agents: int, episodes: int = 3, hdvs: int = 14, seed: int = 0,
                 cache_dir: str | None = None, max_episode_s: float = 30.0) -> EnvBenchResult:
    """Time ``episodes`` episodes of the parallel env with ``agents`` CAVs and a constant-speed
    policy (collisions do not end them, so the CAVs stay in the scene). The warm-start pool
    is made before the timing starts."""
    import numpy as np

    import v2i2v
    from v2i2v.sim.simulation import Simulation

    env = v2i2v.make_parallel_env(site, n_cavs_max=max(agents, 1), n_cavs=agents, hdvs=hdvs,
                                  max_episode_s=max_episode_s, end_on_collision=False, cache_dir=cache_dir)
    resets, reset_sumo, reset_steps, step_s, sumo_s, cosim_s, counts = [], [], [], [], [], [], []
    during_reset: dict[str, float] = defaultdict(float)
    sumo_calls = {name: getattr(Simulation, name) for name in ("start", "load_state", "step")}
    try:
        env.reset(seed=seed + 10**6)  # makes the pool (once per cache) outside the timing
        for ep in range(episodes):
            for name, fn in sumo_calls.items():  # SUMO's share of the reset
                setattr(Simulation, name, _timed(fn, during_reset, "sumo"))
            before_reset = during_reset["sumo"]
            t0 = time.perf_counter()
            env.reset(seed=seed + ep)
            resets.append(time.perf_counter() - t0)
            for name, fn in sumo_calls.items():
                setattr(Simulation, name, fn)
            reset_sumo.append(during_reset["sumo"] - before_reset)
            reset_steps.append(env.cosim.steps)
            acc: dict[str, float] = defaultdict(float)
            env.cosim.sim.step = _timed(env.cosim.sim.step, acc, "sumo")
            env.cosim.step = _timed(env.cosim.step, acc, "cosim")
            while env.agents:
                n, steps = len(env.agents), env.cosim.steps
                before = dict(acc)
                actions = {a: np.zeros(2, dtype=np.float32) for a in env.agents}
                t0 = time.perf_counter()
                env.step(actions)
                wall = time.perf_counter() - t0
                if env.cosim.steps - steps == env.decide_every:
                    step_s.append(wall)
                    sumo_s.append(acc["sumo"] - before.get("sumo", 0.0))
                    cosim_s.append(acc["cosim"] - before.get("cosim", 0.0))
                    counts.append(n)
    finally:
        for name, fn in sumo_calls.items():
            setattr(Simulation, name, fn)
        env.close()
    ms = lambda xs: 1e3 * float(np.mean(xs)) if xs else float("nan")  # noqa: E731
    return EnvBenchResult(site=site, agents=agents, hdvs=hdvs, episodes=episodes, reset_ms=ms(resets),
                          reset_sumo_ms=ms(reset_sumo), reset_steps=float(np.mean(reset_steps)),
                          decisions=len(step_s), step_ms=ms(step_s), sumo_ms=ms(sumo_s),
                          cosim_ms=ms(cosim_s) - ms(sumo_s), env_ms=ms(step_s) - ms(cosim_s),
                          mean_agents=float(np.mean(counts)) if counts else float("nan"))


def _env_table(results: list[EnvBenchResult]):
    from rich.table import Table

    table = Table(title="v2i2v learning env: wall ms per reset and per decision (constant-speed policy)")
    for col in ("site", "CAVs", "HDVs", "episodes", "reset ms", "reset SUMO ms", "reset steps", "decisions",
                "agents/decision", "step ms",
                "SUMO ms", "co-sim rest ms", "env ms", "decisions/s"):
        table.add_column(col, justify="right")
    for r in results:
        table.add_row(r.site, str(r.agents), str(r.hdvs), str(r.episodes), f"{r.reset_ms:.0f}",
                      f"{r.reset_sumo_ms:.0f}", f"{r.reset_steps:.0f}", str(r.decisions),
                      f"{r.mean_agents:.2f}", f"{r.step_ms:.2f}", f"{r.sumo_ms:.2f}", f"{r.cosim_ms:.2f}",
                      f"{r.env_ms:.2f}", f"{r.decisions_per_s:.0f}")
    return table


def _table(results: list[BenchResult], perception_cost: dict[tuple[str, str], float]):
    from rich.table import Table

    table = Table(title="v2i2v co-simulation benchmark: CPU ms per step, by stage, unless noted (x SUMO: CPU per "
                        "step over SUMO's own step in the run, against the target)")
    table.add_column("site")
    table.add_column("controller")
    for col in ("perc.", "users", "wall ms/step", "cpu ms/step", "x SUMO", "target", "RTF", *STAGES, "other",
                "perc. ms/decision", "perc. s/sim s"):
        table.add_column(col, justify="right")
    for r in results:
        per = [1e3 * r.stage_cpu_s[k] / max(r.steps, 1) for k in (*STAGES, "other")]
        cost = perception_cost.get((r.site, r.controller)) if r.perception else None
        target = target_x_sumo(r.controller)
        table.add_row(r.site, r.controller, "on" if r.perception else "off", f"{r.road_users_mean:.1f}",
                      f"{r.ms_per_step:.2f}", f"{r.cpu_ms_per_step:.2f}", f"{r.x_sumo:.1f}",
                      f"{target:g}" + (" ok" if r.x_sumo <= target else ""), f"{r.real_time_factor:.1f}",
                      *(f"{v:.2f}" for v in per), f"{r.perception_ms_per_decision:.2f}" if r.perception else "",
                      "" if cost is None else f"{cost:.3f}")
    return table


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmark from the command line; returns what it writes to ``bench.json``."""
    from rich.console import Console

    from v2i2v.controllers import CONTROLLERS
    from v2i2v.sites.site import bundled_sites

    parser = argparse.ArgumentParser(prog="python -m v2i2v.bench", description=__doc__.split("\n\n")[0])
    parser.add_argument("--sim-seconds", type=float, default=60.0, help="simulated time per case [s]")
    parser.add_argument("--sites", nargs="+", default=None, help="sites (default: every bundled site)")
    parser.add_argument("--controllers", nargs="+", default=None,
                        help=f"controllers (default: those of {', '.join(DEFAULT_CONTROLLERS)} that exist)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every run")
    parser.add_argument("--no-perception-off", action="store_true", help="skip the perception-off runs")
    parser.add_argument("--out", type=Path, default=Path("runs/bench"), help="folder for bench.json")
    parser.add_argument("--env-site", default="tokushima", help="site of the learning-env costs")
    parser.add_argument("--env-agents", type=int, nargs="+", default=[1, 3, 6], help="CAVs per env episode")
    parser.add_argument("--env-episodes", type=int, default=3, help="episodes per agent count (0: skip the env)")
    parser.add_argument("--env-only", action="store_true", help="only the learning env's costs")
    parser.add_argument("--speedup-passages", type=int, default=5,
                        help="passages per job of the 1-vs-2-worker batch (0: skip it)")
    parser.add_argument("--passages-wall", type=int, default=0,
                        help="also time a run of this many passages per site and controller (200: long; 0: skip)")
    args = parser.parse_args(argv)
    if not args.sim_seconds > 0:
        parser.error("--sim-seconds must be positive")
    sites = args.sites or bundled_sites()
    controllers = args.controllers or [c for c in DEFAULT_CONTROLLERS if c in CONTROLLERS]
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        parser.error(f"unknown controllers {', '.join(unknown)} (controllers: {', '.join(CONTROLLERS)})")

    console = Console() if sys.stdout.isatty() else Console(width=220)  # a log file gets the whole table
    results: list[BenchResult] = []
    cost: dict[tuple[str, str], float] = {}
    for site in sites if not args.env_only else ():
        for controller in controllers:
            modes = (True,) if args.no_perception_off else (True, False)
            by_mode = {}
            for on in modes:
                console.log(f"{site} / {controller} / perception {'on' if on else 'off'}: "
                            f"{args.sim_seconds:g} simulated s")
                by_mode[on] = run_case(site, controller, args.sim_seconds, perception=on, seed=args.seed)
                results.append(by_mode[on])
            if False in by_mode:
                r = by_mode[True]
                # the twin's own time, and the whole-loop difference (perception also changes the traffic)
                cost[(r.site, controller)] = r.stage_s["perception"] / r.sim_seconds
    if results:
        console.print(_table(results, cost))
    env_results = []
    for n in args.env_agents if args.env_episodes > 0 else ():
        console.log(f"learning env on {args.env_site}: {n} CAVs, {args.env_episodes} episodes")
        env_results.append(run_env_case(args.env_site, n, args.env_episodes, seed=args.seed))
    if env_results:
        console.print(_env_table(env_results))

    from v2i2v.bench_batch import passage_walls, worker_speedup

    speedup = None
    if args.speedup_passages > 0 and not args.env_only:  # 4 jobs: 2 sites x 2 seeds of the first controller
        console.log(f"evaluate batch: 1 worker, then 2 ({args.speedup_passages} passages per job)")
        speedup = worker_speedup(sites[:2], controllers[:1], [0, 1], args.speedup_passages)
        console.print(f"2 workers over 1: {speedup['speedup']:.2f}x ({speedup['wall_1_worker_s']:.1f} s -> "
                      f"{speedup['wall_2_workers_s']:.1f} s, {speedup['jobs']} jobs)")
    walls = []
    if args.passages_wall > 0 and not args.env_only:
        console.log(f"{args.passages_wall} passages per site and controller")
        walls = passage_walls(sites, controllers, args.passages_wall, seed=args.seed)
        for w in walls:
            console.print(f"{w['site']} / {w['controller']}: {w['passages']} passages in {w['wall_s']:.1f} s")

    out = {
        "sim_seconds": args.sim_seconds,
        "worker_speedup": speedup,
        "passage_wall": walls,
        "seed": args.seed,
        "cases": [r.as_dict() for r in results],
        "env": [r.as_dict() for r in env_results],
        "perception_cost": [
            {"site": s, "controller": c, "twin_tick_s_per_sim_s": v,
             "loop_on_minus_off_s_per_sim_s": next(
                 r.wall_per_sim_s for r in results if (r.site, r.controller, r.perception) == (s, c, True))
             - next(r.wall_per_sim_s for r in results if (r.site, r.controller, r.perception) == (s, c, False))}
            for (s, c), v in cost.items()
        ],
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench.json").write_text(json.dumps(out, indent=2))
    console.print(f"written {args.out / 'bench.json'}")
    return out


if __name__ == "__main__":
    main()
