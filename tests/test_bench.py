"""`make bench` runs: a tiny benchmark through the real entry point writes bench.json with every stage."""

import json
import subprocess
import sys


def test_a_tiny_benchmark_writes_its_table(tmp_path):
    cmd = [sys.executable, "-m", "v2i2v.bench", "--sim-seconds", "2", "--sites", "campus",
           "--controllers", "rule", "autoware", "--no-perception-off", "--env-episodes", "1",
           "--env-site", "campus", "--env-agents", "1", "--speedup-passages", "0", "--out", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    bench = json.loads((tmp_path / "bench.json").read_text())
    text = json.dumps(bench)
    for key in ("sumo_step", "controller", "metrics", "autoware"):
        assert key in text, f"bench.json lacks {key}"
