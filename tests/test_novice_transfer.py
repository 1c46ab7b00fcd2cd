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
from guidance.renderer import ForceRenderer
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


def test_a_guided_trial_with_a_lead_out_holds_the_end_of_the_letter_at_rest(monkeypatch):
    full = expert_trajectory('b', 1).shifted_to_zero()
    target = full[0:int(np.argmax(full.t > 1.6))]  # cut mid-stroke: it ends at 62 mm/s
    setpoints = []
    update = ForceRenderer.update_setpoint

    def recorded(self, t, pos, vel):
        setpoints.append((t, np.array(pos), np.array(vel)))
        return update(self, t, pos, vel)

    monkeypatch.setattr(ForceRenderer, 'update_setpoint', recorded)
    plain = run_trial(NoviceHand('b', 1), target).trajectory
    setpoints.clear()
    held = run_trial(NoviceHand('b', 1), target, lead_out=GUIDED_LEAD_OUT_S).trajectory
    assert held.duration == pytest.approx(plain.duration + GUIDED_LEAD_OUT_S, abs=1e-9)
    np.testing.assert_array_equal(held.pos[:len(plain)], plain.pos)  # the same trial till then
    after = [(p, v) for t, p, v in setpoints if t > target.duration]
    assert len(after) == 9  # at 100 Hz after the end (1.61-1.69 s): the end, at rest
    for pos, vel in after:
        np.testing.assert_array_equal(pos, target.pos[-1])
        np.testing.assert_array_equal(vel, np.zeros(3))
    session = training_session('b', target, trials=1, seed=1, lead_out=GUIDED_LEAD_OUT_S)
    assert session['guided'][0].trajectory.duration == pytest.approx(held.duration, abs=1e-9)
    with pytest.raises(ValueError, match='lead_out'):
        run_trial(NoviceHand('b', 1), target, lead_out=-0.1)
