"""Human hand models that move the stylus: an expert and a novice writer (impedance control).

A hand tracks its internal plan (a template trajectory) with a spring-damper impedance and,
knowing the device's feel, a feed-forward force. The expert is stiff and knows the device well,
so the stylus reproduces the expert's plan; the novice's plan is distorted and its grip is
compliant, so guidance forces on the device visibly change its path.

Motor learning (:func:`adapt_template`): after a trial the novice's plan moves toward what it
felt, ``plan <- plan + alpha (felt - plan)`` on normalised time, its duration the same way.
"""

from __future__ import annotations

import numpy as np

from haptic_teleop.handwriting import PEN_DOWN_Z, expert_trajectory, novice_template
from haptic_teleop.trajectory import Trajectory


def min_jerk_transfer(start: np.ndarray, end: np.ndarray, duration: float,
                      rate_hz: float = 1000.0) -> Trajectory:
    """Plan a minimum-jerk reach from ``start`` to ``end`` (pen up) lasting ``duration`` s."""
    count = max(2, int(round(duration * rate_hz)) + 1)
    t = np.arange(count) / rate_hz
    tau = t / t[-1]
    shape = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    pos = np.asarray(start, float) + np.outer(shape, np.asarray(end, float) - start)
    return Trajectory(t, pos, np.gradient(pos, t, axis=0), np.zeros(count, dtype=bool))


def prepend(first: Trajectory, second: Trajectory) -> Trajectory:
    """``first`` followed by ``second`` (time shifted to continue after ``first``)."""
    dt = float(second.t[1] - second.t[0])
    t2 = second.t - second.t[0] + first.t[-1] + dt
    vel = None if first.vel is None or second.vel is None else np.vstack([first.vel, second.vel])
    pen = None if first.pen is None or second.pen is None else np.concatenate([first.pen,
                                                                               second.pen])
    return Trajectory(np.concatenate([first.t, t2]), np.vstack([first.pos, second.pos]), vel, pen)


#: Device force (N) from which :class:`NoviceLearning` counts the stylus as guided.
FELT_FORCE_N = 0.1
#: A guided trial teaches only if its guidance lasted this fraction of the plan's duration.
MIN_FELT_FRACTION = 0.5
#: A trial records at most this many times the plan's duration (bounds the memory).
FELT_HORIZON = 2.0


class ImpedanceHand:
    """A hand tracking ``template`` (times from 0) with stiffness, damping and feed-forward.

    ``force(t, pos, vel)`` is the force the hand applies to the stylus at hand time ``t``
    (held at the template's ends outside it). ``feedforward`` in [0, 1] is how much of the
    device's own inertia and damping the hand compensates. ``writing_onset``: hand time at
    which the letter starts moving (default: the end of the template's resting head).
    ``letter_start``: hand time at which the letter's plan begins (after a reach, if any).
    """

    def __init__(self, template: Trajectory, stiffness: float, damping: float,
                 feedforward: float, mass: float = 0.05, device_damping: float = 0.3,
                 writing_onset: float | None = None, letter_start: float = 0.0) -> None:
        if stiffness <= 0.0 or damping < 0.0 or not 0.0 <= feedforward <= 1.0:
            raise ValueError('stiffness > 0, damping >= 0 and feedforward in [0, 1] required')
        template = template.shifted_to_zero().with_finite_velocity()
        self.template = template
        self.writing_onset = (_rest_head(template) if writing_onset is None
                              else float(writing_onset))
        self.letter_start = float(letter_start)
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.feedforward = float(feedforward)
        self.mass = float(mass)
        self.device_damping = float(device_damping)
        acc = np.gradient(template.vel, template.t, axis=0)
        ff = self.feedforward * (self.mass * acc + self.device_damping * template.vel)
        # one row per sample: planned position, velocity and feed-forward force
        self._table = np.hstack([template.pos, template.vel, ff])
        self._rate = (len(template) - 1) / max(template.duration, 1e-9)

    @property
    def duration(self) -> float:
        """Length of the plan (s)."""
        return self.template.duration

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned position, velocity and feed-forward force at hand time ``t``."""
        if t <= 0.0 or t >= self.duration:
            row = self._table[0 if t <= 0.0 else -1].copy()
            row[3:] = 0.0
        else:
            x = t * self._rate
            i = min(int(x), len(self._table) - 2)
            w = x - i
            row = (1.0 - w) * self._table[i] + w * self._table[i + 1]
        return row[:3], row[3:6], row[6:]

    def force(self, t: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Hand force on the stylus (N) at hand time ``t`` for the stylus state."""
        ref_pos, ref_vel, ff = self.reference(t)
        return self.stiffness * (ref_pos - pos) + self.damping * (ref_vel - vel) + ff


class ExpertHand(ImpedanceHand):
    """A practised writer: stiff grip (600 N/m), critically damped, full feed-forward."""

    def __init__(self, text: str, seed: int, start: np.ndarray | None = None,
                 stiffness: float = 600.0, damping: float = 11.0) -> None:
        super().__init__(**_with_reach(expert_trajectory(text, seed), start),
                         stiffness=stiffness, damping=damping, feedforward=1.0)


class NoviceHand(ImpedanceHand):
    """A beginner: a distorted, slower plan, a compliant grip and little feed-forward.

    ``plan``: the letter as this novice plans it now (default: its own distorted template,
    :func:`haptic_teleop.handwriting.novice_template`), for a novice that has learned.
    """

    def __init__(self, text: str, seed: int, start: np.ndarray | None = None,
                 stiffness: float = 80.0, damping: float = 3.0,
                 feedforward: float = 0.5, plan: Trajectory | None = None) -> None:
        letter = novice_template(text, seed) if plan is None else plan
        super().__init__(**_with_reach(letter, start),
                         stiffness=stiffness, damping=damping, feedforward=feedforward)


def adapt_template(template: Trajectory, felt: Trajectory, alpha: float) -> Trajectory:
    """Move ``template`` toward ``felt`` by ``alpha`` in shape and duration (normalised time)."""
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f'alpha must be in [0, 1], got {alpha}')
    template = template.shifted_to_zero()
    felt = felt.shifted_to_zero()
    duration = template.duration + alpha * (felt.duration - template.duration)
    rate = (len(template) - 1) / max(template.duration, 1e-9)
    count = max(2, int(round(duration * rate)) + 1)
    tau = np.linspace(0.0, 1.0, count)
    own = _at_phase(template, tau)
    other = _at_phase(felt, tau)
    pos = own + alpha * (other - own)
    t = tau * duration
    return Trajectory(t, pos, np.gradient(pos, t, axis=0), pos[:, 2] <= PEN_DOWN_Z)


class NoviceLearning:
    """A learning novice's memory between trials: its current plan of ``text``.

    During a trial of a hand from :meth:`hand`, :meth:`feel` records the stylus (hand time,
    position) and the device force on it; the trial ends with :meth:`end_trial` (a guided
    trial, when its guidance ends). The novice learns from the letter as it felt it, the
    samples from the letter's start (:attr:`ImpedanceHand.letter_start`) to the trial's end,
    if the device guided it through at least :data:`MIN_FELT_FRACTION` of the plan's duration
    (its force reached :data:`FELT_FORCE_N` that late): the plan moves toward that path by
    ``rate`` (:func:`adapt_template`). Before its writing onset the hand rests: what it feels
    then is where the letter starts (a field that led the resting hand to the start teaches
    that start, not the move), so those samples count as a rest where its writing began. A
    trial without guidance teaches nothing (the novice does not know how far its own writing
    was off), nor does one guided through a part of the letter only (it would squeeze the
    whole plan into that part). Where the hand agrees
    with the field, near the letter's end of a trained novice, the force is small: the
    guidance is still there, so the force does not end the lesson. :meth:`forget_trial`
    undoes the last trial's lesson (a trial that is repeated: its recording was lost).
    """

    def __init__(self, text: str, seed: int) -> None:
        self.text, self.seed = text, seed
        self.plan = novice_template(text, seed)
        self.trials = 0
        self._before_trial = (self.plan, self.trials)
        self._samples: list[tuple[float, float, float, float]] = []
        self._guided = 0
        self._window = (0.0, 0.0)
        self._onset = 0.0

    def hand(self, start: np.ndarray | None = None) -> NoviceHand:
        """Return the hand of the next trial: it writes the current plan, after a reach."""
        hand = NoviceHand(self.text, self.seed, start, plan=self.plan)
        self._before_trial = (self.plan, self.trials)
        self._samples, self._guided = [], 0
        self._window = (hand.letter_start,
                        hand.letter_start + FELT_HORIZON * self.plan.duration)
        self._onset = hand.writing_onset
        return hand

    def feel(self, t: float, pos: np.ndarray, force: np.ndarray) -> None:
        """Record the stylus at hand time ``t`` and the device force (N) on it."""
        if not self._window[0] <= t <= self._window[1]:
            return
        self._samples.append((t, pos[0], pos[1], pos[2]))
        if force[0] ** 2 + force[1] ** 2 + force[2] ** 2 >= FELT_FORCE_N ** 2:
            self._guided = len(self._samples)

    def end_trial(self, rate: float) -> tuple[bool, float]:
        """Learn from the trial just ended: (whether the plan moved, seconds learned from).

        The seconds are those of the letter felt when it learned, else of its guidance.
        """
        samples = np.array(self._samples).reshape(-1, 4)
        guided = (samples[self._guided - 1, 0] - samples[0, 0]) if self._guided else 0.0
        self._samples, self._guided = [], 0
        if rate <= 0.0 or guided < MIN_FELT_FRACTION * self.plan.duration:
            return False, float(guided)
        # Guided through half its plan, longer than its rest: samples after the onset exist.
        resting = samples[:, 0] < self._onset
        samples[resting, 1:] = samples[np.argmin(resting), 1:]
        self.plan = adapt_template(self.plan, Trajectory(samples[:, 0], samples[:, 1:]), rate)
        self.trials += 1
        return True, float(samples[-1, 0] - samples[0, 0])

    def forget_trial(self) -> bool:
        """Undo what the last trial (since :meth:`hand`) taught; whether it had taught any.

        The plan and the count of lessons are those the trial began with; what it felt so far
        is dropped. Calling it again changes nothing more.
        """
        taught = self.trials != self._before_trial[1]
        self.plan, self.trials = self._before_trial
        self._samples, self._guided = [], 0
        return taught


def _at_phase(traj: Trajectory, tau: np.ndarray) -> np.ndarray:
    """Positions of ``traj`` at normalised times ``tau`` in [0, 1]."""
    phase = (traj.t - traj.t[0]) / max(traj.duration, 1e-9)
    return np.column_stack([np.interp(tau, phase, traj.pos[:, a]) for a in range(3)])


def _rest_head(template: Trajectory) -> float:
    """Seconds the template rests before it moves."""
    return float(template.trim_rest().t[0] - template.t[0])


def _with_reach(letter: Trajectory, start: np.ndarray | None) -> dict:
    """Keyword arguments ``template``, ``writing_onset``, ``letter_start`` of ImpedanceHand.

    The plan is the letter, after a minimum-jerk reach from ``start`` when the stylus is
    elsewhere (> 1 mm).
    """
    onset = _rest_head(letter)
    distance = 0.0 if start is None else np.linalg.norm(letter.pos[0] - np.asarray(start, float))
    if distance <= 0.001:
        return {'template': letter, 'writing_onset': onset}
    reach = min_jerk_transfer(start, letter.pos[0], 0.3 + 5.0 * float(distance))
    plan = prepend(reach, letter)
    letter_start = plan.duration - letter.duration
    return {'template': plan, 'writing_onset': letter_start + onset,
            'letter_start': letter_start}
