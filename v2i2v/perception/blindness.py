"""HDV blindness: human drivers do not yield to foes they cannot see.

SUMO's junction model is omniscient. The runner computes each HDV driver's
sight (:meth:`~v2i2v.perception.sensors.Perception.sense` with ``hdv_ids``),
turns it into the foes each driver cannot see with :func:`hidden_foes`, and
hands those to SUMO's ``junctionModel.ignoreIDs`` vehicle parameter with
:func:`apply_ignore_ids`, refreshed at the perception rate.
"""

from __future__ import annotations

from typing import Collection, Mapping, Sequence

import numpy as np

from v2i2v.world import RoadUsers

IGNORE_IDS_PARAM = "junctionModel.ignoreIDs"
"""SUMO vehicle parameter: space-separated ids of foes the junction model ignores."""


def hidden_foes(viewer_rows: Sequence[int], users: RoadUsers, visibility_matrix: np.ndarray) -> dict[str, list[str]]:
    """For each viewer (its row in ``users``), the sorted ids of the road users it cannot see.

    ``visibility_matrix`` (k, n) is the viewers' sight over ``users``' rows; a
    viewer is never its own foe.
    """
    vis = np.asarray(visibility_matrix, dtype=bool)
    viewer_rows = np.asarray(viewer_rows, dtype=int)
    if vis.shape != (len(viewer_rows), len(users)):
        raise ValueError(f"visibility_matrix has shape {vis.shape}, expected {(len(viewer_rows), len(users))}")
    hidden = ~vis
    hidden[np.arange(len(viewer_rows)), viewer_rows] = False
    # the columns put in id order once: each viewer's hidden ids then come out sorted, by one mask
    ids = users.ids
    order = sorted(range(len(ids)), key=ids.__getitem__)
    sorted_ids = np.array([ids[j] for j in order] + [None], dtype=object)[:-1]  # (a None keeps it 1-D)
    hidden = hidden[:, order] if len(order) else hidden
    return {ids[r]: sorted_ids[hidden[i]].tolist() for i, r in enumerate(viewer_rows.tolist())}


class IgnoreIdsCache:
    """The ``junctionModel.ignoreIDs`` of each vehicle: the foes its blindness hides, joined to those
    it ignores for another reason (``extra``: a released driver of a junction lock,
    :mod:`v2i2v.sim.unlock`), and the set last sent (absent = never set = empty)."""

    def __init__(self) -> None:
        self.sent: dict[str, frozenset[str]] = {}
        self.hidden: dict[str, frozenset[str]] = {}
        self.extra: dict[str, frozenset[str]] = {}

    def send(self, sim, vids) -> list[str]:
        """Send each of ``vids``' joined set where it changed; returns the ids updated."""
        updated = []
        for vid in sorted(vids):
            ids = self.hidden.get(vid, frozenset()) | self.extra.get(vid, frozenset())
            if self.sent.get(vid, frozenset()) != ids:
                sim.set_ignored_foes(vid, sorted(ids))
                updated.append(vid)
            self.sent[vid] = ids
        return updated

    def set_extra(self, sim, extra: Mapping[str, frozenset[str]], present: set[str]) -> list[str]:
        """Replace the ``extra`` sets (vehicles of ``present`` only) and send what changed."""
        touched = (set(self.extra) | set(extra)) & present
        self.extra = {vid: frozenset(ids) for vid, ids in extra.items() if ids}
        for gone in set(self.sent) - present:
            del self.sent[gone]
        return self.send(sim, touched)


def apply_ignore_ids(sim, hidden: Mapping[str, Sequence[str]], cache: IgnoreIdsCache,
                     present: Collection[str]) -> list[str]:
    """Set each viewer's ``junctionModel.ignoreIDs`` to its hidden foes (with its ``cache.extra``),
    only where the set changed.

    ``sim`` is the :class:`~v2i2v.sim.simulation.Simulation` (its ``set_ignored_foes``), ``present``
    the ids in the simulation now. Pass every viewer at every refresh: viewers missing from
    ``hidden`` are taken to have gone out of sight, and keep only their ``extra`` set; a vehicle
    that has left the simulation gets no call (a released driver can leave between its release's
    update and this refresh) and is forgotten. Returns the ids updated.
    """
    cache.hidden = {vid: frozenset(ids) for vid, ids in hidden.items()}
    released = set(cache.extra).intersection(present)  # released drivers still in the simulation
    updated = cache.send(sim, set(hidden) | (released & set(cache.sent)))
    for gone in set(cache.sent) - set(hidden) - released:
        del cache.sent[gone]
    return updated
