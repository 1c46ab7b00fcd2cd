"""Pairs the device's pose and twist streams into samples (pure; no ROS).

The device publishes the pose and then the twist of each sample under one stamp, and the two
topics may be delivered in either order. :class:`PoseTwistPairing` gives each pose the
velocity that goes with it, and never the velocity of an earlier stream (a device that was
restarted).
"""

from __future__ import annotations

import numpy as np

#: Longest gap between two poses (s) across which a pose may borrow its predecessor's twist.
MAX_SAMPLE_GAP_S = 0.05


class PoseTwistPairing:
    """Velocity for each device pose from the twist stream (stamps in integer nanoseconds).

    A pose takes its own twist when that is already here. Otherwise it takes its
    predecessor's twist, when the stream is unbroken: the previous pose came at most
    ``max_gap_s`` earlier and that twist carries its stamp. Otherwise, as for the first pose
    of a restarted device, it is taken at rest. A twist that arrives after its pose refines
    that pose: :meth:`on_twist` says so.
    """

    def __init__(self, max_gap_s: float = MAX_SAMPLE_GAP_S) -> None:
        if not max_gap_s > 0.0:
            raise ValueError(f'max_gap_s must be > 0, got {max_gap_s}')
        self.max_gap_ns = int(round(max_gap_s * 1e9))
        self._pose_ns: int | None = None
        self._twist: tuple[int, np.ndarray] | None = None

    def on_pose(self, stamp_ns: int) -> np.ndarray:
        """Velocity (3,) to go with the pose stamped ``stamp_ns``."""
        previous, self._pose_ns = self._pose_ns, stamp_ns
        if self._twist is not None:
            twist_ns, vel = self._twist
            if twist_ns == stamp_ns:
                return vel
            unbroken = previous is not None and 0 < stamp_ns - previous <= self.max_gap_ns
            if unbroken and twist_ns == previous:
                return vel
        return np.zeros(3)

    def on_twist(self, stamp_ns: int, vel: np.ndarray) -> bool:
        """Store a twist; True if it belongs to the latest pose (which it then refines)."""
        self._twist = (stamp_ns, np.asarray(vel, dtype=float).reshape(3))
        return stamp_ns == self._pose_ns
