"""The ``policy`` controller: a tiny checkpoint made here drives campus through the real CLI,
with its decision latency in summary.json; wrong checkpoints are clear errors; without a
checkpoint, ``simulate`` and ``evaluate`` run the shipped policy (here pointed at the tiny one),
and a missing shipped policy is a clear error."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from synthetic_data import synthetic
from typer.testing import CliRunner

import v2i2v.policies as policies
from v2i2v.cli import app
from v2i2v.codec import Codec
from v2i2v.controllers import make_controller
from v2i2v.learn.cql_bc.config import CQLBCConfig
from v2i2v.learn.cql_bc.trainer import save, train
from v2i2v.sim.cosim import CoSimulation, RunConfig
from v2i2v.sites.site import load_site

# behaviour cloning of a gentle constant acceleration: CAVs drive through, so passages finish
BC_ONLY = CQLBCConfig(hidden=8, heads=2, layers=1, batch_size=16, epochs=1, steps_per_epoch=40, threads=1,
                      alpha=0.0, lambda_bc=100.0, actor_lr=1e-2, dropout=0.0)
ACTION = np.float32([0.15, 0.0])


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    data = synthetic(n=64, entities=32)  # the default observation's 32 tokens
    data = dataclasses.replace(data, action=np.tile(ACTION, (len(data), 1)))
    return save(train(data, BC_ONLY), data, tmp_path_factory.mktemp("policy") / "tiny.pt")


def test_simulate_with_the_policy_controller_runs_passages_and_reports_t_dec(checkpoint, tmp_path):
    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["simulate", "--site", "campus", "--controller", "policy", "--policy",
                                      str(checkpoint), "--passages", "3", "--seed", "0", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passages"] == 3 and summary["controller"] == "policy"
    stats = summary["controller_stats"]
    assert stats["decisions"] > 0 and 0 < stats["t_dec_p50_s"] <= stats["t_dec_p99_s"]
    assert stats["threads"] == 1 and stats["checkpoint"] == str(checkpoint)


def _controlled_scene(checkpoint, **options):
    cosim = CoSimulation(RunConfig(site="campus", controller="policy",
                                   controller_options={"checkpoint": str(checkpoint), **options}, passages=1))
    cosim.start()
    for _ in range(400):  # until a CAV is under RSU control
        cosim.step()
        if len(cosim.zone.controlled) >= 1:
            break
    controlled = sorted(cosim.zone.controlled)
    assert controlled, "no CAV reached the RSU's zone"
    cosim.controller.ctx.cav_routes = {v: cosim.demand.route_of[v] for v in controlled}
    return cosim, controlled


def test_one_forward_pass_gives_every_controlled_cav_its_decoded_action(checkpoint):
    cosim, controlled = _controlled_scene(checkpoint, per_cav=False)  # one joint observation
    try:
        ctrl = cosim.controller
        commands = ctrl.act(cosim.view(), controlled)
        obs = cosim.codec.observe_context(cosim.view(), controlled, ctrl.ctx)
        with torch.inference_mode():
            a = ctrl.actor(torch.from_numpy(obs.tokens)[None], torch.from_numpy(obs.mask)[None])[0].numpy()
        lanes = dict(zip(cosim.view().ids, cosim.view().lane))
        assert set(commands) == set(controlled)
        for k, vid in enumerate(obs.ids[:obs.n_controlled]):
            assert commands[vid] == cosim.codec.command(a[k], lanes[vid])
        np.testing.assert_allclose(a[: obs.n_controlled], np.tile(ACTION, (obs.n_controlled, 1)), atol=0.05)
        assert ctrl.codec is cosim.codec  # trained with the run's codec config: the run's codec is used
    finally:
        cosim.close()


def test_an_offline_checkpoint_sees_each_cav_as_the_one_cav_of_its_training_scenes(checkpoint):
    cosim, controlled = _controlled_scene(checkpoint)  # per_cav from the checkpoint: CQL + BC -> True
    try:
        ctrl = cosim.controller
        assert ctrl.per_cav and ctrl.stats()["per_cav"] is True
        view = cosim.view()
        commands = ctrl.act(view, controlled)
        as_trained = dataclasses.replace(view, is_cav=np.zeros(len(view), dtype=bool))
        lanes = dict(zip(view.ids, view.lane))
        assert set(commands) == set(controlled)
        for vid in controlled:
            obs = cosim.codec.observe(as_trained, [vid], ctrl.ctx.cav_routes, ctrl.ctx.signals)
            assert obs.ids[0] == vid and obs.n_controlled == 1
            assert obs.tokens[1:, 1].max(initial=0.0) == 0.0  # no other token is a CAV
            with torch.inference_mode():
                a = ctrl.actor(torch.from_numpy(obs.tokens)[None], torch.from_numpy(obs.mask)[None])[0, 0].numpy()
            assert commands[vid] == cosim.codec.command(a, lanes[vid])
    finally:
        cosim.close()


def test_a_checkpoint_trained_with_another_codec_gets_its_own(checkpoint, tmp_path):
    blob = torch.load(checkpoint, weights_only=True)
    blob["accel_mapping"] = "affine"
    torch.save(blob, tmp_path / "affine.pt")
    ctrl = make_controller("policy", {"checkpoint": str(tmp_path / "affine.pt")})
    site = load_site("campus")
    from v2i2v.controllers.base import ControlContext

    ctrl.reset(ControlContext(site=site, step_length_s=0.05, codec=Codec(site)))
    assert ctrl.codec.config.accel_mapping == "affine"


def test_missing_and_mismatched_checkpoints_are_one_line_cli_errors(checkpoint, tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["simulate", "--site", "campus", "--controller", "policy", "--policy",
                                 str(tmp_path / "nope.pt"), "--passages", "1", "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and "nope.pt: checkpoint not found" in result.output
    blob = torch.load(checkpoint, weights_only=True)
    blob["features"][0][0] = "is_robot"
    torch.save(blob, tmp_path / "bad.pt")
    result = runner.invoke(app, ["simulate", "--site", "campus", "--controller", "policy", "--policy",
                                 str(tmp_path / "bad.pt"), "--passages", "1", "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and "'is_robot' in the checkpoint" in result.output
    result = runner.invoke(app, ["simulate", "--site", "campus", "--controller", "rsu-fcfs", "--policy",
                                 str(checkpoint), "--passages", "1", "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and "--policy is the checkpoint of --controller policy" in result.output


def test_without_a_checkpoint_simulate_and_evaluate_run_the_shipped_policy(checkpoint, tmp_path, monkeypatch):
    monkeypatch.setattr(policies, "DEFAULT_POLICY", Path(checkpoint))
    assert policies.default_policy() == Path(checkpoint)
    assert make_controller("policy").checkpoint.path == Path(checkpoint)
    runner = CliRunner()
    out = tmp_path / "run"
    result = runner.invoke(app, ["simulate", "--site", "campus", "--controller", "policy", "--passages", "1",
                                 "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "summary.json").read_text())["controller_stats"]["checkpoint"] == str(checkpoint)
    assert f"checkpoint: {checkpoint}" in (out / "config.yaml").read_text()  # the run names what it ran
    # evaluate's jobs run in spawned processes: the parent names the checkpoint in each job's config
    result = runner.invoke(app, ["evaluate", "--sites", "campus", "--controllers", "policy", "--passages", "1",
                                 "--workers", "1", "--out", str(tmp_path / "eval")])
    assert result.exit_code == 0, result.output
    [summary] = (tmp_path / "eval").glob("campus/policy/*/seed0/summary.json")
    assert json.loads(summary.read_text())["controller_stats"]["checkpoint"] == str(checkpoint)


def test_a_missing_shipped_policy_is_a_clear_error(tmp_path, monkeypatch):
    missing = tmp_path / "default.pt"
    monkeypatch.setattr(policies, "DEFAULT_POLICY", missing)
    with pytest.raises(policies.MissingPolicyError, match="v2i2v train online"):
        make_controller("policy")
    runner = CliRunner()
    for args in (["simulate", "--site", "campus", "--controller", "policy", "--out", str(tmp_path / "r")],
                 ["evaluate", "--sites", "campus", "--controllers", "policy", "--out", str(tmp_path / "e")]):
        result = runner.invoke(app, [*args, "--passages", "1"])
        assert result.exit_code == 2, result.output
        assert f"the shipped policy {missing} is missing" in result.output and "v2i2v train online" in result.output
    assert not (tmp_path / "r").exists()
