"""The command line through its real entry points, with tiny budgets."""

import json
import signal
import subprocess
import sys
import time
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
    # SUMO options: unknown to SUMO, already set by the testbed; a seed SUMO cannot take
    (["--site", "hyogo", "--sumo-option", "--no-such-option 3"], "SUMO has no option --no-such-option"),
    (["--site", "hyogo", "--sumo-option", "--step-length 0.1"], "--step-length is set by the testbed (use v2i2v's --step-length)"),
    (["--site", "hyogo", "--seed", "9999999999"], "--seed must be an integer in 0..2147483647"),
    # NaN and infinities, named by the option the user typed
    (["--site", "hyogo", "--radius", "nan"], "--radius must be a finite number, got nan"),
    (["--site", "hyogo", "--jitter", "nan"], "--jitter must be a finite number, got nan"),
    (["--site", "hyogo", "--loss", "inf"], "--loss must be a finite number, got inf"),
    (["--site", "hyogo", "--delay", "nan"], "--delay must be a finite number"),
    (["--site", "hyogo", "--max-sim-time", "inf"], "--max-sim-time must be a finite number"),
    (["--site", "hyogo", "--loss", "1.5"], "--loss must be in [0, 1), got 1.5"),
    (["--site", "hyogo", "--hold", "0"], "--hold must be positive"),
    (["--site", "hyogo", "--jitter", "-1"], "--jitter must be >= 0"),
    (["--site", "hyogo", "--gridlock-time", "0"], "--gridlock-time must be positive"),
])
def test_bad_input_is_one_line_and_non_zero(tmp_path, args, message):
    res = run("simulate", *args, "--out", str(tmp_path / "x"))
    assert res.exit_code != 0
    assert message in res.output
    assert "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # no run, half-written or not


def test_gui_without_a_display(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    res = run("simulate", "--site", "hyogo", "--gui", "--out", str(tmp_path / "x"))
    assert res.exit_code != 0 and res.output.strip() == "error: --gui needs a display (DISPLAY is not set)"


def test_out_below_a_regular_file(tmp_path):
    (tmp_path / "file").write_text("x")
    res = run("simulate", "--site", "hyogo", "--out", str(tmp_path / "file" / "run"))
    assert res.exit_code != 0 and len(res.output.strip().splitlines()) == 1
    assert f"output folder {tmp_path / 'file' / 'run'} is below {tmp_path / 'file'}, which is a file" in res.output


def test_an_option_sumo_rejects_on_start_leaves_no_run(tmp_path):
    """A value only SUMO can judge (an output file it cannot write) fails as SUMO starts:
    SUMO's reason in one line, and no run folder (nor its work folder) left behind."""
    out = tmp_path / "run"
    res = run("simulate", "--site", "hyogo", "--controller", "rule", "--passages", "1", "--out", str(out),
              "--sumo-option", f"--fcd-output {tmp_path / 'no' / 'such' / 'folder' / 'fcd.xml'}")
    assert res.exit_code != 0
    errors = [line for line in res.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "SUMO did not start: Could not build output file" in errors[0]
    assert list(tmp_path.iterdir()) == []


def test_version_and_python_dash_m(tmp_path):
    from v2i2v import __version__

    assert run("--version").output.strip() == f"v2i2v {__version__}"
    res = subprocess.run([sys.executable, "-m", "v2i2v", "--version"], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.strip() == f"v2i2v {__version__}"
    res = subprocess.run([sys.executable, "-m", "v2i2v", "sites"], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path)
    assert res.returncode == 0 and "tokushima" in res.stdout


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    """SIGTERM (a batch scheduler's stop) turns the journal into Parquet and summary.json, marked interrupted."""
    from v2i2v.io.results import read_jsonl, work_folder

    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "v2i2v", "simulate", "--site", "hyogo", "--controller", "rule",
                             "--passages", "1000", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    journal = work_folder(out) / "passages.jsonl"
    try:
        for _ in range(1200):  # until the first passage is journaled (at most 120 s)
            if read_jsonl(journal) or proc.poll() is not None:
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.stderr.read()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 143, proc.stderr.read()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["interrupted_by"] == "SIGTERM"
    assert summary["ended_by"] == "interrupted"
    passages = pd.read_parquet(out / "passages.parquet")
    assert len(passages) == summary["passages"] == len(read_jsonl(out / "passages.jsonl")) >= 1
    assert not work_folder(out).exists()
    # an interrupted run does not block the rerun
    res = run("simulate", "--site", "hyogo", "--controller", "rule", "--passages", "1", "--out", str(out))
    assert res.exit_code == 0, res.output
    assert json.loads((out / "summary.json").read_text())["ended_by"] == "passages"


def test_gridlock_stops_the_run_and_says_where_the_cavs_stand(tmp_path):
    """No passage finished within --gridlock-time while CAVs are in the network: the run stops,
    keeps what finished, says where the CAVs stand and exits non-zero."""
    from v2i2v.sites.site import load_site

    out = tmp_path / "run"
    res = run("simulate", "--site", "hyogo", "--controller", "rule", "--passages", "5", "--gridlock-time", "2",
              "--out", str(out))
    assert res.exit_code == 3, res.output
    errors = [line for line in res.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0].startswith("error: gridlock: no passage finished for 2 s")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ended_by"] == "gridlock" and summary["interrupted"] is False
    where = summary["gridlock"]
    net = load_site("hyogo").net
    assert sum(where["cavs_by_edge"].values()) == where["cavs"] >= 1
    assert all(net.hasEdge(edge) for edge in where["cavs_by_edge"])
    assert where["oldest_passage"]["vehicle_id"] in errors[0]
    assert where["time_s"] - where["since_s"] > 2.0
    assert len(pd.read_parquet(out / "passages.parquet")) == summary["passages"]


def test_evaluate_rejects_a_nan_option(tmp_path):
    res = run("evaluate", "--sites", "hyogo", "--max-sim-time", "nan", "--out", str(tmp_path / "e"))
    assert res.exit_code != 0 and "--max-sim-time must be a finite number" in res.output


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
    assert len(table) == 1 and "conflict_rate" in table.columns and list(table["runs"]) == [2]
    assert (out / "hyogo" / "rule" / "delay0.05-loss0" / "seed1" / "passages.parquet").exists()


def test_evaluate_rejects_unknown_site(tmp_path):
    res = run("evaluate", "--sites", "hyogo,nowhere", "--out", str(tmp_path / "e"))
    assert res.exit_code != 0 and "unknown site 'nowhere'" in res.output
