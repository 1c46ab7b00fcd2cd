"""Reference pen paths and the feed-forward + P tracking loop used to qualify the arm.

The loop is what the teleop mapper and the skill learner send: every 10 ms the command is
the reference velocity plus ``kp`` times the position error, ``v = v_ref + kp (p_ref - p)``.
Paths are sampled densely (1 ms) and interpolated; velocities are exact derivatives of the
minimum-jerk time scalings.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import time

import numpy as np

from arm_sim.arm_model import HOME_TIP, PAPER_TOP_Z, TICK_DT, WritingArmSim

SAMPLE_DT = 0.001


@dataclass(frozen=True)
class ReferencePath:
    """Pen reference in arm_base: times (N,), positions (N, 3), velocities (N, 3), pen (N,)."""

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    pen_down: np.ndarray

    @property
    def duration(self) -> float:
        """Length of the path in seconds."""
        return float(self.t[-1] - self.t[0])

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated position and velocity at time ``t`` (held at the ends)."""
        pos = np.array([np.interp(t, self.t, self.pos[:, k]) for k in range(3)])
        vel = np.array([np.interp(t, self.t, self.vel[:, k]) for k in range(3)])
        if t > self.t[-1]:
            vel[:] = 0.0
        return pos, vel

    def then(self, other: ReferencePath) -> ReferencePath:
        """Append ``other`` (whose times restart at zero) to this path."""
        shift = self.t[-1] + SAMPLE_DT
        return ReferencePath(
            np.concatenate([self.t, other.t + shift]),
            np.vstack([self.pos, other.pos]),
            np.vstack([self.vel, other.vel]),
            np.concatenate([self.pen_down, other.pen_down]),
        )


def minimum_jerk(duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample times, progress s in [0, 1] and ds/dt of a minimum-jerk profile."""
    t = np.arange(0.0, duration + 0.5 * SAMPLE_DT, SAMPLE_DT)
    u = np.clip(t / duration, 0.0, 1.0)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    return t, s, ds


def along(
    curve: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], duration: float, pen: bool
) -> ReferencePath:
    """Traverse ``curve(s) -> (pos, dpos/ds)``, s in [0, 1], with a minimum-jerk profile."""
    t, s, ds = minimum_jerk(duration)
    pos, dpos = curve(s)
    return ReferencePath(t, pos, dpos * ds[:, None], np.full(t.shape, pen))


def line(start: Sequence[float], end: Sequence[float], duration: float) -> ReferencePath:
    """Straight move (pen state: down when both ends are on the paper)."""
    a, b = np.asarray(start, float), np.asarray(end, float)
    on_paper = bool(a[2] <= PAPER_TOP_Z and b[2] <= PAPER_TOP_Z)
    return along(lambda s: (a + s[:, None] * (b - a), np.tile(b - a, (len(s), 1))),
                 duration, on_paper)


def arc(
    centre: Sequence[float], radius: float, start_angle: float, sweep: float, duration: float
) -> ReferencePath:
    """Circular arc on the paper (z = paper top), angles in rad, sweep < 0 is clockwise."""
    cx, cy = centre

    def curve(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = start_angle + sweep * s
        pos = np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a),
                               np.full(s.shape, PAPER_TOP_Z)])
        dpos = np.column_stack([-radius * sweep * np.sin(a), radius * sweep * np.cos(a),
                                np.zeros(s.shape)])
        return pos, dpos

    return along(curve, duration, True)


def circle_test_path(radius: float = 0.02, speed: float = 0.05) -> ReferencePath:
    """Home -> pen down -> one circle at constant ``speed`` on the paper -> 30 mm lift.

    The circle runs counter-clockwise around the writing-area centre (0.30, 0); the pen
    starts it from rest, so the reference velocity steps to ``speed`` at pen-down.
    """
    centre = np.array([0.30, 0.0])
    start = np.array([centre[0] + radius, centre[1], PAPER_TOP_Z])
    period = 2 * np.pi * radius / speed
    t = np.arange(0.0, period + 0.5 * SAMPLE_DT, SAMPLE_DT)
    a = speed / radius * t
    pos = np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a),
                           np.full(t.shape, PAPER_TOP_Z)])
    vel = speed * np.column_stack([-np.sin(a), np.cos(a), np.zeros(t.shape)])
    circle = ReferencePath(t, pos, vel, np.ones(t.shape, bool))
    return line(HOME_TIP, start, 0.8).then(circle).then(line(start, start + [0, 0, 0.03], 0.6))


def figure_three_path(height: float = 0.044, duration: float = 2.5) -> ReferencePath:
    """Home -> pen down -> a '3' (two clockwise bowls, ``height`` tall) -> 30 mm lift.

    Each bowl sweeps 240 degrees with its own minimum-jerk profile (peak speed about
    70 mm/s for the defaults), like two strokes of a handwritten 3 joined at the waist.
    """
    r = height / 4
    cx, cy = 0.30, 0.0
    upper = arc((cx, cy + r), r, np.radians(150), -np.radians(240), duration / 2)
    lower = arc((cx, cy - r), r, np.radians(90), -np.radians(240), duration / 2)
    start, end = upper.pos[0], lower.pos[-1]
    return (line(HOME_TIP, start, 0.8).then(upper).then(lower)
            .then(line(end, end + [0, 0, 0.03], 0.6)))


def mapped_demo_path(demo, mapping) -> ReferencePath:
    """Map a device-frame demo into arm_base, preceded by a 0.8 s move from home.

    ``demo`` is a ``haptic_teleop.trajectory.Trajectory`` (t, pos, vel, pen) and ``mapping``
    a ``haptic_teleop.workspace.WorkspaceMap``. Where the hand presses below the paper the
    target is clamped to the paper top, which is where the arm's pen stops.
    """
    pos = np.array(mapping.to_robot(demo.pos), dtype=float)
    vel = np.array(mapping.velocity_to_robot(demo.vel), dtype=float)
    below = pos[:, 2] < PAPER_TOP_Z
    pos[below, 2] = PAPER_TOP_Z
    vel[below, 2] = 0.0
    pen = np.asarray(demo.pen, bool) if demo.pen is not None else below
    letter = ReferencePath(np.asarray(demo.t) - demo.t[0], pos, vel, pen)
    return line(HOME_TIP, pos[0], 0.8).then(letter)


@dataclass(frozen=True)
class TrackingResult:
    """Tick-by-tick outcome of tracking a path (arm_base, SI units)."""

    t: np.ndarray
    reference: np.ndarray
    actual: np.ndarray
    contact: np.ndarray
    step_seconds: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """Euclidean tip position error per tick (m)."""
        return np.linalg.norm(self.actual - self.reference, axis=1)

    def summary(self) -> dict[str, float]:
        """RMS and max tracking error (mm) and the step cost (ms per tick)."""
        e = self.error * 1e3
        return {
            'rms_error_mm': float(np.sqrt(np.mean(e**2))),
            'max_error_mm': float(np.max(e)),
            'step_mean_ms': float(np.mean(self.step_seconds) * 1e3),
            'step_p99_ms': float(np.percentile(self.step_seconds, 99) * 1e3),
            'real_time_factor': float(TICK_DT / np.mean(self.step_seconds)),
        }


def track_path(
    sim: WritingArmSim, path: ReferencePath, kp: float = 10.0, settle: float = 0.2
) -> TrackingResult:
    """Drive ``sim`` along ``path`` with ``v = v_ref + kp (p_ref - p)`` every 10 ms.

    The error at each tick compares the tip after the step with the reference at that time.
    """
    ticks = int(round((path.duration + settle) / TICK_DT))
    state = sim.state()
    ref, act, contact, cost, times = [], [], [], [], []
    for k in range(ticks):
        p_ref, v_ref = path.at(k * TICK_DT)
        command = v_ref + kp * (p_ref - state.tip_position)
        started = time.perf_counter()
        state = sim.step(command, TICK_DT)
        cost.append(time.perf_counter() - started)
        times.append((k + 1) * TICK_DT)
        ref.append(path.at((k + 1) * TICK_DT)[0])
        act.append(state.tip_position)
        contact.append(state.contact)
    return TrackingResult(np.array(times), np.array(ref), np.array(act), np.array(contact),
                          np.array(cost))
