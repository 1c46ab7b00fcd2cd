"""The simulated Phantom Omni stylus: a damped point mass in a box, integrated at 1 kHz."""

from __future__ import annotations

from collections.abc import Callable
import math

import numpy as np

from haptic_teleop.trajectory import Trajectory
from haptic_teleop.workspace import default_map

#: Peak force the Phantom Omni's motors can render (N).
OMNI_FORCE_LIMIT = 3.3

ForceFn = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def saturate(force: np.ndarray, limit: float) -> np.ndarray:
    """``force`` scaled down (direction kept) so that its norm is at most ``limit``.

    The norm is taken with ``math.hypot``, which does not overflow for huge finite forces;
    a non-finite force is refused as zero.
    """
    force = np.asarray(force, dtype=float).reshape(3)
    norm = math.hypot(*force.tolist())
    if not math.isfinite(norm):
        return np.zeros(3)
    return force * (limit / norm) if norm > limit else force


class StylusSim:
    """Point mass with viscous damping; device force saturated, hand force added unclipped.

    The box is a hard limit: the stylus stops at a wall and loses its outward velocity.
    Semi-implicit Euler at ``dt`` (1 ms), which is stable for the hand impedances used here.
    """

    def __init__(self, mass: float = 0.05, damping: float = 0.3, dt: float = 0.001,
                 box_min: np.ndarray | None = None, box_max: np.ndarray | None = None,
                 force_limit: float = OMNI_FORCE_LIMIT,
                 start: np.ndarray | None = None) -> None:
        if mass <= 0.0 or damping < 0.0 or dt <= 0.0 or force_limit <= 0.0:
            raise ValueError('mass, dt and force_limit must be positive, damping >= 0')
        box = default_map()
        self.mass = float(mass)
        self.damping = float(damping)
        self.dt = float(dt)
        self.force_limit = float(force_limit)
        self.box_min = np.asarray(box.device_min if box_min is None else box_min, dtype=float)
        self.box_max = np.asarray(box.device_max if box_max is None else box_max, dtype=float)
        if np.any(self.box_max <= self.box_min):
            raise ValueError('stylus box is empty')
        self.t = 0.0
        self.pos = np.zeros(3)
        self.vel = np.zeros(3)
        self.reset(np.zeros(3) if start is None else start)

    def reset(self, pos: np.ndarray, vel: np.ndarray | None = None) -> None:
        """Place the stylus (clamped into the box) with a velocity (default at rest)."""
        self.pos = np.clip(np.asarray(pos, dtype=float), self.box_min, self.box_max)
        self.vel = np.zeros(3) if vel is None else np.asarray(vel, dtype=float).copy()

    def step(self, hand_force: np.ndarray, device_force: np.ndarray) -> None:
        """Advance one ``dt`` under the hand's force and the (saturated) device force."""
        total = hand_force + saturate(device_force, self.force_limit)
        self.vel = self.vel + (total - self.damping * self.vel) * (self.dt / self.mass)
        self.pos = self.pos + self.vel * self.dt
        if (self.pos < self.box_min).any() or (self.pos > self.box_max).any():
            low, high = self.pos < self.box_min, self.pos > self.box_max
            self.pos = np.clip(self.pos, self.box_min, self.box_max)
            self.vel[(low & (self.vel < 0)) | (high & (self.vel > 0))] = 0.0
        self.t += self.dt

    def simulate(self, hand: ForceFn, duration: float,
                 device_force: ForceFn | None = None) -> Trajectory:
        """Run for ``duration`` s from the current state; return the 1 kHz stylus trajectory."""
        steps = int(round(duration / self.dt))
        t = np.empty(steps + 1)
        pos = np.empty((steps + 1, 3))
        vel = np.empty((steps + 1, 3))
        t[0], pos[0], vel[0] = self.t, self.pos, self.vel
        zero = np.zeros(3)
        for k in range(1, steps + 1):
            now = self.t
            f_hand = hand(now, self.pos, self.vel)
            f_dev = zero if device_force is None else device_force(now, self.pos, self.vel)
            self.step(f_hand, f_dev)
            t[k], pos[k], vel[k] = self.t, self.pos, self.vel
        return Trajectory(t, pos, vel)
