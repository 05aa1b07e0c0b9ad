"""v2i2v: an open testbed for RSU-centric cooperative driving at intersections."""

__version__ = "0.1.0"


def make_parallel_env(site, **config):
    """The RSU's twin as a PettingZoo ParallelEnv (one agent per controlled CAV); see
    :class:`v2i2v.env.V2IParallelEnv`. ``site`` is a bundled site name or a folder,
    ``config`` are :class:`v2i2v.env.EnvConfig` fields."""
    from v2i2v.env import make_parallel_env as make

    return make(site, **config)


def make_env(site, **config):
    """The RSU's joint decision as a Gymnasium env; see :class:`v2i2v.env.V2ICentralEnv`.
    Arguments as for :func:`make_parallel_env`."""
    from v2i2v.env import make_env as make

    return make(site, **config)
