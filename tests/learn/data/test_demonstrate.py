"""Offline transitions from rsu-fcfs driving the env's episodes (v2i2v.learn.data.demonstrate):
real libsumo episodes on campus, labels checked against the commands the controller sent."""

from __future__ import annotations

import numpy as np
import pytest

from v2i2v.codec import Codec
from v2i2v.controllers.base import Command
from v2i2v.controllers.rule import RuleController
from v2i2v.env.config import EnvConfig
from v2i2v.learn.data.demonstrate import Demonstrator, action_of, demonstrate
from v2i2v.learn.data.transitions import Transitions
from v2i2v.sites.site import load_site


@pytest.fixture(scope="module")
def demo():
    return demonstrate("campus", "rsu-fcfs", episodes=2, seed=3, env_config=EnvConfig(n_cavs=3))


def test_action_of_inverts_the_codecs_command():
    site = load_site("campus")
    codec = Codec(site)
    cav = site.config.cav
    for a in ([0.5, 0.0], [-0.25, 0.3], [-1.0, -0.6], [1.0, 1.0]):
        cmd = codec.command(np.array(a), "")
        back = action_of(cmd, cav.accel_mps2, cav.emergency_decel_mps2, codec.lefthand)
        np.testing.assert_allclose(back, a, atol=1e-6)
    # an acceleration beyond what an action can ask for is clipped to the range
    assert action_of(Command(-50.0), cav.accel_mps2, cav.emergency_decel_mps2, True)[0] == -1.0


def test_demonstrations_are_labelled_multi_cav_transitions(demo, tmp_path):
    transitions, report = demo
    assert report.episodes == 2 and report.cavs == [3, 3]
    assert report.transitions == len(transitions) > 0
    assert transitions.multi_cav  # several CAVs under the RSU at once, each row with its own label
    assert report.labelled_rows == int(transitions.label_mask.sum()) > len(transitions)
    np.testing.assert_array_equal(transitions.labels[:, 0], transitions.action)
    assert (np.abs(transitions.action) <= 1.0).all()
    # the ego's own token is row 0: a controlled CAV (the codec puts the controlled rows first)
    assert transitions.mask[:, 0].all()
    # the demonstrator brakes and accelerates as the scene asks: the labels are not one constant
    assert transitions.action[:, 0].std() > 0.05
    # every episode's agents end once (done), and a file round trip keeps it all
    assert transitions.done.sum() >= 2
    path = transitions.save(tmp_path / "transitions.npz")
    again = Transitions.load(path)
    assert again.fingerprint == transitions.fingerprint and again.meta["site"] == "campus"
    assert again.meta["demonstrations"]["episodes"] == 2


def test_the_same_seed_gives_the_same_demonstrations(demo):
    transitions, _ = demonstrate("campus", "rsu-fcfs", episodes=1, seed=3, env_config=EnvConfig(n_cavs=3))
    first = demo[0]
    n = len(transitions)  # the first episode's transitions come first, with the same track ids
    assert 0 < n < len(first)
    assert first.subset(np.arange(n)).fingerprint == transitions.fingerprint


def test_a_controller_that_does_not_take_over_is_refused():
    with pytest.raises(ValueError, match="does not take over"):
        Demonstrator(RuleController())


def test_the_demonstrate_command_writes_what_train_offline_reads(tmp_path):
    from typer.testing import CliRunner

    from v2i2v.cli import app

    runner = CliRunner()
    out = tmp_path / "demo"
    result = runner.invoke(app, ["demonstrate", "--site", "campus", "--episodes", "1", "--seed", "3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    data = Transitions.load(out / "transitions.npz")
    assert len(data) > 0 and data.multi_cav and data.meta["site"] == "campus"
    # nothing is overwritten unasked; a bad controller or count is named
    again = runner.invoke(app, ["demonstrate", "--site", "campus", "--episodes", "1", "--out", str(out)])
    assert again.exit_code != 0 and "--overwrite" in again.output
    for args, words in ((["--controller", "rule"], "does not take over"), (["--controller", "nope"], "nope"),
                        (["--episodes", "0"], "--episodes"), (["--learner", str(tmp_path / "no.pt")], "not found")):
        bad = runner.invoke(app, ["demonstrate", "--site", "campus", "--out", str(tmp_path / "x"), *args])
        assert bad.exit_code != 0 and words in " ".join(bad.output.split()), bad.output
        assert not (tmp_path / "x" / "transitions.npz").exists()


def test_dagger_labels_the_states_a_learner_drives_into():
    # a learner that never brakes: the CAVs do as it says, the labels are what rsu-fcfs would command
    push = np.array([0.6, 0.0], dtype=np.float32)
    transitions, report = demonstrate("campus", "rsu-fcfs", episodes=1, seed=3, env_config=EnvConfig(n_cavs=2),
                                      learner=lambda o: push)
    assert report.transitions == len(transitions) > 0 and transitions.meta["dagger"]
    assert not np.allclose(transitions.action, push)  # the expert's own commands, not the learner's
    driven, _ = demonstrate("campus", "rsu-fcfs", episodes=1, seed=3, env_config=EnvConfig(n_cavs=2))
    # the learner's episode is another episode: other states from the first decision's effect on
    assert len(driven) != len(transitions) or not np.array_equal(driven.tokens, transitions.tokens)
