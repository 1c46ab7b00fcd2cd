"""SVRSkill: one LIBSVM epsilon-SVR per axis, C and gamma chosen by k-fold CV MSE.

The search runs over exponents of 2 in [-10, 10]: ``search='exhaustive'`` evaluates the full
21 x 21 grid (21 values of C for the linear kernel), ``search='fast'`` a coarse grid (every
4th exponent) followed by the full-resolution neighbourhoods (+-2) of the ``refine_top`` best
coarse points.
Cross-validation is done here, svm_train on the folds and the held-out predictions by the
kernel expansion in numpy (LIBSVM's own -v mode prints to stdout even with -q; svm_predict
converts row by row in Python), one joblib task per (axis, gamma) row, so any joblib backend
(loky, Ray, Dask) can run it. The training rows are every ``path_stride``-th sample
of the demos themselves plus ``aug_samples`` rows of the augmented copies (thinning the
stacked set evenly would thin the on-path samples that define the letter) plus
``start_samples`` augmented rows of the first ``start_s`` seconds: a skill starts from
wherever the arm is, and an even thinning leaves that region about two augmented rows (the
'b', which begins with a 12 mm pen descent, then flew off the letter upward from starts a
few mm high). With ``epsilon`` they bound the number of support vectors and so the size.
The search runs on ``search_samples`` of them with the looser stopping tolerance
``search_tol`` (LIBSVM -e), the final models with LIBSVM's default 1e-3.
After the search each axis's tube is widened where the data allow it: at the axis's best C and
gamma, the multipliers of ``widen`` (increasing) are tried in order and ``epsilon x m`` is kept
for the last ``m`` before the first whose CV MSE exceeds the base tube's by more than
``widen_tolerance``. Fewer rows fall outside a wider tube, so the
model has fewer support vectors; where the demos disagree anyway (the two 'b' demos) that
costs no accuracy, where it would (the 'ML'), the tube stays narrow.
Model files are LIBSVM's own format, support-vector values rounded to ``sv_decimals``
decimal places (for a unit-weight position; each feature by its kernel slope,
:meth:`SVRSkill.feature_decimals`) and coefficients to ``coef_digits`` significant digits, a
relative error (5e-6 at 6) of the order of the kernel error the rounded support vectors cause
(:func:`compact_model_file`). Per-tick prediction evaluates the kernel expansion in
numpy from the support vectors of the saved and reloaded LIBSVM models, so it predicts with
exactly what the files hold.
"""

from __future__ import annotations

from collections.abc import Sequence
import ctypes
from pathlib import Path
from typing import Any

from joblib import Parallel, delayed
from libsvm import svm as libsvm_core
from libsvm.svmutil import svm_load_model, svm_predict, svm_problem, svm_save_model, svm_train
import numpy as np
from scipy import sparse

from skill_learner.base import SkillEstimator


def _single_threaded_openmp() -> None:
    """Run LIBSVM's OpenMP loops on one thread (parallelism comes from joblib workers).

    The LIBSVM wheel links libgomp; on a loaded machine its spinning worker threads made a
    0.3 ms svm_predict take 0.2 s. Tiny problems gain nothing from threads anyway.
    """
    try:
        ctypes.CDLL('libgomp.so.1').omp_set_num_threads(1)
    except (OSError, AttributeError):
        pass


_single_threaded_openmp()
# With numba installed, LIBSVM's CSR-to-problem copy is JIT-compiled once per process (about
# 0.9 s in every joblib worker); its numpy fallback copies our few hundred rows in ~1 ms.
libsvm_core.jit_enabled = False
EXPONENTS = np.arange(-10, 11)
KERNELS = {'linear': 0, 'rbf': 2}
AXES = 'xyz'


def _problem(X: np.ndarray, y: np.ndarray) -> svm_problem:
    return svm_problem(np.ascontiguousarray(y, dtype=float), sparse.csr_matrix(X))


def _options(kernel: str, c_exp: float, g_exp: float, epsilon: float, tol: float = 1e-3) -> str:
    opts = f'-s 3 -t {KERNELS[kernel]} -c {2.0 ** c_exp!r} -p {epsilon!r} -e {tol!r} -q'
    return opts + (f' -g {2.0 ** g_exp!r}' if kernel == 'rbf' else '')


def cv_row(
    X: np.ndarray, y: np.ndarray, folds: np.ndarray, kernel: str, g_exp: float,
    c_exps: list[float], epsilon: float, tol: float,
) -> list[float]:
    """K-fold CV MSE of every C in ``c_exps`` at one gamma (one joblib task)."""
    k = int(folds.max()) + 1
    problems = [(_problem(X[folds != f], y[folds != f]), X[folds == f], y[folds == f])
                for f in range(k)]
    out = []
    for c_exp in c_exps:
        sq = 0.0
        for prob, Xv, yv in problems:
            model = svm_train(prob, _options(kernel, c_exp, g_exp, epsilon, tol))
            # the kernel expansion in numpy: svm_predict converts row by row in Python
            sv, coef, rho, gamma = model_arrays(model, X.shape[1])
            pred = expansion(Xv, sv, coef, rho, gamma, kernel)
            sq += float(np.sum((pred - yv) ** 2))
        out.append(sq / y.size)
    return out


def model_arrays(model, n_features: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Dense support vectors (n_sv, n_features), coefficients, rho and gamma of a model."""
    svs = model.get_SV()
    dense = np.zeros((len(svs), n_features))
    for i, sv in enumerate(svs):
        for index, value in sv.items():
            if 1 <= index <= n_features:
                dense[i, index - 1] = value
    coef = np.array([c[0] for c in model.get_sv_coef()])
    return dense, coef, float(model.rho[0]), float(model.param.gamma)


def expansion(X: np.ndarray, sv: np.ndarray, coef: np.ndarray, rho: np.ndarray | float,
              gamma: np.ndarray | float, kernel: str, sv_sq: np.ndarray | None = None
              ) -> np.ndarray:
    """Decision values of kernel expansions: ``K(X, sv) @ coef - rho``.

    One model: ``coef`` (n_sv,), scalar ``rho`` and ``gamma``, values (n,). Several stacked:
    ``coef`` (n_sv, outputs), ``rho`` (outputs,), ``gamma`` one RBF width per support vector,
    values (n, outputs). The linear kernel ignores ``gamma``; ``sv_sq`` holds the support
    vectors' squared norms when precomputed.
    """
    if kernel == 'linear':
        return X @ (sv.T @ coef) - rho
    if sv_sq is None:
        sv_sq = np.sum(sv * sv, axis=1)
    d2 = np.sum(X * X, axis=1)[:, None] + sv_sq - 2.0 * X @ sv.T
    return np.exp(-gamma * np.maximum(d2, 0.0)) @ coef - rho


def fixed_point(value: float, decimals: int) -> str:
    """``value`` rounded to ``decimals`` (>= 1) decimal places in its shortest form.

    Trailing zeros and the leading zero of a magnitude below 1 are dropped (C's strtod, which
    LIBSVM reads with, takes ``.5`` and ``-.5``); a value that rounds to zero gives ``'0'``.
    """
    text = f'{value:.{decimals}f}'.rstrip('0').rstrip('.')
    if text == '-0':
        return '0'
    if text.startswith(('0.', '-0.')):
        text = text.replace('0.', '.', 1)
    return text


def compact_model_file(path: Path, sv_decimals: Sequence[int], coef_digits: int) -> None:
    """Rewrite a LIBSVM model file, feature j of the support vectors to ``sv_decimals[j]``.

    LIBSVM writes support-vector values with 8 significant digits and coefficients with 17.
    The features share one kernel distance, so their precision is set in absolute terms, a
    number of decimals per feature (:meth:`SVRSkill.feature_decimals`); entries that round to
    zero are left out, as LIBSVM's sparse format allows. Coefficients keep ``coef_digits``
    significant digits: they reach C, and the expansion sums large ones of both signs. The
    file stays in LIBSVM's own format (svm-predict reads it); whoever loads it predicts with
    exactly the values it holds.
    """
    header, _, body = path.read_text().partition('\nSV\n')
    lines = []
    for line in body.splitlines():
        coef, *entries = line.split()
        values = []
        for index, value in (entry.split(':') for entry in entries):
            text = fixed_point(float(value), sv_decimals[int(index) - 1])
            if text != '0':
                values.append(f'{index}:{text}')
        lines.append(' '.join([f'{float(coef):.{coef_digits}g}', *values]))
    path.write_text(header + '\nSV\n' + '\n'.join(lines) + '\n')


class SVRSkill(SkillEstimator):
    """Per-axis epsilon-SVR (LIBSVM) with a parallel cross-validated grid search."""

    learner = 'svr'

    def __init__(
        self, kernel: str = 'rbf', search: str = 'fast', folds: int = 5, epsilon: float = 0.065,
        path_stride: int = 6, aug_samples: int = 100, start_samples: int = 6,
        start_s: float = 0.15, search_samples: int = 300,
        search_tol: float = 0.01, refine_top: int = 2,
        widen: Sequence[float] = (1.25, 1.5, 1.75, 2.0), widen_tolerance: float = 0.15,
        sv_decimals: int = 5, coef_digits: int = 6, n_jobs: int = 2, **common: Any,
    ) -> None:
        """Search, sample and storage settings; ``common`` goes to :class:`SkillEstimator`."""
        super().__init__(**common)
        self.widen = tuple(float(m) for m in widen)
        self.widen_tolerance = widen_tolerance
        self.sv_decimals = sv_decimals
        self.coef_digits = coef_digits
        self.kernel = kernel
        self.search = search
        self.folds = folds
        self.epsilon = epsilon
        self.aug_samples = aug_samples
        self.start_samples = start_samples
        self.start_s = start_s
        self.search_samples = search_samples
        self.search_tol = search_tol
        self.refine_top = refine_top
        self.path_stride = path_stride
        self.n_jobs = n_jobs

    # search ----------------------------------------------------------------------
    def _evaluate(self, X, Y, folds, points: list[tuple[int, float, float]], cache: dict):
        """CV MSE of (axis, c_exp, g_exp) points not yet in ``cache``, in parallel by row."""
        rows: dict[tuple[int, float], list[float]] = {}
        for axis, c_exp, g_exp in points:
            if (axis, c_exp, g_exp) not in cache:
                rows.setdefault((axis, g_exp), []).append(c_exp)
        keys = list(rows)
        results = Parallel(n_jobs=self.n_jobs)(
            delayed(cv_row)(X, Y[:, a], folds, self.kernel, g, rows[(a, g)], self.epsilon,
                            self.search_tol)
            for a, g in keys
        )
        for (axis, g_exp), mses in zip(keys, results):
            for c_exp, mse in zip(rows[(axis, g_exp)], mses):
                cache[(axis, c_exp, g_exp)] = mse
        self._report('svr_search', len(cache) / self._grid_size(Y.shape[1]),
                     evaluated=len(cache))

    def _folds(self, n: int) -> np.ndarray:
        """Cross-validation fold of each of ``n`` rows (drawn from the seed)."""
        return np.random.default_rng(self.seed).permutation(np.arange(n) % self.folds)

    def _grid_size(self, n_axes: int) -> int:
        return n_axes * EXPONENTS.size * (EXPONENTS.size if self.kernel == 'rbf' else 1)

    def _best(self, cache: dict, axis: int) -> tuple[float, float, float]:
        mse, c_exp, g_exp = min((m, c, g) for (a, c, g), m in cache.items() if a == axis)
        return c_exp, g_exp, mse

    def search_grid(self, Xs: np.ndarray, Ys: np.ndarray) -> tuple[list[tuple], int]:
        """Best (c_exp, g_exp, cv_mse) per axis and the number of grid points evaluated."""
        if self.kernel not in KERNELS:
            raise ValueError(f'unknown kernel {self.kernel!r}; use one of {sorted(KERNELS)}')
        if self.search not in ('fast', 'exhaustive'):
            raise ValueError(f'unknown search {self.search!r}; use fast or exhaustive')
        folds = self._folds(Xs.shape[0])
        gammas = EXPONENTS if self.kernel == 'rbf' else np.array([0])
        axes = range(Ys.shape[1])
        cache: dict = {}
        if self.search == 'exhaustive':
            grid = [(a, int(c), int(g)) for a in axes for c in EXPONENTS for g in gammas]
            self._evaluate(Xs, Ys, folds, grid, cache)
        else:
            coarse_c = EXPONENTS[::4]
            coarse_g = gammas[::4] if self.kernel == 'rbf' else gammas
            grid = [(a, int(c), int(g)) for a in axes for c in coarse_c for g in coarse_g]
            self._evaluate(Xs, Ys, folds, grid, cache)
            fine = set()
            for a in axes:
                ranked = sorted((m, c, g) for (ax, c, g), m in cache.items() if ax == a)
                for _, c0, g0 in ranked[: self.refine_top]:
                    for c in range(max(-10, c0 - 2), min(10, c0 + 2) + 1):
                        for g in (range(max(-10, g0 - 2), min(10, g0 + 2) + 1)
                                  if self.kernel == 'rbf' else [0]):
                            fine.add((a, c, g))
            fine = sorted(fine)
            self._evaluate(Xs, Ys, folds, fine, cache)
        return [self._best(cache, a) for a in axes], len(cache)

    def widened_epsilons(self, Xs: np.ndarray, Ys: np.ndarray, best: list[tuple]
                         ) -> list[tuple[float, float]]:
        """Per axis, the widened tube and its CV MSE: (epsilon, cv_mse).

        ``best`` holds each axis's (c_exp, g_exp, cv_mse) from :meth:`search_grid` on the same
        rows (and so the same folds); the multipliers of ``widen`` are tried in order, and the
        first that costs more than ``widen_tolerance`` of the base tube's CV MSE ends the
        widening.
        """
        widen = np.asarray(self.widen, dtype=float)
        if np.any(widen <= 1.0) or np.any(np.diff(widen) <= 0.0):
            raise ValueError(f'widen must be increasing multipliers above 1, got {self.widen}')
        if not self.widen_tolerance >= 0.0:
            raise ValueError(f'widen_tolerance must be >= 0, got {self.widen_tolerance}')
        folds = self._folds(Xs.shape[0])
        tasks = [(a, m) for a in range(len(best)) for m in self.widen]
        mses = Parallel(n_jobs=self.n_jobs)(
            delayed(cv_row)(Xs, Ys[:, a], folds, self.kernel, best[a][1], [best[a][0]],
                            self.epsilon * m, self.search_tol)
            for a, m in tasks
        )
        cv = {task: mse[0] for task, mse in zip(tasks, mses)}
        chosen = []
        for a, (_, _, base) in enumerate(best):
            epsilon, mse = self.epsilon, base
            for m in self.widen:
                if cv[(a, m)] > (1.0 + self.widen_tolerance) * base:
                    break
                epsilon, mse = self.epsilon * m, cv[(a, m)]
            chosen.append((epsilon, mse))
        return chosen

    # fit / predict -----------------------------------------------------------------
    @staticmethod
    def _subsample(n: int, count: int) -> np.ndarray:
        if n <= count:
            return np.arange(n)
        if count <= 0:
            return np.arange(0)
        return np.unique(np.linspace(0, n - 1, count).round().astype(int))

    def _rows(self, sample_time: np.ndarray) -> np.ndarray:
        """Training rows: every ``path_stride``-th on-path sample plus augmented ones.

        The demo's own samples (and the rest after it) come first in the training set; the
        augmented copies after them are thinned evenly to ``aug_samples`` rows, and
        ``start_samples`` more are taken evenly from those of the first ``start_s`` seconds
        (``sample_time``: each row's time from its demo's start).
        """
        on_path = np.arange(0, self.n_on_path_, max(1, int(self.path_stride)))
        augmented = np.arange(self.n_on_path_, sample_time.size)
        even = augmented[self._subsample(augmented.size, int(self.aug_samples))]
        near_start = augmented[sample_time[augmented] < self.start_s]
        start = near_start[self._subsample(near_start.size, int(self.start_samples))]
        return np.concatenate([on_path, np.union1d(even, start)])

    def training_rows(self, demos: Sequence[object]) -> tuple[np.ndarray, np.ndarray]:
        """Scaled (X, Y) of the rows the search and the final models train on."""
        Xs, Ys = self.training_set(demos)
        rows = self._rows(self._data.sample_time)
        self._data = None
        return Xs[rows], Ys[rows]

    def _fit_scaled(self, Xs: np.ndarray, Ys: np.ndarray) -> None:
        rows = self._rows(self._data.sample_time)
        Xs, Ys = Xs[rows], Ys[rows]
        search = self._subsample(Xs.shape[0], self.search_samples)
        best, evaluated = self.search_grid(Xs[search], Ys[search])
        tubes = self.widened_epsilons(Xs[search], Ys[search], best)
        self.best_ = [{'axis': AXES[a], 'log2_C': c, 'log2_gamma': g, 'C': 2.0 ** c,
                       'gamma': 2.0 ** g if self.kernel == 'rbf' else None, 'epsilon': e,
                       'cv_mse': m, 'cv_mse_base_tube': base}
                      for a, ((c, g, base), (e, m)) in enumerate(zip(best, tubes))]
        self.evaluated_ = evaluated
        self.models_ = [svm_train(_problem(Xs, Ys[:, a]), _options(self.kernel, c, g, e))
                        for a, ((c, g, _), (e, _)) in enumerate(zip(best, tubes))]
        self._extract()

    def _extract(self) -> None:
        """Support vectors, coefficients, rho and gamma of each axis model for numpy."""
        self.sv_, self.coef_, self.rho_, self.gamma_ = [], [], [], []
        n_features = self.n_features
        for model in self.models_:
            sv, coef, rho, gamma = model_arrays(model, n_features)
            self.sv_.append(sv)
            self.coef_.append(coef)
            self.rho_.append(rho)
            self.gamma_.append(gamma)
        # All axes' support vectors stacked: one kernel evaluation per tick for 3 axes.
        self.stack_sv_ = np.vstack(self.sv_)
        self.stack_sq_ = np.sum(self.stack_sv_ ** 2, axis=1)
        self.stack_gamma_ = np.concatenate(
            [np.full(len(c), g) for c, g in zip(self.coef_, self.gamma_)])
        self.stack_coef_ = np.zeros((len(self.stack_sv_), len(self.sv_)))
        first = 0
        for a, coef in enumerate(self.coef_):
            self.stack_coef_[first: first + len(coef), a] = coef
            first += len(coef)
        self.stack_rho_ = np.array(self.rho_)

    def _predict_scaled(self, Xs: np.ndarray) -> np.ndarray:
        return expansion(Xs, self.stack_sv_, self.stack_coef_, self.stack_rho_,
                         self.stack_gamma_, self.kernel, self.stack_sq_)

    def predict_libsvm(self, X: np.ndarray) -> np.ndarray:
        """Predict like :meth:`predict`, but through LIBSVM's own svm_predict (slow)."""
        Xs = sparse.csr_matrix(self.scaler_x_.transform(np.atleast_2d(X)))
        out = np.column_stack([
            svm_predict(np.zeros(Xs.shape[0]), Xs, model, '-q')[0] for model in self.models_
        ])
        return self.scaler_y_.inverse_transform(out)

    # persistence -------------------------------------------------------------------
    def feature_decimals(self, gamma: float) -> list[int]:
        """Decimals kept per feature in the files of a model with RBF width ``gamma``.

        Moving feature j of a support vector by d changes its kernel value by at most
        ``S_j d``: for the RBF kernel S_j = min(4 gamma w_j, sqrt(2 gamma / e)) (w_j: the
        feature's weight, its half range; the first bound holds inside the box, the second is
        the Gaussian's steepest slope anywhere), for the linear kernel S_j = w_j. Each feature
        gets the decimals that bound this as ``sv_decimals`` do for a unit-weight position, so
        V_prev (weight 0.03) keeps fewer and the time input (weight 8), whose slope the second
        bound caps, as many as a position from gamma 2^-4 up (one more below).
        """
        weights = self.scaler_x_.weights or [1.0] * self.n_features

        def slope(weight: float) -> float:
            if self.kernel == 'linear':
                return weight
            return min(4.0 * gamma * weight, float(np.sqrt(2.0 * gamma / np.e)))

        unit = slope(1.0)
        return [max(1, int(np.ceil(self.sv_decimals + np.log10(slope(w) / unit) - 1e-9)))
                if w > 0 else 1 for w in weights]

    def _save_model(self, directory: Path) -> list[str]:
        names = [f'axis_{axis}.model' for axis in AXES[: len(self.models_)]]
        for name, model in zip(names, self.models_):
            svm_save_model(str(directory / name), model)
            compact_model_file(directory / name, self.feature_decimals(model.param.gamma),
                               self.coef_digits)
        self.models_ = [svm_load_model(str(directory / name)) for name in names]
        self._extract()
        return names

    def _load_model(self, directory: Path, meta: dict) -> None:
        if 'widen' not in meta['params']:  # written before the tubes widened
            self.widen = ()
        self.models_ = []
        for name in meta['files']:
            path = directory / name
            if not path.is_file():
                raise FileNotFoundError(f'missing LIBSVM model file {path}')
            self.models_.append(svm_load_model(str(path)))
        self.best_ = meta.get('best', [])
        self.evaluated_ = int(meta.get('evaluated', 0))
        self._extract()

    def _model_info(self) -> dict:
        return {'best': self.best_, 'evaluated': self.evaluated_,
                'n_sv': [int(sv.shape[0]) for sv in self.sv_],
                'cv_error': float(np.mean([b['cv_mse'] for b in self.best_]))}
