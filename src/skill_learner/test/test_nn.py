"""NNSkill: batched paper networks reach a low error, are deterministic and round-trip."""

import json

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
    # in m/s over the augmented set: an error limit e is an RMS of e times the target span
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
    # the fitted model holds the half-precision weights it saves: exactly the loaded model
    assert state['params'].dtype == torch.float16 and loaded.weight_dtype == 'float16'
    np.testing.assert_array_equal(loaded.predict(X), fitted.predict(X))
    assert meta['model_bytes'] == (tmp_path / WEIGHTS).stat().st_size
    # 4 bytes per float32 parameter, 2 per float16 one, plus about 0.5 kB of pickle framing
    units = sum(fitted.hidden_)
    assert meta['model_bytes'] < 2 * (9 * units + 3) + 600


def test_half_precision_moves_the_predictions_little_and_old_models_load(tmp_path, demo_3):
    wide = NNSkill(max_iter=800, error_limit=0.0, seed=3, weight_dtype='float32').fit([demo_3])
    half = NNSkill(max_iter=800, error_limit=0.0, seed=3).fit([demo_3])
    assert half.hidden_ == wide.hidden_
    Xs = np.random.default_rng(1).uniform(-1, 1, (2000, 7))
    change = np.abs(half._predict_scaled(Xs) - wide._predict_scaled(Xs)).max()
    assert 0.0 < change < 0.005  # of the scaled target range [-1, 1]; measured 0.2-0.3 %
    wide_meta = wide.save(tmp_path / 'wide')
    half_meta = half.save(tmp_path / 'half')
    assert half_meta['model_bytes'] < 0.65 * wide_meta['model_bytes']
    # a model saved before half precision (float32, no weight_dtype) loads as it was saved
    meta_path = tmp_path / 'wide' / 'metadata.json'
    meta = json.loads(meta_path.read_text())
    del meta['params']['weight_dtype']
    meta_path.write_text(json.dumps(meta))
    old = NNSkill.load(tmp_path / 'wide')
    assert old.weight_dtype == 'float32'
    np.testing.assert_array_equal(old._predict_scaled(Xs), wide._predict_scaled(Xs))
    with pytest.raises(ValueError, match='weight_dtype'):
        NNSkill(weight_dtype='int8').fit([demo_3])
    with pytest.raises(ValueError, match='exceed the range of float16'):
        half._stored(np.array([1.0, 7e4]))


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
