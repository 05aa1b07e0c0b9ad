"""Tables for a closing note from `v2i2v evaluate` output folders.

    python benchmarks/figures.py runs/sites500 [--first 200]

Reads every <site>/<controller>/seed*/passages.parquet below the folder and
prints, per site and controller, the conflict rate, collisions and mean travel
time over the first N passages (all by default), computed with the same
`summarize` as the runs themselves.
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
    args = parser.parse_args()
    rows = []
    for path in sorted(args.folder.glob("*/*/seed*/passages.parquet")):
        frame = pd.read_parquet(path)
        if args.first is not None:
            frame = frame.iloc[: args.first]
        s = summarize(frame)
        site, controller, seed = path.parts[-4], path.parts[-3], path.parts[-2]
        rows.append({"site": site, "controller": controller, "seed": seed, "passages": s["passages"],
                     "conflict_rate": s["conflict_rate"], "collisions": s["collisions"],
                     "travel_time_mean_s": s["travel_time_mean_s"], "drac_mean": s["drac_mean"],
                     "drac_var": s["drac_var"]})
    table = pd.DataFrame(rows)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))


if __name__ == "__main__":
    main()
