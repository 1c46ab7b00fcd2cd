import numpy as np
import pytest

from haptic_teleop.hands import (
    FELT_FORCE_N,
    ExpertHand,
    ImpedanceHand,
    NoviceHand,
    NoviceLearning,
    min_jerk_transfer,
)
from haptic_teleop.handwriting import expert_trajectory
from haptic_teleop.stylus import OMNI_FORCE_LIMIT, StylusSim, saturate
from haptic_teleop.trajectory import Trajectory

from .lcss_check import score


def write(hand: ImpedanceHand, push=None):
    sim = StylusSim(start=hand.template.pos[0])
    return sim.simulate(hand.force, hand.duration + 0.2, push)


def test_saturation_keeps_direction() -> None:
    np.testing.assert_allclose(saturate([6.0, 8.0, 0.0], 3.3), [1.98, 2.64, 0.0])
    np.testing.assert_allclose(saturate([1.0, 0.0, 0.0], 3.3), [1.0, 0.0, 0.0])


def test_device_force_is_saturated_hand_force_is_not() -> None:
    sim = StylusSim(mass=0.05, damping=0.0)
    sim.step(np.zeros(3), np.array([10.0, 0.0, 0.0]))
    assert sim.vel[0] == pytest.approx(OMNI_FORCE_LIMIT / 0.05 * 1e-3)
    sim = StylusSim(mass=0.05, damping=0.0)
    sim.step(np.array([10.0, 0.0, 0.0]), np.zeros(3))
    assert sim.vel[0] == pytest.approx(10.0 / 0.05 * 1e-3)


def test_damping_decay_and_box_walls() -> None:
    sim = StylusSim(mass=0.05, damping=0.3)
    sim.reset(np.zeros(3), np.array([0.01, 0.0, 0.0]))
    sim.simulate(lambda t, p, v: np.zeros(3), 0.1)
    assert sim.vel[0] == pytest.approx(0.01 * np.exp(-0.3 / 0.05 * 0.1), rel=0.01)
    sim.simulate(lambda t, p, v: np.array([0.0, 2.0, -2.0]), 0.5)
    np.testing.assert_allclose(sim.pos[1:], [0.060, -0.035])
    np.testing.assert_allclose(sim.vel[1:], [0.0, 0.0])
    with pytest.raises(ValueError):
        StylusSim(mass=0.0)


@pytest.mark.parametrize('text', ['3', 'b', 'ML'])
def test_expert_stylus_reproduces_expert_plan(text: str) -> None:
    hand = ExpertHand(text, seed=1)
    traj = write(hand)
    n = len(hand.template)
    err = np.linalg.norm(traj.pos[:n] - hand.template.pos, axis=1)
    assert err.max() < 0.0003
    forces = [np.linalg.norm(hand.force(t, p, v)) for t, p, v in
              zip(traj.t[:n:20], traj.pos[:n:20], traj.vel[:n:20])]
    assert max(forces) < 1.0  # a light grip


def test_unguided_novice_is_a_plausible_beginner() -> None:
    scores = []
    for text in ('3', 'b', 'ML'):
        expert = write(ExpertHand(text, seed=1))
        scores += [score(expert, write(NoviceHand(text, seed))) for seed in range(3)]
        assert score(expert, write(ExpertHand(text, seed=2))) > 0.9
    assert 0.40 <= float(np.mean(scores)) <= 0.70, scores
    assert min(scores) > 0.2


def test_guidance_force_bends_novice_much_more_than_expert() -> None:
    def push(t, p, v):
        return np.array([1.0, 0.0, 0.0])

    shifts = {}
    for name, hand in (('novice', NoviceHand('3', 0)), ('expert', ExpertHand('3', 1))):
        free = write(hand)
        pushed = write(hand, push)
        shifts[name] = float(np.median(pushed.pos[:, 0] - free.pos[:, 0]))
    assert shifts['novice'] == pytest.approx(1.0 / 80.0, rel=0.15)
    assert shifts['expert'] == pytest.approx(1.0 / 600.0, rel=0.15)


def test_reach_is_prefixed_when_starting_elsewhere() -> None:
    start = np.array([0.03, -0.04, 0.02])
    hand = ExpertHand('3', 1, start=start)
    plain = ExpertHand('3', 1)
    np.testing.assert_allclose(hand.template.pos[0], start)
    assert hand.duration > plain.duration + 0.3
    reach = min_jerk_transfer(np.zeros(3), np.ones(3) * 0.01, 0.5)
    assert np.abs(reach.vel[[0, -1]]).max() < 1e-3
    # The letter starts after the reach and the letter's own rest, wherever the stylus was.
    assert hand.writing_onset == pytest.approx(
        plain.writing_onset + hand.duration - plain.duration, abs=1e-9)
    novice = NoviceHand('3', 1)
    assert 0.3 < novice.writing_onset < 0.6  # the rest before the novice lowers its pen
    lowering = novice.template.pos[:, 2] < novice.template.pos[0, 2] - 0.002
    assert novice.template.t[np.argmax(lowering)] > novice.writing_onset
    assert reach.vel[len(reach) // 2, 0] == pytest.approx(1.875 * 0.01 / 0.5, rel=0.01)


def test_saturate_keeps_huge_finite_forces_at_the_limit() -> None:
    force = saturate(np.array([1e200, -1e200, 0.0]), 3.3)
    assert np.linalg.norm(force) == pytest.approx(3.3)
    assert force[0] > 0 > force[1]
    assert np.all(saturate(np.array([np.inf, 0.0, 0.0]), 3.3) == 0.0)


def feel_path(learning: NoviceLearning, path, offset: float, force: float) -> None:
    """Let ``learning`` feel ``path`` from hand time ``offset`` under a constant force."""
    for t, pos in zip(path.t - path.t[0] + offset, path.pos):
        learning.feel(t, pos, np.array([force, 0.0, 0.0]))


def test_novice_learns_only_from_guided_trials_and_only_the_letter() -> None:
    learning = NoviceLearning('3', 1)
    own = learning.plan
    felt = expert_trajectory('3', 0, rate_hz=1000.0)  # the expert's pace and shape
    learning.hand()
    feel_path(learning, felt, 0.0, 0.5 * FELT_FORCE_N)  # no guidance: nothing learned
    assert learning.end_trial(0.5) == (False, 0.0)
    assert learning.plan is own and learning.trials == 0
    learning.hand()
    feel_path(learning, felt, 0.0, 1.0)
    assert learning.end_trial(0.0)[0] is False  # a novice that does not learn
    learning.hand()
    part = felt.t <= felt.t[0] + 0.4 * own.duration  # guided through 40 % of its plan only
    feel_path(learning, Trajectory(felt.t[part], felt.pos[part]), 0.0, 1.0)
    learned, seconds = learning.end_trial(0.5)
    assert not learned and seconds == pytest.approx(0.4 * own.duration, abs=2e-3)
    # Guided, from elsewhere: the reach before the letter is not part of what is learned,
    # the letter's end, where the hand agrees with the field (no force), is.
    start = own.pos[0] + np.array([0.03, 0.0, 0.01])
    hand = learning.hand(start)
    assert hand.letter_start > 0.3 and hand.duration == pytest.approx(
        hand.letter_start + own.duration, abs=1e-9)
    learning.feel(0.1, start, np.ones(3))  # during the reach
    feel_path(learning, felt, hand.letter_start, 1.0)
    learning.feel(hand.letter_start + felt.duration + 0.2, felt.pos[-1], np.zeros(3))
    learning.feel(hand.letter_start + 2.0 * own.duration + 0.01, start, np.ones(3))  # too late
    learned, seconds = learning.end_trial(0.5)
    felt = Trajectory(np.append(felt.t, felt.t[-1] + 0.2), np.vstack([felt.pos, felt.pos[-1]]))
    assert learned and seconds == pytest.approx(felt.duration, abs=1e-9)
    assert learning.trials == 1
    plan = learning.plan
    assert plan.duration == pytest.approx(0.5 * (own.duration + felt.duration), abs=2e-3)
    # What it felt while it rested before writing counts as a rest where its writing began.
    onset = np.searchsorted(felt.t - felt.t[0] + hand.letter_start, hand.writing_onset)
    np.testing.assert_allclose(plan.pos[0], 0.5 * (own.pos[0] + felt.pos[onset]), atol=1e-9)
    np.testing.assert_allclose(plan.pos[-1], 0.5 * (own.pos[-1] + felt.pos[-1]), atol=1e-9)
    assert learning.hand().duration == pytest.approx(plan.duration, abs=1e-9)
    assert learning.end_trial(0.5) == (False, 0.0)  # a trial that felt nothing


def test_a_forgotten_trial_leaves_the_novice_as_it_began_that_trial() -> None:
    learning = NoviceLearning('3', 1)
    own = learning.plan
    felt = expert_trajectory('3', 0, rate_hz=1000.0)
    learning.hand()
    feel_path(learning, felt, 0.0, 1.0)
    assert learning.end_trial(0.5)[0]
    lesson = learning.plan
    assert learning.forget_trial() is True
    assert learning.plan is own and learning.trials == 0
    assert learning.forget_trial() is False and learning.plan is own
    # The repeated trial teaches what the lost one did; an unguided trial after it, lost
    # too, takes nothing of that lesson with it.
    learning.hand()
    feel_path(learning, felt, 0.0, 1.0)
    assert learning.end_trial(0.5)[0]
    np.testing.assert_array_equal(learning.plan.pos, lesson.pos)
    learning.hand()
    feel_path(learning, felt, 0.0, 0.0)
    assert learning.end_trial(0.5)[0] is False
    assert learning.forget_trial() is False
    assert learning.trials == 1
    np.testing.assert_array_equal(learning.plan.pos, lesson.pos)
    # what the forgotten trial felt so far is dropped: it teaches nothing when it ends
    learning.hand()
    feel_path(learning, felt, 0.0, 1.0)
    assert learning.forget_trial() is False
    assert learning.end_trial(0.5) == (False, 0.0)


def test_a_hand_led_to_the_start_while_resting_learns_the_start_not_the_move() -> None:
    learning = NoviceLearning('b', 1)
    own = learning.plan
    hand = learning.hand()
    shift = np.array([0.003, -0.001, 0.0])  # the field's start, 3 mm from the hand's own
    for t, pos in zip(own.t, own.pos):
        # led to the start 0.1 s into its rest, then along its own letter, shifted
        pulled = min(max((t - 0.1) / 0.1, 0.0), 1.0) if t < hand.writing_onset else 1.0
        learning.feel(t, pos + pulled * shift, np.array([1.0, 0.0, 0.0]))
    assert learning.end_trial(0.5)[0]
    plan = learning.plan
    onset = np.searchsorted(own.t, hand.writing_onset)  # (its rest has a tremor)
    np.testing.assert_allclose(plan.pos[0], 0.5 * (own.pos[0] + own.pos[onset] + shift),
                               atol=1e-9)
    np.testing.assert_allclose(plan.pos[-1], own.pos[-1] + 0.5 * shift, atol=1e-9)
    # its rest before writing stays a rest as long as before: no move at its head
    assert NoviceHand('b', 1, plan=plan).writing_onset == pytest.approx(hand.writing_onset,
                                                                        abs=5e-3)


def test_the_reach_is_not_the_letter_for_either_hand() -> None:
    start = np.array([0.03, -0.04, 0.02])
    for hand, letter in ((ExpertHand('3', 1, start=start), ExpertHand('3', 1)),
                         (NoviceHand('3', 1, start=start), NoviceHand('3', 1))):
        assert letter.letter_start == 0.0
        assert hand.letter_start == pytest.approx(hand.duration - letter.duration, abs=1e-9)
        assert hand.writing_onset == pytest.approx(hand.letter_start + letter.writing_onset,
                                                   abs=1e-9)
