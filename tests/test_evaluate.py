"""`v2i2v evaluate`: the tables, resume, interruption, a killed worker and the Ray backend,
on tiny matrices of real runs (campus, a few passages)."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from v2i2v.cli import app
from v2i2v.evaluate_table import console_table, matrix_table, mean_ci, t975

ROOT = Path(__file__).resolve().parents[1]
V2I2V = [sys.executable, "-m", "v2i2v"]


def evaluate_args(out, *extra, seeds="0-1", passages="4", workers="1"):
    return ["evaluate", "--sites", "campus", "--controllers", "rule", "--seeds", seeds, "--passages", passages,
            "--workers", workers, "--out", str(out), *extra]


def seed_folder(out, seed, setting="delay0.05-loss0"):
    return out / "campus" / "rule" / setting / f"seed{seed}"


def journal_lines(folder):
    path = folder.parent / f".{folder.name}.partial" / "passages.jsonl"
    return len(path.read_text().splitlines()) if path.is_file() else 0


def wait_for(condition, proc, timeout=240.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, proc.communicate()[0]
        assert time.monotonic() < deadline, "timed out waiting for the batch"
        time.sleep(0.1)


def children(pid):
    """Pids of the spawned workers of process ``pid`` (not multiprocessing's resource tracker)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        if int(fields[1]) == pid and b"spawn_main" in cmdline:
            out.append(int(stat.parent.name))
    return out


# -- tables, no simulation --------------------------------------------------------------------

def test_confidence_interval_matches_the_t_quantile():
    mean, std, ci, n = mean_ci([1.0, 2.0, 3.0, float("nan")])
    assert (mean, n) == (2.0, 3) and std == pytest.approx(1.0)
    assert ci == pytest.approx(4.303 / math.sqrt(3))
    assert t975(1000) == pytest.approx(1.96, abs=0.01) and math.isnan(mean_ci([5.0])[2])


def _runs_and_passages():
    runs = pd.DataFrame([
        {"label": f"tokushima/coop-perception/delay{d:g}-loss0/seed{s}", "site": "tokushima", "scenario": "-",
         "controller": "coop-perception", "delay_s": d, "loss_prob": 0.0, "seed": s,
         "status": "finished" if s == 0 else "interrupted", "complete": s == 0, "passages": 3 if s == 0 else 1,
         "requested_passages": 3}
        for d in (0.05, 0.5) for s in (0, 1)])
    rows = []
    for d in (0.05, 0.5):
        for s in (0, 1):  # the interrupted seed's passages must not reach the table
            for k in range(3 if s == 0 else 1):
                rows.append({"site": "tokushima", "scenario": "-", "controller": "coop-perception", "delay_s": d,
                             "loss_prob": 0.0, "seed": s, "passage": k, "travel_time_s": 10.0 + k if s == 0 else 999.0,
                             "zone_time_s": 1.0, "stop_time_s": 0.0, "conflicts": 1 if k == 0 else 0,
                             "conflicts_rear_end": 1 if k == 0 else 0, "conflicts_merging": 0,
                             "conflicts_crossing": 0, "conflicts_pedestrian": 0, "conflicts_cyclist": 0,
                             "collisions": 0, "drac_mean": [0.5, np.nan, 1.5][k], "fallbacks": 0,
                             "ped_yield_distance_m": np.nan})
    return runs, pd.DataFrame(rows)


def test_the_table_leaves_out_runs_that_did_not_complete():
    runs, passages = _runs_and_passages()
    table = matrix_table(runs, passages)
    assert len(table) == 2 and list(table["runs"]) == [1, 1] and list(table["unfinished"]) == [1, 1]
    row = table.iloc[0]
    assert row["passages"] == 3 and row["travel_time_mean_s"] == pytest.approx(11.0)
    assert row["conflict_rate"] == pytest.approx(1 / 3) and row["conflict_rate_rear_end"] == pytest.approx(1 / 3)
    assert row["drac_mean"] == pytest.approx(1.0) and row["drac_var"] == pytest.approx(0.5)


def test_the_console_table_fits_80_columns_and_names_unfinished_runs():
    runs, passages = _runs_and_passages()
    table = matrix_table(runs, passages)
    table["t_dec_p50_s"] = 0.042
    text = console_table(table, runs)
    assert max(len(line) for line in text.splitlines()) <= 80, text
    assert "coop-perception" in text and "500ms/0%" in text and "42.0" in text
    assert "tokushima/coop-perception/delay0.5-loss0/seed1: interrupted (1/3)" in text


# -- real batches -----------------------------------------------------------------------------

@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_batch_writes_its_tables_and_the_rerun_completes_it(tmp_path, sig):
    out = tmp_path / "eval"
    # 12 passages a job: seed 1 still has 11 to go when its first is journaled, so the signal finds
    # it running even on a loaded machine (with 4, the batch sometimes finished first)
    proc = subprocess.Popen(V2I2V + evaluate_args(out, passages="12"), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    # seed 0 done, seed 1 under way with a passage journaled: stop the batch
    wait_for(lambda: (seed_folder(out, 0) / "summary.json").exists() and journal_lines(seed_folder(out, 1)) >= 1, proc)
    proc.send_signal(sig)
    output = proc.communicate(timeout=60)[0]
    assert proc.returncode == 128 + sig, output
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs["status"]) == ["finished", "interrupted"], output
    table = pd.read_csv(out / "table.csv")
    assert list(table["runs"]) == [1] and list(table["unfinished"]) == [1] and list(table["passages"]) == [12]
    assert set(pd.read_parquet(out / "passages.parquet")["seed"]) == {0}
    assert "campus/rule/delay0.05-loss0/seed1: interrupted" in output
    assert json.loads((out / "evaluate.json").read_text())["stopped_by"] == sig.name
    kept = (seed_folder(out, 0) / "summary.json").stat().st_mtime_ns

    res = CliRunner().invoke(app, evaluate_args(out, passages="12"))  # the same command again
    assert res.exit_code == 0, res.output
    assert "1 finished before (skipped), 1 to run" in res.output
    assert (seed_folder(out, 0) / "summary.json").stat().st_mtime_ns == kept
    summary = json.loads((seed_folder(out, 1) / "summary.json").read_text())
    assert summary["passages"] == 12 and summary["resumed"]["reproduced"] is True
    assert summary["resumed"]["journaled_passages"] >= 1
    table = pd.read_csv(out / "table.csv")
    assert list(table["runs"]) == [2] and list(table["unfinished"]) == [0] and list(table["passages"]) == [24]


def test_a_killed_worker_is_retried_once_and_the_other_job_survives(tmp_path):
    out = tmp_path / "eval"
    proc = subprocess.Popen(V2I2V + evaluate_args(out, workers="2"), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    # both jobs under way, each with a passage journaled: kill one of the two workers
    wait_for(lambda: journal_lines(seed_folder(out, 0)) >= 1 and journal_lines(seed_folder(out, 1)) >= 1, proc)
    workers = children(proc.pid)
    assert len(workers) == 2
    os.kill(workers[0], signal.SIGKILL)
    output = proc.communicate(timeout=240)[0]
    assert proc.returncode == 0, output
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs["status"]) == ["finished", "finished"] and (runs["passages"] == 4).all()
    assert sorted(runs["attempts"]) == [1, 2]
    victim = runs[runs["attempts"] == 2].iloc[0]
    assert "SIGKILL" in victim["crashes"] and f"the worker of {victim['label']} died (killed by SIGKILL)" in output
    summary = json.loads((Path(victim["out"]) / "summary.json").read_text())
    assert summary["resumed"]["reproduced"] is True  # the retry reran the seed and met its journal
    assert list(pd.read_csv(out / "table.csv")["runs"]) == [2]


def test_a_finished_run_of_another_config_needs_overwrite(tmp_path):
    out = tmp_path / "eval"
    res = CliRunner().invoke(app, evaluate_args(out, seeds="0", passages="1"))
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(app, evaluate_args(out, seeds="0", passages="2"))
    assert res.exit_code != 0 and "holds a finished run of another config; pass --overwrite" in res.output


def test_the_ray_backend_gives_the_process_backends_results(tmp_path):
    pytest.importorskip("ray")
    args = dict(seeds="0-1", passages="2", workers="2")
    res = CliRunner().invoke(app, evaluate_args(tmp_path / "ray", "--backend", "ray", **args))
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(app, evaluate_args(tmp_path / "proc", **args))
    assert res.exit_code == 0, res.output
    ray_p = pd.read_parquet(tmp_path / "ray" / "passages.parquet")
    proc_p = pd.read_parquet(tmp_path / "proc" / "passages.parquet")
    assert len(ray_p) == 4 and set(ray_p["seed"]) == {0, 1}
    pd.testing.assert_frame_equal(ray_p, proc_p)
    assert (seed_folder(tmp_path / "ray", 1) / "events.parquet").exists()
