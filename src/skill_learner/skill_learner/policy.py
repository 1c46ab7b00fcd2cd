"""SkillPolicy: one control tick of a learned skill, and the closed-loop rollout.

The node and :func:`rollout` use the same :meth:`SkillPolicy.step`. A skill ends by itself
when its learned duration is reached or when the motion has converged (speed below
``rest_speed`` for ``rest_s`` seconds after half the duration). A field that leaves the
letter's region (``max_excursion`` letter sizes beyond the training positions) is stopped.
Past the end of the trained time range the time input is held at its last trained value.
"""

from __future__ import annotations

import numpy as np

from haptic_teleop.trajectory import Trajectory
from skill_learner.base import SkillEstimator

#: Longest hold of the start before the skill moves (lead-in) or of its end after it (s).
MAX_HOLD_S = 2.0


class SkillPolicy:
    """Maps the live arm state to the next velocity command through a fitted estimator."""

    def __init__(
        self, model: SkillEstimator, rest_speed: float = 0.002, rest_s: float = 0.1,
        max_speed: float = 0.5, max_excursion: float = 0.5,
    ) -> None:
        self.model = model
        # The letter's region: the training positions' box grown by max_excursion x size.
        margin = max_excursion * float(model.size_)
        self.region = (model.scaler_x_.data_min_[:3] - margin,
                       model.scaler_x_.data_max_[:3] + margin)
        self.rest_speed = rest_speed
        self.rest_s = rest_s
        self.max_speed = max_speed
        self.duration = float(model.duration_)
        self.dt = 1.0 / float(model.rate_hz)
        # Last trained time input (the rest after the end): later ticks reuse it, so a field
        # driven past the skill's end keeps holding the end point.
        self.tau_max = 1.0 + float(model.hold_s) / self.duration
        self._x = np.zeros(model.n_features)
        self.reset()

    def reset(self) -> None:
        """Forget the rest timer (call before each execution of the skill)."""
        self._rest_time = 0.0

    def step(self, pos: np.ndarray, prev_vel: np.ndarray, t: float) -> np.ndarray:
        """Next velocity (3,) in m/s from position, previous velocity and time since start."""
        x = self._x
        x[0:3] = pos
        x[3:6] = prev_vel
        if self.model.use_time:
            x[6] = min(t / self.duration, self.tau_max)
        scaled = self.model.scaler_x_.transform(x[None, :])
        vel = self.model.scaler_y_.inverse_transform(self.model._predict_scaled(scaled))[0]
        speed = float(np.linalg.norm(vel))
        if speed > self.max_speed:
            vel = vel * (self.max_speed / speed)
        if t >= 0.5 * self.duration and speed < self.rest_speed:
            self._rest_time += self.dt
        else:
            self._rest_time = 0.0
        return vel

    def finished(self, t: float) -> bool:
        """Whether the skill is over at time ``t`` (duration reached or motion converged)."""
        return t >= self.duration - 1e-9 or self._rest_time >= self.rest_s

    def off_course(self, pos: np.ndarray) -> bool:
        """Whether ``pos`` left the letter's region (the learned field diverged)."""
        pos = np.asarray(pos, dtype=float)
        return bool(np.any(pos < self.region[0]) or np.any(pos > self.region[1]))

    def lead_compensated(
        self, pos: np.ndarray, status_stamp_s: float, sent: list[tuple[float, np.ndarray]]
    ) -> np.ndarray:
        """Where the arm will be when the next command acts (a Smith predictor).

        ``pos`` was measured at ``status_stamp_s``; ``sent`` holds (stamp, velocity) of the
        commands already sent. Those sent after the measurement have not moved the arm in it
        yet, and each moves it for one control period. Feeding the learned field this
        prediction instead of the stale measurement keeps a stiff field stable when the
        status-to-actuation delay is one or two control periods.
        """
        pending = [vel for stamp, vel in sent if stamp > status_stamp_s]
        return np.asarray(pos, dtype=float) + self.dt * np.sum(pending, axis=0) if pending \
            else np.asarray(pos, dtype=float)

    def target(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Next target point of a command ``vel`` issued at ``pos``."""
        return np.asarray(pos, dtype=float) + self.dt * np.asarray(vel, dtype=float)


def rollout(
    policy: SkillPolicy, start_pos: np.ndarray, start_vel: np.ndarray | None = None,
    dt: float = 0.01, horizon_s: float | None = None,
) -> Trajectory:
    """Closed-loop generation: integrate the policy's commands from a start state.

    Stops when the policy says the skill is finished, or, when ``horizon_s`` is given, only
    at that horizon (to see what a field does after the skill's end); always when the
    position leaves the letter's region (:meth:`SkillPolicy.off_course`).
    """
    policy.reset()
    pos = np.asarray(start_pos, dtype=float).copy()
    vel = np.zeros(3) if start_vel is None else np.asarray(start_vel, dtype=float).copy()
    ts, ps, vs = [0.0], [pos.copy()], [vel.copy()]
    limit = horizon_s if horizon_s is not None else 3.0 * policy.duration
    steps = int(round(limit / dt))
    for k in range(steps):
        t = k * dt
        if policy.off_course(pos) or horizon_s is None and policy.finished(t):
            break
        vel = policy.step(pos, vel, t)
        pos = pos + dt * vel
        ts.append(t + dt)
        ps.append(pos.copy())
        vs.append(vel.copy())
    return Trajectory(np.array(ts), np.array(ps), np.array(vs))
