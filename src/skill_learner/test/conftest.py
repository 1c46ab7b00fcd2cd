"""Shared demos for the skill_learner tests: expert letters mapped into arm_base."""

import pytest

from haptic_teleop.handwriting import expert_trajectory
from haptic_teleop.trajectory import Trajectory
from haptic_teleop.workspace import default_map


def robot_demo(text: str, seed: int = 1) -> Trajectory:
    """Return an expert demo of ``text`` in arm_base (as the arm would write it)."""
    device = expert_trajectory(text, seed)
    return Trajectory(device.t, default_map().to_robot(device.pos))


@pytest.fixture(scope='session')
def demo_3() -> Trajectory:
    return robot_demo('3')
