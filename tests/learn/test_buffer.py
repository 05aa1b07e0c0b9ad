"""The manoeuvre sub-buffers: balanced sampling by default, uniform over the pool when mixed."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_data import synthetic

from v2i2v.learn.buffer import ManeuverBuffer


def test_balanced_batches_take_each_manoeuvre_equally():
    data = synthetic(n=300)
    buffer = ManeuverBuffer(data)
    assert sum(buffer.sizes().values()) == 300 and buffer.sizes()["straight"] > 2 * buffer.sizes()["left"]
    rows = buffer.sample(99, np.random.default_rng(0))
    assert len(rows) == 99
    np.testing.assert_array_equal(np.bincount(data.maneuver[rows], minlength=3), [33, 33, 33])


def test_mixed_batches_follow_the_data_shares():
    data = synthetic(n=300)
    rows = ManeuverBuffer(data, mixed=True).sample(30000, np.random.default_rng(0))
    share = np.bincount(data.maneuver[rows], minlength=3) / len(rows)
    np.testing.assert_allclose(share, np.bincount(data.maneuver, minlength=3) / 300, atol=0.02)


def test_an_empty_sub_buffer_is_skipped_and_bad_indices_refused():
    data = synthetic(n=60)
    only_straight = data.subset(data.maneuver == 1)
    rows = ManeuverBuffer(only_straight).sample(10, np.random.default_rng(0))
    assert len(rows) == 10 and (only_straight.maneuver[rows] == 1).all()
    bad = data.subset(np.arange(5))
    bad.maneuver[0] = 5
    with pytest.raises(ValueError, match="manoeuvre index 5"):
        ManeuverBuffer(bad)
    with pytest.raises(ValueError, match="empty"):
        ManeuverBuffer(data.subset(np.zeros(60, bool)))
