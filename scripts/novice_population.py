"""Skill transfer over a population of simulated novices (pure closed loop, no ROS).

The main job guides one novice (seed 1) through the node graph. This script asks how far its
figures generalise: ``--novices`` novices (seeds 0..N-1 of haptic_teleop.hands.NoviceHand)
write each letter unguided and then guided by guidance.novice_trial's field (the gains and
3.3 N force limit of the main job) along the expert's second demo, the ideal guidance path
(the learned skill driving the arm can only do worse). Scores: LCSS 5 % against the expert's
first demo (lcss_eval.metrics.score, the default protocol). Prints per letter the mean and
range of the unguided and guided scores and how many novices meet the target of issue 5
(guided >= 90 % and >= 25 points above unguided); writes novice_population.json to ``--out``.
"""

import argparse
import json
from pathlib import Path
import time

import numpy as np

from guidance.novice_trial import TRIAL_CONFIG, novice_trial, run_trial
from haptic_teleop.files import write_text_atomically
from haptic_teleop.hands import NoviceHand
from haptic_teleop.handwriting import expert_trajectory
from lcss_eval.metrics import score

GUIDED_TARGET, GAIN_TARGET = 90.0, 25.0


def letter_population(text: str, novices: int) -> dict:
    """Unguided and guided LCSS 5 % (%) of ``novices`` novices writing ``text``."""
    expert = expert_trajectory(text, 0)
    guide = expert_trajectory(text, 1)
    unguided, guided, peak = [], [], 0.0
    for seed in range(novices):
        unguided.append(100.0 * score(expert, novice_trial(text, seed))['lcss_5'])
        record = run_trial(NoviceHand(text, seed), guide)
        guided.append(100.0 * score(expert, record.trajectory)['lcss_5'])
        peak = max(peak, record.peak_force)
    gains = np.subtract(guided, unguided)
    meets = [g >= GUIDED_TARGET and d >= GAIN_TARGET for g, d in zip(guided, gains)]
    return {'unguided': [round(u, 1) for u in unguided], 'guided': [round(g, 1) for g in guided],
            'unguided_mean': round(float(np.mean(unguided)), 1),
            'guided_mean': round(float(np.mean(guided)), 1),
            'gain_mean': round(float(np.mean(gains)), 1),
            'novices_meeting_target': int(sum(meets)), 'peak_force_n': round(peak, 2)}


def main(argv: list[str] | None = None) -> int:
    """Run the population, print the table, write the JSON; 0 on success."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--letters', nargs='+', default=['3', 'b', 'ML'])
    parser.add_argument('--novices', type=int, default=8, help='novices (seeds 0..N-1)')
    parser.add_argument('--out', type=Path, default=Path('out/bench'))
    args = parser.parse_args(argv)
    if args.novices < 1:
        parser.error('--novices must be at least 1')
    start = time.perf_counter()
    letters = {text: letter_population(text, args.novices) for text in args.letters}
    print(f"{args.novices} simulated novices, guided along the expert's second demo "
          f'(K {TRIAL_CONFIG.stiffness:.0f} N/m, limit {TRIAL_CONFIG.force_limit} N); '
          'LCSS 5 % against the expert (%)')
    print(f'{"letter":<7}{"unguided mean (range)":>24}{"guided mean (range)":>24}'
          f'{"gain":>7}{"meet >=90 & +25":>17}')
    for text, row in letters.items():
        print(f'{text:<7}{row["unguided_mean"]:>8.1f} ({min(row["unguided"]):.1f}-'
              f'{max(row["unguided"]):.1f}){"":>4}{row["guided_mean"]:>8.1f} '
              f'({min(row["guided"]):.1f}-{max(row["guided"]):.1f}){"":>4}'
              f'{row["gain_mean"]:>+7.1f}{row["novices_meeting_target"]:>10d} of {args.novices}')
    args.out.mkdir(parents=True, exist_ok=True)
    result = {'novices': args.novices, 'stiffness': TRIAL_CONFIG.stiffness,
              'force_limit': TRIAL_CONFIG.force_limit, 'letters': letters,
              'seconds': round(time.perf_counter() - start, 1)}
    path = args.out / 'novice_population.json'
    write_text_atomically(path, json.dumps(result, indent=2) + '\n')
    print(f'wrote {path} ({result["seconds"]} s)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
