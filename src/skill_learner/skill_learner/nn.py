"""NNSkill: the paper's per-axis 7 -> h -> 1 tanh networks, all candidates trained at once.

Every candidate hidden size h in ``hidden_sizes`` for every axis (4 sizes x 3 axes = 12 nets)
is one block of a single wide layer, trained with hand-written back-propagation (SGD with
momentum) in torch. One iteration is one epoch: a pass over the shuffled training set in
mini-batches of ``batch_size`` rows (classic pattern-wise BP, batched; ``batch_size=0`` is
one full-batch step per iteration, which converges far slower). Each net stops on its own
when its training error reaches ``error_limit`` (RMS error as a fraction of the scaled
target range [-1, 1]) or after ``max_iter`` iterations, or (ours, ``patience`` > 0; 0 is
the paper's rule) ``patience`` iterations after another candidate of its axis reached the
limit: a net still above it by then does not win the validation choice, but would keep the
whole batch running to ``max_iter``. Per axis the h with the lowest validation error is
kept. Inference is plain numpy on the kept blocks.

The default ``error_limit`` is 3.5 %, not the paper's 5 %: at 5 % the nets stop as soon as
they roughly follow the letter. Over seeds 0-4 (bench_seeds' rollouts, 40 perturbed starts
each) 3.5 % raised the mean LCSS on '3' from 92.6 to 95.1 % and on 'ML' from 92.0 to 96.7 %
(the worst perturbed start 89.8 -> 95.0 %) and left the 'b' within noise (89.3 -> 88.9 %).
Training takes 2-4 times as long (8 / 15 / 20-34 s; the paper's 57 / 62 / 183 s): the 'b' nets
never reach 3.5 % and run all ``max_iter`` iterations, where they reached 5 % in about 1000.

The kept weights are stored in ``weight_dtype`` (half precision by default: it halves the
weights; over seeds 0-4 of each letter it moved the predictions by at most 0.5 % of the scaled
range and the closed-loop LCSS by at most 0.4 points, the end points by 0.03 mm). The fitted
model is rounded to that precision too, so it predicts exactly as the saved and reloaded one
does; the training and validation errors are those of the candidates before rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from skill_learner.base import SkillEstimator

WEIGHTS = 'weights.pt'
#: Storage precisions of the weights.
WEIGHT_DTYPES = {'float16': torch.float16, 'float32': torch.float32}


class NNSkill(SkillEstimator):
    """Per-axis tanh networks with the hidden size chosen by validation error."""

    learner = 'nn'

    def __init__(
        self, hidden_sizes: Sequence[int] = (4, 8, 12, 16), learning_rate: float = 0.15,
        momentum: float = 0.85, error_limit: float = 0.035, max_iter: int = 3000,
        validation_fraction: float = 0.2, batch_size: int = 200, n_threads: int = 1,
        patience: int = 200, weight_dtype: str = 'float16', **common: Any,
    ) -> None:
        """Network and training settings; ``common`` goes to :class:`SkillEstimator`."""
        super().__init__(**common)
        self.hidden_sizes = tuple(int(h) for h in hidden_sizes)
        self.learning_rate = learning_rate
        self.momentum = momentum
        self.error_limit = error_limit
        self.max_iter = max_iter
        self.validation_fraction = validation_fraction
        self.batch_size = batch_size
        self.n_threads = n_threads
        self.patience = patience
        self.weight_dtype = weight_dtype

    def _torch_dtype(self) -> torch.dtype:
        """Return the storage precision :attr:`weight_dtype` (ValueError if unknown)."""
        if self.weight_dtype not in WEIGHT_DTYPES:
            raise ValueError(f'unknown weight_dtype {self.weight_dtype!r}; use one of '
                             f'{sorted(WEIGHT_DTYPES)}')
        return WEIGHT_DTYPES[self.weight_dtype]

    def _stored(self, values: np.ndarray) -> np.ndarray:
        """``values`` rounded to the storage precision (as float64); ValueError on overflow."""
        stored = torch.as_tensor(values, dtype=self._torch_dtype()).double().numpy()
        if not np.all(np.isfinite(stored)):
            raise ValueError(f'weights of up to {np.max(np.abs(values)):.3g} exceed the range '
                             f'of {self.weight_dtype}; use weight_dtype float32')
        return stored

    def _fit_scaled(self, Xs: np.ndarray, Ys: np.ndarray) -> None:
        if not self.hidden_sizes or min(self.hidden_sizes) < 1:
            raise ValueError('hidden_sizes must be positive integers')
        self._torch_dtype()  # an unknown weight_dtype fails before the training
        torch.set_num_threads(max(1, int(self.n_threads)))
        rng = np.random.default_rng(self.seed)
        order = rng.permutation(Xs.shape[0])
        n_val = int(round(self.validation_fraction * Xs.shape[0]))
        val, train = order[:n_val], order[n_val:]
        sizes = self.hidden_sizes
        n_ax = Ys.shape[1]
        net_axis = np.repeat(np.arange(n_ax), len(sizes))
        net_size = np.tile(sizes, n_ax)
        unit_net = np.repeat(np.arange(net_axis.size), net_size)
        gen = torch.Generator().manual_seed(self.seed)
        dtype = torch.float32
        n_units, n_in = unit_net.size, Xs.shape[1]
        # Nguyen-Widrow: spread the hidden units' active regions over the input cube.
        beta = torch.as_tensor(0.7 * net_size[unit_net] ** (1.0 / n_in), dtype=dtype)
        w1 = torch.randn(n_in, n_units, generator=gen, dtype=dtype)
        w1 = w1 / w1.norm(dim=0) * beta
        b1 = (torch.rand(n_units, generator=gen, dtype=dtype) * 2 - 1) * beta
        bound2 = torch.as_tensor(1.0 / np.sqrt(net_size[unit_net]), dtype=dtype)
        w2 = (torch.rand(n_units, generator=gen, dtype=dtype) * 2 - 1) * bound2
        b2 = torch.zeros(net_axis.size, dtype=dtype)
        member = torch.zeros(n_units, net_axis.size, dtype=dtype)
        member[np.arange(n_units), unit_net] = 1.0
        x = torch.as_tensor(Xs[train], dtype=dtype)
        target = torch.as_tensor(Ys[train][:, net_axis], dtype=dtype)
        params = [w1, b1, w2, b2]
        velocity = [torch.zeros_like(p) for p in params]
        active = torch.ones(net_axis.size, dtype=dtype)
        iterations = np.full(net_axis.size, self.max_iter)
        lr, mom = self.learning_rate, self.momentum
        limit_mse = (2.0 * self.error_limit) ** 2
        n = x.shape[0]
        batch = n if not self.batch_size else min(int(self.batch_size), n)
        starts = range(0, n - batch + 1, batch)
        unit_active = torch.ones(n_units, dtype=dtype)

        def update(xb: torch.Tensor, tb: torch.Tensor) -> None:
            hidden = torch.tanh(torch.addmm(b1, xb, w1))
            err = (torch.addmm(b2, hidden * w2, member) - tb) * (active / xb.shape[0])
            unit_err = err @ member.T
            d_pre = unit_err * w2 * (1.0 - hidden * hidden)
            grads = (xb.T @ d_pre, d_pre.sum(0), (unit_err * hidden).sum(0), err.sum(0))
            for p, v, g in zip(params, velocity, grads):
                v.mul_(mom).sub_(g, alpha=lr)
                p.add_(v)

        first_done = np.full(n_ax, -1)  # iteration an axis' first net reached the limit
        for it in range(self.max_iter):
            if it % 10 == 0:
                with torch.no_grad():
                    out = torch.addmm(b2, torch.tanh(torch.addmm(b1, x, w1)) * w2, member)
                mse = ((out - target) ** 2).mean(0)
                done = (mse <= limit_mse) & (active > 0)
                newly = done.numpy() & (first_done[net_axis] < 0)
                first_done[net_axis[newly]] = it
                if self.patience:
                    late = (first_done[net_axis] >= 0) & (it - first_done[net_axis]
                                                          >= self.patience)
                    done |= torch.as_tensor(late) & (active > 0)
                if bool(done.any()):
                    iterations[done.numpy()] = it
                    active[done] = 0.0
                    if not bool(active.any()):
                        break
                    unit_active = active @ member.T
                    for v, mask in zip(velocity, (unit_active, unit_active, unit_active, active)):
                        v.mul_(mask)
                self._report('nn', it / self.max_iter, iteration=it, error=float(mse.max()))
            if batch == n:
                update(x, target)
                continue
            order = torch.randperm(n, generator=gen)
            xp, tp = x[order], target[order]
            for first in starts:
                update(xp[first: first + batch], tp[first: first + batch])
        w1n, b1n, w2n, b2n = (p.double().numpy() for p in params)

        def net_errors(rows: np.ndarray) -> np.ndarray:
            hidden = np.tanh(Xs[rows] @ w1n + b1n)
            out = (hidden * w2n) @ member.double().numpy() + b2n
            return np.sqrt(np.mean((out - Ys[rows][:, net_axis]) ** 2, axis=0)) / 2.0

        train_err = net_errors(train)
        val_err = net_errors(val) if n_val else train_err
        chosen = [int(np.argmin(val_err[net_axis == a])) + a * len(sizes) for a in range(n_ax)]
        keep = np.concatenate([np.flatnonzero(unit_net == j) for j in chosen])
        self.hidden_ = [int(net_size[j]) for j in chosen]
        self.w1_, self.b1_, self.w2_, self.b2_ = (
            self._stored(w) for w in (w1n[:, keep], b1n[keep], w2n[keep], b2n[chosen]))
        self._set_blocks()
        self.candidates_ = [
            {'axis': 'xyz'[int(net_axis[j])], 'hidden': int(net_size[j]),
             'train_error': float(train_err[j]), 'val_error': float(val_err[j]),
             'iterations': int(iterations[j])}
            for j in range(net_axis.size)
        ]
        self.val_error_ = [float(val_err[j]) for j in chosen]
        self.train_error_ = [float(train_err[j]) for j in chosen]

    def _set_blocks(self) -> None:
        """Membership of the kept hidden units in the three axis nets."""
        self.member_ = np.zeros((self.w2_.size, len(self.hidden_)))
        self.member_[np.arange(self.w2_.size), np.repeat(np.arange(3), self.hidden_)] = 1.0
        self.w2_member_ = self.w2_[:, None] * self.member_

    def _predict_scaled(self, Xs: np.ndarray) -> np.ndarray:
        return np.tanh(Xs @ self.w1_ + self.b1_) @ self.w2_member_ + self.b2_

    def _save_model(self, directory: Path) -> list[str]:
        # One packed parameter vector (w1 row-major, b1, w2, b2) and the kept hidden sizes:
        # each tensor of a legacy-format state_dict costs about 100 bytes of pickle framing.
        params = np.concatenate([self.w1_.ravel(), self.b1_, self.w2_, self.b2_])
        state = {
            'params': torch.as_tensor(self._stored(params), dtype=self._torch_dtype()),
            'hidden': torch.as_tensor(self.hidden_, dtype=torch.int16),
        }
        torch.save(state, directory / WEIGHTS, _use_new_zipfile_serialization=False)
        return [WEIGHTS]

    def _load_model(self, directory: Path, meta: dict) -> None:
        state = torch.load(directory / WEIGHTS, weights_only=True)
        if set(state) != {'params', 'hidden'}:
            raise ValueError(f'{directory / WEIGHTS} holds {sorted(state)}, not the packed '
                             "'params' and 'hidden' (another version of skill_learner?)")
        hidden = [int(h) for h in state['hidden']]
        if len(hidden) != 3 or min(hidden) < 1:
            raise ValueError(f'{directory / WEIGHTS}: hidden sizes {hidden}, expected three '
                             'positive ones (x, y, z)')
        units, n_features = sum(hidden), self.n_features
        dtypes = {dtype: name for name, dtype in WEIGHT_DTYPES.items()}
        if state['params'].dtype not in dtypes:
            raise ValueError(f'{directory / WEIGHTS} holds {state["params"].dtype} weights')
        self.weight_dtype = dtypes[state['params'].dtype]  # float32 before half precision
        params = state['params'].double().numpy()
        expected = n_features * units + 2 * units + len(hidden)
        if params.size != expected:
            raise ValueError(f'{directory / WEIGHTS} holds {params.size} parameters; hidden '
                             f'sizes {hidden} with {n_features} inputs need {expected}')
        split = np.cumsum([n_features * units, units, units])
        w1, self.b1_, self.w2_, self.b2_ = np.split(params, split)
        self.w1_ = w1.reshape(n_features, units)
        self.hidden_ = hidden
        self._set_blocks()
        self.candidates_ = meta.get('candidates', [])
        self.val_error_ = meta.get('val_error', [])
        self.train_error_ = meta.get('train_error', [])

    def _model_info(self) -> dict:
        return {'hidden': self.hidden_, 'candidates': self.candidates_,
                'val_error': self.val_error_, 'train_error': self.train_error_,
                'cv_error': float(np.mean(self.val_error_))}
