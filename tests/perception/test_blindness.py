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


ALL = {"h1", "h2", "p1", "z", "a", "b"}  # the ids in the simulation


class RecordingSimulation:
    """A plain recording stand-in for the Simulation's ``set_ignored_foes``."""

    def __init__(self, present: set[str] = ALL) -> None:
        self.calls: list[tuple[str, str, str]] = []
        self.present = present

    def set_ignored_foes(self, vid: str, foes: list[str]) -> None:
        if vid not in self.present:
            raise KeyError(f"Vehicle '{vid}' is not known.")  # what libsumo raises for a vehicle gone
        self.calls.append((vid, "junctionModel.ignoreIDs", " ".join(sorted(foes))))


def test_apply_ignore_ids_calls_set_parameter_only_on_change():
    api, cache = RecordingSimulation(), IgnoreIdsCache()
    calls = api.calls

    assert apply_ignore_ids(api, {"h1": ["b", "a"], "h2": []}, cache, ALL) == ["h1"]
    assert calls == [("h1", "junctionModel.ignoreIDs", "a b")]  # an empty set is SUMO's default: no call

    assert apply_ignore_ids(api, {"h1": ["a", "b"], "h2": []}, cache, ALL) == []  # same sets, any order
    assert len(calls) == 1

    apply_ignore_ids(api, {"h1": [], "h2": ["p1"]}, cache, ALL)
    assert calls[1:] == [("h1", "junctionModel.ignoreIDs", ""), ("h2", "junctionModel.ignoreIDs", "p1")]

    apply_ignore_ids(api, {"h2": ["p1"]}, cache, {"h2", "p1"})  # h1 left: forgotten, no call
    assert len(calls) == 3 and "h1" not in cache.sent
    apply_ignore_ids(api, {"h1": ["z"], "h2": ["p1"]}, cache, ALL)  # a new h1 gets its list
    assert calls[3:] == [("h1", "junctionModel.ignoreIDs", "z")]


def test_a_released_driver_that_left_the_simulation_gets_no_call():
    """fukuoka, rsu-fcfs, seed 0, 500 passages: a cyclist released from a junction lock (its ``extra``
    set), hidden from a foe too, left the simulation in one step; the next refresh dropped its hidden
    set and sent the changed set to a vehicle SUMO no longer knew (TraCIException at passage ~260).
    It is forgotten without a call; the one still there keeps its released set."""
    present = {"bike", "h2", "p1", "c1"}
    api, cache = RecordingSimulation(present), IgnoreIdsCache()
    cache.extra = {"bike": frozenset({"c1"}), "h2": frozenset({"c1"})}
    apply_ignore_ids(api, {"bike": ["p1"], "h2": ["p1"]}, cache, present)
    assert api.calls == [("bike", "junctionModel.ignoreIDs", "c1 p1"), ("h2", "junctionModel.ignoreIDs", "c1 p1")]
    present.discard("bike")  # it left during SUMO's step, before the unlock's update forgets it
    assert apply_ignore_ids(api, {"h2": []}, cache, present) == ["h2"]
    assert api.calls[2:] == [("h2", "junctionModel.ignoreIDs", "c1")]
    assert "bike" not in cache.sent
