"""The paper's ablations: episodes to convergence on hand-made success sequences, the table's order
line, ``train online --no-pretrain`` / ``--no-attention`` errors, and a tiny ``train ablations`` on a
short campus recording that writes the four variants, the figure and the table, and reuses them."""

from __future__ import annotations

import pandas as pd
import pytest
from synthetic_data import synthetic
from typer.testing import CliRunner

from v2i2v.cli import app
from v2i2v.codec.observation import N_FEATURES, ObservationConfig
from v2i2v.learn.ablations import NOT_REACHED, VARIANTS, convergence_episode, markdown, moving_success_rate
from v2i2v.learn.checkpoint import load_checkpoint, save_checkpoint
from v2i2v.learn.data.record import RecordConfig, record
from v2i2v.learn.nets import GaussianActor, NetConfig


def test_moving_success_rate_is_the_share_over_the_last_window():
    assert list(moving_success_rate([1, 0, 1, 1, 0], 2)) == [1.0, 0.5, 0.5, 1.0, 0.5]


def test_convergence_when_reached_and_kept():
    assert convergence_episode([0, 0, 1, 1, 1, 1, 1, 1], window=4, level=0.75) == 5
    assert convergence_episode([1, 1, 1, 1, 0, 1, 1, 1, 1, 0], window=5, level=0.8) == 5  # 4/5 = 0.8 counts


def test_convergence_never_reached():
    assert convergence_episode([0] * 12, window=4, level=0.8) is None
    assert convergence_episode([1, 0] * 10, window=4, level=0.8) is None
    assert convergence_episode([1, 1, 1], window=4, level=0.8) is None  # the window is never full
    assert convergence_episode([], window=4, level=0.8) is None


def test_convergence_reached_then_lost_counts_only_what_stays():
    assert convergence_episode([1] * 8 + [0] * 4, window=4, level=0.75) is None
    # above from episode 4 to 7, below at 8-10, above again from 11 on
    assert convergence_episode([1] * 6 + [0, 0] + [1] * 8, window=4, level=0.75) == 11


def test_the_table_says_where_the_order_differs_from_the_papers():
    def row(name, at):
        return {"variant": name, "episodes": 900, "wall_min": 1.0, "final_success_rate": 0.9,
                "final_mean_return": 10.0, "converged_at_episode": at, "paper_episodes": VARIANTS[name].paper}

    same = markdown([row("full", 200), row("online-only", 900), row("no-attention", 400),
                     row("mixed-buffer", 500)], 20, 0.8)
    assert "| online-only | 900 | 1.00 | 0.90 | 10.0 | 900 | >800 |" in same
    assert "full (200) < no-attention (400) < mixed-buffer (500) < online-only (900)" in same
    assert "The same order as the paper's." in same
    assert "The order differs: online-only before full." in markdown([row("full", 600), row("online-only", 300)],
                                                                     20, 0.8)
    missed = markdown([row("full", NOT_REACHED), row("online-only", NOT_REACHED), row("mixed-buffer", 300)], 20, 0.8)
    assert "| full | 900 | 1.00 | 0.90 | 10.0 | not reached | ~250 |" in missed
    assert "Converged here: mixed-buffer (300); not reached: full, online-only" in missed
    assert "The order differs: mixed-buffer before full." in missed
    slow = markdown([row("full", 250), row("online-only", NOT_REACHED)], 20, 0.8)
    assert "No variant converged before one the paper ranks faster" in slow


def _actor_checkpoint(tmp_path, attention: bool):
    obs = ObservationConfig()
    actor = GaussianActor(NetConfig(n_features=N_FEATURES, max_entities=obs.max_entities, hidden=16, heads=2,
                                    layers=1, attention=attention))
    return save_checkpoint(tmp_path / f"offline_{attention}.pt", algorithm="cql_bc", config={}, net=actor.cfg,
                           modules={"actor": actor}, observation=obs, accel_mapping="piecewise",
                           data_fingerprint="abc", seed=0)


TINY_ONLINE = ("hidden: 16\nheads: 2\nlayers: 1\nrollout_steps: 48\nminibatch: 24\nepochs: 1\nn_cavs_max: 2\n"
               "max_episode_s: 8.0\nt1_episodes: 1\nt2_episodes: 2\nsuccess_window: 2\n")
TINY_OFFLINE = "hidden: 16\nheads: 2\nlayers: 1\nbatch_size: 16\nthreads: 1\n"


def test_no_pretrain_with_init_and_no_attention_with_an_attention_checkpoint_are_errors(tmp_path):
    path = _actor_checkpoint(tmp_path, attention=True)
    (tmp_path / "tiny.yaml").write_text(TINY_ONLINE)
    base = ["train", "online", "--sites", "campus", "--episodes", "1", "--workers", "0", "--config",
            str(tmp_path / "tiny.yaml"), "--out", str(tmp_path / "o.pt")]
    both = CliRunner().invoke(app, base + ["--no-pretrain", "--init", str(path)])
    assert both.exit_code == 2 and "--no-pretrain" in both.output and "--init" in both.output
    mismatch = CliRunner().invoke(app, base + ["--no-attention", "--init", str(path)])
    assert mismatch.exit_code == 2 and "attention True" in mismatch.output and "attention False" in mismatch.output
    assert not (tmp_path / "o.pt").exists()


def test_no_attention_and_no_pretrain_train_the_pooling_encoder_from_scratch(tmp_path):
    data = synthetic(n=64, entities=32)  # the default observation's 32 tokens
    data.save(tmp_path / "t.npz")
    (tmp_path / "off.yaml").write_text(TINY_OFFLINE)
    offline = CliRunner().invoke(app, ["train", "offline", "--data", str(tmp_path / "t.npz"), "--epochs", "1",
                                       "--steps-per-epoch", "2", "--no-attention", "--config",
                                       str(tmp_path / "off.yaml"), "--out", str(tmp_path / "off.pt")])
    assert offline.exit_code == 0, offline.output
    assert load_checkpoint(tmp_path / "off.pt").net.attention is False
    (tmp_path / "on.yaml").write_text(TINY_ONLINE)
    online = CliRunner().invoke(app, ["train", "online", "--no-pretrain", "--no-attention", "--sites", "campus",
                                      "--episodes", "1", "--workers", "0", "--config", str(tmp_path / "on.yaml"),
                                      "--out", str(tmp_path / "on.pt")])
    assert online.exit_code == 0, online.output
    ckpt = load_checkpoint(tmp_path / "on.pt")
    assert ckpt.net.attention is False and ckpt.extra["init"] is None
    assert not any("attn" in k for k in ckpt.state["actor"])  # the PoolEncoder, no attention weights


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campus")
    record(RecordConfig(site="campus", minutes=0.8, seed=3, warmup_s=30.0), folder)  # ~160 transitions
    return folder


def test_train_ablations_writes_four_variants_the_figure_and_the_table_and_reuses_them(recording, tmp_path):
    (tmp_path / "on.yaml").write_text(TINY_ONLINE)
    (tmp_path / "off.yaml").write_text(TINY_OFFLINE)
    out = tmp_path / "abl"
    args = ["train", "ablations", "--data", str(recording), "--sites", "campus", "--episodes", "2", "--seed", "1",
            "--offline-epochs", "1", "--offline-steps", "3", "--workers", "0", "--offline-config",
            str(tmp_path / "off.yaml"), "--online-config", str(tmp_path / "on.yaml"), "--out", str(out)]
    first = CliRunner().invoke(app, args)
    assert first.exit_code == 0, first.output
    for name, variant in VARIANTS.items():
        folder = out / name
        for f in ("online.pt", "online.episodes.csv", "online.updates.csv", "online.curves.png", "done.json"):
            assert (folder / f).is_file(), f"{name}/{f}"
        assert (folder / "offline.pt").is_file() == variant.pretrain
        online = load_checkpoint(folder / "online.pt")
        assert online.net.attention == variant.attention and online.seed == 1
        assert (online.extra["init"] is not None) == variant.pretrain
        if variant.pretrain:
            offline = load_checkpoint(folder / "offline.pt")
            assert offline.config["mixed_buffer"] == variant.mixed_buffer
            assert offline.config["attention"] == variant.attention
            assert offline.extra["history"][-1]["steps"] == 3
        assert len(pd.read_csv(folder / "online.episodes.csv")) == 2
    table = pd.read_csv(out / "ablations.csv")
    assert list(table["variant"]) == list(VARIANTS) and list(table["episodes"]) == [2, 2, 2, 2]
    assert list(table["paper_episodes"]) == ["~250", ">800", "~500", "~600"]
    assert (out / "ablations.png").stat().st_size > 0 and "| full | 2 |" in (out / "ablations.md").read_text()

    stamps = {n: (out / n / "online.pt").stat().st_mtime_ns for n in VARIANTS}
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 0, again.output
    assert again.output.count("(reused)") == 4, again.output
    assert all((out / n / "online.pt").stat().st_mtime_ns == stamps[n] for n in VARIANTS)
    assert pd.read_csv(out / "ablations.csv").equals(table)

    # an interrupted variant (no done.json) reuses its finished offline stage and trains online again
    offline_stamp = (out / "full" / "offline.pt").stat().st_mtime_ns
    returns = pd.read_csv(out / "full" / "online.episodes.csv")["return"]
    (out / "full" / "done.json").unlink()
    resumed = CliRunner().invoke(app, args + ["--variants", "full"])
    assert resumed.exit_code == 0, resumed.output
    assert (out / "full" / "offline.pt").stat().st_mtime_ns == offline_stamp
    assert (out / "full" / "online.pt").stat().st_mtime_ns != stamps["full"]
    assert (out / "full" / "done.json").is_file()
    assert pd.read_csv(out / "full" / "online.episodes.csv")["return"].equals(returns)  # same seed, same run

    longer = list(args)
    longer[longer.index("--episodes") + 1] = "3"
    other = CliRunner().invoke(app, longer)
    assert other.exit_code == 2 and "--overwrite" in other.output and "episodes" in other.output
