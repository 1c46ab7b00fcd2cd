"""Quality figures of a recorded demo: message gaps and how well the arm tracked the hand."""

from __future__ import annotations

import os

import numpy as np

from haptic_teleop.bag_io import deserialize, read_records, read_trajectory, topics_in
from haptic_teleop.workspace import WorkspaceMap, default_map


def max_gap_s(bag: str | os.PathLike, topic: str, clock: str = 'header') -> float:
    """Longest interval between consecutive messages on ``topic`` (s).

    ``clock='header'`` uses the header stamps (when the publisher produced the messages),
    ``'receive'`` the recorder's receive times.
    """
    if clock not in ('header', 'receive'):
        raise ValueError("clock must be 'header' or 'receive'")
    if topic not in topics_in(bag):
        return float('inf')
    times = []
    for record in read_records(bag, [topic]):
        if clock == 'receive':
            times.append(record.t_ns * 1e-9)
        else:
            stamp = deserialize(record.data, record.msgtype).header.stamp
            times.append(stamp.sec + stamp.nanosec * 1e-9)
    return float(np.diff(np.sort(times)).max()) if len(times) > 1 else float('inf')


def tracking_error(bag: str | os.PathLike, wmap: WorkspaceMap | None = None) -> dict:
    """Arm end effector against the mapped hand target at the same stamps (m).

    The target is /omni/pose mapped into the arm frame and interpolated at each /arm/ee_pose
    stamp within the span of the device poses.
    """
    wmap = wmap or default_map()
    device = read_trajectory(bag, '/omni/pose', '/omni/twist')
    arm = read_trajectory(bag, '/arm/ee_pose', '/arm/ee_twist')
    inside = (arm.t >= device.t[0]) & (arm.t <= device.t[-1])
    target = wmap.to_robot(device.pos)
    at = np.column_stack([np.interp(arm.t[inside], device.t, target[:, k]) for k in range(3)])
    error = np.linalg.norm(arm.pos[inside] - at, axis=1)
    return {'rms_m': float(np.sqrt(np.mean(error**2))), 'max_m': float(error.max()),
            'samples': int(inside.sum())}
