"""The offline replay buffer, split by manoeuvre (paper Algorithm 1).

The transitions are split into left / straight / right sub-buffers. By default a batch is
*balanced*: each non-empty sub-buffer gives the same share of it (a remainder goes to
sub-buffers drawn at random), so the rarer turns weigh as much as the straight passages.
``mixed=True`` pools every transition into one buffer and samples uniformly (the paper's
mixed-buffer ablation).
"""

from __future__ import annotations

import numpy as np

from v2i2v.learn.data.transitions import MANEUVERS, Transitions


class ManeuverBuffer:
    """Row indices of a :class:`Transitions` set per manoeuvre, and batch sampling over them."""

    def __init__(self, data: Transitions, mixed: bool = False) -> None:
        if len(data) == 0:
            raise ValueError("replay buffer: the transitions are empty")
        bad = np.setdiff1d(np.unique(data.maneuver), np.arange(len(MANEUVERS)))
        if len(bad):
            raise ValueError(f"replay buffer: manoeuvre index {int(bad[0])} is not one of {MANEUVERS}")
        self.data = data
        self.mixed = mixed
        self.sub = {m: np.flatnonzero(data.maneuver == k) for k, m in enumerate(MANEUVERS)}
        self._nonempty = [rows for rows in self.sub.values() if len(rows)]

    def __len__(self) -> int:
        return len(self.data)

    def sizes(self) -> dict[str, int]:
        """Transitions per manoeuvre sub-buffer."""
        return {m: len(rows) for m, rows in self.sub.items()}

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Row indices of one batch (with replacement): balanced across sub-buffers, or uniform if ``mixed``."""
        if self.mixed:
            return rng.integers(len(self.data), size=batch_size)
        k = len(self._nonempty)
        share = np.full(k, batch_size // k)
        share[rng.choice(k, size=batch_size % k, replace=False)] += 1
        return np.concatenate([rows[rng.integers(len(rows), size=n)] for rows, n in zip(self._nonempty, share)])
