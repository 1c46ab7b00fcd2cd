"""Pure closed-loop simulation of a novice writing with and without haptic guidance.

The novice is :class:`haptic_teleop.hands.NoviceHand` (an impedance hand tracking a distorted,
slower template) holding :class:`haptic_teleop.stylus.StylusSim`, integrated at 1 kHz. In a
guided trial the device adds the force of :class:`guidance.renderer.ForceRenderer` - the very
servo computation of the guidance node - fed with the target's setpoints at 100 Hz (as the
learner streams them) and with the stylus state every tick; the trial lasts as long as the
target and its held end (``lead_out``, as the node graph's skill holds it). Unguided, the novice
writes its own template alone.

Learning over trials (:func:`training_session`): after each guided trial the novice's plan
moves toward what it felt while guided (:class:`haptic_teleop.hands.NoviceLearning`, the rule
of omni_device's ``learning_rate``), and the next trial starts from it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from guidance.device_input import PoseVelocity
from guidance.renderer import ForceRenderer, RendererConfig
from haptic_teleop.hands import ImpedanceHand, NoviceHand, NoviceLearning
from haptic_teleop.handwriting import PEN_DOWN_Z
from haptic_teleop.stylus import StylusSim
from haptic_teleop.trajectory import Trajectory
from haptic_teleop.workspace import default_map

#: Servo and setpoint rates of the simulated loop (Hz).
SERVO_RATE = 1000.0
SETPOINT_RATE = 100.0

#: Gains tuned for the novice hand (80 N/m grip): see test_novice_transfer.py. Damping and pose
#: extrapolation leave the loop over DDS the most delay: the field damps a velocity guidance
#: differentiates from 500 Hz poses that arrive late, and a late damper feeds energy in;
#: extrapolating the pose over its age with that velocity is one more (700 N/m x 4 ms: 2.8 N s/m).
#: Replayed as the graph senses the stylus (run_trial's device_rate 500 Hz, poses 2 ms late), the
#: main jobs' guided trials keep writing at 4-5 N s/m with the force 5 ms late (within 2.9 points
#: of 2 ms; 5 N s/m not extrapolated within 3.1), where 6 N s/m oscillates at 5 ms and 8 N s/m at
#: 4; with the poses 4 ms late and the force 3 ms, 5 N s/m oscillates with the pose extrapolated
#: and writes without; at 2 + 2 ms every field tried (2-8 N s/m extrapolated, 5 without) writes
#: within 1.1 points (docs/RESULTS.md, "The field's damping and the pose's extrapolation"). The
#: graph's hand burst into oscillation at 4 N s/m once, when its force stream had gaps of 17.5 ms
#: (before the loop ran real-time). A stiffer field would hold the hand closer (at the Omni's rated
#: 1000 N/m a 13 mm pen-lift offset against the grip leaves it 0.96 mm off, at 700 N/m 1.3 mm,
#: above the 1 mm z threshold), but with the force 7 ms late (the stylus sensed at every tick) it
#: oscillates where 700 N/m does not (in one CI run of three the node graph's guided '3' did, at
#: 0.57 m/s, on a host that may have been slowed). (The figures from here on were measured at 8 N
#: s/m, the pose extrapolated; at this field novices 0-7 write 95.7 / 96.2 / 93.8 %,
#: scripts/novice_population.py.) The centre waits up to 0.1 s for a novice that lags along the
#: path (guidance.timing): over novices 0-7 guided along the expert's second demo the mean LCSS
#: rose from 90.8 / 94.2 / 87.3 % to 94.6 / 96.5 / 90.3 % on '3' / 'b' / 'ML'. A longer wait
#: exceeds the protocol's time window on the short letters (5 % of '3': 0.145 s): at 0.2 s the main
#: job's novice, guided along the expert's recording, wrote '3' at 90.3 % instead of 96.9. A leaky
#: integral of the error (3500 N/(m s), leak 0.5 s, at most 1.5 N; guidance.fields) stiffens the
#: field to 2450 N/m below 2 rad/s only, where the grip's steady pull left the stylus 1.3-1.6 mm
#: off a pen lift: over the same novices 94.6 / 96.5 / 90.3 -> 95.6 / 96.5 / 93.8 %, and their
#: unguided writing after three (time-indexed) trials 94.1 / 94.8 / 88.4 -> 94.4 / 95.3 / 90.6 %.
TRIAL_CONFIG = RendererConfig(mode='active', stiffness=700.0, damping=5.0, ramp_in=0.1,
                              interpolation_delay=0.0, pose_extrapolation=0.0,
                              passivity=True, timing_gain=5.0,
                              max_lag=0.1, integral_gain=3500.0, integral_leak=0.5,
                              integral_limit=1.5)
#: The field of the learning over trials: time-indexed, as the paper's. A novice learns the
#: timing it feels, and a centre that waits for it teaches its own timing back: over novices
#: 0-7 (scripts/novice_population.py) the unguided writing after the first guided trial fell
#: from 88.4 / 86.2 / 79.5 % to 83.8 / 80.2 / 73.2 % with TRIAL_CONFIG's wait, and after the
#: third 'ML' from 88.4 to 82.6 % (guided trials that ended with the target, before the lead-out).
TRAINING_CONFIG = replace(TRIAL_CONFIG, timing_gain=0.0, max_lag=0.0)
#: Seconds the guiding skill holds the letter's end after its motion in the novice study (the
#: node graph: skill_learner's ``lead_out``; here :func:`run_trial`'s), as the lead-in holds
#: the start: the guided hand lags the field by 60-80 ms, and its trial, which ends with the
#: guidance, cut off the settle of its last pen lift (on 'b' the expert's last 6 samples). As
#: long as the protocol's field waits for a lagging hand (``max_lag``); the learning over trials
#: holds the end as long, so its novice also feels 0.1 s of rest at the letter's end. In the
#: pure loop along the targets of three main jobs' guided trials it raised the SVR-guided 'b' of
#: one from 96.0 to 98.6 % and moved the 17 other trials by -0.2 to +1.0 points.
GUIDED_LEAD_OUT_S = 0.1


class DelayLine:
    """What is passed on at each servo tick comes out ``ticks`` ticks later (``fill`` before)."""

    def __init__(self, ticks: int, fill: Any) -> None:
        self._queue = deque([fill] * ticks)

    def pass_on(self, value: Any) -> Any:
        """Put ``value`` in; return the one put in ``ticks`` ticks ago."""
        self._queue.append(value)
        return self._queue.popleft()


@dataclass(frozen=True)
class TrialRecord:
    """One trial: the stylus trajectory (device frame, with pen) and the device force (N)."""

    trajectory: Trajectory
    force: np.ndarray

    @property
    def peak_force(self) -> float:
        """Largest device force magnitude during the trial (N)."""
        return float(np.max(np.linalg.norm(self.force, axis=1))) if len(self.force) else 0.0


def run_trial(hand: ImpedanceHand, target: Trajectory | None = None,
              config: RendererConfig = TRIAL_CONFIG, start: np.ndarray | None = None,
              learning: NoviceLearning | None = None, lead_out: float = 0.0,
              force_delay: int = 0, writing_surface: bool = False,
              target_at: float = 0.0, device_rate: float = 0.0,
              pose_delay: int = 0) -> TrialRecord:
    """Simulate one trial: unguided if ``target`` is None, else guided along ``target``.

    The stylus starts at rest at ``start`` (default: the target's first point when guided,
    the hand's template start when not). The guided trial lasts ``target.duration`` and
    ``lead_out`` s more, in which the setpoints hold the target's end at rest (as
    skill_learner's ``lead_out``; 0, its default too: the trial ends with the target).
    ``learning`` (whose :meth:`~NoviceLearning.hand` ``hand`` is) feels the trial.
    ``force_delay``: servo ticks between the renderer's force and the stylus feeling it (the
    node graph's: its pose and force cross DDS, and the device takes the force at 500 Hz);
    the record's force is the one the stylus felt. ``writing_surface``: the stylus cannot go
    below the pen-down plane z = 0 (omni_device's ``writing_surface``, as in the main job).
    ``target_at``: hand time (s) of the target's first setpoint, as when a skill starts after
    the hand; before it the field has no setpoint and renders no force. ``device_rate`` (Hz,
    > 0): the renderer gets the stylus's pose every round(1 kHz / rate) ticks only (300 Hz:
    every 3rd, 333 Hz), with the velocity guidance differentiates from the poses
    (:class:`~guidance.device_input.PoseVelocity`), as the node graph's 500 Hz /omni/pose; 0:
    the stylus's own pose and velocity at every tick.
    ``pose_delay``: servo ticks from a pose's sampling to the renderer (the pose's half of the
    graph's delay; the renderer extrapolates the pose over its age up to the config's
    ``pose_extrapolation``, as guidance does).
    """
    if not 0.0 <= lead_out < np.inf:
        raise ValueError(f'lead_out must be finite and >= 0, got {lead_out}')
    if force_delay < 0 or pose_delay < 0:
        raise ValueError(f'force_delay and pose_delay must be >= 0 ticks, got {force_delay}, '
                         f'{pose_delay}')
    if not 0.0 <= device_rate <= SERVO_RATE:
        raise ValueError(f'device_rate must be within 0-{SERVO_RATE:g} Hz, got {device_rate}')
    if not 0.0 <= target_at < np.inf:
        raise ValueError(f'target_at must be finite and >= 0, got {target_at}')
    dt = 1.0 / SERVO_RATE
    if target is not None:
        target = target.shifted_to_zero().with_finite_velocity()
    first = hand.template.pos[0] if target is None else target.pos[0]
    floor = None
    if writing_surface:
        floor = default_map().device_min.copy()
        floor[2] = 0.0
    stylus = StylusSim(dt=dt, start=first if start is None else start, box_min=floor,
                       force_limit=config.force_limit or 1e-9)
    renderer = ForceRenderer(config) if target is not None else None
    duration = hand.duration if target is None else target_at + target.duration + lead_out
    steps = int(round(duration / dt))
    decimation = int(round(SERVO_RATE / SETPOINT_RATE))
    t = np.arange(steps + 1) * dt
    pos = np.empty((steps + 1, 3))
    vel = np.empty((steps + 1, 3))
    force = np.zeros((steps + 1, 3))
    pos[0], vel[0] = stylus.pos, stylus.vel
    if target is not None:
        target_rate = (len(target) - 1) / max(target.duration, 1e-9)
        skill_t = t[::decimation] - target_at
        started = skill_t > -0.5 * dt
        index = np.clip(np.round(skill_t * target_rate).astype(int), 0, len(target) - 1)
        held = skill_t > target.duration
        setpoint_vel = np.where(held[:, None], 0.0, target.vel[index])
    forces_in_flight = DelayLine(force_delay, np.zeros(3))
    poses_in_flight = DelayLine(pose_delay, None)
    sample_every = int(round(SERVO_RATE / device_rate)) if device_rate else 1
    differentiated = PoseVelocity() if device_rate else None
    for k in range(steps):
        now = t[k]
        device = np.zeros(3)
        if renderer is not None:
            if k % decimation == 0 and started[k // decimation]:
                i = index[k // decimation]
                renderer.update_setpoint(now, target.pos[i], setpoint_vel[k // decimation])
            sample = None
            if k % sample_every == 0:
                sampled = stylus.pos.copy()
                velocity = (stylus.vel.copy() if differentiated is None else
                            differentiated.on_pose(int(round(now * 1e9)), sampled))
                sample = (now, sampled, velocity)
            arrived = poses_in_flight.pass_on(sample)
            if arrived is not None:
                renderer.update_device(*arrived)
            device = forces_in_flight.pass_on(renderer.tick(now, dt))
        force[k] = device
        if learning is not None:
            learning.feel(now, stylus.pos, device)
        stylus.step(hand.force(now, stylus.pos, stylus.vel), device)
        pos[k + 1], vel[k + 1] = stylus.pos, stylus.vel
    trajectory = Trajectory(t, pos, vel, pos[:, 2] <= PEN_DOWN_Z)
    return TrialRecord(trajectory, force)


def novice_trial(text: str, seed: int = 0, target: Trajectory | None = None,
                 config: RendererConfig = TRIAL_CONFIG) -> Trajectory:
    """Simulate the novice writing ``text`` (guided along ``target`` if given); the stylus path."""
    return run_trial(NoviceHand(text, seed), target, config).trajectory


def training_session(text: str, target: Trajectory, trials: int = 5, alpha: float = 0.5,
                     seed: int = 0, config: RendererConfig = TRAINING_CONFIG,
                     lead_out: float = 0.0) -> dict[str, list[TrialRecord]]:
    """Alternate unguided and guided trials; the novice learns (rate ``alpha``) from the guided.

    Each guided trial holds the target's end ``lead_out`` s (:func:`run_trial`).

    Returns ``{'unguided': [...], 'guided': [...]}`` with ``trials + 1`` unguided records
    (before training and after each guided trial) and ``trials`` guided records.
    """
    novice = NoviceLearning(text, seed)
    unguided = [run_trial(novice.hand())]
    guided = []
    for _ in range(trials):
        guided.append(run_trial(novice.hand(), target, config, learning=novice,
                                lead_out=lead_out))
        novice.end_trial(alpha)
        unguided.append(run_trial(novice.hand()))
    return {'unguided': unguided, 'guided': guided}
