"""Time-stamped 3-D trajectories: the one data type every package exchanges."""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path

import numpy as np

from haptic_teleop.files import write_atomically

#: Below this smoothed speed (m/s) a hand or a pen is at rest (the protocol's rest rule).
REST_SPEED = 0.005
#: Standard deviation (s) of the Gaussian low-pass used before measuring the rest speed.
REST_SMOOTH_S = 0.04
#: A rest lasts at least this long (s): a pen turning round (an overshoot) is slow only briefly.
REST_HOLD_S = 0.1


def _lasting(still: np.ndarray, t: np.ndarray, hold_s: float) -> np.ndarray:
    """``still`` with the runs spanning less than ``hold_s`` seconds cleared, except at the ends.

    A run that reaches the first or the last sample is kept whatever its length: the
    recording, not the pen, ended it.
    """
    out = still.copy()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(np.int8), [0]])))
    for begin, end in zip(edges[::2], edges[1::2]):  # still[begin:end] is one run
        at_end = begin == 0 or end == len(still)
        # its first to last sample; 1e-9 s of slack so that 11 samples at 100 Hz make 0.1 s
        if not at_end and t[end - 1] - t[begin] < hold_s - 1e-9:
            out[begin:end] = False
    return out


def smoothed_speed(t: np.ndarray, pos: np.ndarray, smooth_s: float = REST_SMOOTH_S) -> np.ndarray:
    """Speed (m/s) at each sample of positions low-pass filtered with a Gaussian in time.

    Works on irregular sampling: every sample's filtered position is the Gaussian-weighted
    mean of the samples within three standard deviations of it.
    """
    t = np.asarray(t, dtype=float)
    pos = np.asarray(pos, dtype=float)
    if smooth_s > 0.0:
        lo = np.searchsorted(t, t - 3.0 * smooth_s)
        hi = np.searchsorted(t, t + 3.0 * smooth_s, side='right')
        filtered = np.empty_like(pos)
        for i in range(t.size):
            w = np.exp(-0.5 * ((t[lo[i]:hi[i]] - t[i]) / smooth_s) ** 2)
            filtered[i] = w @ pos[lo[i]:hi[i]] / w.sum()
        pos = filtered
    return np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)


@dataclass(frozen=True)
class Trajectory:
    """Positions (and optionally velocities and pen state) sampled at increasing times.

    ``t`` has shape (N,) in seconds, ``pos`` and ``vel`` (N, 3) in metres and m/s, ``pen``
    (N,) booleans (True while the pen touches the paper). Arrays are validated and copied
    to float64 / bool on construction.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray | None = None
    pen: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        pos = np.asarray(self.pos, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] != t.shape[0]:
            raise ValueError(f'pos must have shape ({t.shape[0]}, 3), got {pos.shape}')
        if t.size > 1 and np.any(np.diff(t) <= 0.0):
            raise ValueError('trajectory times must be strictly increasing')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(pos))):
            raise ValueError('trajectory contains NaN or inf')
        object.__setattr__(self, 't', t)
        object.__setattr__(self, 'pos', pos)
        if self.vel is not None:
            vel = np.asarray(self.vel, dtype=float)
            if vel.shape != pos.shape:
                raise ValueError(f'vel must have shape {pos.shape}, got {vel.shape}')
            if not np.all(np.isfinite(vel)):
                raise ValueError('trajectory velocity contains NaN or inf')
            object.__setattr__(self, 'vel', vel)
        if self.pen is not None:
            pen = np.asarray(self.pen, dtype=bool).reshape(-1)
            if pen.shape != t.shape:
                raise ValueError(f'pen must have shape {t.shape}, got {pen.shape}')
            object.__setattr__(self, 'pen', pen)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last sample."""
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0

    def finite_difference_velocity(self) -> np.ndarray:
        """Velocity from positions by central differences (one-sided at the ends)."""
        if len(self) < 2:
            return np.zeros_like(self.pos)
        return np.gradient(self.pos, self.t, axis=0)

    def with_finite_velocity(self) -> Trajectory:
        """Return this trajectory with ``vel`` filled from positions when it is missing."""
        if self.vel is not None:
            return self
        return Trajectory(self.t, self.pos, self.finite_difference_velocity(), self.pen)

    def shifted_to_zero(self) -> Trajectory:
        """Return the same samples with time measured from the first sample."""
        return Trajectory(self.t - self.t[0], self.pos, self.vel, self.pen)

    def trim_rest(
        self, rest_speed: float = REST_SPEED, smooth_s: float = REST_SMOOTH_S,
        hold_s: float = REST_HOLD_S,
    ) -> Trajectory:
        """Return the moving part: the still head and tail dropped (the rest rule).

        Speed is taken from positions low-pass filtered with a Gaussian of ``smooth_s``
        seconds, so tremor at rest does not count as motion. The motion is found where the
        speed first and last exceeds a tenth of its peak (so a small settling blip before a
        hover is not mistaken for the start) and is extended outward to the rests: speed at
        most ``rest_speed`` for ``hold_s`` seconds or up to the trajectory's end (so the turn
        of an overshoot, where the pen is slow for a moment, is not taken for its rest). One
        resting sample is kept at each end. A trajectory that never exceeds ``rest_speed``
        keeps its first sample only.
        """
        if len(self) < 3:
            return self
        speed = smoothed_speed(self.t, self.pos, smooth_s)
        if speed.max() <= rest_speed:
            return self[0:1]
        fast = np.flatnonzero(speed > max(rest_speed, 0.1 * speed.max()))
        resting = _lasting(speed <= rest_speed, self.t, hold_s)
        tail = np.flatnonzero(resting[fast[-1]:])
        head = np.flatnonzero(resting[fast[0]::-1])
        first = fast[0] - head[0] if head.size else 0
        last = fast[-1] + tail[0] if tail.size else len(self) - 1
        return self[first: last + 1]

    def __getitem__(self, index: slice) -> Trajectory:
        """Return samples ``index`` (a slice) as a new trajectory."""
        if not isinstance(index, slice):
            raise TypeError('trajectories are sliced with a slice')
        return Trajectory(
            self.t[index], self.pos[index],
            None if self.vel is None else self.vel[index],
            None if self.pen is None else self.pen[index],
        )

    def resample(self, rate_hz: float) -> Trajectory:
        """Linear interpolation onto a uniform grid from the first sample at ``rate_hz``.

        The pen state takes the value of the nearest earlier sample.
        """
        if rate_hz <= 0.0:
            raise ValueError('rate_hz must be positive')
        if len(self) < 2:
            raise ValueError('need at least two samples to resample')
        count = int(np.floor(self.duration * rate_hz + 1e-9)) + 1
        grid = self.t[0] + np.arange(count) / rate_hz

        def interpolate(values: np.ndarray) -> np.ndarray:
            return np.column_stack([np.interp(grid, self.t, values[:, k]) for k in range(3)])

        vel = interpolate(self.vel) if self.vel is not None else None
        pen = None
        if self.pen is not None:
            index = np.clip(np.searchsorted(self.t, grid, side='right') - 1, 0, len(self) - 1)
            pen = self.pen[index]
        return Trajectory(grid, interpolate(self.pos), vel, pen)

    def save_npz(self, path: str | os.PathLike) -> Path:
        """Write ``t``, ``xyz`` (and ``vel``, ``pen`` when present) atomically to an .npz."""
        path = Path(path)
        arrays = {'t': self.t, 'xyz': self.pos}
        if self.vel is not None:
            arrays['vel'] = self.vel
        if self.pen is not None:
            arrays['pen'] = self.pen
        write_atomically(path, lambda stream: np.savez(stream, **arrays))
        return path

    @classmethod
    def load_npz(cls, path: str | os.PathLike) -> Trajectory:
        """Read a trajectory written by :meth:`save_npz` (no pickled objects allowed)."""
        with np.load(Path(path), allow_pickle=False) as data:
            return cls(
                data['t'],
                data['xyz'],
                data['vel'] if 'vel' in data else None,
                data['pen'] if 'pen' in data else None,
            )
