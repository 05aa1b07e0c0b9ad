"""Offline transitions (x, a, r, x', done) with their manoeuvre, as one file on disk.

Each transition is one vehicle (the *ego*) replayed as if it were a CAV under the RSU:
``tokens``/``mask`` are the centralized observation (:func:`v2i2v.env.observation.observe`)
with the ego's token in row 0; ``action`` the normalised ``[a_long, a_lat]`` in [-1, 1]^2 that
reproduces its recorded motion; ``reward`` the env's reward of that step; ``next_tokens``/
``next_mask`` the observation after it; ``done`` whether the ego's track ended there;
``maneuver`` its manoeuvre (:data:`MANEUVERS` index).

The observation may hold more controlled CAVs than the ego (multi-CAV data: every recorded
vehicle in the service area that could be a CAV, as the env's observation marks its agents).
Each controlled row then has its own label: ``labels`` (N, E, 2) the action of that row's
vehicle, ``label_track`` (N, E) its track id, -1 where a row has no label (:attr:`label_mask`).
Row 0 is always the ego's (``labels[:, 0] == action``). Single-CAV data needs neither array
(None: :attr:`row_labels` and :attr:`row_tracks` label the ego's row), so a file written before
they existed loads as single-CAV.

The file is a NumPy ``.npz`` holding the arrays plus ``meta`` (JSON): the feature names and
scales of the codec that built the tokens, the source recording(s), and the data's
fingerprint (SHA-256 of the arrays; the row labels count only where a row other than the
ego's is labelled, so single-CAV data keeps the fingerprint it had before they existed), which
a checkpoint keeps so a policy refuses data it was not trained on.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

MANEUVERS = ("left", "straight", "right")
"""Manoeuvre labels; ``Transitions.maneuver`` holds their index."""

ARRAYS = ("tokens", "mask", "action", "reward", "next_tokens", "next_mask", "done", "maneuver", "track")
ROW_ARRAYS = ("labels", "label_track")
"""The per-row labels; optional in a file (absent: single-CAV, the ego's row labelled)."""
ALL_ARRAYS = ARRAYS + ROW_ARRAYS


@dataclass(frozen=True)
class Transitions:
    """A set of N offline transitions (see the module doc for each array)."""

    tokens: np.ndarray  # (N, E, F) float32, scaled features, ego in row 0
    mask: np.ndarray  # (N, E) bool, real road users
    action: np.ndarray  # (N, 2) float32, [a_long, a_lat] in [-1, 1]
    reward: np.ndarray  # (N,) float32, the env's team reward of the step
    next_tokens: np.ndarray  # (N, E, F) float32
    next_mask: np.ndarray  # (N, E) bool
    done: np.ndarray  # (N,) bool, the ego's track ends after this step
    maneuver: np.ndarray  # (N,) int8, index into MANEUVERS
    track: np.ndarray  # (N,) int64, the recording's track id of the ego
    meta: dict[str, Any] = field(default_factory=dict)  # features, scales, sources, ...
    labels: np.ndarray | None = None  # (N, E, 2) float32, each controlled row's action (None: single-CAV)
    label_track: np.ndarray | None = None  # (N, E) int64, track id of each labelled row, -1 none (None: single-CAV)

    def __post_init__(self) -> None:
        n = len(self.action)
        for name in ARRAYS:
            if len(getattr(self, name)) != n:
                raise ValueError(f"transitions: {name} has {len(getattr(self, name))} rows, action has {n}")
        if self.tokens.shape != self.next_tokens.shape or self.tokens.ndim != 3:
            raise ValueError(f"transitions: tokens {self.tokens.shape} and next_tokens {self.next_tokens.shape} "
                             "must both be (N, E, F)")
        if self.action.shape[1:] != (2,):
            raise ValueError(f"transitions: action must be (N, 2), got {self.action.shape}")
        if (self.labels is None) != (self.label_track is None):
            raise ValueError("transitions: labels and label_track come together")
        if self.labels is None:
            return
        if self.labels.shape != (*self.mask.shape, 2) or self.label_track.shape != self.mask.shape:
            raise ValueError(f"transitions: labels {self.labels.shape} and label_track {self.label_track.shape} "
                             f"must be (N, E, 2) and (N, E) with mask {self.mask.shape}")
        if n and not (np.array_equal(self.label_track[:, 0], self.track)
                      and np.array_equal(self.labels[:, 0], self.action.astype(self.labels.dtype))):
            raise ValueError("transitions: row 0 must hold the ego's label (label_track[:, 0] == track, "
                             "labels[:, 0] == action)")
        if (self.label_mask & ~self.mask.astype(bool)).any():
            raise ValueError("transitions: a padding row has a label")

    @property
    def row_labels(self) -> np.ndarray:
        """(N, E, 2) the label of every row: ``labels``, or for single-CAV data the ego's action in row 0."""
        if self.labels is not None:
            return self.labels
        out = np.zeros((*self.mask.shape, 2), dtype=np.float32)
        out[:, 0] = self.action
        return out

    @property
    def row_tracks(self) -> np.ndarray:
        """(N, E) track id of every labelled row, -1 elsewhere (single-CAV data: the ego's in row 0)."""
        if self.label_track is not None:
            return self.label_track
        out = np.full(self.mask.shape, -1, dtype=np.int64)
        out[:, 0] = self.track
        return out

    def __len__(self) -> int:
        return len(self.action)

    @property
    def label_mask(self) -> np.ndarray:
        """(N, E) bool, the rows with a label (the controlled CAVs of multi-CAV data; else row 0)."""
        return self.row_tracks >= 0

    @property
    def multi_cav(self) -> bool:
        """Whether any row other than the ego's has a label."""
        return bool(self.label_mask[:, 1:].any())

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the arrays (not of ``meta``); the row labels only for multi-CAV data (single-CAV
        labels are the ``action`` and ``track`` again)."""
        h = hashlib.sha256()
        for name in ALL_ARRAYS if self.multi_cav else ARRAYS:  # multi-CAV: the labels are set
            a = np.ascontiguousarray(getattr(self, name))
            h.update(name.encode())
            h.update(str(a.dtype).encode() + str(a.shape).encode())
            h.update(a.tobytes())
        return h.hexdigest()

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array by name (:data:`ALL_ARRAYS`; the row labels only where they are set)."""
        return {name: getattr(self, name) for name in ALL_ARRAYS if getattr(self, name) is not None}

    def subset(self, rows: np.ndarray) -> "Transitions":
        """The transitions at ``rows`` (index array or boolean mask)."""
        return Transitions(**{name: a[rows] for name, a in self.arrays().items()}, meta=dict(self.meta))

    def save(self, path: Path) -> Path:
        """Write ``path`` (.npz); the meta gets the fingerprint."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {**self.meta, "fingerprint": self.fingerprint, "n": len(self)}
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), **self.arrays())
        tmp.replace(path)
        return path

    @staticmethod
    def load(path: Path) -> "Transitions":
        """Read a file written by :meth:`save`; a clear error for a missing or foreign file."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: transitions file not found")
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [n for n in (*ARRAYS, "meta") if n not in z.files]
                if missing:
                    raise ValueError(f"{path}: not a v2i2v transitions file (missing {', '.join(missing)})")
                arrays = {n: z[n] for n in ALL_ARRAYS if n in z.files}
                meta = json.loads(str(z["meta"]))
        except (OSError, ValueError) as exc:
            if isinstance(exc, ValueError) and str(exc).startswith(str(path)):
                raise
            raise ValueError(f"{path}: cannot read transitions ({exc})") from exc
        out = Transitions(**arrays, meta=meta)
        if meta.get("fingerprint") not in (None, out.fingerprint):
            raise ValueError(f"{path}: arrays do not match the fingerprint in the file (corrupted?)")
        return out


def stacked(rows: dict[str, list], max_entities: int, n_features: int, meta: dict[str, Any],
            row_labels: bool) -> Transitions:
    """Transitions from one list per array (:data:`ALL_ARRAYS`) of per-transition values; the row
    labels only if ``row_labels``."""
    E, F = max_entities, n_features

    def stack(name: str, shape: tuple[int, ...], dtype: Any) -> np.ndarray:
        return np.stack(rows[name]).astype(dtype) if rows[name] else np.zeros(shape, dtype=dtype)

    return Transitions(
        tokens=stack("tokens", (0, E, F), np.float32), mask=stack("mask", (0, E), bool),
        action=stack("action", (0, 2), np.float32), reward=np.asarray(rows["reward"], dtype=np.float32),
        next_tokens=stack("next_tokens", (0, E, F), np.float32), next_mask=stack("next_mask", (0, E), bool),
        done=np.asarray(rows["done"], dtype=bool), maneuver=np.asarray(rows["maneuver"], dtype=np.int8),
        track=np.asarray(rows["track"], dtype=np.int64),
        **({"labels": stack("labels", (0, E, 2), np.float32), "label_track": stack("label_track", (0, E), np.int64)}
           if row_labels else {}),
        meta=meta)
