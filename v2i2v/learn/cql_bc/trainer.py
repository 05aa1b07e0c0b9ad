"""Offline pre-training loop: batches from the manoeuvre buffer, CQL + BC updates, per-epoch
curves, and the checkpoint.

:func:`train` is what ``v2i2v train offline`` and the tests call; it returns the trained
:class:`~v2i2v.learn.cql_bc.torch_impl.CQLBC` and one row of mean losses per epoch.
:func:`write_curves` writes those rows as CSV and a PNG beside the checkpoint.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from v2i2v.codec import CodecConfig
from v2i2v.codec.observation import N_FEATURES, ObservationConfig
from v2i2v.config import from_dict
from v2i2v.learn.buffer import ManeuverBuffer
from v2i2v.learn.checkpoint import CheckpointError, check_features, save_checkpoint
from v2i2v.learn.cql_bc.config import CQLBCConfig
from v2i2v.learn.cql_bc.torch_impl import CQLBC, Batch, CQLBCLoss
from v2i2v.learn.curves import save_figure, write_log
from v2i2v.learn.data.transitions import Transitions

CURVES = ("q1", "q2", "td1", "td2", "conservative1", "conservative2", "bc", "actor", "actor_value", "q_data")
"""Loss names logged per epoch (the fields of :class:`CQLBCLoss`)."""
HELD_OUT = ("heldout_bc", "heldout_long_rmse", "heldout_lat_rmse")
"""Logged per epoch on the held-out tracks: E||pi(x) - a||^2 and the RMS error of a_long and of a_lat
over their labelled rows (single-CAV data: the ego's row) [-]."""


@dataclass
class TrainResult:
    """A finished training run."""

    algo: CQLBC
    history: list[dict[str, float]]  # one row per epoch: epoch, steps, wall_s, the mean of each CURVES entry, HELD_OUT
    buffer_sizes: dict[str, int]  # transitions per manoeuvre sub-buffer
    heldout_tracks: tuple[int, ...] = ()  # track ids left out of training (their transitions measure HELD_OUT)


class TensorData:
    """The transitions as torch tensors, gathered by row index into a :class:`Batch`; the labels of
    the tracks in ``unlabel`` (held out) are dropped."""

    def __init__(self, data: Transitions, unlabel: np.ndarray | None = None) -> None:
        self.tokens = torch.from_numpy(np.ascontiguousarray(data.tokens, dtype=np.float32))
        self.mask = torch.from_numpy(np.ascontiguousarray(data.mask, dtype=bool))
        self.action = torch.from_numpy(np.ascontiguousarray(data.action, dtype=np.float32))
        self.reward = torch.from_numpy(np.ascontiguousarray(data.reward, dtype=np.float32))
        self.next_tokens = torch.from_numpy(np.ascontiguousarray(data.next_tokens, dtype=np.float32))
        self.next_mask = torch.from_numpy(np.ascontiguousarray(data.next_mask, dtype=bool))
        self.done = torch.from_numpy(np.ascontiguousarray(data.done, dtype=np.float32))
        self.labels = torch.from_numpy(np.ascontiguousarray(data.row_labels, dtype=np.float32))
        labelled = data.label_mask & ~np.isin(data.row_tracks, unlabel if unlabel is not None else [])
        self.label_mask = torch.from_numpy(np.ascontiguousarray(labelled))

    def batch(self, rows: np.ndarray) -> Batch:
        i = torch.from_numpy(rows)
        return Batch(self.tokens[i], self.mask[i], self.action[i], self.reward[i], self.next_tokens[i],
                     self.next_mask[i], self.done[i], self.labels[i], self.label_mask[i])


def check_data(data: Transitions, source: str = "transitions") -> None:
    """ValueError if the tokens were not built with the current observation codec."""
    if data.tokens.shape[2] != N_FEATURES:
        raise CheckpointError(f"{source}: tokens have {data.tokens.shape[2]} features, the observation {N_FEATURES}")
    features, scales = data.meta.get("features"), data.meta.get("scales")
    if isinstance(features, list) and features and isinstance(features[0], str) and isinstance(scales, list):
        check_features([[n, s] for n, s in zip(features, scales)], source)
    elif isinstance(features, list) and features and isinstance(features[0], (list, tuple)):
        check_features([list(f)[:2] for f in features], source)


def codec_of(data: Transitions) -> CodecConfig:
    """The codec config the data's tokens were built with (its replay config's, else the default at its E)."""
    replay = data.meta.get("replay_config")
    codec = replay.get("codec") if isinstance(replay, dict) else data.meta.get("codec")
    if isinstance(codec, dict):
        out = from_dict(CodecConfig, codec, source="transitions meta codec")
        if out.observation.max_entities != data.tokens.shape[1]:
            raise ValueError(f"transitions: {data.tokens.shape[1]} tokens per observation, their codec says "
                             f"{out.observation.max_entities}")
        return out
    return CodecConfig(observation=ObservationConfig(max_entities=int(data.tokens.shape[1])))


def train(data: Transitions, config: CQLBCConfig,
          on_step: Callable[[int, int], None] | None = None,
          on_epoch: Callable[[dict[str, float]], None] | None = None) -> TrainResult:
    """Train CQL + BC on ``data`` for ``config.epochs`` epochs; ``on_step(step, total)`` after each
    gradient step, ``on_epoch(row)`` after each epoch."""
    check_data(data)
    torch.set_num_threads(config.threads)
    rng = np.random.default_rng(config.seed)
    held = split_tracks(data, config.holdout_share, config.seed)
    heldout = data.subset(np.flatnonzero(np.isin(data.track, held))) if len(held) else None
    data = data.subset(np.flatnonzero(~np.isin(data.track, held))) if len(held) else data
    buffer = ManeuverBuffer(data, mixed=config.mixed_buffer)
    tensors = TensorData(data, unlabel=held)  # a held-out vehicle is no label in another ego's scene either
    algo = CQLBC(config, n_features=data.tokens.shape[2], max_entities=data.tokens.shape[1])
    algo.train(True)
    steps = config.steps_per_epoch or max(1, len(data) // config.batch_size)
    total, done = steps * config.epochs, 0
    history: list[dict[str, float]] = []
    start = time.perf_counter()
    for epoch in range(config.epochs):
        sums = dict.fromkeys(CURVES, 0.0)
        for _ in range(steps):
            loss: CQLBCLoss = algo.update(tensors.batch(buffer.sample(config.batch_size, rng)))
            for k in CURVES:
                sums[k] += getattr(loss, k)
            done += 1
            if on_step is not None:
                on_step(done, total)
        row = {"epoch": epoch + 1, "steps": done, "wall_s": time.perf_counter() - start,
               **{k: v / steps for k, v in sums.items()}, **action_error(algo, heldout, held)}
        history.append(row)
        if on_epoch is not None:
            on_epoch(row)
    algo.train(False)
    return TrainResult(algo=algo, history=history, buffer_sizes=buffer.sizes(),
                       heldout_tracks=tuple(int(t) for t in held))


def split_tracks(data: Transitions, share: float, seed: int) -> np.ndarray:
    """Track ids held out of training: ``share`` of the data's tracks (at least one when share > 0
    and there are two or more), drawn with ``seed``."""
    tracks = np.unique(data.track)
    n = int(round(share * len(tracks)))
    if share > 0 and len(tracks) > 1:
        n = min(max(n, 1), len(tracks) - 1)
    else:
        n = 0
    return np.sort(np.random.default_rng([seed, 11]).choice(tracks, size=n, replace=False)) if n else np.zeros(0, int)


def action_error(algo: CQLBC, data: Transitions | None, tracks: np.ndarray | None = None,
                 chunk: int = 1024) -> dict[str, float]:
    """The actor's deterministic action against the data's labels (HELD_OUT figures; empty without
    data): on every labelled row of a vehicle in ``tracks`` (default: every labelled row); for
    single-CAV data, the ego's row."""
    if data is None or len(data) == 0:
        return {}
    was = algo.actor.training
    algo.actor.eval()
    with torch.inference_mode():
        pi = np.concatenate([algo.actor(torch.from_numpy(np.ascontiguousarray(data.tokens[i:i + chunk])),
                                        torch.from_numpy(np.ascontiguousarray(data.mask[i:i + chunk]))).numpy()
                             for i in range(0, len(data), chunk)])  # (N, E, 2)
    algo.actor.train(was)
    rows = data.label_mask & (np.isin(data.row_tracks, tracks) if tracks is not None else True)
    err = pi[rows] - data.row_labels[rows]  # (labelled rows, 2)
    return {"heldout_bc": float((err ** 2).sum(1).mean()), "heldout_long_rmse": float(np.sqrt((err[:, 0] ** 2).mean())),
            "heldout_lat_rmse": float(np.sqrt((err[:, 1] ** 2).mean()))}


def save(result: TrainResult, data: Transitions, path: Path) -> Path:
    """The trained networks as a checkpoint at ``path`` (see :mod:`v2i2v.learn.checkpoint`)."""
    algo, codec = result.algo, codec_of(data)
    return save_checkpoint(
        path, algorithm="cql_bc", config=algo.config, net=algo.net, modules=algo.modules(),
        observation=codec.observation, accel_mapping=codec.accel_mapping,
        data_fingerprint=data.fingerprint, seed=algo.config.seed,
        extra={"history": result.history, "buffer_sizes": result.buffer_sizes, "single_cav": not data.multi_cav,
               "heldout_tracks": list(result.heldout_tracks)},
    )


def write_curves(history: list[dict[str, float]], csv_path: Path, png_path: Path | None = None) -> None:
    """Per-epoch losses as CSV and, with ``png_path``, a picture of the curves."""
    frame, plt = write_log(history, csv_path, png_path)
    if plt is None:
        return

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    x = frame["epoch"]
    for key, label in (("q1", "Q1 loss"), ("q2", "Q2 loss"), ("td1", "Q1 TD"), ("td2", "Q2 TD")):
        axes[0].plot(x, frame[key], label=label, marker="." if len(frame) < 30 else None)
    axes[0].set_title("critic losses (eq. 13)")
    for key, label in (("conservative1", "Q1 conservative"), ("conservative2", "Q2 conservative"), ("bc", "BC"),
                       ("heldout_bc", "BC, held-out tracks")):
        if key in frame:
            axes[1].plot(x, frame[key], label=label)
    axes[1].set_title("conservative and BC terms")
    for key, label in (("actor_value", "min Q(x, pi(x))"), ("q_data", "min Q(x, a_data)"), ("actor", "actor loss")):
        axes[2].plot(x, frame[key], label=label)
    axes[2].set_title("actor (eq. 14)")
    save_figure(fig, axes, png_path, "epoch")


def summary_of(history: list[dict[str, float]]) -> dict[str, Any]:
    """The first and last epoch's losses (for a report)."""
    if not history:
        return {}
    return {"first": history[0], "last": history[-1]}
