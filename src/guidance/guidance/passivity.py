"""Time-domain passivity observer and controller (Hannaford and Ryu, IEEE T-RO 2002).

The observer integrates the energy that flows from the hand into the rendered environment
through the device port. With ``F`` the force on the hand and ``v`` the stylus velocity,
the power into the environment is ``-F . v`` and

    E(n) = E(n-1) - F(n - d) . v(n) * dt

where ``d`` (``delay_steps``) pairs each velocity sample with the force that was applied
when that velocity was measured (the pose arrives late). A passive environment keeps
``E >= 0``. Whenever ``E`` would go negative (sampling, delay and extrapolation make a stiff
virtual spring generate energy), the controller adds an adaptive damper
``F_pc = -alpha v`` with ``alpha = -E / (dt |v|^2)`` (capped at ``max_damping``), which
dissipates exactly the observed excess, and books that dissipation into ``E``.
"""

from __future__ import annotations

from collections import deque

import numpy as np


class PassivityObserver:
    """Energy observer plus adaptive-damping passivity controller for one device port.

    Damping added by the controller is booked as *pending* until the observer sees the
    velocity measured while it acted, so a delayed port is not damped twice for one deficit.
    """

    def __init__(self, max_damping: float = 20.0, delay_steps: int = 0,
                 min_speed: float = 1e-4) -> None:
        if not (max_damping >= 0.0 and delay_steps >= 0 and min_speed > 0.0):
            raise ValueError('max_damping >= 0, delay_steps >= 0 and min_speed > 0 required')
        self.max_damping = float(max_damping)
        self.delay_steps = int(delay_steps)
        self.min_speed = float(min_speed)
        self.energy = 0.0
        self.dissipated = 0.0
        self.alpha = 0.0
        self._pending = 0.0
        self._history: deque[tuple[np.ndarray, float]] = deque(maxlen=self.delay_steps + 1)
        self.reset()

    def reset(self) -> None:
        """Forget the stored energy and the force history."""
        self.energy = 0.0
        self.dissipated = 0.0
        self.alpha = 0.0
        self._pending = 0.0
        self._history.extend([(np.zeros(3), 0.0)] * (self.delay_steps + 1))

    def step(self, force: np.ndarray, vel: np.ndarray, dt: float) -> np.ndarray:
        """Observe one sample and return ``force`` plus the passivity controller's damper.

        ``force`` is the environment's force on the hand for the coming tick and ``vel`` the
        newest measured stylus velocity, taken ``delay_steps`` ticks after the force paired
        with it was applied (0: the force held during the last tick).
        """
        force = np.asarray(force, dtype=float).reshape(3)
        vel = np.asarray(vel, dtype=float).reshape(3)
        applied_then, booked = self._history[0]
        self.energy -= float(applied_then @ vel) * dt
        self._pending -= booked
        if not (np.isfinite(self.energy) and np.isfinite(self._pending)):
            self.reset()  # absurd inputs (overflow): start the observer afresh
        self.alpha = 0.0
        speed2 = float(vel @ vel)
        out = force
        expected = 0.0
        deficit = self.energy + self._pending
        if deficit < 0.0 and speed2 > self.min_speed ** 2 and dt > 0.0:
            self.alpha = min(self.max_damping, -deficit / (dt * speed2))
            out = force - self.alpha * vel
            expected = self.alpha * speed2 * dt
            self._pending += expected
            self.dissipated += expected
        self._history.append((out.copy(), expected))
        return out

    def record_applied(self, applied: np.ndarray) -> None:
        """Replace the newest history force by the one actually sent (after saturation)."""
        _, booked = self._history[-1]
        self._history[-1] = (np.asarray(applied, dtype=float).reshape(3).copy(), booked)
