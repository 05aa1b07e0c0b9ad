"""The seam between the co-simulation and everything around it: only the Simulation calls
libsumo, a step returns a frozen result, a controller's config reaches it from the CLI and
from config.yaml, and a run's config.yaml reruns the same run."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import v2i2v
from v2i2v.cli import app
from v2i2v.sim.cosim import CoSimulation, RunConfig, StepResult

PACKAGE = Path(v2i2v.__file__).resolve().parent
RAW_HANDLE = re.compile(r"\.api\b|\bapi\.[a-z]+\.|^\s*(import|from)\s+(libsumo|traci)\b", re.MULTILINE)


def test_only_the_simulation_calls_libsumo():
    """Every SUMO call goes through a named method of v2i2v.sim.simulation.Simulation."""
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path == PACKAGE / "sim" / "simulation.py":
            continue
        for m in RAW_HANDLE.finditer(path.read_text()):
            line = path.read_text()[: m.start()].count("\n") + 1
            offenders.append(f"{path.relative_to(PACKAGE)}:{line}: {m.group(0).strip()}")
    assert not offenders, "raw libsumo handle outside Simulation:\n" + "\n".join(offenders)


def test_a_step_returns_a_frozen_result_with_what_happened():
    cosim = CoSimulation(RunConfig(site="fukuoka", controller="rsu-fcfs", passages=1, seed=0))
    cosim.start(target=1)
    try:
        takeovers, finished = [], []
        for _ in range(2400):
            before = len(cosim.events)
            res = cosim.step()
            assert isinstance(res, StepResult)
            assert res.users is cosim.users and res.time_s == pytest.approx(cosim.sim.time_s)
            assert list(res.events) == cosim.events[before:]
            assert res.signals == cosim.sim.signal_states() and res.signals  # fukuoka is signalised
            assert set(res.controlled) <= set(res.users.ids) | {h.vehicle_id for h in res.handovers}
            takeovers += [h for h in res.handovers if h.kind == "takeover"]
            finished += res.passages
            if finished:
                break
        assert takeovers and finished and finished == cosim.passages
        assert finished[0]["vehicle_id"] in res.left
        with pytest.raises(dataclasses.FrozenInstanceError):
            res.time_s = 0.0  # type: ignore[misc]
    finally:
        cosim.close()


def test_a_controller_option_reaches_the_onboard_planner():
    cfg = RunConfig(site="tokushima", controller="autoware", controller_options={"min_gap_m": 3.0}, passages=1)
    cosim = CoSimulation(cfg)
    cosim.start()
    try:
        assert cosim.onboard.planner is not None and cosim.onboard.planner.params.min_gap_m == 3.0
        assert cosim.resolved()["controller"]["config"]["min_gap_m"] == 3.0
    finally:
        cosim.close()
    with pytest.raises(ValueError, match="min_gapm: unknown key"):
        RunConfig(site="tokushima", controller="autoware", controller_options={"min_gapm": 3.0}).validate()


def test_config_yaml_reruns_the_same_passages(tmp_path):
    runner = CliRunner()
    first, again = tmp_path / "first", tmp_path / "again"
    res = runner.invoke(app, ["simulate", "--site", "tokushima", "--controller", "rsu-fcfs", "--passages", "3",
                              "--seed", "4", "--controller-option", "buffer_s=1.2", "--loss", "0.1",
                              "--out", str(first)])
    assert res.exit_code == 0, res.output
    written = yaml.safe_load((first / "config.yaml").read_text())
    assert written["run"]["controller_options"] == {"buffer_s": 1.2}
    assert written["run"]["downlink"]["loss_prob"] == 0.1
    res = runner.invoke(app, ["simulate", "--config", str(first / "config.yaml"), "--out", str(again)])
    assert res.exit_code == 0, res.output
    pd.testing.assert_frame_equal(pd.read_parquet(first / "passages.parquet"),
                                  pd.read_parquet(again / "passages.parquet"))
    assert yaml.safe_load((again / "config.yaml").read_text())["run"] == written["run"]
    res = runner.invoke(app, ["simulate", "--config", str(first / "config.yaml"), "--seed", "5",
                              "--out", str(tmp_path / "x")])
    assert res.exit_code != 0 and "--seed cannot be combined with it" in res.output


@pytest.mark.parametrize("text, message", [
    ("site: tokushima\ncontroller_options: {bufer_s: 1}\n", "controller 'rsu-fcfs' options: bufer_s: unknown key"),
    ("site: tokushima\npasages: 3\n", "pasages: unknown key"),
    ("site: tokushima\ncontroller: autoware\ncontroller_options: {min_gap_m: far}\n", "min_gap_m: expected a number"),
])
def test_a_bad_run_config_file_names_the_file_and_key(tmp_path, text, message):
    path = tmp_path / "run.yaml"
    path.write_text(text)
    res = CliRunner().invoke(app, ["simulate", "--config", str(path), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and str(path) in res.output and message in res.output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("option, message", [
    ("nope=1", "--controller-option 'nope=1': rsu-fcfs has no option 'nope'"),
    ("buffer_s=slow", "--controller-option 'buffer_s=slow': expected a number, got 'slow'"),
    ("planner.min_gap_m=-", "--controller-option 'planner.min_gap_m=-': expected a number"),
])
def test_a_bad_controller_option_is_one_line_naming_it(tmp_path, option, message):
    res = CliRunner().invoke(app, ["simulate", "--site", "tokushima", "--controller-option", option,
                                   "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and message in res.output and len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()
