"""The tables of a batch (``v2i2v evaluate``), written over whatever has finished.

- ``runs.csv``: one row per job with its ``status`` (finished, gridlock, max_sim_time:
  complete; interrupted, killed, crashed, failed, not started: not) and its run's
  summary figures.
- ``passages.parquet``: the passages of every complete run, one table, with the
  job's ``scenario``, ``delay_s`` and ``loss_prob``.
- ``table.csv``: per (site, scenario, controller, delay, loss), over the passages of
  its complete runs only (an interrupted run is never averaged in): travel time
  mean, std and 95 % confidence interval; the conflict rate R_conf (events per
  passage, each counted once) with its interval and by type; collisions; DRAC mean
  (with its interval) and variance; T_dec p50/p99 where the controller measures it
  (the mean over runs). ``unfinished`` counts its jobs that are not complete.
- ``evaluate.json``: the matrix, the resolved base config, SUMO version, git commit
  and every job's status.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pandas as pd

from v2i2v.io.results import finished_run, work_folder
from v2i2v.metrics.summary import summarize

COMPLETE = ("finished", "gridlock", "max_sim_time")
"""Statuses of a run that ended by itself: its passages are results."""

KEYS = ["site", "scenario", "controller", "delay_s", "loss_prob"]
"""A row of the table: one controller at one site under one channel setting."""

# t quantiles (0.975) for 1..30 degrees of freedom; beyond, the normal's 1.96 plus a small correction
_T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
         2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
         2.045, 2.042]


def t975(df: int) -> float:
    """Student's t quantile 0.975 for ``df`` degrees of freedom (the half-width factor of a 95 % CI)."""
    if df < 1:
        return math.nan
    return _T975[df - 1] if df <= len(_T975) else 1.960 + 2.4 / df


def mean_ci(values: Iterable[float]) -> tuple[float, float, float, int]:
    """(mean, std, 95 % CI half-width, n) of the finite ``values``; NaN where undefined."""
    v = np.asarray(list(values), dtype=float)
    v = v[np.isfinite(v)]
    n = len(v)
    if n == 0:
        return math.nan, math.nan, math.nan, 0
    std = float(v.std(ddof=1)) if n > 1 else math.nan
    return float(v.mean()), std, t975(n - 1) * std / math.sqrt(n) if n > 1 else math.nan, n


def read_summary(out: Path) -> dict[str, Any] | None:
    path = Path(out) / "summary.json"
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def job_status(job: Any, outcome: Any) -> str:
    """What a job's folder holds after the batch (see the module doc)."""
    from v2i2v.evaluate import is_done

    if outcome.error is not None:
        return "failed"
    if is_done(job):
        ended = (read_summary(job.out) or {}).get("ended_by", "passages")
        return "finished" if ended == "passages" else str(ended)
    if finished_run(job.out):
        return "other config"
    summary = read_summary(job.out)
    if summary is not None and summary.get("interrupted"):
        return "interrupted"
    if len(outcome.crashes) >= 2:
        return "crashed"
    if work_folder(job.out).exists():
        return "killed"
    return "not started"


def conflict_events(passages: pd.DataFrame) -> np.ndarray:
    """In-scope conflict events per passage, each event once (the per-type counts; as ``summarize``)."""
    from v2i2v.metrics.projection import CONFLICT_TYPES

    typed = [f"conflicts_{t}" for t in CONFLICT_TYPES]
    if all(c in passages for c in typed):
        return passages[typed].to_numpy(dtype=float).sum(axis=1)
    return passages["conflicts"].to_numpy(dtype=float)


def runs_frame(jobs: list[Any], outcomes: dict[int, Any]) -> pd.DataFrame:
    """One row per job: its key, status, attempts, crashes, error and its summary's figures."""
    rows = []
    for i, job in enumerate(jobs):
        c, o = job.config, outcomes[i]
        status = job_status(job, o)
        row: dict[str, Any] = {
            "label": job.label, "site": c.site, "scenario": c.scenario or "-", "controller": c.controller,
            "delay_s": job.setting.delay_s, "loss_prob": job.setting.loss_prob, "seed": c.seed,
            "status": status, "complete": status in COMPLETE, "skipped": o.skipped, "attempts": o.attempts,
            "crashes": "; ".join(o.crashes), "error": o.error or "", "out": str(job.out),
            "requested_passages": c.passages,
        }
        summary = read_summary(job.out) if status in (*COMPLETE, "interrupted") else None
        if summary is not None:
            row.update({k: v for k, v in summary.items() if not isinstance(v, (dict, list)) and k not in row})
            for t, rate in (summary.get("conflict_rate_by_type") or {}).items():
                row[f"conflict_rate_{t}"] = rate
            for k, v in (summary.get("controller_stats") or {}).items():
                if k.startswith(("t_dec", "t_obs")):
                    row[k] = v
            resumed = summary.get("resumed")
            if resumed:
                row["resumed_from"] = resumed.get("journaled_passages")
                row["resume_reproduced"] = resumed.get("reproduced")
        else:
            from v2i2v.io.results import read_jsonl

            row["passages"] = len(read_jsonl(work_folder(job.out) / "passages.jsonl"))
        rows.append(row)
    return pd.DataFrame(rows)


def combined_passages(jobs: list[Any], runs: pd.DataFrame) -> pd.DataFrame:
    """The passages of every complete run, with their job's scenario and channel setting."""
    frames = []
    for job, (_, run) in zip(jobs, runs.iterrows()):
        if not run["complete"]:
            continue
        frame = pd.read_parquet(Path(job.out) / "passages.parquet")
        frame["site"], frame["controller"] = job.config.site, job.config.controller  # the job's key (a site may be a path)
        frame["scenario"] = run["scenario"]
        frame["delay_s"] = job.setting.delay_s
        frame["loss_prob"] = job.setting.loss_prob
        frames.append(frame)
    frames = [f for f in frames if len(f)]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def matrix_table(runs: pd.DataFrame, passages: pd.DataFrame) -> pd.DataFrame:
    """One row per (site, scenario, controller, delay, loss), over its complete runs (module doc)."""
    from v2i2v.metrics.projection import CONFLICT_TYPES

    if len(passages):  # the passages of complete runs only, whatever the caller passed
        done = runs.loc[runs["complete"].astype(bool), KEYS + ["seed"]].drop_duplicates()
        passages = passages.merge(done, on=KEYS + ["seed"], how="inner")
    rows = []
    for key, group in runs.groupby(KEYS, sort=False, dropna=False):
        done = group[group["complete"]]
        row: dict[str, Any] = dict(zip(KEYS, key))
        row.update(runs=len(done), unfinished=len(group) - len(done))
        sel = np.ones(len(passages), dtype=bool) if len(passages) else np.zeros(0, dtype=bool)
        for k, v in zip(KEYS, key):
            if len(passages):
                sel &= (passages[k] == v).to_numpy()
        frame = passages[sel] if len(passages) else pd.DataFrame()
        row["passages"] = len(frame)
        if len(frame):
            s = summarize(frame)
            tt, tt_std, tt_ci, _ = mean_ci(frame["travel_time_s"])
            rate, _, rate_ci, _ = mean_ci(conflict_events(frame))
            drac, _, drac_ci, _ = mean_ci(frame["drac_mean"])
            row.update(travel_time_mean_s=tt, travel_time_std_s=tt_std, travel_time_ci95_s=tt_ci,
                       conflict_rate=s["conflict_rate"], conflict_rate_ci95=rate_ci,
                       **{f"conflict_rate_{t}": (s.get("conflict_rate_by_type") or {}).get(t, math.nan)
                          for t in CONFLICT_TYPES},
                       collisions=s["collisions"], collision_rate=s["collisions"] / len(frame),
                       drac_mean=drac, drac_mean_ci95=drac_ci,
                       drac_var=s["drac_var"] if s["drac_var"] is not None else math.nan,
                       stop_time_mean_s=s.get("stop_time_mean_s"), zone_time_mean_s=s.get("zone_time_mean_s"))
        for col in ("t_dec_p50_s", "t_dec_p99_s", "t_dec_mean_s"):
            if col in done and done[col].notna().any():
                row[col] = float(done[col].astype(float).mean())
        if "wall_time_s" in done:
            row["wall_time_s"] = float(done["wall_time_s"].astype(float).sum())
        rows.append(row)
    return pd.DataFrame(rows)


def _num(v: Any, fmt: str) -> str:
    try:
        return "-" if v is None or not math.isfinite(float(v)) else format(float(v), fmt)
    except (TypeError, ValueError):
        return "-"


def console_table(table: pd.DataFrame, runs: pd.DataFrame, width: int = 80) -> str:
    """The table as plain text for an ``width``-column terminal: one block per site, one row per
    controller (and channel setting when there are several), then the jobs that did not complete."""
    settings = table[["delay_s", "loss_prob"]].drop_duplicates()
    sweep = len(settings) > 1
    has_tdec = "t_dec_p50_s" in table and table["t_dec_p50_s"].notna().any()
    head = ["controller"] + (["delay/loss"] if sweep else []) + ["runs", "n", "travel [s]", "R_conf", "coll",
                                                                 "DRAC", "var"] + (["T_dec"] if has_tdec else [])
    body = []
    blocks: dict[str, list[int]] = {}
    for _, r in table.iterrows():
        site = r["site"] + ("" if r["scenario"] in ("-", None) else f"-{r['scenario']}")
        blocks.setdefault(site, []).append(len(body))
        cells = [str(r["controller"])]
        if sweep:
            cells.append(f"{1e3 * r['delay_s']:g}ms/{100 * r['loss_prob']:g}%")
        runs_text = f"{int(r['runs'])}" + (f"+{int(r['unfinished'])}?" if r["unfinished"] else "")
        cells += [runs_text, str(int(r["passages"])),
                  f"{_num(r.get('travel_time_mean_s'), '.1f')}±{_num(r.get('travel_time_ci95_s'), '.1f')}",
                  _num(r.get("conflict_rate"), ".3f"), _num(r.get("collisions"), ".0f"),
                  _num(r.get("drac_mean"), ".2f"), _num(r.get("drac_var"), ".2f")]
        if has_tdec:
            cells.append(_num(1e3 * r["t_dec_p50_s"] if pd.notna(r.get("t_dec_p50_s")) else None, ".1f"))
        body.append(cells)
    widths = [max(len(h), *(len(b[j]) for b in body)) if body else len(h) for j, h in enumerate(head)]
    gap = 2 if sum(widths) + 2 * (len(widths) - 1) + 2 <= width else 1

    def line(cells: list[str]) -> str:
        parts = [cells[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(cells[1:], widths[1:])]
        return ("  " + (" " * gap).join(parts)).rstrip()

    lines = []
    for site, idx in blocks.items():
        lines.append(site if not lines else f"\n{site}")
        lines.append(line(head))
        lines += [line(body[k]) for k in idx]
    lines.append("n: passages; travel [s]: mean ± 95 % CI; R_conf: conflicts per passage")
    lines.append("coll: collisions; DRAC: mean [m/s^2]; var: its variance" + ("; T_dec: p50 [ms]" if has_tdec else ""))
    if any(r["unfinished"] for _, r in table.iterrows()):
        lines.append("N+k?: k runs did not complete and are left out:")
        for _, r in runs[~runs["complete"]].iterrows():
            lines.append(f"  {r['label']}: {r['status']} ({int(r.get('passages') or 0)}/{int(r['requested_passages'])})")
    return "\n".join(lines)


def write_batch(out: Path, jobs: list[Any], outcomes: dict[int, Any], meta: dict[str, Any]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write runs.csv, passages.parquet, table.csv and evaluate.json into ``out``; returns (runs, table)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = runs_frame(jobs, outcomes)
    passages = combined_passages(jobs, runs)
    table = matrix_table(runs, passages)
    runs.to_csv(out / "runs.csv", index=False)
    passages.to_parquet(out / "passages.parquet", index=False)
    table.to_csv(out / "table.csv", index=False)
    status = {r["label"]: r["status"] for _, r in runs.iterrows()}
    (out / "evaluate.json").write_text(json.dumps({**meta, "jobs": status}, indent=2, default=str) + "\n")
    return runs, table
