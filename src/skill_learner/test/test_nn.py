"""NNSkill: batched paper networks reach a low error, are deterministic and round-trip."""

import numpy as np
import pytest
import torch

from skill_learner.nn import WEIGHTS, NNSkill


@pytest.fixture(scope='module')
def fitted(demo_3):
    return NNSkill(max_iter=800, error_limit=0.0, seed=3).fit([demo_3])


def test_nn_learns_the_letter(fitted):
    assert fitted.hidden_ and all(h in (4, 8, 12, 16) for h in fitted.hidden_)
    # RMS error as a fraction of the scaled target range, per axis, on held-out samples.
    assert max(fitted.val_error_) < 0.1  # predicting the mean gives about 0.3
    # in m/s over the augmented set: the 5 % limit is an RMS of 5 % of the target span
    span = fitted.scaler_y_.data_max_ - fitted.scaler_y_.data_min_
    assert fitted.train_rmse_ < 0.1 * span.max()
    assert len(fitted.candidates_) == 12


def test_nn_is_deterministic(demo_3, fitted):
    again = NNSkill(max_iter=800, error_limit=0.0, seed=3).fit([demo_3])
    assert np.array_equal(again.w1_, fitted.w1_) and np.array_equal(again.b2_, fitted.b2_)


def test_error_limit_stops_early(demo_3):
    loose = NNSkill(max_iter=800, error_limit=0.3, seed=3).fit([demo_3])
    assert all(c['iterations'] < 800 for c in loose.candidates_)
    assert all(c['train_error'] <= 0.3 for c in loose.candidates_)


def test_patience_stops_the_candidates_left_behind(demo_3):
    model = NNSkill(max_iter=400, error_limit=0.08, patience=50, seed=3).fit([demo_3])
    for axis in 'xyz':
        its = [c['iterations'] for c in model.candidates_ if c['axis'] == axis]
        reached = [c['iterations'] for c in model.candidates_
                   if c['axis'] == axis and c['train_error'] <= 0.08]
        assert reached, axis  # some candidate of each axis reaches the limit
        assert max(its) <= min(reached) + 50


def test_nn_save_load_round_trip(tmp_path, fitted):
    meta = fitted.save(tmp_path)
    state = torch.load(tmp_path / WEIGHTS, weights_only=True)
    assert [int(h) for h in state['hidden']] == fitted.hidden_
    loaded = NNSkill.load(tmp_path)
    X = fitted.scaler_x_.inverse_transform(np.random.default_rng(0).uniform(-1, 1, (20, 7)))
    assert np.allclose(loaded.predict(X), fitted.predict(X), atol=1e-5)
    assert meta['model_bytes'] == (tmp_path / WEIGHTS).stat().st_size
    assert meta['model_bytes'] < 4096


def test_weights_that_do_not_fit_the_hidden_sizes_are_refused(tmp_path, fitted):
    fitted.save(tmp_path)
    state = torch.load(tmp_path / WEIGHTS, weights_only=True)
    state['params'] = state['params'][:-1]
    torch.save(state, tmp_path / WEIGHTS)
    with pytest.raises(ValueError, match='parameters'):
        NNSkill.load(tmp_path)


def test_weights_of_another_layout_are_refused(tmp_path, fitted):
    fitted.save(tmp_path)
    torch.save({'w1': torch.zeros(7, 4), 'hidden': torch.tensor([4])}, tmp_path / WEIGHTS)
    with pytest.raises(ValueError, match='packed'):
        NNSkill.load(tmp_path)
