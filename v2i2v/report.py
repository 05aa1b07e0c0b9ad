"""``v2i2v report runs/eval``: the figures and a Markdown page of an ``evaluate`` batch.

Reads the batch's ``passages.parquet``, ``table.csv``, ``runs.csv`` and
``evaluate.json`` and writes into ``<batch>/report/``:

- ``fig8_<site>.png``, per site, the paper's Fig. 8 layout against the number of
  passages n, one line per controller: efficiency (average travel time over the
  first n passages), safety (cumulative conflict rate R_conf(n)), comfort (DRAC
  mean and variance over the first n passages); with several seeds, the mean of
  the seeds' curves over the n they all reach. The first channel setting of the
  sweep is drawn.
- ``bars.png``: travel time, R_conf and DRAC mean per site and controller with
  their 95 % confidence intervals.
- ``delay_sweep.png`` when the batch swept the delay: travel time and R_conf
  against the delay.
- ``report.md``: the figures and the table.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import typer

from v2i2v.evaluate_table import conflict_events
from v2i2v.metrics.passage import cumulative_conflict_rate


def _curves(frame: pd.DataFrame) -> dict[str, np.ndarray]:
    """Per-n curves of one run's passages (in the order they finished)."""
    frame = frame.sort_values("passage") if "passage" in frame else frame
    n = np.arange(1, len(frame) + 1)
    tt = frame["travel_time_s"].to_numpy(dtype=float)
    drac = frame["drac_mean"].to_numpy(dtype=float)
    have = np.isfinite(drac)
    k = np.cumsum(have)  # passages with a closing pair so far
    s1 = np.cumsum(np.where(have, drac, 0.0))
    s2 = np.cumsum(np.where(have, drac**2, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(k > 0, s1 / k, np.nan)
        var = np.where(k > 1, (s2 - k * mean**2) / (k - 1), np.nan)
    return {"travel": np.cumsum(tt) / n, "rconf": cumulative_conflict_rate(conflict_events(frame)),
            "drac_mean": mean, "drac_var": np.maximum(var, 0.0)}


def _seed_mean(frames: list[pd.DataFrame]) -> dict[str, np.ndarray]:
    curves = [_curves(f) for f in frames if len(f)]
    if not curves:
        return {}
    n = min(len(c["travel"]) for c in curves)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an n with no DRAC in any seed yet: NaN
        return {k: np.nanmean(np.stack([c[k][:n] for c in curves]), axis=0) for k in curves[0]}


PANELS = (("travel", "Efficiency: average travel time [s]"), ("rconf", "Safety: cumulative conflict rate R_conf(n) [per passage]"),
          ("drac_mean", "Comfort: DRAC mean [m/s²]"), ("drac_var", "Comfort: DRAC variance [(m/s²)²]"))


def fig8(passages: pd.DataFrame, site: str, title: str, path: Path) -> None:
    """The paper's Fig. 8 panels for one site, one line per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    for controller, group in passages[passages["site"] == site].groupby("controller", sort=False):
        curves = _seed_mean([g for _, g in group.groupby("seed")])
        if not curves:
            continue
        n = np.arange(1, len(curves["travel"]) + 1)
        for ax, (key, _) in zip(axes.flat, PANELS):
            ax.plot(n, curves[key], label=controller, linewidth=1.6)
    for ax, (_, label) in zip(axes.flat, PANELS):
        ax.set_title(label, fontsize=11)
        ax.set_xlabel("number of passages n")
        ax.grid(alpha=0.3)
        ax.set_xlim(left=1)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=max(len(labels), 1), frameon=False, fontsize=11,
               title="controller")
    fig.suptitle(title, fontsize=13)
    fig.tight_layout(rect=(0, 0.08, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)


BARS = (("travel_time_mean_s", "travel_time_ci95_s", "Average travel time [s]"),
        ("conflict_rate", "conflict_rate_ci95", "Conflict rate R_conf [conflicts / passage]"),
        ("drac_mean", "drac_mean_ci95", "DRAC mean [m/s²]"))


def bars(table: pd.DataFrame, title: str, path: Path) -> None:
    """Grouped bars (sites x controllers) of the table's main figures with their 95 % CIs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sites = list(dict.fromkeys(table["site"]))
    controllers = list(dict.fromkeys(table["controller"]))
    width = 0.8 / max(len(controllers), 1)
    fig, axes = plt.subplots(1, len(BARS), figsize=(5 * len(BARS), 4.5))
    for ax, (col, ci, label) in zip(axes, BARS):
        for j, controller in enumerate(controllers):
            rows = [table[(table["site"] == s) & (table["controller"] == controller)] for s in sites]
            y = np.array([float(r[col].iloc[0]) if len(r) and col in r else math.nan for r in rows])
            err = np.array([float(r[ci].iloc[0]) if len(r) and ci in r and pd.notna(r[ci].iloc[0]) else 0.0
                            for r in rows])
            ax.bar(np.arange(len(sites)) + (j - (len(controllers) - 1) / 2) * width, y, width,
                   yerr=_nonnegative(y, err), capsize=3, label=controller)
        ax.set_ylim(bottom=0)
        ax.set_xticks(np.arange(len(sites)), sites)
        ax.set_title(label, fontsize=11)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=max(len(labels), 1), frameon=False, fontsize=11,
               title="controller")
    fig.suptitle(f"{title}; error bars: 95 % confidence interval", fontsize=13)
    fig.tight_layout(rect=(0, 0.14, 1, 0.94))
    fig.savefig(path, dpi=110)
    plt.close(fig)


SWEEP = (("travel_time_mean_s", "travel_time_ci95_s", "Average travel time [s]"),
         ("conflict_rate", "conflict_rate_ci95", "Conflict rate R_conf [conflicts / passage]"))


def delay_sweep(table: pd.DataFrame, title: str, path: Path) -> None:
    """Travel time and R_conf against the V2I delay, per site (rows), one line per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    loss = table["loss_prob"].iloc[0]
    table = table[table["loss_prob"] == loss]
    sites = list(dict.fromkeys(table["site"]))
    fig, axes = plt.subplots(len(sites), len(SWEEP), figsize=(11, max(3.6 * len(sites), 4.8)), squeeze=False)
    for row, site in zip(axes, sites):
        for ax, (col, ci, label) in zip(row, SWEEP):
            groups = list(table[table["site"] == site].groupby("controller", sort=False))
            span = 1e3 * (table["delay_s"].max() - table["delay_s"].min())
            for j, (controller, g) in enumerate(groups):
                g = g.sort_values("delay_s")
                y = g[col].to_numpy(dtype=float)
                err = g[ci].fillna(0.0).to_numpy(dtype=float) if ci in g else np.zeros(len(g))
                dodge = (j - (len(groups) - 1) / 2) * 0.012 * span  # overlapping bars stay apart
                ax.errorbar(1e3 * g["delay_s"] + dodge, y, yerr=_nonnegative(y, err), marker="o", capsize=3,
                            label=controller)
            if col == "conflict_rate":
                ax.set_ylim(bottom=0)
            ax.set_title(f"{site}: {label}", fontsize=11)
            ax.set_xlabel("V2I delay [ms]")
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=max(len(labels), 1), frameon=False, fontsize=11,
               title="controller")
    fig.suptitle(f"{title}: latency robustness (loss {100 * loss:g} %, error bars: 95 % CI)", fontsize=13)
    fig.tight_layout(rect=(0, 0.09, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _nonnegative(y: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Asymmetric error bars that stop at zero (none of the figures can be negative)."""
    return np.vstack([np.minimum(err, np.nan_to_num(y)), err])


def _fmt(v: Any, fmt: str) -> str:
    try:
        return "–" if v is None or not math.isfinite(float(v)) else format(float(v), fmt)
    except (TypeError, ValueError):
        return str(v)


def frame_markdown(table: pd.DataFrame) -> str:
    """Any frame as a Markdown table, floats to 3 decimals, missing values as '-'."""
    def cell(v) -> str:
        if v is None or (isinstance(v, float) and v != v):
            return "-"
        return f"{v:.3f}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in table.itertuples(index=False)]
    return "\n".join(lines)


def markdown_table(table: pd.DataFrame) -> str:
    """The batch table as a Markdown table."""
    head = ["site", "controller", "delay [ms]", "loss [%]", "runs", "passages", "travel time [s] ± 95 % CI",
            "R_conf ± 95 % CI", "collisions", "DRAC mean [m/s²]", "DRAC var", "T_dec p50 / p99 [ms]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in table.iterrows():
        tdec = (f"{_fmt(1e3 * r['t_dec_p50_s'], '.1f')} / {_fmt(1e3 * r.get('t_dec_p99_s', math.nan), '.1f')}"
                if pd.notna(r.get("t_dec_p50_s", math.nan)) else "–")
        site = r["site"] + ("" if r["scenario"] in ("-", None) or pd.isna(r["scenario"]) else f" ({r['scenario']})")
        cells = [site, r["controller"], _fmt(1e3 * r["delay_s"], "g"), _fmt(100 * r["loss_prob"], "g"),
                 f"{int(r['runs'])}" + (f" (+{int(r['unfinished'])} unfinished)" if r["unfinished"] else ""),
                 str(int(r["passages"])),
                 f"{_fmt(r.get('travel_time_mean_s'), '.2f')} ± {_fmt(r.get('travel_time_ci95_s'), '.2f')}",
                 f"{_fmt(r.get('conflict_rate'), '.4f')} ± {_fmt(r.get('conflict_rate_ci95'), '.4f')}",
                 _fmt(r.get("collisions"), ".0f"), f"{_fmt(r.get('drac_mean'), '.3f')} ± {_fmt(r.get('drac_mean_ci95'), '.3f')}",
                 _fmt(r.get("drac_var"), ".3f"), tdec]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_report(batch: Path, out: Path | None = None) -> list[Path]:
    """Write the figures and report.md of the batch in ``batch``; returns the files written."""
    batch = Path(batch)
    out = Path(out) if out is not None else batch / "report"
    for name in ("table.csv", "runs.csv", "passages.parquet"):
        if not (batch / name).is_file():
            raise FileNotFoundError(f"{batch} has no {name} (is it an `v2i2v evaluate` output folder?)")
    table = pd.read_csv(batch / "table.csv")
    table["scenario"] = table["scenario"].fillna("-")
    runs = pd.read_csv(batch / "runs.csv")
    passages = pd.read_parquet(batch / "passages.parquet")
    meta = json.loads((batch / "evaluate.json").read_text()) if (batch / "evaluate.json").is_file() else {}
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    md = [f"# v2i2v evaluation: {batch}", ""]
    matrix = meta.get("matrix", {})
    md += [f"- matrix: sites {', '.join(matrix.get('sites', []))}; controllers {', '.join(matrix.get('controllers', []))}; "
           f"seeds {matrix.get('seeds', '?')}; {matrix.get('passages', '?')} passages per run",
           f"- SUMO {meta.get('sumo_version', '?')}, v2i2v {meta.get('v2i2v_version', '?')}, "
           f"commit `{meta.get('git_commit', '?')}`", ""]
    if len(passages) and len(table):
        first = table.iloc[0]
        base = passages[(passages["delay_s"] == first["delay_s"]) & (passages["loss_prob"] == first["loss_prob"])]
        setting = f"delay {1e3 * first['delay_s']:g} ms, loss {100 * first['loss_prob']:g} %"
        for site in dict.fromkeys(base["site"]):
            path = out / f"fig8_{Path(site).name}.png"
            fig8(base, site, f"{site} ({setting})", path)
            written.append(path)
            md += [f"## {site}", "", f"![{site}: Fig. 8 layout]({path.name})", ""]
        path = out / "bars.png"
        bars(table[(table["delay_s"] == first["delay_s"]) & (table["loss_prob"] == first["loss_prob"])],
             f"All sites, {setting}", path)
        written.append(path)
        md += ["## Comparison", "", f"![bars]({path.name})", ""]
        if table["delay_s"].nunique() > 1:
            path = out / "delay_sweep.png"
            delay_sweep(table, "Delay sweep", path)
            written.append(path)
            md += ["## Delay sweep", "", f"![delay sweep]({path.name})", ""]
    md += ["## Table", "", "Over the passages of the complete runs; R_conf: in-scope conflict events per passage, "
           "each counted once.", "", markdown_table(table), ""]
    unfinished = runs[~runs["complete"].astype(bool)]
    if len(unfinished):
        md += ["## Runs left out (not complete)", ""]
        md += [f"- {r['label']}: {r['status']}" for _, r in unfinished.iterrows()] + [""]
    (out / "report.md").write_text("\n".join(md))
    written.append(out / "report.md")
    return written


def register(app: typer.Typer) -> None:
    """Add the ``report`` command to ``app``."""

    @app.command()
    def report(folder: Path = typer.Argument(..., help="An `evaluate` output folder (runs/eval)."),
               out: Path = typer.Option(None, "--out", help="Where the report goes (default: FOLDER/report)."),
               ) -> None:
        """Figures (the paper's Fig. 8 per site, bars with 95 % CIs, the delay sweep) and report.md of a batch."""
        from v2i2v.cli import fail

        try:
            files = write_report(folder, out)
        except (FileNotFoundError, ValueError, KeyError) as exc:
            fail(str(exc))
            return
        for path in files:
            typer.echo(f"written {path}")
