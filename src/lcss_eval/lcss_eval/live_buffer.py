"""Fixed-size buffer of the newest (t, x, y, z) samples of a live trajectory (no rclpy)."""

from __future__ import annotations

import numpy as np


class SampleRing:
    """The last ``capacity`` samples in one preallocated array: memory does not grow.

    Samples must come in increasing time; older or repeated stamps are ignored.
    """

    def __init__(self, capacity: int, width: int = 4) -> None:
        if capacity < 1:
            raise ValueError(f'capacity must be positive, got {capacity}')
        self._data = np.empty((int(capacity), int(width)))
        self._count = 0

    def __len__(self) -> int:
        return min(self._count, len(self._data))

    def append(self, sample: tuple[float, ...]) -> bool:
        """Store ``sample`` (time first); False when it is not newer than the last one."""
        if self._count and sample[0] <= self._data[(self._count - 1) % len(self._data), 0]:
            return False
        self._data[self._count % len(self._data)] = sample
        self._count += 1
        return True

    def clear(self) -> None:
        """Forget every sample."""
        self._count = 0

    def samples(self) -> np.ndarray:
        """Return the stored samples, oldest first (a copy)."""
        if self._count <= len(self._data):
            return self._data[: self._count].copy()
        return np.roll(self._data, -(self._count % len(self._data)), axis=0)
