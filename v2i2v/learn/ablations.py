"""The paper's ablations (issue 12, section 2): four variants trained with the same budget and seed.

- ``full``: offline CQL + BC on the manoeuvre sub-buffers, then online MAPPO from its actor;
- ``online-only``: online MAPPO from scratch (``train online --no-pretrain``);
- ``no-attention``: offline and online with the per-token MLP + mean pooling encoder
  (``attention: false`` in both configs, ``--no-attention``);
- ``mixed-buffer``: offline on one pooled buffer (``train offline --mixed-buffer``), then online.

:func:`run` trains them one after another by calling the functions the ``train offline`` and
``train online`` commands call (:mod:`v2i2v.learn.cql_bc.trainer`, :mod:`v2i2v.learn.mappo.trainer`),
each into ``OUT/<variant>/`` (``offline.pt`` and its curves, ``online.pt``, ``online.episodes.csv``,
``online.updates.csv``, ``online.curves.png``, and ``done.json`` last). A variant whose
``done.json`` holds the same settings is reused on a rerun, a finished offline stage too
(``offline.json``), so an interrupted run loses at most the stage it was in. Then it writes
``OUT/ablations.png`` (every variant's moving success rate and moving average reward against
episodes) and the table ``OUT/ablations.csv`` / ``OUT/ablations.md``.

Episodes to convergence (:func:`convergence_episode`): the first episode from which the moving
success rate, over the config's ``success_window`` episodes, stays at or above a level to the end
of the run. The moving rate is the curriculum's SR_t (the share of successes among the last
``window`` finished episodes), but it only counts once the window is full, so one lucky early
episode is no convergence.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from v2i2v.config import to_dict
from v2i2v.learn.cql_bc.config import CQLBCConfig
from v2i2v.learn.curves import save_figure
from v2i2v.learn.mappo.config import MAPPOConfig


@dataclass(frozen=True)
class Variant:
    """One ablation: which stages and encoder it trains with."""

    name: str
    pretrain: bool  # offline CQL + BC first, the online actor starting from it
    attention: bool  # False: the MLP + mean pooling encoder, offline and online
    mixed_buffer: bool  # the offline stage samples one pooled buffer
    paper: str  # the paper's episodes to convergence


VARIANTS: dict[str, Variant] = {v.name: v for v in (
    Variant("full", pretrain=True, attention=True, mixed_buffer=False, paper="~250"),
    Variant("online-only", pretrain=False, attention=True, mixed_buffer=False, paper=">800"),
    Variant("no-attention", pretrain=True, attention=False, mixed_buffer=False, paper="~500"),
    Variant("mixed-buffer", pretrain=True, attention=True, mixed_buffer=True, paper="~600"),
)}
"""The four variants, in the paper's order."""
PAPER_ORDER = ("full", "no-attention", "mixed-buffer", "online-only")
"""The variants from fastest to slowest convergence, as the paper reports them."""
NOT_REACHED = "not reached"
DONE_FILE, OFFLINE_FILE = "done.json", "offline.json"
# settings that change where or how fast a run goes, not what it learns: a rerun with other
# values still reuses the finished variants (a seed gives the same run whatever --workers)
_NOT_COMPARED = ("workers", "threads")


# ----- pure functions: the moving success rate, convergence, the table -----

def moving_success_rate(success: Sequence[bool], window: int) -> np.ndarray:
    """SR after each episode: the share of successes among the last ``window`` episodes (fewer at
    the start), the curriculum's SR_t."""
    if window < 1:
        raise ValueError(f"window must be at least 1, got {window}")
    s = np.asarray(success, dtype=float)
    csum = np.concatenate([[0.0], np.cumsum(s)])
    end = np.arange(1, len(s) + 1)
    n = np.minimum(end, window)
    return (csum[end] - csum[end - n]) / n


def convergence_episode(success: Sequence[bool], window: int, level: float) -> int | None:
    """The first episode (1-based) from which the moving success rate (a full ``window``) is at or
    above ``level`` in it and every later episode; None when the run never gets there."""
    if not 0.0 <= level <= 1.0:
        raise ValueError(f"the convergence level must be in [0, 1], got {level}")
    ok = moving_success_rate(success, window) >= level - 1e-9  # SR is k/n: keep 16/20 >= 0.8 exact
    ok[: window - 1] = False  # the window is not full yet
    if len(ok) == 0 or not ok[-1]:
        return None
    below = np.flatnonzero(~ok)
    return int(below[-1]) + 2 if len(below) else 1


def summary_row(variant: Variant, episodes: Any, wall: dict[str, float], window: int,
                level: float) -> dict[str, Any]:
    """A variant's table row from its per-episode frame (columns ``success``, ``return``) and its
    wall times (``offline_s``, ``online_s``)."""
    success = episodes["success"].astype(bool).to_numpy()
    returns = episodes["return"].astype(float).to_numpy()
    converged = convergence_episode(success, window, level)
    sr = moving_success_rate(success, window)
    return {
        "variant": variant.name,
        "episodes": int(len(success)),
        "offline_s": round(float(wall.get("offline_s", 0.0)), 1),
        "online_s": round(float(wall.get("online_s", 0.0)), 1),
        "wall_min": round((wall.get("offline_s", 0.0) + wall.get("online_s", 0.0)) / 60.0, 2),
        "final_success_rate": round(float(sr[-1]), 3) if len(sr) else float("nan"),
        "final_mean_return": round(float(returns[-window:].mean()), 2) if len(returns) else float("nan"),
        "converged_at_episode": converged if converged is not None else NOT_REACHED,
        "paper_episodes": variant.paper,
    }


def _converged(rows: Sequence[dict[str, Any]]) -> dict[str, int | None]:
    return {r["variant"]: None if r["converged_at_episode"] == NOT_REACHED else int(r["converged_at_episode"])
            for r in rows}


def order_line(rows: Sequence[dict[str, Any]]) -> str:
    """The variants that converged, fastest first, those that did not, and where that order differs
    from the paper's (a variant converging before one the paper ranks faster, or that one not at all)."""
    at = _converged(rows)
    reached = sorted((c, v) for v, c in at.items() if c is not None)
    missed = [v for v in PAPER_ORDER if v in at and at[v] is None]
    paper = [v for v in PAPER_ORDER if v in at]
    inverted = [f"{slow} before {fast}" for i, fast in enumerate(paper) for slow in paper[i + 1:]
                if at[slow] is not None and (at[fast] is None or at[fast] > at[slow])]
    here = " < ".join(f"{v} ({c})" for c, v in reached) or "none"
    text = f"Converged here: {here}" + (f"; not reached: {', '.join(missed)}" if missed else "")
    text += f". The paper's order: {' < '.join(paper)}. "
    if inverted:
        return text + f"The order differs: {', '.join(inverted)}."
    if missed:
        return text + "No variant converged before one the paper ranks faster; some did not converge at all."
    return text + "The same order as the paper's."


def markdown(rows: Sequence[dict[str, Any]], window: int, level: float) -> str:
    """The table as markdown, with the convergence rule and the order beside the paper's."""
    head = ["variant", "episodes", "wall [min]", "final moving success rate", "final mean return",
            f"episodes to SR >= {level:g}", "paper"]
    lines = [f"Episodes to convergence: the first episode from which the success rate over the last {window} "
             f"episodes stays at or above {level:g} to the end of the run.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append(f"| {r['variant']} | {r['episodes']} | {r['wall_min']:.2f} | {r['final_success_rate']:.2f} | "
                     f"{r['final_mean_return']:.1f} | {r['converged_at_episode']} | {r['paper_episodes']} |")
    return "\n".join(lines + ["", order_line(rows)]) + "\n"


def draw(curves: dict[str, Any], png: Path, window: int, level: float,
         converged: dict[str, int | None] | None = None) -> None:
    """One figure: each variant's moving success rate and moving average reward against episodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for name, frame in curves.items():
        x = frame["episode"].to_numpy()
        sr = moving_success_rate(frame["success"].astype(bool).to_numpy(), window)
        (line,) = axes[0].plot(x, sr, label=name)
        at = (converged or {}).get(name)
        if at is not None:
            axes[0].plot([at], [sr[at - 1]], "o", color=line.get_color())
        axes[1].plot(x, frame["return"].astype(float).rolling(window, min_periods=1).mean(), label=name,
                     color=line.get_color())
    axes[0].axhline(level, color="grey", linestyle="--", linewidth=1, label=f"level {level:g}")
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].set_title(f"success rate (last {window} episodes; dot: convergence)")
    axes[1].set_title(f"average reward (last {window} episodes)")
    save_figure(fig, axes, png, "episode")


# ----- the runs -----

@dataclass(frozen=True)
class Plan:
    """What every variant shares: the configs (sizes, seed), the sites and the budget."""

    offline: CQLBCConfig  # the offline stage's (its epochs and steps_per_epoch are its budget)
    online: MAPPOConfig
    sites: tuple[str, ...]
    episodes: int  # online episodes per variant
    minutes: float | None = None  # online wall-time budget per variant (None: none)
    converged_at: float = 0.8  # the success rate of convergence
    variants: tuple[str, ...] = tuple(VARIANTS)

    def __post_init__(self) -> None:
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown or not self.variants:
            raise ValueError(f"unknown variant(s) {', '.join(unknown) or '(none given)'}: "
                             f"pick from {', '.join(VARIANTS)}")
        if not self.sites:
            raise ValueError("no training site given")
        if self.episodes < 1:
            raise ValueError(f"episodes must be at least 1, got {self.episodes}")
        if self.minutes is not None and not 0 < self.minutes < float("inf"):
            raise ValueError(f"minutes must be a positive finite number, got {self.minutes}")
        if not 0.0 <= self.converged_at <= 1.0:
            raise ValueError(f"the convergence level must be in [0, 1], got {self.converged_at}")
        if any(VARIANTS[v].pretrain for v in self.variants):
            theirs = (self.offline.hidden, self.offline.heads, self.offline.layers)
            ours = (self.online.hidden, self.online.heads, self.online.layers)
            if theirs != ours:  # found now, not after the first offline stage
                raise ValueError(f"the offline config has hidden {theirs[0]}, {theirs[1]} heads, {theirs[2]} "
                                 f"layers, the online one hidden {ours[0]}, {ours[1]} heads, {ours[2]} layers: "
                                 "the online actor starts from the offline one, so they must match")

    def configs(self, variant: Variant) -> tuple[CQLBCConfig | None, MAPPOConfig]:
        """The variant's offline config (None: no offline stage) and online config."""
        online = self.online.replace(attention=variant.attention)
        if not variant.pretrain:
            return None, online
        return self.offline.replace(attention=variant.attention, mixed_buffer=variant.mixed_buffer), online


def _settings(config: Any) -> dict[str, Any]:
    return {k: v for k, v in to_dict(config).items() if k not in _NOT_COMPARED}


def _plain(data: Any) -> Any:
    return json.loads(json.dumps(data))


def _reusable(path: Path, settings: dict[str, Any], overwrite: bool) -> dict[str, Any] | None:
    """The stage's record when it finished with ``settings``; None when it must run; ValueError
    when it finished with other settings and ``overwrite`` is off."""
    if not path.is_file() or overwrite:
        return None
    done = json.loads(path.read_text())
    if done.get("settings") == _plain(settings):
        return done
    theirs = done.get("settings", {})
    differ = sorted(k for k in set(theirs) | set(settings) if theirs.get(k) != _plain(settings).get(k))
    raise ValueError(f"{path.parent} was trained with other settings ({', '.join(differ)} differ): "
                     "pass --overwrite to train it again, or another --out")


@dataclass
class Callbacks:
    """Progress of :func:`run` (each optional)."""

    start: Callable[[str, bool], None] | None = None  # (variant, reused)
    offline_step: Callable[[str, int, int], None] | None = None  # (variant, step, total)
    episode: Callable[[str, dict[str, Any]], None] | None = None  # (variant, row)
    done: Callable[[str, dict[str, Any]], None] | None = None  # (variant, its table row)


def run_variant(plan: Plan, variant: Variant, transitions: Any, folder: Path, overwrite: bool = False,
                callbacks: Callbacks | None = None) -> dict[str, Any]:
    """Train one variant into ``folder`` (or reuse it); its ``done.json`` record."""
    from v2i2v.learn.cql_bc import trainer as offline_trainer
    from v2i2v.learn.mappo import trainer as online_trainer

    cb = callbacks or Callbacks()
    offline_cfg, online_cfg = plan.configs(variant)
    codec = offline_trainer.codec_of(transitions)  # online-only drives the same env as the others
    offline_settings = ({"config": _settings(offline_cfg), "data": transitions.fingerprint}
                        if offline_cfg is not None else None)
    settings = {"variant": variant.name, "offline": offline_settings, "online": _settings(online_cfg),
                "codec": to_dict(codec), "sites": list(plan.sites), "episodes": plan.episodes,
                "minutes": plan.minutes}
    out, episodes_csv = folder / "online.pt", folder / "online.episodes.csv"
    done = _reusable(folder / DONE_FILE, settings, overwrite) if episodes_csv.is_file() else None
    if cb.start is not None:
        cb.start(variant.name, done is not None)
    if done is not None:
        return done
    folder.mkdir(parents=True, exist_ok=True)
    (folder / DONE_FILE).unlink(missing_ok=True)
    init, offline_s = None, 0.0
    if offline_cfg is not None:
        init = folder / "offline.pt"
        stage = _reusable(folder / OFFLINE_FILE, offline_settings, overwrite)
        if stage is not None and init.is_file():
            offline_s = float(stage["offline_s"])
        else:
            start = time.perf_counter()
            result = offline_trainer.train(transitions, offline_cfg, on_step=(
                (lambda n, total: cb.offline_step(variant.name, n, total)) if cb.offline_step else None))
            offline_trainer.save(result, transitions, init)
            offline_trainer.write_curves(result.history, folder / "offline.curves.csv", folder / "offline.curves.png")
            offline_s = time.perf_counter() - start
            (folder / OFFLINE_FILE).write_text(json.dumps({"settings": offline_settings, "offline_s": offline_s},
                                                          indent=2))

    def snapshot(partial: Any) -> None:  # an interrupted run keeps its last snapshot to look at
        online_trainer.save(partial, out)
        online_trainer.write_curves(partial.episodes, episodes_csv, None, window=online_cfg.success_window)

    start = time.perf_counter()
    result = online_trainer.train(
        online_cfg, list(plan.sites), plan.episodes, init=init,
        env={"observation": codec.observation, "accel_mapping": codec.accel_mapping},
        on_episode=(lambda row: cb.episode(variant.name, row)) if cb.episode else None, snapshot=snapshot,
        time_budget_s=plan.minutes * 60.0 if plan.minutes is not None else None)
    online_s = time.perf_counter() - start
    online_trainer.save(result, out)
    online_trainer.write_curves(result.episodes, episodes_csv, folder / "online.curves.png",
                                window=online_cfg.success_window)
    import pandas as pd

    pd.DataFrame(result.updates).to_csv(folder / "online.updates.csv", index=False)
    done = {"settings": _plain(settings), "offline_s": offline_s, "online_s": online_s,
            "episodes": len(result.episodes), "updates": len(result.updates)}
    (folder / DONE_FILE).write_text(json.dumps(done, indent=2))  # last: the variant is finished
    return done


def run(plan: Plan, transitions: Any, out: Path, overwrite: bool = False,
        callbacks: Callbacks | None = None) -> list[dict[str, Any]]:
    """Train (or reuse) every variant of ``plan`` into ``out``, then write the figure and the table;
    the table's rows."""
    import pandas as pd

    cb = callbacks or Callbacks()
    out.mkdir(parents=True, exist_ok=True)
    window = plan.online.success_window
    rows, curves = [], {}
    for name in plan.variants:
        variant, folder = VARIANTS[name], out / name
        done = run_variant(plan, variant, transitions, folder, overwrite, cb)
        frame = pd.read_csv(folder / "online.episodes.csv")
        row = summary_row(variant, frame, done, window, plan.converged_at)
        rows.append(row)
        curves[name] = frame
        if cb.done is not None:
            cb.done(name, row)
    draw(curves, out / "ablations.png", window, plan.converged_at, _converged(rows))
    pd.DataFrame(rows).to_csv(out / "ablations.csv", index=False)
    (out / "ablations.md").write_text(markdown(rows, window, plan.converged_at))
    return rows
