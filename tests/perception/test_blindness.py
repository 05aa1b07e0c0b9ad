"""HDV blindness: hidden foes and the cached junctionModel.ignoreIDs updates."""

from __future__ import annotations

import numpy as np

from v2i2v.perception import IgnoreIdsCache, apply_ignore_ids, hidden_foes
from v2i2v.world import Kind


def test_hidden_foes_returns_exactly_the_hidden_ones(make_users):
    users = make_users([(v, Kind.CAR, float(i), 0.0, 0.0) for i, v in enumerate(["h1", "c1", "h2", "p1"])])
    vis = np.array([
        [False, False, True, False],  # h1 sees h2 only (its own False is not a foe)
        [True, True, False, True],  # h2 sees all but itself
    ])
    assert hidden_foes([0, 2], users, vis) == {"h1": ["c1", "p1"], "h2": []}


class RecordingSimulation:
    """A plain recording stand-in for the Simulation's ``set_ignored_foes``."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, str, str]] = []

    def set_ignored_foes(self, vid: str, foes: list[str]) -> None:
        self.calls.append((vid, "junctionModel.ignoreIDs", " ".join(sorted(foes))))


def test_apply_ignore_ids_calls_set_parameter_only_on_change():
    api, cache = RecordingSimulation(), IgnoreIdsCache()
    calls = api.calls

    assert apply_ignore_ids(api, {"h1": ["b", "a"], "h2": []}, cache) == ["h1"]
    assert calls == [("h1", "junctionModel.ignoreIDs", "a b")]  # an empty set is SUMO's default: no call

    assert apply_ignore_ids(api, {"h1": ["a", "b"], "h2": []}, cache) == []  # same sets, any order
    assert len(calls) == 1

    apply_ignore_ids(api, {"h1": [], "h2": ["p1"]}, cache)
    assert calls[1:] == [("h1", "junctionModel.ignoreIDs", ""), ("h2", "junctionModel.ignoreIDs", "p1")]

    apply_ignore_ids(api, {"h2": ["p1"]}, cache)  # h1 left: forgotten, no call
    assert len(calls) == 3 and "h1" not in cache.sent
    apply_ignore_ids(api, {"h1": ["z"], "h2": ["p1"]}, cache)  # a new h1 gets its list
    assert calls[3:] == [("h1", "junctionModel.ignoreIDs", "z")]
