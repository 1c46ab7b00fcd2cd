#!/usr/bin/env python3
"""Benchmark of the skill learners beside the paper's Tables I-III.

Per letter ('3', 'b', 'ML') and learner (NN, SVR; with and without the time input): training
time, model size, CV / training error, per-tick inference latency (numpy; LIBSVM's own
svm_predict for comparison), closed-loop rollout LCSS and end-point error from the expert
start and from starts perturbed by 10 % of the letter size, and whether the skill keeps
moving after its end (the paper's circling 'b'). For the SVR also the exhaustive versus fast
search (time and optimum) and the joblib speed-up with 1 versus ``--n-jobs`` workers.
Rollouts start at the first demo's start and are scored (lcss_eval default protocol) against
that demo's raw positions over the span the skill learned (``SkillEstimator.reference``:
rest and the trembling hesitation before the stroke trimmed, as in training). With
``--nn-full-batch`` the NN is also trained with one full-batch step per iteration.

Demos are the recorded bags ``<bags>/expert_<letter>_<i>`` when they exist, otherwise the
expert hand model of haptic_teleop.handwriting mapped into arm_base. Prints a table and
writes ``bench_learners.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

from haptic_teleop.bag_io import read_trajectory
from haptic_teleop.files import write_text_atomically
from haptic_teleop.handwriting import expert_trajectory
from haptic_teleop.trajectory import Trajectory
from haptic_teleop.workspace import default_map
from lcss_eval.metrics import score
from lcss_eval.report import KB
from skill_learner.model_store import save_model
from skill_learner.nn import NNSkill
from skill_learner.policy import SkillPolicy, rollout
from skill_learner.svr import SVRSkill

PAPER = {  # Tables I-III of the paper: size kB, training time s, LCSS %
    '3': {'nn': (2, 57, 65.7), 'svr': (17, 1.39, 87.7), 'raw_kB': 27},
    'b': {'nn': (4, 62, 83.5), 'svr': (14, 5.62, 85.6), 'raw_kB': 22},
    'ML': {'nn': (6, 183, 42.9), 'svr': (21, 9.31, None), 'raw_kB': 36},
}
DEMOS = {'3': 1, 'b': 2, 'ML': 2}


def load_demos(letter: str, bags: Path) -> tuple[list[Trajectory], str]:
    """Demos of ``letter`` from the bags, or from the expert hand model if none exist."""
    paths = [bags / f'expert_{letter}_{i}' for i in range(1, DEMOS[letter] + 1)]
    if all(p.exists() for p in paths):
        return [read_trajectory(p) for p in paths], 'bags'
    wmap = default_map()
    demos = []
    for seed in range(1, DEMOS[letter] + 1):
        device = expert_trajectory(letter, seed)
        demos.append(Trajectory(device.t, wmap.to_robot(device.pos)))
    return demos, 'handwriting model'


def tick_latency_us(policy: SkillPolicy, x0: np.ndarray, calls: int = 2000) -> float:
    """Median wall time of one SkillPolicy.step (3 axes) in microseconds."""
    v = np.zeros(3)
    times = np.empty(calls)
    for k in range(calls):
        start = time.perf_counter()
        policy.step(x0, v, 0.5 * policy.duration)
        times[k] = time.perf_counter() - start
    return float(np.median(times) * 1e6)


def libsvm_latency_us(model: SVRSkill, x: np.ndarray, calls: int = 200) -> float:
    """Median wall time of LIBSVM's svm_predict for one tick (3 axes) in microseconds."""
    times = np.empty(calls)
    for k in range(calls):
        start = time.perf_counter()
        model.predict_libsvm(x)
        times[k] = time.perf_counter() - start
    return float(np.median(times) * 1e6)


def closed_loop(model, expert: Trajectory, starts: list[np.ndarray]) -> dict:
    """LCSS / end-point error of rollouts, and motion after the skill's end."""
    policy = SkillPolicy(model)
    runs = []
    for start in starts:
        traj = rollout(policy, start, np.zeros(3))
        result = score(expert, traj)
        runs.append({'lcss_5': result['lcss_5'], 'lcss_2_5': result['lcss_2_5'],
                     'endpoint_mm': 1e3 * result['endpoint_error_m'],
                     'duration_s': traj.duration})
    long = rollout(policy, starts[0], np.zeros(3), horizon_s=2.0 * policy.duration)
    after = long.pos[long.t >= policy.duration]
    travel = float(np.sum(np.linalg.norm(np.diff(after, axis=0), axis=1)))
    return {
        'lcss_expert_start': runs[0]['lcss_5'], 'lcss_2_5_expert_start': runs[0]['lcss_2_5'],
        'endpoint_mm_expert_start': runs[0]['endpoint_mm'],
        'lcss_perturbed_min': min(r['lcss_5'] for r in runs[1:]),
        'lcss_perturbed_mean': float(np.mean([r['lcss_5'] for r in runs[1:]])),
        'endpoint_mm_perturbed_max': max(r['endpoint_mm'] for r in runs[1:]),
        'travel_after_end_mm': 1e3 * travel, 'runs': runs,
    }


def perturbed(model, start: np.ndarray, count: int, seed: int = 7) -> list[np.ndarray]:
    """Expert start plus ``count`` starts offset by 10 % of the letter size."""
    rng = np.random.default_rng(seed)
    out = [start.copy()]
    for _ in range(count):
        d = rng.normal(size=3)
        out.append(start + d / np.linalg.norm(d) * 0.1 * model.size_)
    return out


def bench_letter(letter: str, args: argparse.Namespace, store: Path) -> dict:
    """All figures for one letter."""
    demos, source = load_demos(letter, args.bags)
    out = {'source': source, 'demos': len(demos), 'learners': {}}
    variants = [(learner, use_time, {}) for learner in args.learners for use_time in (True, False)]
    if args.nn_full_batch and 'nn' in args.learners:
        variants.append(('nn', True, {'batch_size': 0}))
    for learner, use_time, extra in variants:
        if learner == 'nn':
            model = NNSkill(use_time=use_time, n_threads=args.nn_threads, **extra)
        else:
            model = SVRSkill(use_time=use_time, n_jobs=args.n_jobs)
        model.fit(demos)
        # Reference: the first demo's raw positions over the span the skill learned.
        expert_p = model.reference(demos[0])
        expert = Trajectory(np.arange(len(expert_p)) / 100.0, expert_p)
        _, meta = save_model(model, store, letter)
        x0 = np.concatenate([model.start_, np.zeros(3), [0.5]])[: model.n_features]
        row = {
            'training_time_s': meta['training_time_s'], 'model_bytes': meta['model_bytes'],
            'cv_error': meta['cv_error'], 'train_rmse_mps': meta['train_rmse_mps'],
            'tick_us_numpy': tick_latency_us(SkillPolicy(model), model.start_),
            **closed_loop(model, expert,
                           perturbed(model, expert_p[0], args.perturbations)),
        }
        if learner == 'nn':
            row['hidden'] = meta['hidden']
        else:
            row['tick_us_libsvm'] = libsvm_latency_us(model, x0)
            row['n_sv'] = meta['n_sv']
            row['best'] = [(b['log2_C'], b['log2_gamma']) for b in meta['best']]
            err = np.max(np.abs(model.predict(x0) - model.predict_libsvm(x0)))
            row['numpy_vs_libsvm_max_abs'] = float(err)
        key = (learner if use_time else f'{learner}_notime') + ('_fullbatch' if extra else '')
        out['learners'][key] = row
        print(f'  {letter} {key}: {row["training_time_s"]:.2f} s, '
              f'{row["model_bytes"] / KB:.1f} kB, LCSS {row["lcss_expert_start"]:.3f}',
              flush=True)
    if 'svr' in args.learners and letter in args.exhaustive:
        out['search'] = bench_search(demos, args)
    return out


def bench_search(demos: list[Trajectory], args: argparse.Namespace) -> dict:
    """Exhaustive versus fast search (time, optimum) and the joblib speed-up."""
    Xs, Ys = SVRSkill().training_rows(demos)
    # Untimed: the joblib workers start and import LIBSVM on their first search (about 1 s).
    SVRSkill(n_jobs=args.n_jobs).search_grid(Xs, Ys)
    result = {}
    for mode, jobs in (('fast', 1), ('fast', args.n_jobs), ('exhaustive', args.n_jobs)):
        start = time.perf_counter()
        best, evaluated = SVRSkill(search=mode, n_jobs=jobs).search_grid(Xs, Ys)
        result[f'{mode}_jobs{jobs}'] = {'time_s': time.perf_counter() - start,
                                        'evaluated': evaluated,
                                        'best': [(c, g, m) for c, g, m in best]}
    fast = result[f'fast_jobs{args.n_jobs}']['best']
    full = result[f'exhaustive_jobs{args.n_jobs}']['best']
    result['fast_over_exhaustive_cv_mse'] = [f[2] / e[2] for f, e in zip(fast, full)]
    result['speedup_fast'] = (result['fast_jobs1']['time_s']
                              / result[f'fast_jobs{args.n_jobs}']['time_s'])
    return result


def print_table(results: dict) -> None:
    """Our figures beside the paper's."""
    head = (f'{"letter":6} {"learner":11} {"train s":>8} {"paper":>6} {"kB":>6} {"paper":>6} '
            f'{"LCSS":>6} {"2.5%":>6} {"pert":>6} {"paper":>6} {"end mm":>7} {"after":>7} '
            f'{"tick us":>8}')
    print(head)
    print('-' * len(head))
    for letter, res in results['letters'].items():
        for key, row in res['learners'].items():
            paper = PAPER[letter].get(key)
            p_size, p_time, p_lcss = paper if paper else (None, None, None)
            fmt = (lambda v, f: f'{v:{f}}' if v is not None else '-')  # noqa: E731
            print(f'{letter:6} {key:11} {row["training_time_s"]:8.2f} {fmt(p_time, "6.2f"):>6} '
                  f'{row["model_bytes"] / KB:6.1f} {fmt(p_size, "6.0f"):>6} '
                  f'{100 * row["lcss_expert_start"]:6.1f} '
                  f'{100 * row["lcss_2_5_expert_start"]:6.1f} '
                  f'{100 * row["lcss_perturbed_min"]:6.1f} '
                  f'{fmt(p_lcss, "6.1f"):>6} {row["endpoint_mm_perturbed_max"]:7.2f} '
                  f'{row["travel_after_end_mm"]:7.2f} {row["tick_us_numpy"]:8.1f}')
        if 'search' in res:
            s = res['search']
            print(f'{letter:6} SVR search: fast {s["fast_jobs1"]["time_s"]:.1f} s (1 job), '
                  f'exhaustive {max(v["time_s"] for k, v in s.items() if k.startswith("exh")):.1f}'
                  f' s; fast/exhaustive CV MSE '
                  f'{", ".join(f"{r:.3f}" for r in s["fast_over_exhaustive_cv_mse"])}; '
                  f'joblib speed-up {s["speedup_fast"]:.2f}x')


def letter_arguments(description: str) -> argparse.ArgumentParser:
    """Command line shared by the learner benchmarks: --out, --bags, --letters, --learners."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument('--out', type=Path, default=Path('out/bench'), help='output directory')
    parser.add_argument('--bags', type=Path, default=Path(__file__).resolve().parents[1] / 'bags')
    parser.add_argument('--letters', nargs='+', default=['3', 'b', 'ML'], choices=list(PAPER))
    parser.add_argument('--learners', nargs='+', default=['nn', 'svr'], choices=['nn', 'svr'])
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark."""
    parser = letter_arguments(__doc__.splitlines()[0])
    parser.add_argument('--exhaustive', nargs='*', default=['3'],
                        help='letters on which to time the exhaustive 21 x 21 search')
    parser.add_argument('--n-jobs', type=int, default=2)
    parser.add_argument('--nn-threads', type=int, default=1)
    parser.add_argument('--perturbations', type=int, default=4)
    parser.add_argument('--nn-full-batch', action='store_true',
                        help='also train the NN with one full-batch step per iteration')
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    results = {'cpu_count': os.cpu_count(), 'load_avg': os.getloadavg(), 'letters': {}}
    with tempfile.TemporaryDirectory() as store:
        for letter in args.letters:
            print(f'letter {letter}', flush=True)
            results['letters'][letter] = bench_letter(letter, args, Path(store))
    results['paper'] = PAPER
    results['load_avg_end'] = os.getloadavg()
    print_table(results)
    path = args.out / 'bench_learners.json'
    write_text_atomically(path, json.dumps(results, indent=1))
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
