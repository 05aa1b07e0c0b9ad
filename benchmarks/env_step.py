"""Cost of one environment decision: ``V2IParallelEnv.step`` wall time per decision.

Default scene (the paper's demand on tokushima): 6 CAVs per episode among 14
background HDVs, pedestrians and cyclists, perception on, a constant-speed
policy, collisions not ending the episode (so the CAVs stay in the scene). Only
steps that ran exactly one decision interval are timed; the idle run-on to the
next takeover (no agent in the zone) is reported apart.

    .venv/bin/python benchmarks/env_step.py [--site tokushima] [--episodes 3] [--no-perception]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

import v2i2v


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--site", default="tokushima")
    p.add_argument("--cavs", type=int, default=6)
    p.add_argument("--hdvs", type=int, default=14)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--max-episode-s", type=float, default=60.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-perception", action="store_true", help="the RSU sees ground truth")
    args = p.parse_args()

    env = v2i2v.make_parallel_env(args.site, n_cavs_max=args.cavs, n_cavs=args.cavs, hdvs=args.hdvs,
                                  max_episode_s=args.max_episode_s, end_on_collision=False,
                                  perception=not args.no_perception)
    decision_ms, agents, idle_ms, reset_s = [], [], [], []
    for ep in range(args.episodes):
        t0 = time.perf_counter()
        env.reset(seed=args.seed + ep)
        reset_s.append(time.perf_counter() - t0)
        while env.agents:
            n, steps = len(env.agents), env.cosim.steps
            actions = {a: np.zeros(2, dtype=np.float32) for a in env.agents}
            t0 = time.perf_counter()
            env.step(actions)
            ms = (time.perf_counter() - t0) * 1e3
            if env.cosim.steps - steps == env.decide_every:
                decision_ms.append(ms)
                agents.append(n)
            else:
                idle_ms.append(ms)
    env.close()

    d = np.array(decision_ms)
    cfg = env.config
    print(f"site {args.site}: {args.cavs} CAVs, {args.hdvs} HDVs, pedestrians and cyclists; "
          f"perception {'off' if args.no_perception else 'on'}; step {cfg.step_length_s:g} s, "
          f"decision {cfg.decision_interval_s:g} s, delay {cfg.delay_s:g} s")
    print(f"env.step: {d.mean():.2f} ms/decision mean, {np.percentile(d, 95):.2f} ms p95 "
          f"({len(d)} decisions, {np.mean(agents):.1f} agents on average, max {max(agents)})")
    print(f"reset (SUMO start + run to the first takeover): {np.mean(reset_s) * 1e3:.0f} ms mean; "
          f"{len(idle_ms)} steps ran on to a later takeover")
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}")


if __name__ == "__main__":
    main()
