"""The offline transitions file: round trip, fingerprint, clear errors."""

import numpy as np
import pytest

from v2i2v.learn.data.transitions import Transitions


def tiny(n=5, e=4, f=3, seed=0):
    rng = np.random.default_rng(seed)
    return Transitions(
        tokens=rng.uniform(-1, 1, (n, e, f)).astype(np.float32), mask=np.ones((n, e), bool),
        action=rng.uniform(-1, 1, (n, 2)).astype(np.float32), reward=rng.normal(size=n).astype(np.float32),
        next_tokens=rng.uniform(-1, 1, (n, e, f)).astype(np.float32), next_mask=np.ones((n, e), bool),
        done=np.arange(n) == n - 1, maneuver=np.zeros(n, np.int8), track=np.arange(n), meta={"site": "x"})


def test_round_trip_keeps_arrays_and_fingerprint(tmp_path):
    t = tiny()
    back = Transitions.load(t.save(tmp_path / "t.npz"))
    assert back.fingerprint == t.fingerprint
    np.testing.assert_array_equal(back.tokens, t.tokens)
    assert back.meta["site"] == "x" and back.meta["n"] == 5


def test_fingerprint_changes_with_the_data():
    assert tiny(seed=0).fingerprint != tiny(seed=1).fingerprint


def test_mismatched_rows_and_missing_file_are_errors(tmp_path):
    t = tiny()
    with pytest.raises(ValueError, match="reward has 4 rows"):
        Transitions(**{**{k: getattr(t, k) for k in ("tokens", "mask", "action", "next_tokens", "next_mask",
                                                       "done", "maneuver", "track")}, "reward": t.reward[:4]})
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        Transitions.load(tmp_path / "nope.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="not a v2i2v transitions file"):
        Transitions.load(tmp_path / "other.npz")
