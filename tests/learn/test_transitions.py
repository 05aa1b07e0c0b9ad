"""The offline transitions file: round trip, fingerprint, clear errors, per-row labels."""

import dataclasses
import json

import numpy as np
import pytest

from v2i2v.learn.data.transitions import ARRAYS, Transitions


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


def two_cavs(t: Transitions, label=(0.5, -0.5)) -> Transitions:
    """``t`` with row 1 a second labelled controlled CAV (track 99)."""
    labels, label_track = t.row_labels.copy(), t.row_tracks.copy()
    labels[:, 1], label_track[:, 1] = label, 99
    return Transitions(**{**t.arrays(), "labels": labels, "label_track": label_track}, meta=t.meta)


def test_single_cav_labels_the_ego_row_only():
    t = tiny()
    assert t.labels is None and "labels" not in t.arrays()
    assert not t.multi_cav and t.label_mask[:, 0].all() and not t.label_mask[:, 1:].any()
    np.testing.assert_array_equal(t.row_labels[:, 0], t.action)
    np.testing.assert_array_equal(t.row_tracks[:, 0], t.track)
    other = dataclasses.replace(t, action=np.zeros_like(t.action))  # the labels follow the actions
    np.testing.assert_array_equal(other.row_labels[:, 0], 0.0)


def test_an_old_file_without_row_labels_loads_as_single_cav_with_its_fingerprint(tmp_path):
    t = tiny()
    # as written before the row labels existed: the arrays of ARRAYS and the fingerprint of those
    np.savez_compressed(tmp_path / "old.npz", meta=np.array(json.dumps({"fingerprint": t.fingerprint})),
                        **{n: getattr(t, n) for n in ARRAYS})
    back = Transitions.load(tmp_path / "old.npz")
    assert not back.multi_cav and back.fingerprint == t.fingerprint
    np.testing.assert_array_equal(back.row_labels[:, 0], t.action)


def test_multi_cav_labels_round_trip_and_count_in_the_fingerprint(tmp_path):
    t = tiny()
    m = two_cavs(t)
    assert m.multi_cav and m.label_mask[:, :2].all() and m.fingerprint != t.fingerprint
    assert two_cavs(t, (0.5, -0.4)).fingerprint != m.fingerprint
    back = Transitions.load(m.save(tmp_path / "m.npz"))
    assert back.multi_cav and back.fingerprint == m.fingerprint
    np.testing.assert_array_equal(back.labels, m.labels)
    np.testing.assert_array_equal(back.subset(np.array([1, 3])).label_track, m.label_track[[1, 3]])


def test_bad_row_labels_are_errors():
    t = tiny()
    wrong_ego = t.row_labels.copy()
    wrong_ego[:, 0] += 0.1
    with pytest.raises(ValueError, match="row 0 must hold the ego's label"):
        Transitions(**{**t.arrays(), "labels": wrong_ego, "label_track": t.row_tracks})
    mask = t.mask.copy()
    mask[:, 1] = False
    with pytest.raises(ValueError, match="padding row has a label"):
        Transitions(**{**two_cavs(t).arrays(), "mask": mask})
    with pytest.raises(ValueError, match="come together"):
        Transitions(**{**t.arrays(), "labels": t.row_labels})
