"""Tables for a closing note from `v2i2v evaluate` output folders.

    python benchmarks/figures.py runs/sites500 [--first 200]
    python benchmarks/figures.py runs/poc --vehicle cav1

Reads every <site>/<controller>/[<setting>/]seed*/passages.parquet below the folder and
prints, per site and controller, the conflict rate, collisions and mean travel
time over the first N passages (all by default), computed with the same
`summarize` as the runs themselves. With ``--vehicle``, the proof-of-concept
table instead: for the passages of the scripted vehicle (one per repetition),
mean ± std over all seeds of the stop waiting time and the total passing time
through the service area, and of the stopping distance to the pedestrian over
the passages that stopped for one, with how many did.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from v2i2v.metrics.summary import summarize


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--first", type=int, default=None, help="only the first N passages of each run")
    parser.add_argument("--vehicle", default=None, help="proof-of-concept table of this scripted vehicle (cav1)")
    args = parser.parse_args()
    if args.vehicle is not None:
        print(poc_table(args.folder, args.vehicle).to_string(index=False))
        return
    rows = []
    for (site, controller, seed), frame in _runs(args.folder):
        if args.first is not None:
            frame = frame.iloc[: args.first]
        s = summarize(frame)
        rows.append({"site": site, "controller": controller, "seed": seed, "passages": s["passages"],
                     "conflict_rate": s["conflict_rate"], "collisions": s["collisions"],
                     "travel_time_mean_s": s["travel_time_mean_s"], "drac_mean": s["drac_mean"],
                     "drac_var": s["drac_var"]})
    table = pd.DataFrame(rows)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))


def _runs(folder: Path):
    """((site, controller, seed folder), passages) of every run below ``folder``: the layout of
    ``v2i2v evaluate`` (``<site>/<controller>/<setting>/seed<k>/``) and the older one without the setting."""
    for path in sorted(folder.glob("**/seed*/passages.parquet")):
        rel = path.relative_to(folder).parts
        yield (rel[0], rel[1], rel[-2]), pd.read_parquet(path)


def _mean_std(values: pd.Series) -> str:
    return f"{values.mean():.2f} ± {values.std(ddof=1):.2f}" if len(values) > 1 else "-"


def poc_table(folder: Path, vehicle: str) -> pd.DataFrame:
    """Per site and controller, the proof-of-concept metrics of ``vehicle``'s passages, mean ± std."""
    frames = [frame[frame["vehicle_id"].str.split(".").str[0] == vehicle] for _, frame in _runs(folder)]
    rows = []
    for (site, controller), g in pd.concat(frames).groupby(["site", "controller"], sort=False):
        stops = g["ped_stop_distance_m"].dropna()
        rows.append({"site": site, "controller": controller, "seeds": g["seed"].nunique(), "passages": len(g),
                     "stopped_for_pedestrian": len(stops), "ped_stop_distance_m": _mean_std(stops),
                     "stop_time_s": _mean_std(g["stop_time_s"]), "zone_time_s": _mean_std(g["zone_time_s"]),
                     "rsu_saw_critical_foe_earlier_s": _mean_std(g["first_seen_onboard_s"] - g["first_seen_rsu_s"]),
                     "collisions": int(g["collisions"].sum())})
    return pd.DataFrame(rows)


if __name__ == "__main__":
    main()
