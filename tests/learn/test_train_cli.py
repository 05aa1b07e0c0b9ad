"""``v2i2v train offline`` through the real entry point: checkpoint, per-epoch CSV and PNG."""

from __future__ import annotations

import pandas as pd
from synthetic_data import synthetic
from typer.testing import CliRunner

from v2i2v.cli import app
from v2i2v.learn.checkpoint import load_checkpoint
from v2i2v.learn.normalized import demonstrator_returns


def test_train_offline_writes_the_checkpoint_and_its_curves(tmp_path):
    data = synthetic(n=96)
    (tmp_path / "data").mkdir()
    data.save(tmp_path / "data" / "transitions.npz")
    (tmp_path / "tiny.yaml").write_text("hidden: 8\nheads: 2\nlayers: 1\nbatch_size: 16\nthreads: 1\n")
    out = tmp_path / "ck" / "offline.pt"
    result = CliRunner().invoke(app, ["train", "offline", "--data", str(tmp_path / "data"), "--epochs", "3",
                                      "--config", str(tmp_path / "tiny.yaml"), "--out", str(out)])
    assert result.exit_code == 0, result.output
    curves = pd.read_csv(out.with_suffix(".curves.csv"))
    assert list(curves["epoch"]) == [1, 2, 3]
    for column in ("q1", "q2", "conservative1", "conservative2", "bc", "actor_value"):
        assert curves[column].notna().all()
    assert out.with_suffix(".curves.png").stat().st_size > 0
    ckpt = load_checkpoint(out, data_fingerprint=data.fingerprint)
    assert ckpt.config["epochs"] == 3 and ckpt.net.hidden == 8


def test_train_offline_names_a_missing_data_folder_and_a_bad_config(tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["train", "offline", "--data", str(tmp_path), "--out", str(tmp_path / "c.pt")])
    assert result.exit_code == 2 and "no XX_v2i2v.json" in result.output
    result = runner.invoke(app, ["train", "offline", "--data", str(tmp_path / "nope"), "--out", str(tmp_path / "c.pt")])
    assert result.exit_code == 2 and "nope: no such data folder" in result.output
    synthetic(n=16).save(tmp_path / "t.npz")
    (tmp_path / "bad.yaml").write_text("alpah: 1\n")
    result = runner.invoke(app, ["train", "offline", "--data", str(tmp_path / "t.npz"), "--config",
                                 str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "c.pt")])
    assert result.exit_code == 2 and "alpah: unknown key" in result.output


def test_demonstrator_returns_sum_each_track():
    data = synthetic(n=30)  # tracks of 10 transitions, reward 1 each
    assert list(demonstrator_returns(data)) == [10.0, 10.0, 10.0]
