"""Saving the ink trace as an atomic, pickle-free .npy file (no rclpy)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from haptic_teleop.files import write_atomically


def save_npy_atomic(path: Path, array: np.ndarray) -> None:
    """Write ``array`` to ``path`` atomically as a pickle-free .npy file."""
    write_atomically(path, lambda stream: np.save(stream, np.asarray(array), allow_pickle=False))
