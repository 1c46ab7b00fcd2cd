#!/usr/bin/env python3
"""Seed sensitivity of the skill learners: size, LCSS and robustness over training seeds.

bench_learners trains each learner once, at seed 0. The seed draws the augmentation noise,
the SVR's cross-validation folds and the NN's initial weights and batches, and the figures
move with it. Per letter, learner (time input on) and seed in ``--seeds``, this script trains
on the same demos as bench_learners (the shipped bags) and reports the model size, the
rollout's LCSS 5 % from the expert start and from ``--perturbations`` starts offset by 10 %
of the letter size (bench_learners.closed_loop), the largest end-point error and how many
perturbed rollouts miss the expert's end point by more than 2 mm (issue 4's criterion).
Prints a table and writes ``bench_seeds.json`` into ``--out``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import sys
import tempfile
import time

from bench_learners import PAPER, closed_loop, letter_arguments, load_demos, perturbed
import numpy as np

from haptic_teleop.files import write_text_atomically
from haptic_teleop.trajectory import Trajectory
from lcss_eval.report import KB
from skill_learner.model_store import save_model
from skill_learner.nn import NNSkill
from skill_learner.svr import SVRSkill

END_TOLERANCE_MM = 2.0


def seed_run(learner: str, seed: int, demos: list[Trajectory], perturbations: int,
             store: Path, letter: str) -> dict:
    """Train one learner at ``seed``; its size and closed-loop figures."""
    model = NNSkill(seed=seed) if learner == 'nn' else SVRSkill(seed=seed)
    model.fit(demos)
    reference = model.reference(demos[0])
    expert = Trajectory(np.arange(len(reference)) / model.rate_hz, reference)
    _, meta = save_model(model, store, f'{letter}_{learner}_{seed}')
    loop = closed_loop(model, expert, perturbed(model, reference[0], perturbations))
    ends = [run['endpoint_mm'] for run in loop['runs'][1:]]
    return {
        'seed': seed, 'model_bytes': meta['model_bytes'],
        'training_time_s': meta['training_time_s'],
        'lcss_expert_start': loop['lcss_expert_start'],
        'lcss_perturbed_min': loop['lcss_perturbed_min'],
        'lcss_perturbed_mean': loop['lcss_perturbed_mean'],
        'endpoint_mm_perturbed_max': loop['endpoint_mm_perturbed_max'],
        'perturbed_off_end': int(sum(end > END_TOLERANCE_MM for end in ends)),
    }


def summary(runs: list[dict]) -> dict:
    """Ranges over the seeds and the total of failed perturbed rollouts."""
    def span(key: str) -> list[float]:
        values = [run[key] for run in runs]
        return [min(values), float(np.mean(values)), max(values)]
    return {
        'kB': [v / KB for v in span('model_bytes')],
        'lcss_expert_start': span('lcss_expert_start'),
        'lcss_perturbed_min': min(run['lcss_perturbed_min'] for run in runs),
        'endpoint_mm_perturbed_max': max(run['endpoint_mm_perturbed_max'] for run in runs),
        'perturbed_off_end': sum(run['perturbed_off_end'] for run in runs),
    }


def print_table(results: dict, perturbations: int) -> None:
    """One row per letter and learner: ranges over the seeds."""
    print(f'{"letter":6} {"learner":7} {"kB min-max":>12} {"paper":>6} '
          f'{"LCSS min-mean-max":>19} {"pert min":>8} {"end mm":>7} {"off end":>9}')
    for letter, learners in results['letters'].items():
        for learner, entry in learners.items():
            s = entry['summary']
            lcss = '-'.join(f'{100 * v:.1f}' for v in s['lcss_expert_start'])
            total = perturbations * len(entry['runs'])
            print(f'{letter:6} {learner:7} {s["kB"][0]:5.1f}-{s["kB"][2]:<6.1f} '
                  f'{PAPER[letter][learner][0]:6} {lcss:>19} '
                  f'{100 * s["lcss_perturbed_min"]:8.1f} '
                  f'{s["endpoint_mm_perturbed_max"]:7.2f} '
                  f'{s["perturbed_off_end"]:>4}/{total:<4}')


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark."""
    parser = letter_arguments(__doc__.splitlines()[0])
    parser.set_defaults(learners=['svr', 'nn'])
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2, 3, 4])
    parser.add_argument('--perturbations', type=int, default=40)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    results = {'cpu_count': os.cpu_count(), 'seeds': args.seeds,
               'perturbations': args.perturbations, 'letters': {}}
    with tempfile.TemporaryDirectory() as store:
        for letter in args.letters:
            demos, source = load_demos(letter, args.bags)
            results['letters'][letter] = {}
            for learner in args.learners:
                runs = []
                for seed in args.seeds:
                    runs.append(seed_run(learner, seed, demos, args.perturbations, Path(store),
                                         letter))
                    print(f'  {letter} {learner} seed {seed}: '
                          f'{runs[-1]["model_bytes"] / KB:.1f} kB, '
                          f'LCSS {runs[-1]["lcss_expert_start"]:.3f}, '
                          f'{runs[-1]["perturbed_off_end"]} off end ({source})', flush=True)
                results['letters'][letter][learner] = {'runs': runs, 'summary': summary(runs)}
    results['elapsed_s'] = time.perf_counter() - started
    print_table(results, args.perturbations)
    path = args.out / 'bench_seeds.json'
    write_text_atomically(path, json.dumps(results, indent=1))
    print(f'wrote {path} ({results["elapsed_s"]:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
