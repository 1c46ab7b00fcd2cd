"""Skill transfer to the simulated novice: LCSS against the expert, unguided vs guided.

Default protocol of lcss_eval.metrics.score: per-axis threshold 5 % of the expert's range
(floor 1 mm), time window 5 % of the length, normalised by the shorter sequence.
"""

from dataclasses import replace
import importlib.util
import json
from pathlib import Path
import sys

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
from haptic_teleop.workspace import default_map
from lcss_eval.metrics import score
from lcss_eval.trajectory_io import save_npz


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


def test_a_late_force_reaches_the_stylus_late_and_a_writing_surface_holds_it_up(monkeypatch):
    target = expert_trajectory('3', 1)
    renderer_forces = []
    tick = ForceRenderer.tick

    def recorded(self, now, dt):
        renderer_forces.append(tick(self, now, dt))
        return renderer_forces[-1]

    monkeypatch.setattr(ForceRenderer, 'tick', recorded)
    late = run_trial(NoviceHand('3', 1), target, force_delay=7)
    ticks = len(renderer_forces)
    np.testing.assert_array_equal(late.force[:7], np.zeros((7, 3)))
    np.testing.assert_array_equal(late.force[7:ticks], renderer_forces[:ticks - 7])
    with pytest.raises(ValueError, match='force_delay'):
        run_trial(NoviceHand('3', 1), target, force_delay=-1)
    free = run_trial(NoviceHand('3', 1), target).trajectory
    held = run_trial(NoviceHand('3', 1), target, writing_surface=True).trajectory
    assert free.pos[:, 2].min() < -0.0004  # the novice presses the pen into the paper
    assert held.pos[:, 2].min() == 0.0


def test_the_guided_novice_sensed_as_the_graph_senses_it_oscillates_once_the_loop_is_8_ms_late():
    expert = expert_trajectory('3', 0)
    target = expert_trajectory('3', 1)
    before = replace(TRIAL_CONFIG, damping=8.0, pose_extrapolation=0.02)  # the field until now

    def guided(config, pose_delay, force_delay):
        return score(expert, run_trial(NoviceHand('3', 0), target, config, device_rate=500.0,
                                       pose_delay=pose_delay, force_delay=force_delay
                                       ).trajectory)['lcss_5']

    study = {delays: guided(TRIAL_CONFIG, *delays) for delays in ((2, 2), (2, 5), (4, 3), (2, 6))}
    assert study[2, 2] >= 0.90
    assert min(study[2, 5], study[4, 3]) >= study[2, 2] - 0.02  # 7 ms in all, either way
    assert study[2, 6] < 0.75
    assert max(guided(before, 2, 5), guided(before, 4, 3)) < 0.75
    # the pose's extrapolation alone: 4 ms of it at 700 N/m is a late damper of 2.8 N s/m more
    assert guided(replace(TRIAL_CONFIG, pose_extrapolation=0.02), 4, 3) < 0.75


def test_poses_at_the_device_rate_reach_the_field_late_and_differentiated(monkeypatch):
    target = expert_trajectory('3', 1)
    ticks, samples = [], []  # the renderer's ticks; (ticks before it, stamp, pose, velocity)
    update, tick = ForceRenderer.update_device, ForceRenderer.tick

    def recorded_sample(self, t, pos, vel):
        samples.append((len(ticks), t, np.array(pos), np.array(vel)))
        return update(self, t, pos, vel)

    def counted_tick(self, now, dt):
        ticks.append(now)
        return tick(self, now, dt)

    monkeypatch.setattr(ForceRenderer, 'update_device', recorded_sample)
    monkeypatch.setattr(ForceRenderer, 'tick', counted_tick)
    stylus = run_trial(NoviceHand('3', 0), target, device_rate=500.0, pose_delay=3).trajectory
    stamps = np.array([stamp for _, stamp, _, _ in samples])
    np.testing.assert_allclose(np.diff(stamps), 0.002)  # every 2nd tick's pose
    np.testing.assert_allclose([ticks[k] for k, *_ in samples], stamps + 0.003)  # 3 ticks late
    sampled = np.round(stamps * 1000).astype(int)
    np.testing.assert_array_equal([pos for *_, pos, _ in samples], stylus.pos[sampled])
    velocity = np.array([vel for *_, vel in samples])
    np.testing.assert_array_equal(velocity[0], np.zeros(3))  # the first pose: at rest
    np.testing.assert_allclose(velocity[1:], np.diff(stylus.pos[sampled], axis=0) / 0.002)
    assert score(expert_trajectory('3', 0), stylus)['lcss_5'] >= 0.90
    with pytest.raises(ValueError, match='device_rate'):
        run_trial(NoviceHand('3', 0), target, device_rate=-500.0)
    with pytest.raises(ValueError, match='pose_delay'):
        run_trial(NoviceHand('3', 0), target, pose_delay=-1)


def test_replay_guided_replays_a_saved_guided_trial(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location(
        'replay_guided', Path(__file__).parents[1] / 'scripts' / 'replay_guided.py')
    replay_guided = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, 'replay_guided', replay_guided)  # its pool's workers
    spec.loader.exec_module(replay_guided)
    wmap = default_map()
    saved = tmp_path / 'run' / 'trajectories'
    for role, demo in (('expert', 0), ('novice_guided_nn_target', 1), ('novice_guided_nn', 0)):
        path = expert_trajectory('3', demo, rate_hz=100.0)
        save_npz(saved / f'3_{role}.npz', 1000.0 + path.t,
                 np.array([wmap.to_robot(p) for p in path.pos]))
    assert replay_guided.guided_trials([tmp_path / 'run']) == [(tmp_path / 'run', '3', 'nn')]
    assert replay_guided.main([str(tmp_path / 'run'), '--force-delay', '2', '10',
                               '--out', str(tmp_path / 'out')]) == 0
    result = json.loads((tmp_path / 'out' / 'replay_guided.json').read_text())
    assert result['recorded']['3 nn']['mean'] == 100.0  # the saved writing: the expert's own
    assert result['replayed']['2 ms']['3 nn']['mean'] >= 90.0  # the novice led along it
    assert result['replayed']['10 ms']['3 nn']['mean'] < 75.0
    assert replay_guided.main([str(tmp_path / 'run'), '--device-rate', '500', '--pose-delay',
                               '2', '--force-delay', '6', '--out', str(tmp_path / 'out')]) == 0
    result = json.loads((tmp_path / 'out' / 'replay_guided.json').read_text())
    assert (result['device_rate_hz'], result['pose_delay_ms']) == (500.0, 2.0)
    assert result['replayed']['6 ms']['3 nn']['mean'] < 75.0  # sensed as the graph: 8 ms in all
    with pytest.raises(SystemExit):
        replay_guided.main([str(tmp_path / 'run'), '--set', 'mode=off'])
    with pytest.raises(SystemExit):
        replay_guided.main([str(tmp_path / 'run'), '--device-rate', '2000'])


def test_a_target_that_starts_after_the_hand_leaves_the_field_without_force_until_then(
        monkeypatch):
    target = expert_trajectory('3', 1).shifted_to_zero()
    first = []
    update = ForceRenderer.update_setpoint

    def recorded(self, t, pos, vel):
        first.append(t)
        return update(self, t, pos, vel)

    monkeypatch.setattr(ForceRenderer, 'update_setpoint', recorded)
    record = run_trial(NoviceHand('3', 1), target, target_at=0.5)
    assert first[0] == pytest.approx(0.5)
    assert record.trajectory.duration == pytest.approx(0.5 + target.duration, abs=1e-9)
    np.testing.assert_array_equal(record.force[:500], np.zeros((500, 3)))
    assert np.linalg.norm(record.force[500:], axis=1).max() > 0.5
    with pytest.raises(ValueError, match='target_at'):
        run_trial(NoviceHand('3', 1), target, target_at=-1.0)
