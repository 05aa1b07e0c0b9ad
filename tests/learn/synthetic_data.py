"""Synthetic offline transitions with a known answer, for the CQL + BC tests.

The demonstrator's action is a fixed function of the ego's token (two of its features), so an
actor can reproduce it; the reward is the same for every action, so only the conservative
term can rank the data's actions above random ones. Tokens have the real layout (N_FEATURES columns) so checkpoints made from them
load in the ``policy`` controller.
"""

from __future__ import annotations

import numpy as np

from v2i2v.codec.observation import FEATURES, N_FEATURES
from v2i2v.learn.data.transitions import Transitions


def demo_action(tokens: np.ndarray, row: int = 0) -> np.ndarray:
    """The demonstrator's [a_long, a_lat] of each token in ``row`` (the ego's: row 0)."""
    tok = tokens[:, row]
    return np.stack([np.tanh(2.0 * tok[:, 5]), 0.5 * np.tanh(2.0 * tok[:, 6])], axis=1).astype(np.float32)


def synthetic(n: int = 256, entities: int = 4, seed: int = 0, multi_cav: bool = False) -> Transitions:
    """``n`` transitions of ``entities`` tokens, manoeuvres spread unevenly over the three sub-buffers;
    ``multi_cav``: row 1 is a second controlled CAV (another track's) with its own label, from a
    driver with the opposite rule (so only its own labels can teach the actor its row)."""
    rng = np.random.default_rng(seed)
    tokens = rng.uniform(-1, 1, (n, entities, N_FEATURES)).astype(np.float32)
    mask = np.ones((n, entities), bool)
    mask[: n // 4, -1] = False
    tokens[~mask] = 0.0
    action = demo_action(tokens)
    reward = np.ones(n, np.float32)  # the same for every action: only CQL ranks the data's actions first
    next_tokens = np.roll(tokens, -1, axis=0)
    done = np.zeros(n, bool)
    done[9::10] = True
    maneuver = rng.choice(3, size=n, p=[0.2, 0.6, 0.2]).astype(np.int8)
    track = np.arange(n) // 10
    rows = {}
    if multi_cav:
        labels = np.zeros((n, entities, 2), np.float32)
        labels[:, 0], labels[:, 1] = action, -demo_action(tokens, 1)
        label_track = np.full((n, entities), -1, np.int64)
        label_track[:, 0], label_track[:, 1] = track, (track + 1) % (track.max() + 1)
        rows = {"labels": labels, "label_track": label_track}
    return Transitions(tokens=tokens, mask=mask, action=action, reward=reward, next_tokens=next_tokens,
                       next_mask=np.roll(mask, -1, axis=0), done=done, maneuver=maneuver,
                       track=track, meta={"site": "campus", "features": [f.name for f in FEATURES],
                                          "scales": [float(f.scale) for f in FEATURES]}, **rows)
