"""Offline transitions (x, a, r, x', done) with their manoeuvre, as one file on disk.

Each transition is one vehicle (the *ego*) replayed as if it were a CAV under the RSU:
``tokens``/``mask`` are the centralized observation (:func:`v2i2v.env.observation.observe`)
with the ego as the only controlled CAV, so its token is row 0; ``action`` the normalised
``[a_long, a_lat]`` in [-1, 1]^2 that reproduces its recorded motion; ``reward`` the env's
reward of that step; ``next_tokens``/``next_mask`` the observation after it; ``done`` whether
the ego's track ended there; ``maneuver`` its manoeuvre (:data:`MANEUVERS` index).

The file is a NumPy ``.npz`` holding the arrays plus ``meta`` (JSON): the feature names and
scales of the codec that built the tokens, the source recording(s), and the data's
fingerprint (SHA-256 of the arrays), which a checkpoint keeps so a policy refuses data it
was not trained on.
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

    def __len__(self) -> int:
        return len(self.action)

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the arrays (not of ``meta``)."""
        h = hashlib.sha256()
        for name in ARRAYS:
            a = np.ascontiguousarray(getattr(self, name))
            h.update(name.encode())
            h.update(str(a.dtype).encode() + str(a.shape).encode())
            h.update(a.tobytes())
        return h.hexdigest()

    def subset(self, rows: np.ndarray) -> "Transitions":
        """The transitions at ``rows`` (index array or boolean mask)."""
        return Transitions(**{name: getattr(self, name)[rows] for name in ARRAYS}, meta=dict(self.meta))

    def save(self, path: Path) -> Path:
        """Write ``path`` (.npz); the meta gets the fingerprint."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {**self.meta, "fingerprint": self.fingerprint, "n": len(self)}
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), **{n: getattr(self, n) for n in ARRAYS})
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
                arrays = {n: z[n] for n in ARRAYS}
                meta = json.loads(str(z["meta"]))
        except (OSError, ValueError) as exc:
            if isinstance(exc, ValueError) and str(exc).startswith(str(path)):
                raise
            raise ValueError(f"{path}: cannot read transitions ({exc})") from exc
        out = Transitions(**arrays, meta=meta)
        if meta.get("fingerprint") not in (None, out.fingerprint):
            raise ValueError(f"{path}: arrays do not match the fingerprint in the file (corrupted?)")
        return out
