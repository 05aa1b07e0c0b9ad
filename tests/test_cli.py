"""The command line through its real entry points, with tiny budgets."""

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from v2i2v.cli import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def run(*args):
    return runner.invoke(app, list(args))


def test_simulate_writes_every_output(tmp_path):
    out = tmp_path / "run"
    res = run("simulate", "--site", "hyogo", "--controller", "rule", "--passages", "2", "--seed", "0", "--out", str(out),
              "--sumo-option", f"--fcd-output {tmp_path / 'fcd.xml'}")
    assert res.exit_code == 0, res.output
    assert "conflict_rate" in res.output
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["seed"] == 0 and config["sumo_version"] == "1.28.0" and config["git_commit"]
    assert config["run"]["sumo_options"] == [f"--fcd-output {tmp_path / 'fcd.xml'}"]
    passages = pd.read_parquet(out / "passages.parquet")
    for col in ["passage", "vehicle_id", "site", "controller", "seed", "route", "maneuver", "depart_s", "arrive_s",
                "travel_time_s", "zone_time_s", "stop_time_s", "conflicts", "collisions", "min_ttc_s", "min_pet_s",
                "drac_mean", "drac_max", "ped_stop_distance_m", "fallbacks"]:
        assert col in passages.columns, col
    assert len(passages) == 2
    events = pd.read_parquet(out / "events.parquet")
    assert {"time_s", "kind", "vehicle_id", "x", "y"} <= set(events.columns)
    summary = json.loads((out / "summary.json").read_text())
    for key in ["passages", "conflict_rate", "collisions", "travel_time_mean_s", "travel_time_std_s", "drac_mean",
                "drac_var", "sumo_version", "git_commit", "seed"]:
        assert key in summary, key
    assert summary["passages"] == 2
    assert (tmp_path / "fcd.xml").stat().st_size > 0  # SUMO's own output, passed through


@pytest.mark.parametrize("args, message", [
    (["--site", "atlantis"], "unknown site 'atlantis'"),
    (["--site", "hyogo", "--controller", "magic"], "unknown controller 'magic'"),
    (["--site", "hyogo", "--delay", "-0.05"], "must be >= 0"),
    (["--site", "hyogo", "--delay", "0.07"], "not a whole multiple of the step"),
    (["--site", "hyogo", "--radius", "0"], "radius must be positive"),
    (["--site", "hyogo", "--passages", "0"], "passages must be at least 1"),
    (["--site", "hyogo", "--scenario", "crossing"], "has no scenario 'crossing'"),
])
def test_bad_input_is_one_line_and_non_zero(tmp_path, args, message):
    res = run("simulate", *args, "--out", str(tmp_path / "x"))
    assert res.exit_code != 0
    assert message in res.output
    assert "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_refuses_an_output_folder_with_another_run(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    res = run("simulate", "--site", "hyogo", "--passages", "1", "--out", str(out))
    assert res.exit_code != 0 and "holds another run" in res.output
    assert (out / "summary.json").read_text() == "{}"


def test_sites_lists_the_four_sites():
    res = run("sites")
    assert res.exit_code == 0
    for name in ("hyogo", "fukuoka", "tokushima", "campus"):
        assert name in res.output


def test_top_level_cli_py_runs_the_same_app():
    res = subprocess.run([sys.executable, str(ROOT / "cli.py"), "sites"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "tokushima" in res.stdout


def test_evaluate_runs_a_small_batch_in_processes(tmp_path):
    out = tmp_path / "eval"
    res = run("evaluate", "--sites", "hyogo", "--controllers", "rule", "--seeds", "0-1", "--passages", "1",
              "--workers", "2", "--out", str(out))
    assert res.exit_code == 0, res.output
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs["seed"]) == [0, 1] and (runs["passages"] == 1).all()
    table = pd.read_csv(out / "table.csv")
    assert len(table) == 1 and "conflict_rate_mean" in table.columns
    assert (out / "hyogo" / "rule" / "seed1" / "passages.parquet").exists()


def test_evaluate_rejects_unknown_site(tmp_path):
    res = run("evaluate", "--sites", "hyogo,nowhere", "--out", str(tmp_path / "e"))
    assert res.exit_code != 0 and "unknown site 'nowhere'" in res.output
