"""Skill end, policy step and the atomic model store (closed-loop quality: tests/)."""

import json

import numpy as np
import pytest

from skill_learner.model_store import (
    load_model,
    model_dir,
    read_metadata,
    save_model,
    train_and_store,
)
from skill_learner.policy import SkillPolicy, rollout
from skill_learner.svr import SVRSkill


@pytest.fixture(scope='module')
def svr_3(demo_3):
    return SVRSkill(path_stride=4, aug_samples=60, folds=3, n_jobs=2).fit([demo_3])


def test_rollout_ends_near_the_end_from_perturbed_starts(svr_3):
    policy = SkillPolicy(svr_3)
    rng = np.random.default_rng(7)
    for _ in range(4):
        d = rng.normal(size=3)
        traj = rollout(policy, svr_3.start_ + d / np.linalg.norm(d) * 0.1 * svr_3.size_)
        assert traj.duration <= policy.duration + 0.011
        assert np.linalg.norm(traj.pos[-1] - svr_3.end_) < 0.002


def test_rollout_stops_a_field_that_leaves_the_letter(svr_3):
    policy = SkillPolicy(svr_3)
    far = policy.region[1] + 0.01
    assert policy.off_course(far) and not policy.off_course(svr_3.start_)
    traj = rollout(policy, far)
    assert len(traj) == 1


def test_rollout_stays_at_the_end_after_the_skill(svr_3):
    policy = SkillPolicy(svr_3)
    traj = rollout(policy, svr_3.start_, np.zeros(3), horizon_s=policy.duration + 1.0)
    after = traj.pos[traj.t >= policy.duration]
    assert np.max(np.linalg.norm(after - svr_3.end_, axis=1)) < 0.002


def test_step_handles_scaling(svr_3):
    policy = SkillPolicy(svr_3)
    x = np.concatenate([svr_3.start_, np.zeros(3), [0.0]])
    assert np.allclose(policy.step(svr_3.start_, np.zeros(3), 0.0), svr_3.predict(x)[0])


def test_store_replaces_atomically_and_keeps_the_old_model(tmp_path, demo_3, svr_3):
    path, meta = save_model(svr_3, tmp_path, '3')
    assert path == model_dir(tmp_path, '3', 'svr', True) == tmp_path / '3' / 'svr'
    stored = read_metadata(path)
    for key in ('learner', 'params', 'best', 'scaler_x', 'data_sha256', 'training_time_s',
                'cv_error', 'model_bytes'):
        assert key in stored
    before = {p.name: p.read_bytes() for p in path.iterdir()}
    with pytest.raises(ValueError, match='NaN'):
        train_and_store(SVRSkill(), [_nan_demo(demo_3)], tmp_path, '3')
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before

    class Broken(SVRSkill):
        def _save_model(self, directory):
            (directory / 'axis_x.model').write_text('partial')
            raise OSError('disk full')

    broken = Broken.__new__(Broken)
    broken.__dict__.update(svr_3.__dict__)
    with pytest.raises(OSError, match='disk full'):
        save_model(broken, tmp_path, '3')
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before
    assert sorted(p.name for p in path.parent.iterdir()) == ['svr']
    loaded = load_model(path)
    X = np.concatenate([svr_3.start_, np.zeros(3), [0.5]])
    assert np.allclose(loaded.predict(X), svr_3.predict_libsvm(X), atol=1e-9)
    assert json.loads((path / 'metadata.json').read_text())['skill'] == '3'


def _nan_demo(demo):
    class Raw:
        t = demo.t
        pos = demo.pos.copy()
    Raw.pos[10, 0] = np.nan
    return Raw


def test_store_rejects_bad_names(tmp_path, svr_3):
    with pytest.raises(ValueError, match='skill name'):
        model_dir(tmp_path, '../x', 'svr', True)
    with pytest.raises(ValueError, match='unknown learner'):
        model_dir(tmp_path, '3', 'knn', True)


def test_a_model_of_another_version_is_refused_by_name(tmp_path, svr_3):
    path, _ = save_model(svr_3, tmp_path, '3')
    meta = read_metadata(path)
    meta['params']['sv_digits'] = 6  # a storage setting this version no longer has
    (path / 'metadata.json').write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"another version.*'sv_digits'"):
        load_model(path)
