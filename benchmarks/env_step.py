"""Cost of the learning environment: reset wall time and ``V2IParallelEnv.step`` wall time per
decision, beside SUMO's own step and the rest of the co-simulation step.

Default scene (the paper's demand on tokushima): 6 CAVs per episode among 14 background
HDVs, pedestrians and cyclists, perception on, a constant-speed policy, collisions not
ending the episode (so the CAVs stay in the scene). The reset's SUMO share is its start,
the warm state's load and its steps to the first decision. Only steps that ran exactly one
decision interval are timed. The same measurement runs in ``make bench``
(:func:`v2i2v.bench.run_env_case`).

    .venv/bin/python benchmarks/env_step.py [--site tokushima] [--cavs 6] [--episodes 3]
"""

from __future__ import annotations

import argparse
import platform

from v2i2v.bench import run_env_case


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--site", default="tokushima")
    p.add_argument("--cavs", type=int, nargs="+", default=[6])
    p.add_argument("--hdvs", type=int, default=14)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--max-episode-s", type=float, default=30.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cache-dir", default=None, help="warm-start pools (default ~/.cache/v2i2v)")
    args = p.parse_args()
    for n in args.cavs:
        r = run_env_case(args.site, n, args.episodes, hdvs=args.hdvs, seed=args.seed, cache_dir=args.cache_dir,
                         max_episode_s=args.max_episode_s)
        print(f"site {r.site}: {n} CAVs, {r.hdvs} HDVs, {r.episodes} episodes: reset {r.reset_ms:.0f} ms mean "
              f"(SUMO {r.reset_sumo_ms:.0f} ms, {r.reset_steps:.0f} steps to the first decision); "
              f"step {r.step_ms:.2f} ms/decision = SUMO {r.sumo_ms:.2f} + co-sim rest {r.cosim_ms:.2f} "
              f"+ env {r.env_ms:.2f} ({r.decisions} decisions, {r.mean_agents:.2f} agents/decision, "
              f"{r.decisions_per_s:.0f} decisions/s)")
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}")


if __name__ == "__main__":
    main()
