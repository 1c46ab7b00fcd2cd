"""PoseTwistPairing: each device pose gets its own sample's velocity, never a dead stream's."""

import numpy as np
import pytest

from guidance.device_input import PoseTwistPairing
from guidance.renderer import ForceRenderer, RendererConfig

MS = 1_000_000  # ns


def test_pose_before_twist_borrows_the_previous_twist_then_takes_its_own():
    pairing = PoseTwistPairing()
    assert np.all(pairing.on_pose(0) == 0.0)  # the first pose: nothing yet
    assert pairing.on_twist(0, [1.0, 0.0, 0.0])  # refines pose 0
    for k in range(1, 5):  # 100 Hz, each pose delivered before its twist
        np.testing.assert_array_equal(pairing.on_pose(10 * MS * k), [float(k), 0.0, 0.0])
        assert pairing.on_twist(10 * MS * k, [k + 1.0, 0.0, 0.0])


def test_twist_before_pose_is_taken_as_it_is():
    pairing = PoseTwistPairing()
    for k in range(3):
        assert not pairing.on_twist(2 * MS * k, [0.0, k, 0.0])  # 500 Hz, twist first
        np.testing.assert_array_equal(pairing.on_pose(2 * MS * k), [0.0, k, 0.0])


@pytest.mark.parametrize('gap_ms', [51, 500])
def test_a_restarted_device_starts_at_rest(gap_ms):
    pairing = PoseTwistPairing(max_gap_s=0.05)
    pairing.on_pose(0)
    pairing.on_twist(0, [0.06, 0.0, 0.0])  # the old device, moving
    assert np.all(pairing.on_pose(gap_ms * MS) == 0.0)  # the new one's first pose


def test_a_twist_from_elsewhere_in_the_stream_is_not_paired():
    pairing = PoseTwistPairing()
    pairing.on_pose(0)
    pairing.on_pose(10 * MS)
    assert not pairing.on_twist(3 * MS, [1.0, 1.0, 1.0])  # neither pose's stamp
    assert np.all(pairing.on_pose(20 * MS) == 0.0)


def test_bad_gap_raises():
    with pytest.raises(ValueError, match='max_gap_s'):
        PoseTwistPairing(max_gap_s=0.0)


def test_the_renderer_refines_only_the_sample_the_twist_belongs_to():
    renderer = ForceRenderer(RendererConfig(mode='passive'))
    renderer.update_device(1.0, np.zeros(3), np.zeros(3))
    assert not renderer.refine_device_velocity(0.99, np.ones(3))  # an older sample's twist
    assert not renderer.refine_device_velocity(1.0, np.full(3, 1e6))  # implausible
    assert renderer.rejected_inputs == 1
    assert renderer.refine_device_velocity(1.0, np.array([0.1, 0.0, 0.0]))
    renderer.tick(1.01, 0.001)  # the position is extrapolated with the refined velocity
    np.testing.assert_allclose(renderer.position, [0.001, 0.0, 0.0])
