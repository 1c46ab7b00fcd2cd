"""Report tables and figures, and the lcss_score command line, on synthetic letters."""

import json
import subprocess
import sys

import numpy as np
import pytest

from lcss_eval import report as rep
from lcss_eval.metrics import score
from lcss_eval.trajectory_io import load_trajectory, save_npz


def synthetic_letter(offset=0.0, n=300):
    t = np.linspace(0.0, 3.0, n)
    xyz = np.column_stack([0.3 + 0.02 * np.sin(2 * t) + offset, 0.02 * np.cos(3 * t),
                           0.001 + 0 * t])
    return t, xyz


def synthetic_report(tmp_path):
    traj = tmp_path / 'trajectories'
    te, xe = synthetic_letter()
    save_npz(traj / '3_expert.npz', te, xe)
    save_npz(traj / '3_novice_guided_nn_target.npz', te, xe)
    save_npz(traj / '3_novice_guided_nn.npz', *synthetic_letter(0.001))
    entries = {}
    for learner, offset in (('nn', 0.0005), ('svr', 0.004)):
        t, xyz = synthetic_letter(offset)
        save_npz(traj / f'3_robot_{learner}.npz', t, xyz)
        entries[learner] = dict(score((te, xe), (t, xyz)), duration_s=3.0, train_s=1.5,
                                model_bytes=2253, novice_unguided=score((te, xe), (t, xyz)),
                                novice_guided=score((te, xe), (te, xe)),
                                no_time=dict(score((te, xe), (t, xyz)), duration_s=3.0,
                                             stopped=True))
    return {'letters': {'3': {'expert': {'demos': 1, 'raw_bytes': 27648, 'duration_s': 3.0},
                              'learners': entries}}, 'notes': ['synthetic']}


def test_tables_hold_ours_beside_the_paper(tmp_path):
    text = rep.tables_markdown(synthetic_report(tmp_path))
    assert '| 3 | 2.2 | 2 | 2.2 | 17 | 27.0 | 27 |' in text  # 2253 bytes: 2.3 kB of 1000
    assert '| 3 | 100.0 |' in text and '| 65.7 |' in text and '| 87.7 |' in text
    assert '| 3 | NN | 100.0 | 100.0 | +0.0 |' in text  # unguided = the 0.5 mm copy
    assert 'SVR paper' in text
    data = synthetic_report(tmp_path)
    del data['letters']['3']['learners']['nn']
    only_svr = rep.tables_markdown(data)
    assert '| 3 | n/a | n/a | 65.7 |' in only_svr  # NN not run: ours n/a, the paper's 65.7


def with_training(data: dict) -> dict:
    """Add a two-trial learning session of the novice on '3', guided by the SVR, to ``data``."""
    data['letters']['3']['learners']['svr']['novice_unguided'] = {'lcss_5': 0.423}
    data['letters']['3']['novice_training'] = {
        'skill': 'svr', 'learning_rate': 0.5,
        'trials': [{'guided': {'lcss_5': g}, 'unguided_after': {'lcss_5': u}}
                   for g, u in ((0.91, 0.857), (0.935, 0.9))]}
    return data


def test_training_table_holds_each_trial_and_the_gain(tmp_path):
    text = rep.tables_markdown(with_training(synthetic_report(tmp_path)))
    assert ('| letter | guiding skill | learning rate | unguided before | trial 1: guided / '
            'unguided after | trial 2: guided / unguided after | unguided gain |') in text
    assert '| 3 | SVR | 0.5 | 42.3 | 91.0 / 85.7 | 93.5 / 90.0 | +47.7 |' in text
    assert 'learning over trials' not in rep.tables_markdown(synthetic_report(tmp_path))


def test_write_report_files(tmp_path):
    data = with_training(synthetic_report(tmp_path))
    written = rep.write_report(data, tmp_path)
    names = {p.name for p in written}
    assert {'report.json', 'report.md', 'letter_3.png', 'table1_model_size.png',
            'table2_training_time.png', 'guidance_3_nn.png', 'novice_training.png'} <= names
    assert 'guidance_3_svr.png' not in names  # no guidance target saved for SVR
    assert json.loads((tmp_path / 'report.json').read_text()) == json.loads(json.dumps(data))
    assert all(p.stat().st_size > 1000 for p in written)
    assert '![letter_3](figures/letter_3.png)' in (tmp_path / 'report.md').read_text()


def test_npz_round_trip_and_bad_file(tmp_path):
    t, xyz = synthetic_letter()
    save_npz(tmp_path / 'a.npz', t, xyz)
    t2, xyz2 = load_trajectory(tmp_path / 'a.npz')
    np.testing.assert_array_equal(xyz, xyz2)
    np.savez(tmp_path / 'bad.npz', time=t)
    with pytest.raises(ValueError, match='needs arrays t and xyz'):
        load_trajectory(tmp_path / 'bad.npz')


def run_cli(*args):
    return subprocess.run([sys.executable, '-m', 'lcss_eval.cli', *args], capture_output=True,
                          text=True, timeout=60)


def test_lcss_score_cli(tmp_path):
    save_npz(tmp_path / 'e.npz', *synthetic_letter())
    save_npz(tmp_path / 'c.npz', *synthetic_letter(0.0015))
    done = run_cli('--expert', str(tmp_path / 'e.npz'), '--candidate', str(tmp_path / 'c.npz'),
                   '--json')
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result['endpoint_error_m'] == pytest.approx(0.0015)
    assert result['lcss_5'] > 0.9
    text = run_cli('--expert', str(tmp_path / 'e.npz'), '--candidate', str(tmp_path / 'c.npz'))
    assert 'end-point error   1.50 mm' in text.stdout
    t, xyz = synthetic_letter(n=301)  # at 100 Hz, as the score resamples
    save_npz(tmp_path / 'e100.npz', t, xyz)
    xyz[100:110, 2] += 0.003  # 3 mm above the letter for 0.1 s, 1 s after the writing began
    save_npz(tmp_path / 'lifted.npz', t, xyz)
    pair = ('--expert', str(tmp_path / 'e100.npz'), '--candidate', str(tmp_path / 'lifted.npz'))
    where = run_cli(*pair, '--where').stdout.splitlines()[-1]
    assert where.startswith('unmatched (5 %) 10 samples, among the '), where
    assert where.endswith(' s after the writing began: every longest common subsequence holds '
                          'the others'), where
    both = json.loads(run_cli(*pair, '--where', '--json').stdout)
    assert both['unmatched_5'] == 10 and round(both['lcss_5'] * 301) == 301 - 10
    assert set(range(100, 110)) <= set(both['unmatched_5_among'])
    missing = run_cli('--expert', str(tmp_path / 'nope.npz'), '--candidate', 'x.npz')
    assert missing.returncode == 1 and 'no such trajectory' in missing.stderr
    assert run_cli('--help').returncode == 0
