"""Training data of the skill learners: features F(P, V_prev, tau) -> V_next from demos.

Each demonstration is resampled to the control grid (100 Hz), its leading and trailing rest
is trimmed, and per tick ``k`` the features are the position ``P = p[k]``, the previous
motion vector ``V_prev = (p[k] - p[k-1]) / dt`` and optionally the normalised time
``tau = k dt / T``; the target is the next motion vector ``V_next = (p[k+1] - p[k]) / dt``.
Velocities come from position differences (not the recorded twist) so that integrating the
targets reproduces the demonstration exactly, which is how the rollout uses them.

Plain behaviour cloning of V_next drifts in closed loop, so the training set is augmented
(noise injection in the spirit of DART): copies of every sample with the position perturbed
by ``delta`` get the target ``V_next - gain * delta``, i.e. the demonstrated motion plus a
correction that removes the offset with time constant ``1 / gain``. ``delta`` is Gaussian
(``pos_noise`` of the letter size) plus, with ``time_noise`` > 0, the displacement to the
demo's position a random time shift (that fraction of the duration) away: a rollout that
lags or leads its clock is pulled back to where the skill should be at that time. V_prev is
perturbed too (its target is unchanged) so the field cannot just integrate the previous
motion. Samples past the end (``hold_s``) teach the field to come to rest at the end point.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import hashlib
import math

import numpy as np
from scipy.ndimage import gaussian_filter1d

#: Smoothing (s) of the positions on which the motion span is found: tremor bursts of a
#: trembling, resting hand (up to 2 mm for a few ticks in the expert bags) must not count.
SPAN_SMOOTH_S = 0.06
#: Minimum number of moving samples for a usable demo (0.1 s at 100 Hz).
MIN_SAMPLES = 10
#: Rest (s) after which the hand has ended its motion: a twitch that follows so long a rest
#: and stays within ``rest_radius`` of where the hand rested is tremor, not the letter.
TAIL_REST_S = 0.1


@dataclass(frozen=True)
class AugmentConfig:
    """How the training set is built from demos (see the module docstring)."""

    rate_hz: float = 100.0
    use_time: bool = True
    copies: int = 4
    pos_noise: float = 0.03
    time_noise: float = 0.0
    vel_noise: float = 0.1
    gain: float = 80.0
    hold_s: float = 0.3
    rest_speed: float = 0.002
    rest_radius: float = 0.001
    smooth_s: float = 0.02
    seed: int = 0

    def __post_init__(self) -> None:
        if self.rate_hz <= 0.0 or self.gain < 0.0 or self.copies < 0 or self.hold_s < 0.0:
            raise ValueError('rate_hz must be positive; gain, copies and hold_s non-negative')
        noise = (self.pos_noise, self.time_noise, self.vel_noise, self.smooth_s)
        if min(noise) < 0.0:
            raise ValueError('noise scales must be non-negative')


@dataclass(frozen=True)
class SkillData:
    """Training set and the facts about the skill the policy needs to drive it."""

    X: np.ndarray
    Y: np.ndarray
    duration: float
    start: np.ndarray
    end: np.ndarray
    size: float
    sha256: str
    n_demo_samples: int
    #: Per row of X, seconds from its demo's first sample to the sample it was made from
    #: (an augmented row has its original's time): where on the skill a row teaches.
    sample_time: np.ndarray


class MinMaxScaler:
    """Affine per-feature scaling of the training range onto [-1, 1].

    ``groups`` lists columns measured in the same unit (position x, y, z; velocity x, y, z);
    a column's span is floored at ``span_floor`` times the largest span in its group, so a
    nearly constant axis (z of a one-stroke letter, whose range is only the augmentation
    noise) is not blown up to the full [-1, 1] range. Constant columns map to the centre.
    ``weights`` (one per column, default 1) stretch a column to [w low, w high]: a kernel or
    a net then resolves that feature ``w`` times finer than the others (feature weighting).
    """

    def __init__(self, low: float = -1.0, high: float = 1.0, span_floor: float = 0.0,
                 groups: Sequence[Sequence[int]] = (),
                 weights: Sequence[float] | None = None) -> None:
        self.low = low
        self.high = high
        self.span_floor = span_floor
        self.groups = [list(g) for g in groups]
        self.weights = None if weights is None else [float(w) for w in weights]

    def fit(self, data: np.ndarray) -> MinMaxScaler:
        """Learn the per-column minimum and maximum (with the group span floor)."""
        data = np.asarray(data, dtype=float)
        if data.ndim != 2 or data.shape[0] == 0 or not np.all(np.isfinite(data)):
            raise ValueError('scaler needs a finite, non-empty 2-D array')
        low, high = data.min(axis=0), data.max(axis=0)
        centre, half = (low + high) / 2.0, (high - low) / 2.0
        for group in self.groups:
            half[group] = np.maximum(half[group], self.span_floor * half[group].max())
        self.data_min_ = centre - half
        self.data_max_ = centre + half
        self._update()
        return self

    def _update(self) -> None:
        span = self.data_max_ - self.data_min_
        half = np.where(span > 1e-12, span / 2.0, 1.0)
        self.scale_ = (self.high - self.low) / 2.0 / half
        if self.weights is not None:
            if len(self.weights) != span.size:
                raise ValueError(f'{len(self.weights)} weights for {span.size} columns')
            self.scale_ = self.scale_ * np.asarray(self.weights)
        self.center_ = (self.data_max_ + self.data_min_) / 2.0
        self.offset_ = (self.high + self.low) / 2.0

    def transform(self, data: np.ndarray) -> np.ndarray:
        """Scale down to [low, high]."""
        return (np.asarray(data, dtype=float) - self.center_) * self.scale_ + self.offset_

    def inverse_transform(self, data: np.ndarray) -> np.ndarray:
        """Scale back up to physical units."""
        return (np.asarray(data, dtype=float) - self.offset_) / self.scale_ + self.center_

    def to_dict(self) -> dict:
        """JSON-serialisable state."""
        return {'low': self.low, 'high': self.high, 'span_floor': self.span_floor,
                'groups': self.groups, 'weights': self.weights,
                'data_min': self.data_min_.tolist(),
                'data_max': self.data_max_.tolist()}

    @classmethod
    def from_dict(cls, state: dict) -> MinMaxScaler:
        """Rebuild a scaler from :meth:`to_dict` output."""
        scaler = cls(float(state['low']), float(state['high']), float(state['span_floor']),
                     state['groups'], state.get('weights'))
        scaler.data_min_ = np.asarray(state['data_min'], dtype=float)
        scaler.data_max_ = np.asarray(state['data_max'], dtype=float)
        scaler._update()
        return scaler


def prepare_demo(
    demo: object, rate_hz: float = 100.0, rest_speed: float = 0.002, smooth_s: float = 0.0,
    rest_radius: float = 0.0, unsmoothed: bool = False,
) -> np.ndarray:
    """Positions (n, 3) of a demo on the ``rate_hz`` grid with its rest at both ends trimmed.

    With ``smooth_s`` > 0 the positions are low-pass filtered (Gaussian, that standard
    deviation in seconds), which removes hand tremor from the motion vectors. The span is
    found on positions smoothed with at least :data:`SPAN_SMOOTH_S`: rest is where their
    speed is below ``rest_speed``; with ``rest_radius`` > 0 the hesitation
    before the stroke (samples within that distance of the first position, the hand
    trembling in place) is trimmed too, so the learned skill starts moving at once, and so is
    a twitch of the resting hand after the motion (:func:`end_of_motion`). The settling tail
    is kept, so the end point is where the hand came to rest. With ``unsmoothed`` the span
    is found on the smoothed positions but the raw (resampled) positions are returned: the
    expert's reference for scoring a rollout, timed like the learned skill.

    ``demo`` is a Trajectory (or anything with ``t`` and ``pos`` arrays). One rest sample is
    kept before the motion so the first previous motion vector is zero.
    """
    t = np.asarray(getattr(demo, 't', []), dtype=float).reshape(-1)
    pos = np.asarray(getattr(demo, 'pos', np.zeros((0, 3))), dtype=float)
    if t.size == 0:
        raise ValueError('empty demo: no samples')
    if pos.ndim != 2 or pos.shape != (t.size, 3):
        raise ValueError(f'demo positions must have shape ({t.size}, 3), got {pos.shape}')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(pos))):
        raise ValueError('demo contains NaN or inf')
    if t.size < 2:
        raise ValueError(f'demo has {t.size} sample; need at least {MIN_SAMPLES}')
    if np.any(np.diff(t) <= 0.0):
        raise ValueError('demo times must be strictly increasing')
    count = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1
    grid = t[0] + np.arange(count) / rate_hz
    raw = np.column_stack([np.interp(grid, t, pos[:, k]) for k in range(3)])
    p = raw
    if smooth_s > 0.0:
        p = gaussian_filter1d(raw, smooth_s * rate_hz, axis=0, mode='nearest')
    span = gaussian_filter1d(raw, max(smooth_s, SPAN_SMOOTH_S) * rate_hz, axis=0,
                             mode='nearest')
    speed = np.linalg.norm(np.diff(span, axis=0), axis=1) * rate_hz
    moving = np.flatnonzero(speed > rest_speed)
    if moving.size == 0:
        raise ValueError('demo never moves (no speed above the rest threshold)')
    first = moving[0]
    stop = end_of_motion(span, moving, rest_radius, math.ceil(TAIL_REST_S * rate_hz - 1e-9))
    if rest_radius > 0.0:
        away = np.flatnonzero(
            np.linalg.norm(span[first:stop] - span[first], axis=1) > rest_radius)
        if away.size:
            first += max(0, away[0] - 1)
    if stop - first < MIN_SAMPLES:
        raise ValueError(f'demo has {stop - first} moving samples; need at least {MIN_SAMPLES}')
    return (raw if unsmoothed else p)[first:stop]


def end_of_motion(span: np.ndarray, moving: np.ndarray, rest_radius: float,
                  min_rest: int) -> int:
    """Index past a demo's last motion, leaving out the twitches of the hand come to rest.

    ``moving`` holds the (sorted) steps ``i`` in which the hand moved from ``span[i]`` to
    ``span[i + 1]``. From the end, a run of them that follows at least ``min_rest`` still
    steps is dropped while the hand, from where it rested before that run to the end of all
    motion, stays within ``rest_radius``: what is dropped never leaves the kept end's
    neighbourhood (with ``rest_radius`` 0 nothing is). The motion ends after the last run
    kept, with the sample it moved to.
    """
    runs = np.split(moving, np.flatnonzero(np.diff(moving) > 1) + 1)
    last = moving[-1] + 2
    while len(runs) > 1:
        start = runs[-1][0]
        rested = start - runs[-2][-1] - 1
        reach = np.max(np.linalg.norm(span[start:last] - span[start], axis=1))
        if rested < min_rest or reach > rest_radius:
            break
        runs.pop()
    return int(runs[-1][-1] + 2)


def dtw_path(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) of the dynamic-time-warping path between ``a`` (n, d) and ``b``.

    Euclidean local cost, steps (1, 0), (0, 1), (1, 1); the table is filled one
    anti-diagonal at a time (vectorised), then the path is traced back from the end.
    """
    n, m = len(a), len(b)
    cost = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    table = np.full((n + 1, m + 1), np.inf)
    table[0, 0] = 0.0
    for diag in range(2, n + m + 1):
        i = np.arange(max(1, diag - m), min(n, diag - 1) + 1)
        j = diag - i
        best = np.minimum(np.minimum(table[i - 1, j], table[i, j - 1]), table[i - 1, j - 1])
        table[i, j] = cost[i - 1, j - 1] + best
    i, j, path = n, m, [(n - 1, m - 1)]
    while (i, j) != (1, 1):
        steps = ((i - 1, j - 1), (i - 1, j), (i, j - 1))
        i, j = min((s for s in steps if s[0] >= 1 and s[1] >= 1), key=lambda s: table[s])
        path.append((i - 1, j - 1))
    pairs = np.array(path[::-1])
    return pairs[:, 0], pairs[:, 1]


def aligned_time(reference: np.ndarray, demo: np.ndarray) -> np.ndarray:
    """Normalised time (len(demo),) of ``demo``'s samples on the ``reference`` demo's clock.

    Each sample gets the mean normalised time of the reference samples DTW matches it to,
    so two demos with a different pace (a pen lift early in one, late in the other) agree
    on what tau means; the reference's own time is ``k / (n - 1)``.
    """
    i, j = dtw_path(reference, demo)
    tau = np.bincount(j, i / (len(reference) - 1), len(demo)) / np.bincount(j, None, len(demo))
    return np.maximum.accumulate(tau)


def _features(p: np.ndarray, rate_hz: float, tau: np.ndarray | None) -> tuple:
    """Per-tick features and targets of one prepared demo (without augmentation).

    ``tau`` is the normalised time of each sample of ``p`` (None: no time input).
    """
    v = np.diff(p, axis=0) * rate_hz
    v_prev = np.vstack([np.zeros((1, 3)), v[:-1]])
    cols = [p[:-1], v_prev]
    if tau is not None:
        cols.append(tau[:-1, None])
    return np.hstack(cols), v


def build_dataset(demos: Sequence[object], config: AugmentConfig) -> SkillData:
    """Concatenated, augmented training set of several demos of one skill."""
    if len(demos) == 0:
        raise ValueError('no demos given')
    prepared = [prepare_demo(d, config.rate_hz, config.rest_speed, config.smooth_s,
                             config.rest_radius) for d in demos]
    dt = 1.0 / config.rate_hz
    rng = np.random.default_rng(config.seed)
    ends = np.array([p[-1] for p in prepared])
    end = ends.mean(axis=0)
    # Every demo's time input is on the first demo's clock (aligned_time), so the skill
    # lasts as long as that reference demo, not the mean of the demos.
    reference_steps = len(prepared[0]) - 1
    every = np.vstack(prepared)
    size = max(float(np.max(np.ptp(every[:, :2], axis=0))), 1e-3)
    vmax = float(np.max([np.max(np.abs(np.diff(p, axis=0))) for p in prepared]) * config.rate_hz)
    xs, ys, lengths = [], [], []
    hold = int(round(config.hold_s * config.rate_hz))
    for p in prepared:
        tau = None
        if config.use_time:
            tau = (np.arange(len(p)) / (len(p) - 1) if p is prepared[0]
                   else aligned_time(prepared[0], p))
        X, Y = _features(p, config.rate_hz, tau)
        xs.append(X)
        ys.append(Y)
        lengths.append(len(X))
        if hold > 0:
            rest = np.repeat(p[-1:], hold + 1, axis=0)
            Xh, Yh = _features(rest, config.rate_hz, None if tau is None
                               else 1.0 + np.arange(hold + 1) / reference_steps)
            xs.append(Xh[1:])
            ys.append(Yh[1:])
            lengths[-1] += len(Xh) - 1
    X0, Y0 = np.vstack(xs), np.vstack(ys)
    sample_time = np.concatenate([np.arange(n) * dt for n in lengths])
    # Each demo's rows (motion, then rest) are one segment; a time shift moves a sample's
    # position along its own segment.
    first = np.repeat(np.cumsum([0] + lengths[:-1]), lengths)
    count = np.repeat(lengths, lengths)
    local = np.arange(X0.shape[0]) - first
    xs, ys = [X0], [Y0]
    for _ in range(config.copies):
        shift = np.rint(rng.normal(0.0, config.time_noise, X0.shape[0]) * count).astype(int)
        moved = first + np.clip(local + shift, 0, count - 1)
        dp = X0[moved, 0:3] - X0[:, 0:3]
        dp += rng.normal(0.0, config.pos_noise * size, size=(X0.shape[0], 3))
        dv = rng.normal(0.0, config.vel_noise * vmax, size=(X0.shape[0], 3))
        X = X0.copy()
        X[:, 0:3] += dp
        X[:, 3:6] += dv
        xs.append(X)
        ys.append(Y0 - config.gain * dp)
    X, Y = np.vstack(xs), np.vstack(ys)
    digest = hashlib.sha256()
    for p in prepared:
        digest.update(np.ascontiguousarray(p).tobytes())
    return SkillData(
        X=X, Y=Y, duration=reference_steps * dt, start=np.mean([p[0] for p in prepared], 0),
        end=end, size=size, sha256=digest.hexdigest(), n_demo_samples=int(X0.shape[0]),
        sample_time=np.tile(sample_time, config.copies + 1),
    )
