"""The measurement table of a site x controller matrix, with SUMO's SSM device beside our conflicts.

    python benchmarks/matrix.py --out runs/matrix --passages 200 --seed 0 \
        [--sites hyogo,fukuoka,tokushima,campus] [--controllers rule,rsu-fcfs,autoware,coop-perception] [--workers 2]

Each (site, controller) is one ``v2i2v simulate`` process (libsumo: one simulation per
process) with SSM logging every vehicle pair (threshold 3 s, range 50 m) into
``<out>/<site>/<controller>.ssm.xml`` (beside the run folder); finished runs are reused on a rerun. Then one row per
run: conflict rate (unique in-scope events per passage) and by type, collisions, mean
travel time, DRAC mean and variance, the agreement of our vehicle conflict pairs with
SSM's (precision / recall, and precision with a 0.1 s band above the threshold, :mod:`v2i2v.metrics.ssm`), the applied commands' age p50/p99
and the share of RSU-commanded lane changes that completed. Written to ``<out>/matrix.csv``
and printed as Markdown.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

from v2i2v.metrics.ssm import compare_run
from v2i2v.report import frame_markdown as markdown

SSM = ("--device.ssm.probability 1 --device.ssm.measures TTC --device.ssm.thresholds 3.0 "
       "--device.ssm.range 50 --device.ssm.file {file}")


def run_one(out: Path, site: str, controller: str, passages: int, seed: int) -> Path:
    folder = out / site / controller
    if (folder / "summary.json").exists():
        return folder
    folder.parent.mkdir(parents=True, exist_ok=True)
    ssm = folder.parent / f"{controller}.ssm.xml"
    cmd = [sys.executable, "-m", "v2i2v", "simulate", "--site", site, "--controller", controller,
           "--passages", str(passages), "--seed", str(seed), "--out", str(folder),
           "--sumo-option", SSM.format(file=ssm)]
    log = folder.parent / f"{controller}.log"
    with open(log, "w") as f:
        subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, check=False)
    return folder


def row(folder: Path) -> dict:
    s = json.loads((folder / "summary.json").read_text())
    ssm = folder.parent / f"{folder.name}.ssm.xml"
    agree = compare_run(folder, ssm) if ssm.exists() else None
    by_type = s.get("conflict_rate_by_type") or {}
    return {
        "site": s["site"], "controller": s["controller"], "passages": s["passages"],
        "ended_by": s.get("ended_by"),
        "conflict_rate": s["conflict_rate"],
        **{f"rate_{k}": v for k, v in sorted(by_type.items())},
        "collisions": s["collisions"], "travel_time_s": s["travel_time_mean_s"],
        "drac_mean": s["drac_mean"], "drac_var": s["drac_var"],
        "ssm_ours": len(agree.ours) if agree else None, "ssm_theirs": len(agree.ssm) if agree else None,
        "ssm_precision": agree.precision if agree else None, "ssm_recall": agree.recall if agree else None,
        # ours counted as found when SSM's minTTC is within 0.1 s above the threshold (SSM logs to 3 s)
        "ssm_precision_band": agree.banded_precision(0.1) if agree else None,
        "age_p50_ms": None if s.get("command_age_p50_s") is None else 1000 * s["command_age_p50_s"],
        "age_p99_ms": None if s.get("command_age_p99_s") is None else 1000 * s["command_age_p99_s"],
        "lane_changes": f"{s.get('lane_changes_completed', 0)}/{s.get('lane_changes_commanded', 0)}",
        "wall_s": s.get("wall_time_s"),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/matrix"))
    p.add_argument("--sites", default="hyogo,fukuoka,tokushima,campus")
    p.add_argument("--controllers", default="rule,rsu-fcfs,autoware,coop-perception")
    p.add_argument("--passages", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args()
    pairs = [(s, c) for s in a.sites.split(",") for c in a.controllers.split(",")]
    with ThreadPoolExecutor(a.workers) as pool:  # threads only wait on the simulate processes
        folders = list(pool.map(lambda sc: run_one(a.out, *sc, a.passages, a.seed), pairs))
    rows = [row(f) for f in folders if (f / "summary.json").exists()]
    table = pd.DataFrame(rows)
    table.to_csv(a.out / "matrix.csv", index=False)
    print(markdown(table))


if __name__ == "__main__":
    main()
