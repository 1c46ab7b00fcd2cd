"""SVRSkill: numpy kernel expansion equals LIBSVM, fast search close to exhaustive, files."""

import json
from types import SimpleNamespace

from libsvm.svmutil import svm_load_model
import numpy as np
import pytest

from skill_learner.dataset import build_dataset
from skill_learner.svr import SVRSkill, fixed_point


@pytest.fixture(scope='module')
def fitted(demo_3):
    return SVRSkill(path_stride=4, aug_samples=60, folds=3, n_jobs=1, seed=2).fit([demo_3])


@pytest.mark.parametrize('kernel', ['rbf', 'linear'])
def test_numpy_prediction_equals_libsvm(tmp_path, demo_3, fitted, kernel):
    model = fitted if kernel == 'rbf' else SVRSkill(
        kernel='linear', path_stride=6, aug_samples=40, folds=3, n_jobs=1).fit([demo_3])
    model.save(tmp_path)
    X = model.scaler_x_.inverse_transform(np.random.default_rng(1).uniform(-1.2, 1.2, (64, 7)))
    assert np.max(np.abs(model.predict(X) - model.predict_libsvm(X))) < 1e-9
    loaded = SVRSkill.load(tmp_path)
    assert np.max(np.abs(loaded.predict(X) - model.predict_libsvm(X))) < 1e-9


def test_model_files_are_native_libsvm(tmp_path, fitted):
    meta = fitted.save(tmp_path)
    assert meta['files'] == ['axis_x.model', 'axis_y.model', 'axis_z.model']
    for name, n_sv in zip(meta['files'], meta['n_sv']):
        text = (tmp_path / name).read_text()
        assert text.startswith('svm_type epsilon_svr')
        assert svm_load_model(str(tmp_path / name)).get_nr_sv() == n_sv > 0
    assert meta['model_bytes'] == sum((tmp_path / n).stat().st_size for n in meta['files'])


def test_fit_uses_the_searched_optimum(fitted):
    assert fitted.evaluated_ < 3 * 21 * 21 / 2
    for best in fitted.best_:
        assert -10 <= best['log2_C'] <= 10 and -10 <= best['log2_gamma'] <= 10
        assert best['cv_mse'] < 0.05  # scaled targets in [-1, 1]


def test_fast_search_within_5_percent_of_exhaustive():
    rng = np.random.default_rng(4)
    X = rng.uniform(-1, 1, (60, 3))
    y = np.column_stack([np.sin(2.5 * X[:, 0]) * X[:, 1], np.tanh(3 * X[:, 2])])
    y = y + 0.02 * rng.standard_normal(y.shape)
    fast, n_fast = SVRSkill(search='fast', folds=3, epsilon=0.02, n_jobs=2).search_grid(X, y)
    full, n_full = SVRSkill(search='exhaustive', folds=3, epsilon=0.02,
                            n_jobs=2).search_grid(X, y)
    assert n_full == 2 * 21 * 21 and n_fast < n_full / 3
    for (_, _, mse_fast), (_, _, mse_full) in zip(fast, full):
        assert mse_full <= mse_fast <= 1.05 * mse_full


def test_the_tube_widens_where_the_data_disagree_and_stays_narrow_where_they_do_not():
    # Two "demos" of one smooth field: on axis 0 they disagree by +-0.15 at the same inputs
    # (a wider tube costs nothing there), on axis 1 they agree (a wider tube loses accuracy).
    rng = np.random.default_rng(5)
    X = np.tile(rng.uniform(-1, 1, (120, 3)), (2, 1))
    field = np.sin(2.0 * X[:, 0]) * np.cos(1.5 * X[:, 1])
    disagree = np.where(np.arange(240) < 120, 0.15, -0.15)
    Y = np.column_stack([field + disagree, field])
    model = SVRSkill(folds=3, epsilon=0.05, n_jobs=2)
    best, _ = model.search_grid(X, Y)
    (wide, wide_mse), (narrow, narrow_mse) = model.widened_epsilons(X, Y, best)
    assert (wide, narrow) == pytest.approx((0.05 * 2.0, 0.05))
    assert wide_mse <= (1.0 + model.widen_tolerance) * best[0][2] and narrow_mse == best[1][2]
    fixed = SVRSkill(folds=3, epsilon=0.05, widen=(), n_jobs=2)
    assert fixed.widened_epsilons(X, Y, best) == [(0.05, best[0][2]), (0.05, best[1][2])]
    for bad in ({'widen': (0.8,)}, {'widen': (1.5, 1.25)}, {'widen_tolerance': -0.1}):
        with pytest.raises(ValueError, match='widen'):
            SVRSkill(folds=3, n_jobs=1, **bad).widened_epsilons(X, Y, best)


def test_bad_search_settings_raise():
    X, y = np.zeros((10, 2)), np.zeros((10, 1))
    with pytest.raises(ValueError, match='kernel'):
        SVRSkill(kernel='poly').search_grid(X, y)
    with pytest.raises(ValueError, match='search'):
        SVRSkill(search='random').search_grid(X, y)


def test_a_model_saved_before_the_tube_widening_loads_as_a_fixed_tube(tmp_path, fitted):
    fitted.save(tmp_path)
    meta = json.loads((tmp_path / 'metadata.json').read_text())
    assert SVRSkill.load(tmp_path).widen == tuple(meta['params']['widen'])
    del meta['params']['widen']
    (tmp_path / 'metadata.json').write_text(json.dumps(meta))
    assert SVRSkill.load(tmp_path).widen == ()


def test_compact_files_are_smaller_and_predict_the_same(tmp_path, demo_3):
    from libsvm.svmutil import svm_save_model

    model = SVRSkill(path_stride=4, aug_samples=60, folds=3, n_jobs=1, seed=2).fit([demo_3])
    X, _ = model.training_rows([demo_3])  # scaled: the states the skill was taught
    before = model._predict_scaled(X)  # the models as trained, full precision
    svm_save_model(str(tmp_path / 'full.model'), model.models_[0])
    meta = model.save(tmp_path / 'compact')
    compact = (tmp_path / 'compact' / 'axis_x.model').stat().st_size
    assert compact < 0.75 * (tmp_path / 'full.model').stat().st_size
    moved = np.max(np.abs(model._predict_scaled(X) - before))
    assert moved < 0.2 * model.epsilon  # well inside the tube the training itself leaves
    assert meta['n_sv'] == [len(sv) for sv in model.sv_]


@pytest.mark.parametrize('value, text', [
    (0.5, '.5'), (-0.000908246, '-.000908'), (3.4567891, '3.456789'), (-7.25, '-7.25'),
    (10.0, '10'), (4e-7, '0'), (-4e-7, '0'), (6e-7, '.000001'), (0.9999996, '1'),
])
def test_fixed_point_is_shortest_and_rounds_absolutely(value, text):
    assert fixed_point(value, 6) == text
    assert abs(float(text) - value) <= 5e-7


@pytest.mark.parametrize('gamma, decimals', [
    (2.0 ** -4, [5, 5, 5, 4, 4, 4, 5]),  # the time input's slope capped as a position's
    (1.0, [5, 5, 5, 5, 5, 5, 5]),  # a narrow kernel: V_prev's slope is a seventh of a position's
    (2.0 ** -10, [5, 5, 5, 4, 4, 4, 6]),  # a wide one: only the time input keeps more
])
def test_each_feature_keeps_the_decimals_its_kernel_slope_needs(gamma, decimals):
    model = SVRSkill()  # weights 1, 0.03, 8
    model.scaler_x_ = SimpleNamespace(weights=[1.0] * 3 + [0.03] * 3 + [8.0])
    assert model.feature_decimals(gamma) == decimals


def test_files_keep_the_decimals_of_each_feature_and_leave_zeros_out(tmp_path, fitted):
    decimals = fitted.feature_decimals(fitted.gamma_[0])
    fitted.save(tmp_path)
    entries = [entry.split(':') for line in (tmp_path / 'axis_x.model').read_text()
               .partition('\nSV\n')[2].splitlines() for entry in line.split()[1:]]
    assert entries
    for index, value in entries:
        assert float(value) != 0.0
        assert len(value.partition('.')[2]) <= decimals[int(index) - 1]


def test_a_zero_feature_weight_keeps_one_decimal():
    model = SVRSkill(vel_weight=0.0)
    model.scaler_x_ = SimpleNamespace(weights=[1.0] * 3 + [0.0] * 3 + [8.0])
    assert model.feature_decimals(2.0 ** -4) == [5, 5, 5, 1, 1, 1, 5]
    model.kernel = 'linear'  # the slope of x . s in s_j is |x_j| <= w_j
    assert model.feature_decimals(2.0 ** -4) == [5, 5, 5, 1, 1, 1, 6]


def test_training_rows_add_augmented_rows_near_the_start(demo_3):
    model = SVRSkill(path_stride=4, aug_samples=60, start_samples=8, start_s=0.1)
    X, _ = model.training_rows([demo_3])
    data = build_dataset([demo_3], model._augment_config())
    n_on_path = data.n_demo_samples
    on_path = len(range(0, n_on_path, 4))
    scaled = model.scaler_x_.transform(data.X)
    index = [int(np.flatnonzero(np.all(scaled == row, axis=1))[0]) for row in X[on_path:]]
    assert all(i >= n_on_path for i in index)  # the rest come from the augmented copies
    early = [i for i in index if data.sample_time[i] < 0.1]
    assert len(early) >= 8 and len(index) <= 60 + 8
    even = SVRSkill(path_stride=4, aug_samples=60, start_samples=0).training_rows([demo_3])[0]
    assert len(even) == on_path + 60
