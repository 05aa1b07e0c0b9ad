"""CQL + BC's contract on a tiny dataset: losses fall, the data's actions get the higher Q,
pure behaviour cloning reproduces them, save/load and a fixed seed give identical results."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from synthetic_data import synthetic

from v2i2v.config import ConfigError
from v2i2v.learn.checkpoint import load_checkpoint
from v2i2v.learn.cql_bc.config import PAPER, CQLBCConfig, load_config
from v2i2v.learn.cql_bc.torch_impl import bc_loss
from v2i2v.learn.cql_bc.trainer import TensorData, save, train

TINY = CQLBCConfig(hidden=16, heads=2, layers=1, batch_size=32, epochs=10, n_actions=8, threads=1, dropout=0.0, holdout_share=0.0,
                   critic_lr=3e-3, actor_lr=1e-3)


@pytest.fixture(scope="module")
def data():
    return synthetic()


@pytest.fixture(scope="module")
def trained(data):
    return train(data, TINY)


def _actor_actions(actor, data) -> np.ndarray:
    with torch.inference_mode():
        return actor(torch.from_numpy(data.tokens), torch.from_numpy(data.mask))[:, 0].numpy()


def test_losses_fall(trained):
    first, last = trained.history[0], trained.history[-1]
    assert last["q1"] < first["q1"] and last["q2"] < first["q2"]
    assert last["bc"] < first["bc"]
    assert len(trained.history) == TINY.epochs and last["steps"] == TINY.epochs * (256 // TINY.batch_size)


def test_q_of_dataset_actions_exceeds_q_of_uniform_actions(trained, data):
    t = TensorData(data)
    q_data = trained.algo.q_values(t.tokens, t.mask, t.action)  # (N,)
    uniform = torch.rand((len(data), 16, 2), generator=torch.Generator().manual_seed(1)) * 2 - 1
    q_uniform = trained.algo.q_values(t.tokens, t.mask, uniform)  # (N, 16)
    assert q_data.mean() > q_uniform.mean()


def test_pure_behaviour_cloning_reproduces_the_data_actions(data):
    cfg = TINY.replace(alpha=0.0, lambda_bc=100.0, epochs=25, actor_lr=3e-3)
    result = train(data, cfg)
    err = np.abs(_actor_actions(result.algo.actor.eval(), data) - data.action).mean()
    baseline = np.abs(data.action - data.action.mean(axis=0)).mean()  # the best constant action
    assert err < 0.3 * baseline


def test_save_load_gives_identical_actions(trained, data, tmp_path):
    path = save(trained, data, tmp_path / "c.pt")
    ckpt = load_checkpoint(path, data_fingerprint=data.fingerprint)
    np.testing.assert_array_equal(_actor_actions(ckpt.actor(), data), _actor_actions(trained.algo.actor.eval(), data))
    assert ckpt.config["alpha"] == TINY.alpha and ckpt.seed == TINY.seed and ckpt.git_commit
    assert ckpt.data_fingerprint == data.fingerprint and ckpt.extra["history"][-1]["epoch"] == TINY.epochs


def test_a_fixed_seed_gives_identical_results(data):
    cfg = TINY.replace(epochs=2)
    a, b, c = train(data, cfg), train(data, cfg), train(data, cfg.replace(seed=1))
    assert a.history[-1] | {"wall_s": 0} == b.history[-1] | {"wall_s": 0}
    np.testing.assert_array_equal(_actor_actions(a.algo.actor.eval(), data), _actor_actions(b.algo.actor.eval(), data))
    assert not np.array_equal(_actor_actions(a.algo.actor.eval(), data), _actor_actions(c.algo.actor.eval(), data))


def test_the_mixed_buffer_and_the_pooling_encoder_train(data):
    result = train(data, TINY.replace(epochs=1, mixed_buffer=True, attention=False))
    assert np.isfinite(result.history[-1]["q1"])


def test_config_errors_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match="cql_bc.tau"):
        CQLBCConfig(tau=0.0)
    with pytest.raises(ConfigError, match="multiple of cql_bc.heads"):
        CQLBCConfig(hidden=10, heads=4)
    (tmp_path / "c.yaml").write_text("alpha: 2.0\nlamda_bc: 1.0\n")
    with pytest.raises(ConfigError, match="lamda_bc: unknown key"):
        load_config(tmp_path / "c.yaml")
    (tmp_path / "c.yaml").write_text("alpha: 2.0\n")
    assert load_config(tmp_path / "c.yaml", preset="paper") == PAPER.replace(alpha=2.0)
    assert (PAPER.hidden, PAPER.heads, PAPER.layers, PAPER.dropout) == (256, 8, 3, 0.1)


def test_bc_loss_reads_every_labelled_row_and_nothing_else():
    action = torch.tensor([[[0.5, 0.0], [1.0, 1.0], [9.0, 9.0]]])  # (1, 3, 2)
    labels = torch.tensor([[[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]]])
    ego_only = torch.tensor([[True, False, False]])
    assert bc_loss(action, labels, ego_only).item() == pytest.approx(0.25)  # the single-CAV BC term
    assert bc_loss(action, labels, torch.tensor([[True, True, False]])).item() == pytest.approx((0.25 + 1.0) / 2)


def test_multi_cav_labels_teach_the_other_controlled_rows():
    single, multi = synthetic(), synthetic(multi_cav=True)
    cfg = TINY.replace(alpha=0.0, lambda_bc=100.0, epochs=25, actor_lr=3e-3)
    row1 = multi.labels[:, 1]
    errors = []
    for data in (single, multi):
        actor = train(data, cfg).algo.actor.eval()
        with torch.inference_mode():
            out = actor(torch.from_numpy(data.tokens), torch.from_numpy(data.mask))[:, 1].numpy()
        errors.append(np.abs(out - row1).mean())
    assert errors[1] < 0.5 * errors[0]


def test_held_out_tracks_lend_no_label_to_training(tmp_path):
    data = synthetic(multi_cav=True)
    t = TensorData(data, unlabel=np.array([3]))
    assert not t.label_mask[torch.from_numpy(data.label_track == 3)].any()
    assert t.label_mask.sum() == data.label_mask.sum() - (data.label_track == 3).sum()
    result = train(data, TINY.replace(epochs=1, holdout_share=0.2))
    assert np.isfinite(result.history[-1]["heldout_bc"])
    ckpt = load_checkpoint(save(result, data, tmp_path / "m.pt"))
    assert not ckpt.single_cav  # the policy controller runs it on the joint observation
    assert load_checkpoint(save(train(synthetic(), TINY.replace(epochs=1)), synthetic(), tmp_path / "s.pt")).single_cav
