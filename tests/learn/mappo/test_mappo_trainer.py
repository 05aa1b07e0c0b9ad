"""MAPPO on short real campus episodes: a few updates with finite losses, the same seed gives the
same weights (in this process and through a spawned worker), a save/load round trip, the offline
actor as the start, and the CLI through its entry point."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from v2i2v.codec.observation import N_FEATURES, ObservationConfig
from v2i2v.env.reward import RewardConfig
from v2i2v.learn.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from v2i2v.learn.mappo.config import MAPPOConfig
from v2i2v.learn.mappo.trainer import load, make_algo, save, train, write_curves
from v2i2v.learn.nets import GaussianActor, NetConfig

TINY = MAPPOConfig(hidden=16, heads=2, layers=1, rollout_steps=48, minibatch=24, epochs=2, n_cavs_max=2,
                   max_episode_s=8.0, workers=0, t1_episodes=1, t2_episodes=2, success_window=4)
EPISODES = 3


def _same(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


@pytest.fixture(scope="module")
def run():
    return train(TINY, ["campus"], EPISODES)


def test_a_few_updates_with_finite_losses(run, tmp_path):
    assert len(run.episodes) == EPISODES and len(run.updates) >= 2
    assert [r["phase"] for r in run.episodes] == ["exploration", "guided", "autonomous"]
    for u in run.updates:
        assert u["loss/steps"] >= 1
        assert all(math.isfinite(u[k]) for k in ("loss/policy", "loss/value", "loss/entropy", "loss/kl"))
    for r in run.episodes:
        assert r["end_reason"] in {"all_through", "collision", "time_limit"}
        assert 1 <= r["n_cavs"] <= TINY.n_cavs_max and r["decisions"] >= 1
        assert r["return"] == pytest.approx(sum(v for k, v in r.items() if k.startswith("reward/")), abs=1e-6)
    csv, png = tmp_path / "e.csv", tmp_path / "e.png"
    write_curves(run.episodes, csv, png, window=TINY.success_window)
    assert len(csv.read_text().strip().splitlines()) == EPISODES + 1 and png.stat().st_size > 0


def test_same_seed_same_weights(run):
    again = train(TINY, ["campus"], EPISODES)
    assert _same(run.algo.actor, again.algo.actor) and _same(run.algo.critic, again.algo.critic)
    assert [r["return"] for r in run.episodes] == [r["return"] for r in again.episodes]
    other = train(TINY.replace(seed=1), ["campus"], 1)
    assert not _same(run.algo.actor, other.algo.actor)


def test_a_spawned_worker_gives_the_same_run(run):
    spawned = train(TINY.replace(workers=1), ["campus"], EPISODES)
    assert [r["return"] for r in run.episodes] == [r["return"] for r in spawned.episodes]
    assert _same(run.algo.actor, spawned.algo.actor)


def test_save_load_round_trip(run, tmp_path):
    path = save(run, tmp_path / "online.pt")
    algo = load(path)
    assert algo.config == TINY
    assert _same(algo.actor, run.algo.actor) and _same(algo.critic, run.algo.critic)
    ckpt = load_checkpoint(path)  # what the policy controller reads
    assert ckpt.algorithm == "mappo" and len(ckpt.extra["episodes"]) == EPISODES
    tokens = torch.rand((1, ckpt.net.max_entities, N_FEATURES))
    mask = torch.ones((1, ckpt.net.max_entities), dtype=torch.bool)
    with torch.no_grad():
        assert torch.equal(ckpt.actor()(tokens, mask), run.algo.actor.eval()(tokens, mask))


def test_the_config_reward_weights_the_episodes():
    """The episodes are scored with ``config.reward`` (alpha_s 0.1 by default, see TRAINING_REWARD),
    unless ``env`` names a reward: the same episode (no update before it ends) under the paper's
    alpha_s 2 has a safety term 20 times as large and the same other terms."""
    cfg = TINY.replace(rollout_steps=100)  # more than the 80 decisions of an 8 s episode
    assert cfg.reward.alpha_s == pytest.approx(0.1) and cfg.reward.alpha_succ == RewardConfig().alpha_succ
    ours = train(cfg, ["campus"], 1)
    paper = train(cfg, ["campus"], 1, env={"reward": RewardConfig()})
    assert ours.env.reward == cfg.reward and paper.env.reward == RewardConfig()
    a, b = ours.episodes[0], paper.episodes[0]
    assert a["decisions"] == b["decisions"] and a["reward/safety"] < 0
    assert b["reward/safety"] == pytest.approx(20 * a["reward/safety"], rel=1e-6)
    for term in ("success", "progress", "collision", "smooth"):
        assert b[f"reward/{term}"] == pytest.approx(a[f"reward/{term}"], abs=1e-9)


def _offline(tmp_path, hidden: int = 16):
    obs = ObservationConfig()
    torch.manual_seed(5)
    actor = GaussianActor(NetConfig(n_features=N_FEATURES, max_entities=obs.max_entities, hidden=hidden, heads=2,
                                    layers=1))
    path = save_checkpoint(tmp_path / f"offline{hidden}.pt", algorithm="cql_bc", config={}, net=actor.cfg,
                           modules={"actor": actor}, observation=obs, accel_mapping="piecewise",
                           data_fingerprint="abc", seed=5)
    return path, actor


def test_actor_starts_from_the_offline_checkpoint(tmp_path):
    path, offline = _offline(tmp_path)
    algo = make_algo(TINY, ObservationConfig(), load_checkpoint(path))
    assert _same(algo.actor, offline)
    fresh = make_algo(TINY, ObservationConfig())
    assert not _same(fresh.actor, offline)


def test_a_size_mismatch_is_a_clear_error(tmp_path):
    path, _ = _offline(tmp_path, hidden=32)
    with pytest.raises(CheckpointError, match="hidden 32.*hidden 16"):
        train(TINY, ["campus"], 1, init=path)


def test_cli_online_smoke(tmp_path):
    from v2i2v.cli import app

    path, _ = _offline(tmp_path)
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text("hidden: 16\nheads: 2\nlayers: 1\nrollout_steps: 48\nminibatch: 24\nepochs: 1\n"
                   "n_cavs_max: 2\nmax_episode_s: 8.0\n")
    out = tmp_path / "online.pt"
    result = CliRunner().invoke(app, ["train", "online", "--init", str(path), "--sites", "campus", "--episodes", "2",
                                      "--out", str(out), "--workers", "0", "--config", str(cfg)])
    assert result.exit_code == 0, result.output
    assert load_checkpoint(out).data_fingerprint == "abc"
    for suffix in (".episodes.csv", ".updates.csv", ".curves.png"):
        assert out.with_suffix(suffix).is_file()
    bad = CliRunner().invoke(app, ["train", "online", "--sites", "campus", "--episodes", "1", "--out",
                                   str(tmp_path / "x.pt"), "--init", str(tmp_path / "missing.pt"), "--workers", "0"])
    assert bad.exit_code == 2 and "missing.pt" in bad.output
