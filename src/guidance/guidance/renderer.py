"""Per-servo-tick force rendering: device-state extrapolation, field, passivity, safety.

:class:`ForceRenderer` is the whole servo-loop computation of the guidance node without ROS:
the node feeds it device samples and setpoints (with their stamps) and calls :meth:`tick`
at the servo rate. Times are seconds on the clock of the stamps.
"""

from __future__ import annotations

from dataclasses import dataclass
import threading

import numpy as np

from guidance.fields import CentringField, GuidanceField, LeakyIntegral, deadbanded
from guidance.passivity import PassivityObserver
from guidance.safety import ForceLimiter, Ramp, SafetyChain, Watchdog
from guidance.timing import AdaptiveTiming

MODES = ('active', 'passive', 'off')
#: Inputs beyond these magnitudes are physically impossible for a desktop device: dropped.
MAX_POSITION = 1.0
MAX_SPEED = 10.0


def plausible(pos: np.ndarray, vel: np.ndarray | None) -> bool:
    """Whether a position (m) and velocity (m/s) are finite and physically possible."""
    if not (np.all(np.isfinite(pos)) and np.all(np.abs(pos) <= MAX_POSITION)):
        return False
    return vel is None or bool(np.all(np.isfinite(vel)) and np.all(np.abs(vel) <= MAX_SPEED))


@dataclass
class RendererConfig:
    """Parameters of :class:`ForceRenderer` (the node's parameters, same names and units)."""

    mode: str = 'active'
    stiffness: float = 300.0
    damping: float = 2.0
    deadband: float = 0.0
    centring_stiffness: float = 40.0
    centring_damping: float = 0.5
    centring_lag: float = 0.15
    force_limit: float = 3.3
    continuous_limit: float = 0.0
    thermal_tau: float = 10.0
    ramp_in: float = 0.3
    ramp_out: float = 0.015
    stale_timeout: float = 0.1
    max_extrapolation: float = 0.02
    pose_extrapolation: float = 0.02
    interpolation_delay: float = 0.01
    timing_gain: float = 0.0
    max_lag: float = 0.0
    integral_gain: float = 0.0
    integral_leak: float = 0.5
    integral_limit: float = 1.5
    passivity: bool = True
    max_damping: float = 5.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {self.mode!r}')


class ForceRenderer:
    """Thread-safe state of the servo loop (inputs from callbacks, ticks from the servo)."""

    def __init__(self, config: RendererConfig | None = None) -> None:
        self.config = config or RendererConfig()
        self._lock = threading.Lock()
        self.rejected_inputs = 0
        #: Times the inputs went stale while they had been fresh (the force ramped out).
        self.stale_outages = 0
        self._fresh = False
        self._device: tuple[float, np.ndarray, np.ndarray] | None = None
        self.force = np.zeros(3)
        self.position = np.zeros(3)
        #: Seconds from the newest device sample's stamp to the last tick (inf before one).
        self.device_age = float('inf')
        self.guidance = GuidanceField()
        self.safety: SafetyChain | None = None
        self.watchdog: Watchdog | None = None
        self.apply_config(self.config)

    def apply_config(self, config: RendererConfig) -> None:
        """(Re)build the field and safety stages from ``config`` (ramps in from zero)."""
        c = config
        with self._lock:
            self.config = c
            self.guidance.set_gains(c.stiffness, c.damping, c.deadband)
            self.guidance.max_extrapolation = c.max_extrapolation
            self.centring = CentringField(c.centring_stiffness, c.centring_damping,
                                          c.centring_lag)
            limiter = ForceLimiter(c.force_limit, c.continuous_limit or None, c.thermal_tau)
            if self.safety is not None:  # the motors do not cool down on a parameter change
                limiter.heat = self.safety.limiter.heat
            self.safety = SafetyChain(limiter, Ramp(c.ramp_in, c.ramp_out))
            # The inputs stay as fresh as they were: a parameter change is no outage.
            self.watchdog = (Watchdog(c.stale_timeout) if self.watchdog is None
                             else self.watchdog.retimed(c.stale_timeout))
            self.passivity = PassivityObserver(max_damping=c.max_damping)
            self.timing = AdaptiveTiming(c.timing_gain, c.max_lag)
            self.integral = LeakyIntegral(c.integral_gain, c.integral_leak, c.integral_limit)

    # inputs ------------------------------------------------------------------------------
    def update_device(self, t: float, pos: np.ndarray, vel: np.ndarray) -> bool:
        """Store a device sample (device frame); False (dropped) if not :func:`plausible`."""
        pos = np.asarray(pos, dtype=float).reshape(3)
        vel = np.asarray(vel, dtype=float).reshape(3)
        if not (np.isfinite(t) and plausible(pos, vel)):
            self.rejected_inputs += 1
            return False
        with self._lock:
            self._device = (float(t), pos, vel)
            self.watchdog.feed('device', t)
        return True

    def update_setpoint(self, t: float, pos: np.ndarray, vel: np.ndarray) -> bool:
        """Append a guidance setpoint (device frame); False (dropped) if bad or out of order."""
        pos = np.asarray(pos, dtype=float).reshape(3)
        vel = None if vel is None else np.asarray(vel, dtype=float).reshape(3)
        if not (np.isfinite(t) and plausible(pos, vel)):
            self.rejected_inputs += 1
            return False
        with self._lock:
            stale_gap = t - self.guidance.last_setpoint_time > self.config.stale_timeout
            if stale_gap and self.guidance.has_setpoints:
                self.guidance.clear()  # a new run of the skill: do not bridge the gap
                self.timing.reset()
                self.integral.reset()
            ok = self.guidance.add_setpoint(t, pos, vel)
            if ok:
                self.watchdog.feed('setpoint', t)
        if not ok:
            self.rejected_inputs += 1
        return ok

    # servo tick --------------------------------------------------------------------------
    def inputs_fresh(self, now: float) -> bool:
        """Whether the inputs the current mode needs are fresh at ``now``."""
        needed = ('device', 'setpoint') if self.config.mode == 'active' else ('device',)
        return self.watchdog.fresh(now, needed)

    def tick(self, now: float, dt: float) -> np.ndarray:
        """Safe force (device frame, N) to apply for the next ``dt`` s."""
        with self._lock:
            c = self.config
            raw = np.zeros(3)
            vel = np.zeros(3)
            fresh = self.inputs_fresh(now)
            self.stale_outages += self._fresh and not fresh
            self._fresh = fresh
            enabled = c.mode != 'off' and self._device is not None and fresh
            if self._device is not None:
                t_dev, pos, vel = self._device
                self.device_age = now - t_dev
                ahead = min(max(self.device_age, 0.0), c.pose_extrapolation)
                self.position = pos + vel * ahead
                if c.mode == 'active' and self.guidance.has_setpoints:
                    at = now - c.interpolation_delay
                    if enabled:
                        at = self.timing.advance(at, self.position, self.guidance.centre)
                    else:  # stale inputs: neither the wait nor the integral goes on
                        self.timing.reset()
                        self.integral.reset()
                    centre, raw = self.guidance.centre_and_force(at, self.position, vel)
                    if enabled and self.integral.enabled:
                        error = deadbanded(centre - self.position, c.deadband)
                        raw = raw + self.integral.step(error, dt)
                elif c.mode == 'passive':
                    raw = self.centring.force(dt, self.position, vel)
            if c.passivity and enabled:
                raw = self.passivity.step(raw, vel, dt)
            force = self.safety.step(raw, enabled, dt)
            if c.passivity:
                self.passivity.record_applied(force)
            self.force = force
            return force
