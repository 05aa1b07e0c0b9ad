"""The RSU's local digital twin as a learning environment: centralized observation,
actions over the V2I downlink, the paper's reward, a PettingZoo ParallelEnv and the
Gymnasium view of the joint policy."""

from v2i2v.env.actions import ExternalController
from v2i2v.env.config import EnvConfig
from v2i2v.env.gym import V2ICentralEnv
from v2i2v.env.observation import FEATURES, FeatureSpec, Observation, ObservationConfig, feature_table, observe
from v2i2v.env.parallel import V2IParallelEnv
from v2i2v.env.reward import TERMS, RewardConfig, reward_terms

__all__ = [
    "FEATURES",
    "TERMS",
    "EnvConfig",
    "ExternalController",
    "FeatureSpec",
    "Observation",
    "ObservationConfig",
    "RewardConfig",
    "V2ICentralEnv",
    "V2IParallelEnv",
    "feature_table",
    "make_env",
    "make_parallel_env",
    "observe",
    "reward_terms",
]


def make_parallel_env(site, **config) -> V2IParallelEnv:
    """A :class:`V2IParallelEnv` of ``site`` (a bundled name or a folder); ``config`` are
    :class:`EnvConfig` fields (``observation``/``reward`` as dicts or configs)."""
    return V2IParallelEnv(site, EnvConfig.from_kwargs(**config))


def make_env(site, **config) -> V2ICentralEnv:
    """A :class:`V2ICentralEnv` of ``site``; ``config`` as for :func:`make_parallel_env`."""
    return V2ICentralEnv(site, EnvConfig.from_kwargs(**config))
