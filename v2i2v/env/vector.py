"""Several envs side by side, each in a spawned worker process.

libsumo holds one simulation per process, so two envs in one process would share
(and silently take over) one SUMO: a second env's ``reset`` is an error there
(see :class:`v2i2v.sim.simulation.Simulation`). :func:`make_vector_env` gives
gymnasium's :class:`~gymnasium.vector.AsyncVectorEnv` over one
:class:`~v2i2v.env.gym.V2ICentralEnv` per site, each in a process of its own
started with ``spawn`` (a forked child would inherit the parent's libsumo state).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Sequence

from gymnasium.vector import AsyncVectorEnv

from v2i2v.env.config import EnvConfig
from v2i2v.env.gym import V2ICentralEnv
from v2i2v.sites.site import Site


def _make_env(site: str, config: EnvConfig) -> V2ICentralEnv:
    return V2ICentralEnv(site, config)


def make_vector_env(sites: Sequence[str | Path | Site], config: EnvConfig | None = None,
                    **kwargs) -> AsyncVectorEnv:
    """An :class:`~gymnasium.vector.AsyncVectorEnv` of one env per entry of ``sites`` (bundled
    names or folders; a site may repeat), each in a spawned process.

    ``config`` (or ``kwargs``, :class:`~v2i2v.env.config.EnvConfig` fields) is shared by all,
    so their spaces agree. ``reset(seed=s)`` seeds env ``i`` with ``s + i``; each env's
    ``info["site"]`` names its site.
    """
    if config is not None and kwargs:
        raise TypeError("pass either config or EnvConfig fields as keyword arguments, not both")
    if not sites:
        raise ValueError("make_vector_env needs at least one site")
    cfg = config if config is not None else EnvConfig.from_kwargs(**kwargs)
    names = [str(s.folder) if isinstance(s, Site) else str(s) for s in sites]
    return AsyncVectorEnv([functools.partial(_make_env, name, cfg) for name in names], context="spawn")
