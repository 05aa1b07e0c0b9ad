"""How often a driver gets every CAV of an env episode through without a collision, by N.

    .venv/bin/python benchmarks/offline_success.py ck/offline.pt [rsu-fcfs sumo ...] \
        [--site campus] [--seeds 7] [--cavs 1,2,3,4,5,6]

Each driver drives the same episodes of :class:`~v2i2v.env.parallel.V2IParallelEnv` (the env's
evaluation conditions): for every N in ``--cavs``, ``--seeds`` episodes seeded 0, 1, ... with N
CAVs (42 by default). A driver is a checkpoint (its actor's mean action, one torch thread),
``rsu-fcfs`` (the reservation baseline, through :class:`~v2i2v.learn.data.demonstrate.Demonstrator`)
or ``sumo`` (SUMO's driver model, the recorded demonstrators). Success: the episode ended
with every CAV through and no collision. Prints one table row per driver; ``v2i2v demonstrate``
seeds its episodes from 1000 by default, clear of these.
"""

from __future__ import annotations

import argparse
import dataclasses
import time


def success_by_n(site: str, driver: str, seeds: int, cavs: list[int]) -> tuple[dict[int, float], dict[str, int]]:
    """Success rate per N and the episodes' end reasons of ``driver``."""
    from v2i2v.env.config import EnvConfig
    from v2i2v.env.parallel import V2IParallelEnv

    env_config, act, controller = EnvConfig(), None, None
    if driver == "sumo":
        from v2i2v.env.actions import SumoDrivers

        controller = SumoDrivers()
    elif driver == "rsu-fcfs":
        from v2i2v.controllers import make_controller
        from v2i2v.learn.data.demonstrate import Demonstrator

        controller = Demonstrator(make_controller("rsu-fcfs"))
    else:
        from v2i2v.learn.normalized import actor_driver

        act, needs = actor_driver(driver)
        env_config = dataclasses.replace(needs, n_cavs=None)  # the checkpoint's codec, N as asked
    env = V2IParallelEnv(site, env_config, controller=controller)
    rates, reasons = {}, {}
    try:
        for n in cavs:
            ok = 0
            for s in range(seeds):
                obs, _ = env.reset(seed=s, options={"n_cavs": n})
                while env.agents:
                    obs, *_ = env.step({v: (act(obs[v]) if act else None) for v in list(env.agents)})
                ok += int(env.succeeded)
                reasons[str(env.end_reason)] = reasons.get(str(env.end_reason), 0) + 1
            rates[n] = ok / seeds
    finally:
        env.close()
    return rates, reasons


def main() -> None:
    import torch

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("drivers", nargs="+", help="checkpoint paths, rsu-fcfs or sumo")
    p.add_argument("--site", default="campus")
    p.add_argument("--seeds", type=int, default=7)
    p.add_argument("--cavs", default="1,2,3,4,5,6")
    a = p.parse_args()
    torch.set_num_threads(1)
    cavs = [int(v) for v in a.cavs.split(",")]
    print(f"| driver | success | {' | '.join(f'N={n}' for n in cavs)} | end reasons | wall [s] |")
    print(f"|---|---|{'---|' * len(cavs)}---|---|")
    for driver in a.drivers:
        start = time.perf_counter()
        rates, reasons = success_by_n(a.site, driver, a.seeds, cavs)
        mean = sum(rates.values()) / len(rates)
        ends = ", ".join(f"{k} {v}" for k, v in sorted(reasons.items()))
        print(f"| {driver} | {mean:.3f} | {' | '.join(f'{rates[n]:.2f}' for n in cavs)} | {ends} | "
              f"{time.perf_counter() - start:.0f} |", flush=True)


if __name__ == "__main__":
    main()
