"""The curriculum (eq. 24), the KL threshold (eq. 25), the learning rate (eq. 26) and the config."""

from __future__ import annotations

import pytest

from v2i2v.config import ConfigError
from v2i2v.learn.mappo.config import CPU, PAPER, MAPPOConfig, load_config
from v2i2v.learn.mappo.curriculum import PHASES, Curriculum

CFG = MAPPOConfig(t1_episodes=3, t2_episodes=5, success_window=4, delta_0=0.02, kappa=0.5)


def test_phase_switches_at_t1_and_t2():
    cur = Curriculum(CFG)
    assert [PHASES[cur.phase(t)] for t in range(7)] == ["exploration"] * 3 + ["guided"] * 2 + ["autonomous"] * 2
    assert cur.params(2) is CFG.exploration and cur.params(3) is CFG.guided and cur.params(5) is CFG.autonomous
    assert CFG.exploration.min_std > CFG.guided.min_std > CFG.autonomous.min_std


def test_kl_threshold_per_phase_and_success():
    cur = Curriculum(CFG)
    assert cur.kl_threshold(0) == pytest.approx(5 * 0.02)
    assert cur.kl_threshold(3) == pytest.approx(2 * 0.02)
    assert cur.kl_threshold(5) == pytest.approx(2 * 0.02)  # rho = 0: f = 2, continuous with the guided phase
    for s in (True, True, True, False):
        cur.record(s)
    assert cur.success_rate == pytest.approx(0.75)
    assert cur.kl_threshold(5) == pytest.approx(0.02 * 1.25)
    assert cur.kl_threshold(0) == pytest.approx(5 * 0.02)  # the early phases ignore the success rate


def test_learning_rate_follows_the_sliding_success_window():
    cur = Curriculum(CFG)
    assert cur.lr(1e-3) == pytest.approx(1e-3)
    for s in (True, True, True, True):
        cur.record(s)
    assert cur.lr(1e-3) == pytest.approx(1.5e-3)
    for s in (False, False):  # the window keeps the last 4: two successes left
        cur.record(s)
    assert cur.success_rate == pytest.approx(0.5)
    assert cur.lr(1e-3) == pytest.approx(1.25e-3)


def test_presets_and_yaml(tmp_path):
    assert (PAPER.hidden, PAPER.heads, PAPER.layers, PAPER.dropout) == (256, 8, 3, 0.1)
    assert (CPU.gamma, CPU.gae_lambda, CPU.clip) == (0.99, 0.95, 0.1)
    path = tmp_path / "m.yaml"
    path.write_text("clip: 0.2\nexploration: {min_std: 0.9, arrival_spread_s: 8.0, hdv_density: 0.2}\n")
    cfg = load_config(path)
    assert cfg.clip == 0.2 and cfg.exploration.min_std == 0.9 and cfg.guided == CPU.guided
    path.write_text("clipp: 0.2\n")
    with pytest.raises(ConfigError, match="clipp"):
        load_config(path)
    with pytest.raises(ConfigError, match="t1_episodes"):
        MAPPOConfig(t1_episodes=10, t2_episodes=5)
    with pytest.raises(ConfigError, match="preset"):
        load_config(None, "gpu")
