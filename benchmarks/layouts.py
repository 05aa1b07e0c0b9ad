"""The generated layouts' long runs: every layout x controller, 100 passages, seed 0 (``make layouts``).

    .venv/bin/python benchmarks/layouts.py [--out runs/layouts] [--passages 100] [--seed 0] \
        [--layouts cross45,...] [--controllers rule,rsu-fcfs,autoware,coop-perception] [--workers 1]

Writes the layouts of tests/layouts/generate_layouts.py into ``<out>/sites/`` and runs each
(layout, controller) as one ``v2i2v simulate --site <folder>`` process (libsumo: one
simulation per process; a finished run in ``<out>/<layout>/<controller>/`` is reused on a
rerun). One row per run: how it ended (gridlock or not), conflict rate and by type,
collisions by foe type (each colliding pair once), mean travel time; written to
``<out>/layouts.csv`` and ``<out>/layouts.md`` and printed, with the gridlocks and CAV–CAV
collisions spelled out below. Exit code 1 if a CAV controller (not ``rule``, the reference)
gridlocked or had a CAV–CAV collision on any layout.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

from v2i2v.report import frame_markdown as markdown

GENERATOR = Path(__file__).resolve().parents[1] / "tests" / "layouts" / "generate_layouts.py"
CONTROLLERS = "rule,rsu-fcfs,autoware,coop-perception"
CONFLICT_TYPES = ("rear_end", "merging", "crossing", "pedestrian", "cyclist")
FOES = {"cav": "cav", "hdv": "hdv", "ped": "pedestrian", "bike": "cyclist"}  # id prefix -> foe type


def generator():
    """The layout generator, loaded from its file (it lives with the tests, and tests/ is no package)."""
    spec = importlib.util.spec_from_file_location("generate_layouts", GENERATOR)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def run_one(out: Path, site: Path, controller: str, passages: int, seed: int) -> Path:
    """Run ``controller`` on ``site`` into ``<out>/<layout>/<controller>`` unless already done."""
    folder = out / site.name / controller
    if (folder / "summary.json").exists():
        return folder
    folder.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "v2i2v", "simulate", "--site", str(site), "--controller", controller,
           "--passages", str(passages), "--seed", str(seed), "--out", str(folder), "--overwrite"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode not in (0, 3):  # 3: ended by gridlock, which the table reports
        print(f"{site.name} / {controller}: exit {proc.returncode}\n{proc.stderr[-2000:]}", file=sys.stderr)
    return folder


def foe_type(vehicle_id: str) -> str:
    return FOES.get(str(vehicle_id).split(".")[0], "other")


def collisions(folder: Path) -> pd.DataFrame:
    """A run's collisions, each colliding pair once: time, the CAV, the foe, its type, x, y."""
    path = folder / "events.parquet"
    if not path.exists():
        return pd.DataFrame(columns=["time_s", "vehicle_id", "other_id", "foe", "x", "y"])
    e = pd.read_parquet(path)
    e = e[e["kind"] == "collision"].copy()
    e["pair"] = [tuple(sorted((a, b))) for a, b in zip(e["vehicle_id"], e["other_id"])]
    e = e.drop_duplicates("pair")  # a CAV–CAV collision is logged by both CAVs
    e["foe"] = [foe_type(o) for o in e["other_id"]]
    return e[["time_s", "vehicle_id", "other_id", "foe", "x", "y"]]


def row(folder: Path) -> dict:
    s = json.loads((folder / "summary.json").read_text())
    col = collisions(folder)
    rates = s.get("conflict_rate_by_type") or {}
    r = {"layout": folder.parent.name, "controller": folder.name, "passages": s["passages"],
         "ended_by": s["ended_by"], "gridlock": "yes" if s["ended_by"] == "gridlock" else "no",
         "conflict_rate": s["conflict_rate"]}
    r.update({f"rate_{t}": rates.get(t) for t in CONFLICT_TYPES})
    r.update({f"coll_{f}": int((col["foe"] == f).sum()) for f in ("cav", "hdv", "pedestrian", "cyclist")})
    r.update({"travel_time_mean_s": s["travel_time_mean_s"], "wall_s": s.get("wall_time_s")})
    return r


def failures(folder: Path) -> list[str]:
    """What a run did wrong: its gridlock (where the CAVs stood) and its CAV–CAV collisions."""
    s = json.loads((folder / "summary.json").read_text())
    where = f"{folder.parent.name} / {folder.name}"
    lines = []
    if s["ended_by"] == "gridlock":
        lines.append(f"{where}: gridlock after {s['passages']} passages: {json.dumps(s['gridlock'])}")
    elif s["ended_by"] != "passages":
        lines.append(f"{where}: ended by {s['ended_by']} after {s['passages']} passages")
    for c in collisions(folder).itertuples():
        if c.foe == "cav":
            lines.append(f"{where}: CAV–CAV collision {c.vehicle_id} / {c.other_id} at t = {c.time_s:.2f} s, "
                         f"(x, y) = ({c.x:.1f}, {c.y:.1f})")
    return lines


def main() -> int:
    gen = generator()
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/layouts"))
    p.add_argument("--layouts", default=",".join(gen.LAYOUTS))
    p.add_argument("--controllers", default=CONTROLLERS)
    p.add_argument("--passages", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1)
    a = p.parse_args()
    sites = [gen.write_layout(name, a.out / "sites").folder for name in a.layouts.split(",")]
    pairs = [(s, c) for s in sites for c in a.controllers.split(",")]
    with ThreadPoolExecutor(a.workers) as pool:  # threads only wait on the simulate processes
        folders = list(pool.map(lambda sc: run_one(a.out, *sc, a.passages, a.seed), pairs))
    done = [f for f in folders if (f / "summary.json").exists()]
    table = pd.DataFrame([row(f) for f in done])
    table.to_csv(a.out / "layouts.csv", index=False)
    bad = [line for f in done for line in failures(f)]
    text = markdown(table) + "\n\n" + ("\n".join(f"- {line}" for line in bad) or "- no gridlock, no CAV–CAV collision")
    (a.out / "layouts.md").write_text(text + "\n")
    print(text)
    cav_bad = [line for f in done if f.name != "rule" for line in failures(f)]
    return 1 if cav_bad or len(done) < len(pairs) else 0


if __name__ == "__main__":
    sys.exit(main())
