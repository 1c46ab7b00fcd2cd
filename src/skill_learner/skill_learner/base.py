"""Common part of the skill estimators: dataset building, scaling, metadata, save / load."""

from __future__ import annotations

from collections.abc import Callable, Sequence
import json
import os
from pathlib import Path
import time

import numpy as np

from skill_learner.dataset import AugmentConfig, MinMaxScaler, build_dataset, prepare_demo

METADATA = 'metadata.json'
#: Optional progress callback: ``progress(stage, fraction, detail)``.
Progress = Callable[[str, float, dict], None]


class SkillEstimator:
    """Learns F(P, V_prev[, tau]) -> V_next from demos; subclasses supply the regressor.

    Subclasses implement ``_fit_scaled(Xs, Ys)`` and ``_predict_scaled(Xs)`` on data scaled
    to [-1, 1], ``_save_model(dir) -> list[file names]``, ``_load_model(dir, meta)`` and
    ``_model_info() -> dict`` (chosen hyper-parameters and errors for the metadata).

    Common parameters: the augmentation (``copies``, ``pos_noise``, ``time_noise``,
    ``vel_noise``, ``gain``, ``hold_s``, ``smooth_s``; see :mod:`skill_learner.dataset`), the
    scaler's ``span_floor`` and the feature weights: the time input is scaled to
    [-time_weight, time_weight] and V_prev to [-vel_weight, vel_weight] (positions to [-1, 1]),
    so one RBF gamma (or one net's input layer) resolves tau finely, and the field depends on
    the previous motion only weakly (it then cannot feed its own errors back in closed loop).
    """

    learner = ''

    def __init__(
        self, use_time: bool = True, rate_hz: float = 100.0, copies: int = 4,
        pos_noise: float = 0.03, vel_noise: float = 0.1, gain: float = 80.0,
        hold_s: float = 0.3, span_floor: float = 0.75, smooth_s: float = 0.02, seed: int = 0,
        time_weight: float = 8.0, vel_weight: float = 0.03, time_noise: float = 0.0,
    ) -> None:
        self.use_time = use_time
        self.rate_hz = rate_hz
        self.copies = copies
        self.pos_noise = pos_noise
        self.vel_noise = vel_noise
        self.gain = gain
        self.hold_s = hold_s
        self.span_floor = span_floor
        self.smooth_s = smooth_s
        self.seed = seed
        self.time_weight = time_weight
        self.vel_weight = vel_weight
        self.time_noise = time_noise
        self.progress: Progress | None = None

    # scikit-learn style parameter access ------------------------------------------------
    @classmethod
    def param_names(cls) -> list[str]:
        """Names of the constructor parameters: the subclass's, then the common ones."""
        names = []
        for init in (cls.__init__, SkillEstimator.__init__):
            code = init.__code__
            names += [n for n in code.co_varnames[1: code.co_argcount] if n not in names]
        return names

    def get_params(self) -> dict:
        """Return the constructor parameters (the subclass's and the common ones) and values."""
        return {name: getattr(self, name) for name in self.param_names()}

    @property
    def n_features(self) -> int:
        """7 with the time input, 6 without."""
        return 7 if self.use_time else 6

    def _augment_config(self) -> AugmentConfig:
        return AugmentConfig(
            rate_hz=self.rate_hz, use_time=self.use_time, copies=self.copies,
            pos_noise=self.pos_noise, time_noise=self.time_noise, vel_noise=self.vel_noise,
            gain=self.gain,
            hold_s=self.hold_s, smooth_s=self.smooth_s, seed=self.seed,
        )

    def _report(self, stage: str, fraction: float, **detail: object) -> None:
        if self.progress is not None:
            self.progress(stage, fraction, detail)

    # fit / predict -------------------------------------------------------------------
    def training_set(self, demos: Sequence[object]) -> tuple[np.ndarray, np.ndarray]:
        """Build the augmented dataset, fit the scalers; return scaled (X, Y)."""
        data = build_dataset(demos, self._augment_config())
        groups = [[0, 1, 2], [3, 4, 5]]
        weights = [1.0] * 3 + [self.vel_weight] * 3 + [self.time_weight] * self.use_time
        self.scaler_x_ = MinMaxScaler(span_floor=self.span_floor, groups=groups,
                                      weights=weights).fit(data.X)
        self.scaler_y_ = MinMaxScaler(span_floor=self.span_floor, groups=groups[:1]).fit(data.Y)
        self.duration_ = data.duration
        self.start_, self.end_ = data.start, data.end
        self.size_ = data.size
        self.data_sha256_ = data.sha256
        self.n_samples_ = int(data.X.shape[0])
        self.n_on_path_ = data.n_demo_samples
        self._data = data
        return self.scaler_x_.transform(data.X), self.scaler_y_.transform(data.Y)

    def reference(self, demo: object) -> np.ndarray:
        """Raw positions (n, 3) of ``demo`` on the control grid over the span the skill learns.

        The span (rest and the hesitation before the stroke trimmed) is found as in training;
        the positions are not smoothed: the expert reference to score a rollout against.
        """
        cfg = self._augment_config()
        return prepare_demo(demo, cfg.rate_hz, cfg.rest_speed, cfg.smooth_s, cfg.rest_radius,
                            unsmoothed=True)

    def fit(self, demos: Sequence[object]) -> SkillEstimator:
        """Train on one or more demos (Trajectory objects in arm_base)."""
        Xs, Ys = self.training_set(demos)
        start = time.perf_counter()
        self._fit_scaled(Xs, Ys)
        self.fit_time_s_ = time.perf_counter() - start
        data, self._data = self._data, None
        pred = self.predict(data.X)
        self.train_rmse_ = float(np.sqrt(np.mean((pred - data.Y) ** 2)))
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Next velocities (n, 3) in m/s for raw features (n, 6 or 7)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.n_features:
            raise ValueError(f'expected {self.n_features} features, got {X.shape[1]}')
        Ys = self._predict_scaled(self.scaler_x_.transform(X))
        return self.scaler_y_.inverse_transform(Ys)

    # persistence ---------------------------------------------------------------------
    def metadata(self) -> dict:
        """Everything needed to rebuild and judge the model (JSON-serialisable)."""
        return {
            'learner': self.learner,
            'params': self.get_params(),
            'scaler_x': self.scaler_x_.to_dict(),
            'scaler_y': self.scaler_y_.to_dict(),
            'duration_s': self.duration_,
            'start': self.start_.tolist(),
            'end': self.end_.tolist(),
            'letter_size_m': self.size_,
            'data_sha256': self.data_sha256_,
            'n_samples': self.n_samples_,
            'training_time_s': self.fit_time_s_,
            'train_rmse_mps': self.train_rmse_,
            **self._model_info(),
        }

    def save(self, directory: str | os.PathLike) -> dict:
        """Write the model files and metadata.json into ``directory``; return the metadata.

        Use :func:`skill_learner.model_store.save_model` for an atomic replace of a model.
        """
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        files = self._save_model(directory)
        meta = self.metadata()
        meta['files'] = files
        meta['model_bytes'] = sum((directory / name).stat().st_size for name in files)
        (directory / METADATA).write_text(json.dumps(meta, indent=1))
        return meta

    @classmethod
    def load(cls, directory: str | os.PathLike) -> SkillEstimator:
        """Rebuild an estimator saved with :meth:`save`."""
        directory = Path(directory)
        meta = json.loads((directory / METADATA).read_text())
        if meta.get('learner') != cls.learner:
            found = meta.get('learner')
            raise ValueError(f'{directory} holds a {found!r} model, not {cls.learner}')
        unknown = sorted(set(meta['params']) - set(cls.param_names()))
        if unknown:
            raise ValueError(f'{directory} was written by another version of skill_learner '
                             f'(unknown parameters {unknown}); train it again')
        model = cls(**meta['params'])
        model.scaler_x_ = MinMaxScaler.from_dict(meta['scaler_x'])
        model.scaler_y_ = MinMaxScaler.from_dict(meta['scaler_y'])
        model.duration_ = float(meta['duration_s'])
        model.start_ = np.asarray(meta['start'], dtype=float)
        model.end_ = np.asarray(meta['end'], dtype=float)
        model.size_ = float(meta['letter_size_m'])
        model.data_sha256_ = meta['data_sha256']
        model.n_samples_ = int(meta['n_samples'])
        model.fit_time_s_ = float(meta['training_time_s'])
        model.train_rmse_ = float(meta['train_rmse_mps'])
        model._load_model(directory, meta)
        return model

    # subclass hooks ------------------------------------------------------------------
    def _fit_scaled(self, Xs: np.ndarray, Ys: np.ndarray) -> None:
        raise NotImplementedError

    def _predict_scaled(self, Xs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _save_model(self, directory: Path) -> list[str]:
        raise NotImplementedError

    def _load_model(self, directory: Path, meta: dict) -> None:
        raise NotImplementedError

    def _model_info(self) -> dict:
        raise NotImplementedError
