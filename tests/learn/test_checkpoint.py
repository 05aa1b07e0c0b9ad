"""Checkpoints refuse a missing file, a foreign file, another feature layout and other shapes,
each with an error naming the file and the mismatch."""

from __future__ import annotations

import pytest
import torch
from synthetic_data import synthetic

from v2i2v.learn.checkpoint import CheckpointError, load_checkpoint, load_module
from v2i2v.learn.cql_bc.config import CQLBCConfig
from v2i2v.learn.cql_bc.trainer import save, train
from v2i2v.learn.nets import GaussianActor, NetConfig

TINY = CQLBCConfig(hidden=8, heads=2, layers=1, batch_size=16, epochs=1, steps_per_epoch=2, threads=1)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    data = synthetic(n=64)
    return save(train(data, TINY), data, tmp_path_factory.mktemp("ckpt") / "tiny.pt"), data


def _rewrite(path, tmp_path, change):
    blob = torch.load(path, weights_only=True)
    change(blob)
    out = tmp_path / "changed.pt"
    torch.save(blob, out)
    return out


def test_a_missing_or_foreign_file_names_the_path(tmp_path):
    with pytest.raises(CheckpointError, match="nope.pt: checkpoint not found"):
        load_checkpoint(tmp_path / "nope.pt")
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    with pytest.raises(CheckpointError, match="junk.pt: not a readable checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"a": 1}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="other.pt: not a v2i2v policy checkpoint"):
        load_checkpoint(tmp_path / "other.pt")


def test_another_feature_layout_is_refused_naming_the_feature(checkpoint, tmp_path):
    path, _ = checkpoint

    def rename(blob):
        blob["features"][5][0] = "x_east"

    def rescale(blob):
        blob["features"][6][1] = 50.0

    with pytest.raises(CheckpointError, match="column 5: 'x_east' in the checkpoint, 'x' in the observation"):
        load_checkpoint(_rewrite(path, tmp_path, rename))
    with pytest.raises(CheckpointError, match="feature 'y' is scaled by 50 in the checkpoint, by 75"):
        load_checkpoint(_rewrite(path, tmp_path, rescale))
    with pytest.raises(CheckpointError, match="features per token"):
        load_checkpoint(_rewrite(path, tmp_path, lambda b: b["features"].pop()))


def test_weights_of_another_shape_are_refused_naming_the_parameter(checkpoint, tmp_path):
    path, data = checkpoint
    with pytest.raises(CheckpointError, match=r"actor\.encoder\.position has shape \(4, 8\) in the checkpoint, \(4, 16\) expected"):
        load_checkpoint(_rewrite(path, tmp_path, lambda b: b["net"].update(hidden=16)))
    ckpt = load_checkpoint(path)
    other = GaussianActor(NetConfig(n_features=ckpt.net.n_features, max_entities=ckpt.net.max_entities + 2, hidden=8,
                                    heads=2, layers=1))
    with pytest.raises(CheckpointError, match="actor.encoder.position has shape"):
        load_module(other, ckpt, "actor")
    with pytest.raises(CheckpointError, match="trained on data"):
        load_checkpoint(path, data_fingerprint=synthetic(n=64, seed=3).fingerprint)
