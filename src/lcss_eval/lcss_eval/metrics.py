"""Trajectory similarity metrics in plain numpy: LCSS, DTW, discrete Frechet, end-point error.

LCSS follows the paper's Eq. 5 (Vlachos et al., ICDE 2002): samples ``a_i`` and ``b_j`` match
when ``|a_i,k - b_j,k| < delta_k`` on *every* axis ``k`` and ``|i - j| <= window`` (Vlachos'
time window, in samples); LCSS is the length of the longest common subsequence under that
match relation. :func:`lcss` normalises it by the **shorter** length, min(n, m), so the
score is in [0, 1], symmetric in its arguments and 1 for identical trajectories.

The LCSS length is computed with the bit-parallel LCS recurrence (Allison-Dix / Hyyro),
which is exact for an arbitrary match matrix: one row of the banded match matrix becomes a
Python integer bit mask and each row costs a handful of big-integer operations, so the work
is O(n x window) for building the band plus O(n x m / 64) word operations. DTW and Frechet
use an anti-diagonal dynamic programme vectorised with numpy over each diagonal (optionally
restricted to a Sakoe-Chiba band).

Resampling (:func:`resample`): ``'time'`` interpolates linearly onto a uniform clock at
``rate_hz`` starting at the first stamp (keeps each trajectory's own duration and pace);
``'normalized'`` maps each trajectory's duration onto [0, 1] and samples ``n`` points (removes
differences of pace); ``'arclength'`` samples ``n`` points equally spaced along the path
length (pure geometry, no timing).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import math
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from haptic_teleop.trajectory import Trajectory

#: The default reporting protocol (issue 6): threshold and window fractions, threshold floor.
PROTOCOL_FRACTIONS = (0.05, 0.025)
DELTA_FLOOR_M = 0.001
DEFAULT_RATE_HZ = 100.0
RESAMPLE_MODES = ('time', 'normalized', 'arclength')
_OFFSET_BLOCK = 32
#: Largest match matrix (samples x samples) :func:`lcss_unmatched` fills: with its tables about
#: 130 MB.
MAX_TRACEBACK_CELLS = 10_000_000


def as_txyz(traj: Any, rate_hz: float = DEFAULT_RATE_HZ) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(t, xyz)`` from a Trajectory-like object, a ``(t, xyz)`` pair or an array.

    Accepted: an object with ``.t`` and ``.pos`` (``haptic_teleop.trajectory.Trajectory``),
    a mapping with keys ``t`` and ``xyz`` (our .npz files), a ``(t, xyz)`` tuple, or an
    ``(N, d)`` array taken as sampled at ``rate_hz``.
    """
    if hasattr(traj, 't') and hasattr(traj, 'pos'):
        t, xyz = traj.t, traj.pos
    elif hasattr(traj, 'keys') and 't' in traj and 'xyz' in traj:
        t, xyz = traj['t'], traj['xyz']
    elif isinstance(traj, tuple) and len(traj) == 2:
        t, xyz = traj
    else:
        xyz = np.asarray(traj, dtype=float)
        t = np.arange(len(xyz)) / rate_hz
    t = np.asarray(t, dtype=float).reshape(-1)
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim == 1:
        xyz = xyz[:, None]
    if xyz.ndim != 2 or len(t) != len(xyz):
        raise ValueError(f'need t (N,) and xyz (N, d), got {t.shape} and {xyz.shape}')
    if len(t) == 0:
        raise ValueError('empty trajectory')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(xyz))):
        raise ValueError('trajectory contains NaN or inf')
    if np.any(np.diff(t) < 0):
        raise ValueError('trajectory time stamps must be non-decreasing')
    return t, xyz


def _interp(x_new: np.ndarray, x: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(x_new, x, values[:, k]) for k in range(values.shape[1])])


def resample(
    t: np.ndarray,
    xyz: np.ndarray,
    mode: str = 'time',
    rate_hz: float = DEFAULT_RATE_HZ,
    n: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Resample a trajectory; see the module docstring for the three modes.

    ``'time'`` uses ``rate_hz``; ``'normalized'`` and ``'arclength'`` use ``n`` points (the
    returned ``t`` is then normalised time in [0, 1] or arc length in metres).
    """
    t, xyz = as_txyz((t, xyz))
    if mode == 'time':
        count = max(1, int(math.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1)
        grid = t[0] + np.arange(count) / rate_hz
        return grid, _interp(grid, t, xyz)
    if n is None or n < 1:
        raise ValueError(f'resample mode {mode!r} needs n >= 1')
    if mode == 'normalized':
        span = t[-1] - t[0]
        tau = (t - t[0]) / span if span > 0 else np.zeros_like(t)
        grid = np.linspace(0.0, 1.0, n)
        return grid, _interp(grid, tau, xyz)
    if mode == 'arclength':
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
        keep = np.concatenate([[True], np.diff(s) > 0])
        grid = np.linspace(0.0, s[-1], n)
        if keep.sum() < 2:
            return grid, np.repeat(xyz[:1], n, axis=0)
        return grid, _interp(grid, s[keep], xyz[keep])
    raise ValueError(f'unknown resample mode {mode!r}; one of {RESAMPLE_MODES}')


def trim_rest(t: np.ndarray, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop the resting head and tail with the project's rest rule (see Trajectory.trim_rest).

    Rest is a speed below 5 mm/s after a 40 ms Gaussian low-pass for at least 0.1 s, so a pen
    hovering with tremor before or after writing is not part of the writing, and the turn of
    an overshoot is; one resting sample is kept at each end.
    """
    t, xyz = as_txyz((t, xyz))
    moving = Trajectory(t, xyz).trim_rest()
    return moving.t, moving.pos


def _band_radius(window: int | None, n: int, m: int) -> int:
    """Offsets ``|i - j|`` the match band spans: ``window``, at most the longer length."""
    return max(n, m) if window is None or window >= max(n, m) else window


def _match_rows(
    a: np.ndarray, b: np.ndarray, delta: np.ndarray, window: int | None
) -> tuple[np.ndarray, np.ndarray]:
    """Per-row match bits (packed little-endian) and the first column of each row.

    The band is built in blocks of offsets ``j - i`` with contiguous vector operations, the
    test ``|a_k - b_k| < delta_k`` on every axis ``k`` taken in float64 as Eq. 5 states it, so it
    is the same either way round.
    """
    n, m = len(a), len(b)
    window = _band_radius(window, n, m)
    width = 2 * window + 1
    a_axes = np.ascontiguousarray(a.T)
    padded = np.full((b.shape[1], window + max(n, m) + window), np.nan)
    padded[:, window:window + m] = b.T
    ok_t = np.empty((width, n), dtype=bool)
    diff = np.empty((_OFFSET_BLOCK, n))
    near = np.empty((_OFFSET_BLOCK, n), dtype=bool)
    with np.errstate(invalid='ignore'):
        for c0 in range(0, width, _OFFSET_BLOCK):
            rows = min(_OFFSET_BLOCK, width - c0)
            ok, out, axis_ok = ok_t[c0:c0 + rows], diff[:rows], near[:rows]
            for k in range(a.shape[1]):
                shifted = sliding_window_view(padded[k, c0:c0 + rows + n - 1], n)
                np.subtract(a_axes[k], shifted, out=out)
                np.abs(out, out=out)
                np.less(out, delta[k], out=ok if k == 0 else axis_ok)
                if k:
                    np.logical_and(ok, axis_ok, out=ok)
    packed = np.packbits(ok_t.T, axis=1, bitorder='little')
    return packed, np.arange(n, dtype=np.int64) - window


def _lcss_inputs(a: Any, b: Any, delta: float | Sequence[float], window: int | None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.atleast_2d(np.asarray(a, dtype=float).T).T
    b = np.atleast_2d(np.asarray(b, dtype=float).T).T
    if a.shape[1] != b.shape[1]:
        raise ValueError(f'dimension mismatch: {a.shape[1]} vs {b.shape[1]}')
    if window is not None and window < 0:
        raise ValueError('window must be >= 0')
    return a, b, np.broadcast_to(np.asarray(delta, dtype=float), (a.shape[1],))


def lcss_length(
    a: Any, b: Any, delta: float | Sequence[float], window: int | None = None
) -> int:
    """Length of the longest common subsequence under the per-axis threshold and window.

    ``delta`` is a scalar or one threshold per axis (strict ``<``, as in Eq. 5); ``window``
    is Vlachos' maximum index offset ``|i - j|`` (None: unconstrained).
    """
    a, b, delta = _lcss_inputs(a, b, delta, window)
    if len(a) == 0 or len(b) == 0:
        return 0
    packed, first = _match_rows(a, b, delta, window)
    m = len(b)
    full = (1 << m) - 1
    row_bytes = packed.shape[1]
    raw = packed.tobytes()
    v = full
    for i in range(len(a)):
        bits = int.from_bytes(raw[i * row_bytes:(i + 1) * row_bytes], 'little')
        if bits == 0:
            continue
        shift = int(first[i])
        bits = (bits << shift) if shift >= 0 else (bits >> -shift)
        u = v & bits
        v = ((v + u) | (v - u)) & full
    return m - v.bit_count()


def lcss_unmatched(
    a: Any, b: Any, delta: float | Sequence[float], window: int | None = None
) -> tuple[int, np.ndarray]:
    """Return how many samples of ``a`` the LCSS with ``b`` leaves out, and which ones may be.

    Same match relation as :func:`lcss_length`; the count is ``len(a)`` minus its length.
    Many longest common subsequences usually exist, and where they differ, which samples one
    of them leaves out is arbitrary; the indices returned are the samples that at least one
    leaves out (every other sample is in all of them), so every LCSS loses its count among
    them: where a writing lost its score. Sample ``i`` is in all of them when leaving it out
    shortens the longest: ``max_j F[i, j] + G[i + 1, j] < F[n, m]``, with ``F`` and ``G`` the
    classic dynamic programme's tables of the prefixes and the suffixes. They hold ``len(a) x
    len(b)`` cells each, at most :data:`MAX_TRACEBACK_CELLS` (letters at 100 Hz take a few
    hundred thousand).
    """
    a, b, delta = _lcss_inputs(a, b, delta, window)
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        return n, np.arange(n)
    if n * m > MAX_TRACEBACK_CELLS:
        raise ValueError(f'{n} x {m} samples are too many to locate the LCSS losses (at most '
                         f'{MAX_TRACEBACK_CELLS} cells: 30 s each at 100 Hz)')
    packed, first = _match_rows(a, b, delta, window)
    width = 2 * _band_radius(window, n, m) + 1
    match = np.zeros((n, m), dtype=bool)
    for i in range(n):
        lo, hi = max(0, int(first[i])), min(m, int(first[i]) + width)
        if lo < hi:
            row = np.unpackbits(packed[i], count=width, bitorder='little')
            match[i, lo:hi] = row[lo - first[i]:hi - first[i]]
    prefix = _lcs_table(match)  # prefix[i, j]: a[:i] with b[:j]
    suffix = _lcs_table(match[::-1, ::-1])[n - 1::-1, ::-1]  # suffix[i, j]: a[i + 1:], b[j:]
    longest = int(prefix[n, m])
    without = (prefix[:n] + suffix).max(axis=1)  # the longest with sample i left out
    return n - longest, np.flatnonzero(without == longest)


def _lcs_table(match: np.ndarray) -> np.ndarray:
    """Table ``T[i, j]``: the longest common subsequence of the first i rows and j columns."""
    n, m = match.shape
    table = np.zeros((n + 1, m + 1), dtype=np.int32)
    for i in range(n):
        table[i + 1, 1:] = np.maximum.accumulate(
            np.maximum(table[i, 1:], table[i, :-1] + match[i]))
    return table


def lcss(a: Any, b: Any, delta: float | Sequence[float], window: int | None = None) -> float:
    """LCSS similarity in [0, 1]: :func:`lcss_length` divided by min(len(a), len(b))."""
    shorter = min(len(a), len(b))
    return lcss_length(a, b, delta, window) / shorter if shorter else 0.0


def _antidiagonal_dp(
    a: np.ndarray,
    b: np.ndarray,
    window: int | None,
    combine: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> float:
    """Value at (n-1, m-1) of ``D = combine(cost, min(up, left, diagonal))``, by diagonals.

    ``cost`` is the Euclidean distance of the two samples; cells with ``|i - j| > window``
    are infinite. Each diagonal ``i + j = k`` is one vectorised numpy step.
    """
    n, m = len(a), len(b)
    if window is not None and abs(n - m) > window:
        return math.inf
    # slot s = i + 1 of a diagonal buffer holds cell (i, k - i); slot 0 stays infinite
    prev2 = np.full(n + 1, np.inf)
    prev1 = np.full(n + 1, np.inf)
    for k in range(n + m - 1):
        lo, hi = max(0, k - m + 1), min(n - 1, k)
        if window is not None:
            lo, hi = max(lo, (k - window + 1) // 2), min(hi, (k + window) // 2)
        cur = np.full(n + 1, np.inf)
        if lo <= hi:
            ii = np.arange(lo, hi + 1)
            cost = np.linalg.norm(a[ii] - b[k - ii], axis=1)
            if k == 0:
                cur[1] = cost[0]
            else:
                best = np.minimum(np.minimum(prev1[ii], prev1[ii + 1]), prev2[ii])
                cur[ii + 1] = combine(cost, best)
        prev2, prev1 = prev1, cur
    return float(prev1[n])


def _prepare_pair(a: Any, b: Any) -> tuple[np.ndarray, np.ndarray]:
    a = np.atleast_2d(np.asarray(a, dtype=float).T).T
    b = np.atleast_2d(np.asarray(b, dtype=float).T).T
    if a.shape[1] != b.shape[1] or len(a) == 0 or len(b) == 0:
        raise ValueError(f'need two non-empty series of one dimension, got {a.shape}, {b.shape}')
    return a, b


def dtw(a: Any, b: Any, window: int | None = None) -> float:
    """Classic DTW: minimum summed Euclidean distance over warping paths (metres).

    ``window`` restricts the path to the Sakoe-Chiba band ``|i - j| <= window``.
    """
    a, b = _prepare_pair(a, b)
    return _antidiagonal_dp(a, b, window, np.add)


def frechet(a: Any, b: Any) -> float:
    """Discrete Frechet distance (Eiter and Mannila 1994) in metres."""
    a, b = _prepare_pair(a, b)
    return _antidiagonal_dp(a, b, None, np.maximum)


def endpoint_error(a: Any, b: Any) -> float:
    """Euclidean distance between the last samples of the two trajectories (metres)."""
    a, b = _prepare_pair(a, b)
    return float(np.linalg.norm(a[-1] - b[-1]))


def protocol_delta(expert_xyz: np.ndarray, fraction: float) -> np.ndarray:
    """Per-axis threshold: ``fraction`` of the expert's range on each axis, floor 1 mm."""
    span = np.ptp(np.asarray(expert_xyz, dtype=float), axis=0)
    return np.maximum(fraction * span, DELTA_FLOOR_M)


def protocol_window(length: int, fraction: float) -> int:
    """Vlachos time window: ``fraction`` of the expert's sample count (at least 1 sample)."""
    return max(1, int(round(fraction * length)))


def score(
    expert: Any,
    candidate: Any,
    resample_mode: str = 'time',
    rate_hz: float = DEFAULT_RATE_HZ,
) -> dict[str, float]:
    """Score ``candidate`` against ``expert`` with the default reporting protocol.

    The resting head and tail of both are dropped first (:func:`trim_rest`): how long a pen
    hovers before it starts writing is not part of the writing.
    Both trajectories are resampled (``'time'``: a uniform ``rate_hz`` clock on each
    trajectory's own time; other modes: the expert's sample count). LCSS uses the per-axis
    threshold of :func:`protocol_delta` and the window of :func:`protocol_window`, at 5 %
    (``lcss_5``) and 2.5 % (``lcss_2_5``), divided by the expert's sample count: that is the
    shorter length whenever the candidate lasts at least as long as the expert, and a
    truncated or motionless candidate cannot score high. ``dtw`` is the unconstrained DTW
    cost divided by the longer length (mean metres per sample), ``frechet`` the discrete
    Frechet distance and ``endpoint_error_m`` the distance between the last samples of the
    raw trajectories.
    """
    raw_expert, raw_candidate = as_txyz(expert, rate_hz), as_txyz(candidate, rate_hz)
    ye, yc = _compared(raw_expert, raw_candidate, resample_mode, rate_hz)
    result = {}
    for fraction, key in zip(PROTOCOL_FRACTIONS, ('lcss_5', 'lcss_2_5')):
        delta = protocol_delta(ye, fraction)
        matched = lcss_length(ye, yc, delta, protocol_window(len(ye), fraction))
        result[key] = matched / len(ye)
    result['dtw'] = dtw(ye, yc) / max(len(ye), len(yc))
    result['frechet'] = frechet(ye, yc)
    result['endpoint_error_m'] = endpoint_error(raw_expert[1], raw_candidate[1])
    return result


def _compared(expert: tuple[np.ndarray, np.ndarray], candidate: tuple[np.ndarray, np.ndarray],
              resample_mode: str, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the expert's and the candidate's samples as :func:`score` compares them."""
    te, xe = trim_rest(*expert)
    tc, xc = trim_rest(*candidate)
    count = len(resample(te, xe, 'time', rate_hz)[0])
    return (resample(te, xe, resample_mode, rate_hz, n=count)[1],
            resample(tc, xc, resample_mode, rate_hz, n=count)[1])


def unmatched_expert_samples(
    expert: Any,
    candidate: Any,
    fraction: float = PROTOCOL_FRACTIONS[0],
    resample_mode: str = 'time',
    rate_hz: float = DEFAULT_RATE_HZ,
) -> tuple[int, np.ndarray]:
    """Return how many expert samples :func:`score`'s LCSS at ``fraction`` lost, and among which.

    See :func:`lcss_unmatched`. Indices into the expert as it is scored: its resting head and
    tail dropped and resampled (``'time'``: sample ``k`` is ``k / rate_hz`` s after the writing
    began). The count over the expert's sample count is what the LCSS score lost.
    """
    ye, yc = _compared(as_txyz(expert, rate_hz), as_txyz(candidate, rate_hz), resample_mode,
                       rate_hz)
    return lcss_unmatched(ye, yc, protocol_delta(ye, fraction),
                          protocol_window(len(ye), fraction))
