"""Force safety: NaN rejection, ramp envelope, watchdog and saturation (the last stage).

Order in the servo loop (see :class:`SafetyChain`): non-finite forces become zero, the
ramp envelope scales the force (rising to 1 over ``ramp_in`` s when the inputs are fresh,
falling to 0 over ``ramp_out`` s when the watchdog trips), then :class:`ForceLimiter`
saturates the vector. Saturation is last, so no output ever exceeds the peak limit.
"""

from __future__ import annotations

import math

import numpy as np

#: Phantom Omni peak force (N) and continuous force (N) from the device data sheet.
OMNI_PEAK_FORCE = 3.3
OMNI_CONTINUOUS_FORCE = 0.88


def safe_norm(vector: np.ndarray) -> float:
    """Euclidean norm of a 3-vector that does not overflow for huge finite components."""
    return math.hypot(*np.asarray(vector, dtype=float).reshape(3).tolist())


def finite_or_zero(force: np.ndarray) -> tuple[np.ndarray, bool]:
    """Return ``(force, True)`` if every component is finite, else ``(zeros(3), False)``."""
    force = np.asarray(force, dtype=float).reshape(3)
    if all(map(math.isfinite, force.tolist())):
        return force, True
    return np.zeros(3), False


def _shrink_to(force: np.ndarray, cap: float) -> np.ndarray:
    """Step ``force`` toward zero by single ulps until no norm of it exceeds ``cap``.

    Scaling to ``cap / norm`` can leave the norm a few ulp above ``cap``; if a handful of
    steps do not settle it (denormal caps), the safe answer is zero.
    """
    for _ in range(16):
        if max(safe_norm(force), float(np.linalg.norm(force))) <= cap:
            return force
        force = np.nextafter(force, 0.0)
    return np.zeros(3)


class ForceLimiter:
    """Vector saturation to ``peak`` N, optionally to ``continuous`` N on average.

    The continuous limit uses a first-order thermal model of the motors (heat ~ current^2 ~
    |F|^2): ``h_dot = (|F|^2 - h) / thermal_tau``. While ``h`` is below ``(0.5 c)^2`` the full
    peak is allowed; from there the allowed magnitude falls linearly to ``c`` at ``h = c^2``,
    so the RMS force over a few ``thermal_tau`` stays at or below the continuous limit.
    """

    def __init__(
        self,
        peak: float = OMNI_PEAK_FORCE,
        continuous: float | None = None,
        thermal_tau: float = 10.0,
    ) -> None:
        if not (0.0 <= peak <= OMNI_PEAK_FORCE):
            raise ValueError(f'peak must be in [0, {OMNI_PEAK_FORCE}] N, got {peak}')
        if continuous is not None and not (0.0 < continuous <= peak):
            raise ValueError(f'continuous must be in (0, peak={peak}] N, got {continuous}')
        if not thermal_tau > 0.0:
            raise ValueError(f'thermal_tau must be > 0, got {thermal_tau}')
        self.peak = float(peak)
        self.continuous = None if continuous is None else float(continuous)
        self.thermal_tau = float(thermal_tau)
        self.heat = 0.0

    def allowed(self) -> float:
        """Largest magnitude allowed now (N)."""
        if self.continuous is None:
            return self.peak
        c2 = self.continuous ** 2
        knee = 0.25 * c2
        if self.heat <= knee:
            return self.peak
        frac = min(1.0, (self.heat - knee) / (c2 - knee))
        return self.peak - frac * (self.peak - self.continuous)

    def limit(self, force: np.ndarray, dt: float = 0.0) -> np.ndarray:
        """Saturate ``force`` (non-finite -> zero) and advance the thermal model by ``dt``."""
        force, _ = finite_or_zero(force)
        norm = safe_norm(force)
        cap = self.allowed()
        if norm > cap:
            force = _shrink_to(force * (cap / norm), cap)
            norm = cap
        if self.continuous is not None and dt > 0.0:
            self.heat += (norm * norm - self.heat) * (1.0 - math.exp(-dt / self.thermal_tau))
        return force


class Ramp:
    """Rate-limited gain envelope in [0, 1]: up over ``ramp_in`` s, down over ``ramp_out`` s."""

    def __init__(self, ramp_in: float = 0.3, ramp_out: float = 0.015) -> None:
        if not (ramp_in >= 0.0 and ramp_out >= 0.0):
            raise ValueError(f'ramp times must be >= 0, got {ramp_in}, {ramp_out}')
        self.ramp_in = float(ramp_in)
        self.ramp_out = float(ramp_out)
        self.gain = 0.0

    def step(self, enabled: bool, dt: float) -> float:
        """Advance the envelope toward 1 (enabled) or 0 by ``dt`` s and return the gain."""
        duration = self.ramp_in if enabled else self.ramp_out
        target = 1.0 if enabled else 0.0
        if duration <= 0.0:
            self.gain = target
        else:
            delta = dt / duration
            self.gain = min(target, self.gain + delta) if enabled else max(0.0, self.gain - delta)
        return self.gain


class Watchdog:
    """Tracks the newest time of each named input; stale after ``timeout`` s."""

    def __init__(self, timeout: float = 0.1, required: tuple[str, ...] = ()) -> None:
        if not timeout > 0.0:
            raise ValueError(f'timeout must be > 0, got {timeout}')
        self.timeout = float(timeout)
        self.required = tuple(required)
        self._last: dict[str, float] = {}

    def feed(self, name: str, t: float) -> None:
        """Record that input ``name`` was fresh at time ``t`` (its stamp)."""
        if math.isfinite(t):
            self._last[name] = max(t, self._last.get(name, -math.inf))

    def retimed(self, timeout: float) -> Watchdog:
        """Return a watchdog with ``timeout`` that knows the inputs this one has seen."""
        dog = Watchdog(timeout, self.required)
        dog._last = dict(self._last)
        return dog

    def forget(self, name: str) -> None:
        """Drop an input (it becomes stale)."""
        self._last.pop(name, None)

    def age(self, name: str, now: float) -> float:
        """Seconds since ``name`` was last fed (inf if never)."""
        return now - self._last.get(name, -math.inf)

    def fresh(self, now: float, names: tuple[str, ...] | None = None) -> bool:
        """Whether every input in ``names`` (default: the required ones) is fresh."""
        names = self.required if names is None else names
        return all(abs(self.age(n, now)) <= self.timeout for n in names)


class SafetyChain:
    """NaN rejection -> ramp envelope (watchdog-driven) -> saturation, per servo tick."""

    def __init__(self, limiter: ForceLimiter, ramp: Ramp) -> None:
        self.limiter = limiter
        self.ramp = ramp
        self.rejected = 0

    def step(self, force: np.ndarray, enabled: bool, dt: float) -> np.ndarray:
        """Return the safe force for one tick of ``dt`` s."""
        force, ok = finite_or_zero(force)
        if not ok:
            self.rejected += 1
        gain = self.ramp.step(enabled and ok, dt)
        return self.limiter.limit(force * gain, dt)
