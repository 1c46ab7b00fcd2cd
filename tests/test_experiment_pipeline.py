"""Headless integration test: a reduced run of the main job (letter '3', SVR, one demo)."""

import json
import subprocess

import numpy as np
import pytest

from lcss_eval.metrics import score
from lcss_eval.trajectory_io import load_as_scored
from tests.ros_harness import executable


@pytest.fixture(scope='module')
def reduced_run(tmp_path_factory):
    """Run ``skill_experiment --letters 3 --learners svr --quick`` once; its output.

    ``--quick``: one demo, no without-time ablation, one trial of learning over trials.
    """
    out = tmp_path_factory.mktemp('experiment') / 'out'
    done = subprocess.run(
        [executable('skill_experiment'), '--letters', '3', '--learners', 'svr', '--quick',
         '--out', str(out)], capture_output=True, text=True, timeout=420,
        stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    return out, done.stdout, json.loads((out / 'report.json').read_text())


@pytest.mark.ros
@pytest.mark.slow
def test_reduced_experiment_writes_a_consistent_report(reduced_run):
    out, stdout, report = reduced_run
    assert 'Table III' in stdout
    svr = report['letters']['3']['learners']['svr']
    for key in ('lcss_5', 'lcss_2_5', 'dtw', 'frechet', 'endpoint_error_m', 'train_s',
                'model_bytes', 'novice_unguided', 'novice_guided'):
        assert key in svr, key
    assert svr['model_bytes'] > 0 and svr['train_s'] > 0
    # the haptic loop's two halves of delay in the guided trial (ms)
    for key in ('force_age_ms', 'pose_age_ms'):
        ages = svr['novice_guided'][key]
        assert ages['ticks'] > 100 and 0.0 < ages['p50'] <= ages['p99'] <= ages['max'], ages
    # every number is recomputable from the saved trajectories
    traj = out / 'trajectories'
    for role, scores in (('robot_svr', svr), ('novice_unguided', svr['novice_unguided']),
                         ('novice_guided_svr', svr['novice_guided'])):
        with np.load(traj / '3_expert.npz') as e, np.load(traj / f'3_{role}.npz') as r:
            again = score((e['t'], e['xyz']), (r['t'], r['xyz']))
        for key in ('lcss_5', 'lcss_2_5', 'frechet', 'endpoint_error_m'):
            assert again[key] == pytest.approx(scores[key], abs=1e-9), (role, key)
        assert 0.0 <= scores['lcss_2_5'] <= 1.0 and 0.0 <= scores['lcss_5'] <= 1.0
    assert (out / 'report.md').read_text().count('| 3 |') >= 3
    assert (out / 'figures' / 'letter_3.png').stat().st_size > 1000


@pytest.mark.ros
@pytest.mark.slow
def test_reduced_experiment_robot_writes_the_letter(reduced_run):
    svr = reduced_run[2]['letters']['3']['learners']['svr']
    # The SVR skill writes '3' at 96-99 % LCSS through the graph (the main job); the bound
    # leaves room for a loaded CI machine and guards the pipeline, which scored 1-30 % while
    # broken, and the end point.
    assert svr['lcss_5'] >= 0.8, svr
    assert svr['endpoint_error_m'] < 0.003, svr


@pytest.mark.ros
@pytest.mark.slow
def test_reduced_experiment_guidance_moves_the_novice_toward_the_expert(reduced_run):
    svr = reduced_run[2]['letters']['3']['learners']['svr']
    unguided, guided = svr['novice_unguided']['lcss_5'], svr['novice_guided']['lcss_5']
    # measured 40-46 % unguided (its own plan, 40 % slower; scored from the writing onset) and
    # 87-94 % guided in the main job
    assert guided >= 0.6 and guided >= unguided + 0.25, (unguided, guided)
    # The guiding skill holds its start first (GUIDED_LEAD_IN_S), and the field leads the
    # resting hand there: the guided writing began 0.13-0.22 mm from the expert's start in
    # the main job, the unguided 0.6-3.0 mm (1.7-3.0 mm guided before the lead-in).
    traj = reduced_run[0] / 'trajectories'
    expert_path = load_as_scored(traj / '3_expert.npz')[1]
    guided_path = load_as_scored(traj / '3_novice_guided_svr.npz')[1]
    assert np.linalg.norm(guided_path[0] - expert_path[0]) < 0.0005


@pytest.mark.ros
@pytest.mark.slow
def test_reduced_experiment_novice_learns_from_guidance(reduced_run):
    letter = reduced_run[2]['letters']['3']
    session = letter['novice_training']
    assert session['skill'] == 'svr' and len(session['trials']) == 1  # --quick: one trial
    trial = session['trials'][0]
    assert trial['guided']['trials_learned'] == 0
    assert trial['unguided_after']['trials_learned'] == 1
    assert trial['guided']['learned'] and not trial['unguided_after']['learned']
    before = letter['learners']['svr']['novice_unguided']['lcss_5']
    after = trial['unguided_after']['lcss_5']
    # measured 45.3 -> 76.1 % after one guided trial at learning rate 0.5
    assert after >= before + 0.1, (before, after)
    assert '| trial 1: guided / unguided after |' in reduced_run[1]
    # each guided trial keeps its own guidance centre (the training trial's once overwrote
    # the guided trial's, which the guidance figure then drew)
    traj = reduced_run[0] / 'trajectories'
    with np.load(traj / '3_novice_guided_svr_target.npz') as guided, \
            np.load(traj / '3_novice_training_1_guided_target.npz') as training:
        assert len(guided['t']) > 100 and len(training['t']) > 100
        assert not np.array_equal(guided['xyz'], training['xyz'])
