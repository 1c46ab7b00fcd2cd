"""SampleRing keeps the newest samples in order, in constant memory."""

import numpy as np
import pytest

from lcss_eval.live_buffer import SampleRing


def test_ring_keeps_the_newest_samples_in_order():
    ring = SampleRing(5)
    assert len(ring) == 0 and ring.samples().shape == (0, 4)
    for k in range(12):
        assert ring.append((float(k), k, 2 * k, 3 * k))
    assert len(ring) == 5
    assert np.array_equal(ring.samples()[:, 0], [7, 8, 9, 10, 11])
    assert np.array_equal(ring.samples()[:, 2], 2 * np.arange(7, 12))


def test_ring_ignores_old_stamps_and_clears():
    ring = SampleRing(3)
    assert ring.append((1.0, 0, 0, 0)) and not ring.append((1.0, 5, 5, 5))
    assert not ring.append((0.5, 5, 5, 5)) and len(ring) == 1
    ring.clear()
    assert len(ring) == 0 and ring.append((0.1, 1, 2, 3))


def test_ring_refuses_no_capacity():
    with pytest.raises(ValueError, match='capacity'):
        SampleRing(0)
