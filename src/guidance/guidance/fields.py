"""Haptic force fields in the device (``omni``) frame: active guidance and passive centring.

Both fields are spring-dampers pulling the stylus toward a moving centre ``c(t)``:

    e = c(t) - x
    F = K * db(e) + B * (c_dot(t) - x_dot)
    db(e) = e * max(0, |e| - r) / |e|         (deadband of radius r, continuous at |e| = r)

with stiffness ``K`` (N/m), damping ``B`` (N s/m) and deadband radius ``r`` (m; 0 = none).
What differs is where the centre comes from:

- :class:`GuidanceField` (active guidance, paper Sec. haptic training loop): the centre is the
  sequence of learned points (100 Hz setpoints) mapped into device space, interpolated at the
  servo rate with cubic Hermite segments (positions and velocities of the setpoints), and
  extrapolated along the last setpoint velocity for at most ``max_extrapolation`` seconds.
- :class:`LeakyIntegral` (optional, with the guidance field): a leaky integral of the error
  ``c - x``, a lag compensator. It stiffens the field below ``1 / leak`` rad/s only (DC
  stiffness ``K + gain * leak``), where a steady pull of the hand would otherwise leave the
  stylus ``K_hand / (K + K_hand)`` of its offset off the path, and leaves the stiffness near
  the stylus's resonance, which sets the loop's delay margin, at ``K``.
- :class:`CentringField` (passive centring during teleoperation): a weak potential whose centre
  follows the hand through a first-order lag, so it supports the hand (resists jerks and
  tremor, holds the stylus where it was left) without pulling it anywhere. This is the only
  implementation of passive centring in the project.
"""

from __future__ import annotations

from collections import deque
import math

import numpy as np


def spring_damper(
    centre: np.ndarray,
    centre_vel: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    stiffness: float,
    damping: float,
    deadband: float = 0.0,
) -> np.ndarray:
    """Force ``K db(c - x) + B (c_dot - x_dot)`` of the module docstring (N, shape (3,))."""
    error = deadbanded(np.asarray(centre, dtype=float) - np.asarray(pos, dtype=float), deadband)
    rel_vel = np.asarray(centre_vel, dtype=float) - np.asarray(vel, dtype=float)
    return stiffness * error + damping * rel_vel


def deadbanded(error: np.ndarray, deadband: float) -> np.ndarray:
    """``db(e)`` of the module docstring: the error shortened by ``deadband`` m (not below 0)."""
    if deadband <= 0.0:
        return error
    dist = float(np.linalg.norm(error))
    return error * (max(0.0, dist - deadband) / dist) if dist > 0.0 else error


def _check_gains(stiffness: float, damping: float, deadband: float) -> None:
    if not (stiffness >= 0.0 and damping >= 0.0 and deadband >= 0.0):
        raise ValueError(
            f'stiffness, damping and deadband must be finite and >= 0, got '
            f'{stiffness}, {damping}, {deadband}'
        )


class GuidanceField:
    """Spring-damper field centred on interpolated learned setpoints (device frame).

    Setpoints ``(t, p, v)`` are appended in time order (:meth:`add_setpoint`) or given all at
    once (:meth:`set_path`). :meth:`centre` returns ``c(t), c_dot(t)``: cubic Hermite
    interpolation inside the buffer, the first setpoint before it, and linear extrapolation
    along the last velocity for at most ``max_extrapolation`` s after it (then hold).
    """

    def __init__(
        self,
        stiffness: float = 400.0,
        damping: float = 2.0,
        deadband: float = 0.0,
        max_extrapolation: float = 0.03,
        buffer_size: int = 64,
    ) -> None:
        self.set_gains(stiffness, damping, deadband)
        self.max_extrapolation = float(max_extrapolation)
        self.buffer_size = int(buffer_size)
        self._t: deque[float] = deque(maxlen=self.buffer_size)
        self._p: deque[np.ndarray] = deque(maxlen=self.buffer_size)
        self._v: deque[np.ndarray] = deque(maxlen=self.buffer_size)
        self._path_t: np.ndarray | None = None
        self._path_p: np.ndarray | None = None
        self._path_v: np.ndarray | None = None
        self._segment: tuple[int, float, np.ndarray] | None = None

    def set_gains(self, stiffness: float, damping: float, deadband: float = 0.0) -> None:
        """Change stiffness (N/m), damping (N s/m) and deadband (m), keeping the setpoints."""
        _check_gains(stiffness, damping, deadband)
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.deadband = float(deadband)

    # setpoints -----------------------------------------------------------------------
    def clear(self) -> None:
        """Forget every setpoint."""
        self._t.clear()
        self._p.clear()
        self._v.clear()
        self._path_t = self._path_p = self._path_v = None
        self._segment = None

    def add_setpoint(self, t: float, pos: np.ndarray, vel: np.ndarray | None = None) -> bool:
        """Append a setpoint; returns False (ignored) if non-finite or not after the last."""
        pos = np.asarray(pos, dtype=float).reshape(3)
        vel = np.zeros(3) if vel is None else np.asarray(vel, dtype=float).reshape(3)
        if not (np.isfinite(t) and np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            return False
        if self._t and t <= self._t[-1]:
            return False
        self._path_t = None
        self._t.append(float(t))
        self._p.append(pos)
        self._v.append(vel)
        return True

    def set_path(self, t: np.ndarray, pos: np.ndarray, vel: np.ndarray | None = None) -> None:
        """Use a whole trajectory as setpoints (pure simulations; no buffer limit)."""
        t = np.asarray(t, dtype=float)
        pos = np.asarray(pos, dtype=float).reshape(-1, 3)
        if vel is None:
            vel = np.gradient(pos, t, axis=0) if len(t) > 1 else np.zeros_like(pos)
        vel = np.asarray(vel, dtype=float).reshape(-1, 3)
        if len(t) == 0 or np.any(np.diff(t) <= 0):
            raise ValueError('set_path needs a non-empty, strictly increasing time vector')
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            raise ValueError('set_path needs finite positions and velocities')
        self.clear()
        self._path_t, self._path_p, self._path_v = t, pos, vel

    @property
    def has_setpoints(self) -> bool:
        """Whether any setpoint is known."""
        return self._path_t is not None or bool(self._t)

    @property
    def last_setpoint_time(self) -> float:
        """Time of the newest setpoint (-inf when empty)."""
        if self._path_t is not None:
            return float(self._path_t[-1])
        return self._t[-1] if self._t else -np.inf

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._path_t is None:
            self._path_t = np.fromiter(self._t, float, len(self._t))
            self._path_p = np.array(self._p).reshape(-1, 3)
            self._path_v = np.array(self._v).reshape(-1, 3)
            self._segment = None
        return self._path_t, self._path_p, self._path_v

    # field ---------------------------------------------------------------------------
    def centre(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Centre position and velocity at time ``t`` (raises if there is no setpoint)."""
        if not self.has_setpoints:
            raise RuntimeError('GuidanceField has no setpoints')
        ts, ps, vs = self._arrays()
        if t <= ts[0]:
            return ps[0].copy(), np.zeros(3)
        if t >= ts[-1]:
            dt = t - ts[-1]
            if dt <= self.max_extrapolation:
                return ps[-1] + vs[-1] * dt, vs[-1].copy()
            return ps[-1] + vs[-1] * self.max_extrapolation, np.zeros(3)
        i = int(np.searchsorted(ts, t, side='right')) - 1
        if self._segment is None or self._segment[0] != i:
            h = float(ts[i + 1] - ts[i])
            self._segment = (i, h, np.stack([ps[i], vs[i] * h, ps[i + 1], vs[i + 1] * h]))
        _, h, coeffs = self._segment
        s = (t - ts[i]) / h
        s2, s3 = s * s, s * s * s
        basis = np.array([2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2])
        slope = np.array([6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s])
        return basis @ coeffs, (slope @ coeffs) / h

    def force(self, t: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Guidance force on the stylus at ``t`` (zero when there is no setpoint)."""
        return self.centre_and_force(t, pos, vel)[1]

    def centre_and_force(self, t: float, pos: np.ndarray, vel: np.ndarray
                         ) -> tuple[np.ndarray | None, np.ndarray]:
        """Return the centre at ``t`` (None when there is no setpoint) and :meth:`force`."""
        if not self.has_setpoints:
            return None, np.zeros(3)
        centre, centre_vel = self.centre(t)
        return centre, spring_damper(centre, centre_vel, pos, vel, self.stiffness,
                                     self.damping, self.deadband)


class LeakyIntegral:
    """Force ``I`` with ``dI/dt = gain * e - I / leak``, its norm held to ``limit`` N."""

    def __init__(self, gain: float = 0.0, leak: float = 0.5, limit: float = 1.5) -> None:
        if not (0.0 <= gain < math.inf and 0.0 < leak < math.inf and 0.0 <= limit < math.inf):
            raise ValueError(f'gain and limit must be >= 0 and leak > 0, got {gain}, {leak}, '
                             f'{limit}')
        self.gain, self.leak, self.limit = float(gain), float(leak), float(limit)
        self.force = np.zeros(3)

    @property
    def enabled(self) -> bool:
        """Whether the integral acts at all."""
        return self.gain > 0.0 and self.limit > 0.0

    def reset(self) -> None:
        """Forget the integral (stale inputs, a new run of the skill)."""
        self.force = np.zeros(3)

    def step(self, error: np.ndarray, dt: float) -> np.ndarray:
        """Integrate the error ``c - x`` (m) over ``dt`` s; the integral force (N)."""
        decay = math.exp(-max(dt, 0.0) / self.leak)
        force = decay * self.force + (1.0 - decay) * self.leak * self.gain * np.asarray(error)
        norm = float(np.linalg.norm(force))
        if not math.isfinite(norm):  # a non-finite error must not stay in the integral
            force, norm = np.zeros(3), 0.0
        self.force = force * (self.limit / norm) if norm > self.limit else force
        return self.force


class CentringField:
    """Passive centring: a weak spring to a centre that follows the hand with a lag.

    The centre obeys ``c_dot = (x - c) / lag`` and never trails the hand by more than
    ``max_offset`` m, so the force ``K (c - x) - B x_dot`` is bounded by
    ``K max_offset + B |x_dot|``, vanishes when the hand rests, and opposes fast motion
    (about ``-K lag x_dot`` at constant speed): it supports the hand without guiding it.
    """

    def __init__(
        self,
        stiffness: float = 40.0,
        damping: float = 0.5,
        lag: float = 0.15,
        max_offset: float = 0.01,
    ) -> None:
        _check_gains(stiffness, damping, 0.0)
        if not (lag > 0.0 and max_offset > 0.0):
            raise ValueError(f'lag and max_offset must be > 0, got {lag}, {max_offset}')
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.lag = float(lag)
        self.max_offset = float(max_offset)
        self._centre: np.ndarray | None = None

    def reset(self, pos: np.ndarray | None = None) -> None:
        """Re-centre on ``pos`` (or on the next position seen)."""
        self._centre = None if pos is None else np.asarray(pos, dtype=float).reshape(3).copy()

    @property
    def centre(self) -> np.ndarray | None:
        """Current centre (None before the first update)."""
        return None if self._centre is None else self._centre.copy()

    def force(self, dt: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Advance the centre by ``dt`` s toward ``pos`` and return the centring force."""
        pos = np.asarray(pos, dtype=float).reshape(3)
        if self._centre is None or not np.all(np.isfinite(self._centre)):
            self._centre = pos.copy()
        alpha = 1.0 - np.exp(-max(dt, 0.0) / self.lag)
        self._centre = self._centre + alpha * (pos - self._centre)
        offset = self._centre - pos
        dist = float(np.linalg.norm(offset))
        if dist > self.max_offset:
            self._centre = pos + offset * (self.max_offset / dist)
        return spring_damper(self._centre, np.zeros(3), pos, vel, self.stiffness, self.damping)
