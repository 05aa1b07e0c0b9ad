"""The env's observation is the one a controller builds from what it sees.

One run, driven through the env with a fixed policy: the env's controller records, at every
decision, what the co-simulation hands it (the view, the controlled CAVs and its context:
shared routes and signal states) and builds the observation from those alone with the run's
codec (``ctx.codec``), as the ``policy`` controller does. At every decision the agents acted
on, that observation must be identical to the env's, on a signalised site (fukuoka: the
right-of-way feature reads the signal states) and an unsignalised one (tokushima)."""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
import pytest

from v2i2v.channel.v2i import ChannelConfig
from v2i2v.codec import CodecConfig
from v2i2v.codec.observation import COLUMN, Observation
from v2i2v.env import EnvConfig, ExternalController, V2IParallelEnv
from v2i2v.sim.cosim import RunConfig
from v2i2v.twin.local import PerceptionConfig
from v2i2v.world import RoadUsers

ACTION = np.array([0.2, 0.0], dtype=np.float32)  # a fixed policy: mild acceleration, keep the lane


class RecordingController(ExternalController):
    """The env's controller, recording the observation it can build from its own inputs."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: dict[float, tuple[tuple[str, ...], Observation, Observation]] = {}

    def act(self, view: RoadUsers, controlled: Sequence[str]):
        codec, ctx = self.ctx.codec, self.ctx
        obs = codec.observe_context(view, controlled, ctx)
        unsignalled = codec.observe(view, controlled, ctx.cav_routes, signals={})  # as if it knew no signals
        self.seen[round(view.time_s, 6)] = (tuple(controlled), obs, unsignalled)
        return super().act(view, controlled)


def same(a: Observation, b: Observation) -> bool:
    return (a.ids == b.ids and a.n_controlled == b.n_controlled and np.array_equal(a.tokens, b.tokens)
            and np.array_equal(a.mask, b.mask) and np.array_equal(a.raw, b.raw))


@pytest.mark.parametrize("site", ["fukuoka", "tokushima"])
def test_env_and_controller_observations_are_identical_at_every_decision(site):
    recorder = RecordingController()
    env = V2IParallelEnv(site, EnvConfig(n_cavs=3, max_episode_s=20.0), controller=recorder)
    decisions = signal_dependent = 0
    try:
        for seed in (0, 1):
            env.reset(seed=seed)
            while env.agents:
                now = round(env.cosim.sim.time_s, 6)
                agents, observed = tuple(env.agents), env.last_observation
                env.step({vid: ACTION for vid in agents})
                assert now in recorder.seen, f"no decision at t={now} s"
                controlled, built, unsignalled = recorder.seen[now]
                assert controlled == agents
                assert same(observed, built), f"observations differ at t={now} s on {site}"
                decisions += 1
                col = COLUMN["right_of_way"]
                n = observed.n_controlled
                signal_dependent += int(not np.array_equal(built.raw[:n, col], unsignalled.raw[:n, col]))
    finally:
        env.close()
    assert decisions > 20
    if site == "fukuoka":  # the signals decide the right of way there: the test sees them
        assert signal_dependent > 0


def test_the_env_takes_a_run_config_and_its_lossy_channel():
    """Training can use the channel (and codec) evaluation uses: the env built from a RunConfig."""
    run = RunConfig(site="tokushima", downlink=ChannelConfig(delay_s=0.1, jitter_s=0.05, loss="bernoulli",
                                                             loss_prob=0.3),
                    codec=CodecConfig(accel_mapping="affine"))
    cfg = EnvConfig.from_run_config(run, n_cavs=2, max_episode_s=10.0)
    assert cfg.delay_s == 0.1 and cfg.accel_mapping == "affine"
    recorder = RecordingController()
    env = V2IParallelEnv("tokushima", cfg, controller=recorder)
    try:
        assert env.cosim.config.downlink == dataclasses.replace(run.downlink, hold_s=run.command_hold_s)
        assert env.codec.config == run.codec
        env.reset(seed=0)
        while env.agents:
            env.step({vid: ACTION for vid in env.agents})
        link = env.cosim.downlink.stats()
        assert link["sent"] > 10 and 0 < link["lost"] < link["sent"]  # the lossy link carried the env's commands
        assert recorder.ctx.codec is env.codec  # the controller's codec is the env's
    finally:
        env.close()
    with pytest.raises(ValueError, match="uplink delay plus perception latency must be 0"):
        EnvConfig.from_run_config(dataclasses.replace(run, uplink=ChannelConfig(delay_s=0.05)))
    with pytest.raises(ValueError, match="perception latency must be 0|latency_s must be 0"):
        EnvConfig(perception_config=PerceptionConfig(rsu=dataclasses.replace(PerceptionConfig().rsu, latency_s=0.05)))
