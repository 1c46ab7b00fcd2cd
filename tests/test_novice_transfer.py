"""Skill transfer to the simulated novice: LCSS against the expert, unguided vs guided.

Default protocol of lcss_eval.metrics.score: per-axis threshold 5 % of the expert's range
(floor 1 mm), time window 5 % of the length, normalised by the shorter sequence.
"""

import numpy as np
import pytest

from guidance.novice_trial import (
    GUIDED_LEAD_OUT_S,
    TRIAL_CONFIG,
    novice_trial,
    run_trial,
    training_session,
)
from haptic_teleop.hands import NoviceHand
from haptic_teleop.handwriting import expert_trajectory
from lcss_eval.metrics import score


@pytest.mark.parametrize('text', ['3', 'b'])
def test_guided_novice_reaches_90_percent_and_25_points_above_unguided(text):
    expert = expert_trajectory(text, 0)
    target = expert_trajectory(text, 1)  # another demo of the expert as the guidance path
    unguided = score(expert, novice_trial(text, 0))['lcss_5']
    record = run_trial(NoviceHand(text, 0), target)
    guided = score(expert, record.trajectory)['lcss_5']
    assert guided >= 0.90
    assert guided - unguided >= 0.25
    assert record.peak_force <= TRIAL_CONFIG.force_limit


def test_novice_improves_over_trials():
    expert = expert_trajectory('3', 0)
    session = training_session('3', expert, trials=2, alpha=0.3)
    scores = [score(expert, r.trajectory)['lcss_5'] for r in session['unguided']]
    assert len(scores) == 3
    assert scores[1] > scores[0] + 0.1
    assert scores[2] >= scores[1]
    assert all(r.peak_force <= 3.3 for r in session['guided'])
    assert np.isfinite(session['guided'][0].force).all()


def test_a_guided_trial_with_a_lead_out_holds_the_end_of_the_letter_at_rest():
    target = expert_trajectory('b', 1).shifted_to_zero()
    plain = run_trial(NoviceHand('b', 1), target).trajectory
    held = run_trial(NoviceHand('b', 1), target, lead_out=GUIDED_LEAD_OUT_S).trajectory
    assert held.duration == pytest.approx(plain.duration + GUIDED_LEAD_OUT_S, abs=1e-9)
    # the same trial up to the target's end; then the hand settles toward the held end
    np.testing.assert_array_equal(held.pos[:len(plain)], plain.pos)
    before = np.linalg.norm(plain.pos[-1] - target.pos[-1])
    after = np.linalg.norm(held.pos[-1] - target.pos[-1])
    assert after < before and np.linalg.norm(held.vel[-1]) < np.linalg.norm(plain.vel[-1])
    with pytest.raises(ValueError, match='lead_out'):
        run_trial(NoviceHand('b', 1), target, lead_out=-0.1)
