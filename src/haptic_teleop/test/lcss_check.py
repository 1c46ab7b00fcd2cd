"""A small independent LCSS (Vlachos et al. 2002) used only to check the hand models' range."""

import numpy as np

from haptic_teleop.trajectory import Trajectory


def lcss_fraction(a: np.ndarray, b: np.ndarray, delta: np.ndarray, window: int) -> float:
    """LCSS length / min(len) with a per-axis threshold and a time window in samples."""
    n, m = len(a), len(b)
    prev = np.zeros(m + 1, dtype=int)
    for i in range(1, n + 1):
        cur = np.zeros(m + 1, dtype=int)
        lo, hi = max(1, i - window), min(m, i + window)
        match = np.all(np.abs(b[lo - 1:hi] - a[i - 1]) < delta, axis=1)
        cur[:lo] = prev[:lo]
        for j in range(lo, hi + 1):
            cur[j] = prev[j - 1] + 1 if match[j - lo] else max(prev[j], cur[j - 1])
        cur[hi + 1:] = cur[hi]
        prev = cur
    return prev[m] / min(n, m)


def score(expert: Trajectory, candidate: Trajectory) -> float:
    """Thresholds 5 % of the expert's range per axis (floor 1 mm), window 5 % of the length."""
    e = expert.resample(100.0).pos
    c = candidate.resample(100.0).pos
    delta = np.maximum(0.05 * (e.max(axis=0) - e.min(axis=0)), 0.001)
    return lcss_fraction(e, c, delta, int(0.05 * max(len(e), len(c))))
