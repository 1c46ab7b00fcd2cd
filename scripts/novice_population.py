"""Skill transfer over a population of simulated novices (pure closed loop, no ROS).

The main job guides one novice (seed 1) through the node graph. This script asks how far its
figures generalise: ``--novices`` novices (seeds 0..N-1 of haptic_teleop.hands.NoviceHand)
write each letter unguided and then guided by guidance.novice_trial's field (the gains and
3.3 N force limit of the main job) along the expert's second demo, the ideal guidance path
(the learned skill driving the arm can only do worse). Scores: LCSS 5 % against the expert's
first demo (lcss_eval.metrics.score, the default protocol). Prints per letter the mean and
range of the unguided and guided scores and how many novices meet the target of issue 5
(guided >= 90 % and >= 25 points above unguided); writes novice_population.json to ``--out``.

Learning over trials (``--trials``, as the main job's training session): each novice then
keeps training (guidance.novice_trial.training_session, learning rate ``--rate``), a guided
trial followed by an unguided one; per trial the mean guided and unguided-after scores and
how many novices meet the target in the guided trial (gain over the unguided score before
training) and reach 90 % unguided. As in the main job, the field's centre waits up to
``--max-lag`` s for a novice that lags along the path in the protocol's guided trial and is
time-indexed, the paper's, in the learning over trials (``--training-max-lag`` 0;
guidance.timing), and every guided trial holds the letter's end ``--lead-out`` s.
"""

import argparse
import dataclasses
from pathlib import Path
import time

import numpy as np

from guidance.novice_trial import (
    GUIDED_LEAD_OUT_S,
    TRAINING_CONFIG,
    TRIAL_CONFIG,
    run_trial,
    training_session,
)
from guidance.renderer import RendererConfig
from haptic_teleop.hands import NoviceHand
from haptic_teleop.handwriting import expert_trajectory
from lcss_eval.metrics import score
from lcss_eval.trajectory_io import write_json
from skill_learner.policy import MAX_HOLD_S

GUIDED_TARGET, GAIN_TARGET = 90.0, 25.0


def letter_population(text: str, novices: int, trials: int = 1, rate: float = 0.5,
                      config: RendererConfig = TRIAL_CONFIG,
                      training_config: RendererConfig = TRAINING_CONFIG,
                      lead_out: float = GUIDED_LEAD_OUT_S) -> dict:
    """Unguided and guided LCSS 5 % (%) of ``novices`` novices writing ``text``, per trial.

    The protocol's guided trial uses ``config``, the learning over trials ``training_config``;
    every guided trial holds the letter's end ``lead_out`` s.
    """
    expert = expert_trajectory(text, 0)
    guide = expert_trajectory(text, 1)
    first, unguided, guided, peak = [], [], [], 0.0
    for seed in range(novices):
        trial = run_trial(NoviceHand(text, seed), guide, config, lead_out=lead_out)
        first.append(100.0 * score(expert, trial.trajectory)['lcss_5'])
        session = training_session(text, guide, trials, rate, seed, training_config, lead_out)
        unguided.append([100.0 * score(expert, r.trajectory)['lcss_5']
                         for r in session['unguided']])
        guided.append([100.0 * score(expert, r.trajectory)['lcss_5']
                       for r in session['guided']])
        peak = max([peak, trial.peak_force, *(r.peak_force for r in session['guided'])])
    first, unguided, guided = np.array(first), np.array(unguided), np.array(guided)
    before = unguided[:, 0]
    meets = (guided >= GUIDED_TARGET) & (guided - before[:, None] >= GAIN_TARGET)
    meets_first = (first >= GUIDED_TARGET) & (first - before >= GAIN_TARGET)
    return {'unguided': np.round(before, 1).tolist(), 'guided': np.round(first, 1).tolist(),
            'unguided_mean': round(float(before.mean()), 1),
            'guided_mean': round(float(first.mean()), 1),
            'gain_mean': round(float((first - before).mean()), 1),
            'novices_meeting_target': int(meets_first.sum()), 'peak_force_n': round(peak, 2),
            'learning_rate': rate,
            'guided_mean_by_trial': np.round(guided.mean(axis=0), 1).tolist(),
            'unguided_after_mean_by_trial': np.round(unguided[:, 1:].mean(axis=0), 1).tolist(),
            'meeting_target_by_trial': meets.sum(axis=0).tolist(),
            'unguided_at_90_by_trial': (unguided[:, 1:] >= GUIDED_TARGET).sum(axis=0).tolist()}


def main(argv: list[str] | None = None) -> int:
    """Run the population, print the table, write the JSON; 0 on success."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--letters', nargs='+', default=['3', 'b', 'ML'])
    parser.add_argument('--novices', type=int, default=8, help='novices (seeds 0..N-1)')
    parser.add_argument('--trials', type=int, default=3,
                        help='guided trials of the learning over trials (default 3)')
    parser.add_argument('--rate', type=float, default=0.5,
                        help='learning rate of the novices (default 0.5)')
    parser.add_argument('--max-lag', type=float, default=TRIAL_CONFIG.max_lag,
                        help="longest wait of the field's centre for a lagging novice in the "
                        f'guided trial, s (guidance.timing; default {TRIAL_CONFIG.max_lag:g}, '
                        '0: time-indexed)')
    parser.add_argument('--training-max-lag', type=float, default=TRAINING_CONFIG.max_lag,
                        help='the same in the learning over trials (default '
                        f'{TRAINING_CONFIG.max_lag:g})')
    parser.add_argument('--lead-out', type=float, default=GUIDED_LEAD_OUT_S,
                        help="how long each guided trial holds the letter's end, s (default "
                        f'{GUIDED_LEAD_OUT_S:g}, as the main job)')
    parser.add_argument('--out', type=Path, default=Path('out/bench'))
    args = parser.parse_args(argv)
    if args.novices < 1 or args.trials < 1:
        parser.error('--novices and --trials must be at least 1')
    if not 0.0 <= args.rate <= 1.0:
        parser.error('--rate must be in [0, 1]')
    if not (0.0 <= args.max_lag <= 0.1 and 0.0 <= args.training_max_lag <= 0.1):
        parser.error("--max-lag and --training-max-lag must be in [0, 0.1] s (guidance's range)")
    if not 0.0 <= args.lead_out <= MAX_HOLD_S:
        parser.error(f"--lead-out must be in [0, {MAX_HOLD_S:g}] s (skill_learner's range)")
    config = dataclasses.replace(TRIAL_CONFIG, max_lag=args.max_lag)
    training = dataclasses.replace(TRAINING_CONFIG, max_lag=args.training_max_lag,
                                   timing_gain=TRIAL_CONFIG.timing_gain)
    start = time.perf_counter()
    letters = {text: letter_population(text, args.novices, args.trials, args.rate, config,
                                       training, args.lead_out) for text in args.letters}
    print(f"{args.novices} simulated novices, guided along the expert's second demo "
          f'(K {config.stiffness:.0f} N/m, limit {config.force_limit} N, centre waits up to '
          f'{config.max_lag:g} s, in the training {training.max_lag:g} s, end held '
          f'{args.lead_out:g} s); LCSS 5 % against the expert (%)')
    print(f'{"letter":<7}{"unguided mean (range)":>24}{"guided mean (range)":>24}'
          f'{"gain":>7}{"meet >=90 & +25":>17}')
    for text, row in letters.items():
        print(f'{text:<7}{row["unguided_mean"]:>8.1f} ({min(row["unguided"]):.1f}-'
              f'{max(row["unguided"]):.1f}){"":>4}{row["guided_mean"]:>8.1f} '
              f'({min(row["guided"]):.1f}-{max(row["guided"]):.1f}){"":>4}'
              f'{row["gain_mean"]:>+7.1f}{row["novices_meeting_target"]:>10d} of {args.novices}')
    print(f'\nlearning over {args.trials} trials (rate {args.rate:g}): per trial the mean guided '
          '/ unguided-after LCSS, novices meeting the target guided, novices at 90 % unguided')
    for text, row in letters.items():
        cells = [f'{g:.1f} / {u:.1f} ({m}, {n})' for g, u, m, n in zip(
            row['guided_mean_by_trial'], row['unguided_after_mean_by_trial'],
            row['meeting_target_by_trial'], row['unguided_at_90_by_trial'])]
        print(f'{text:<7}' + '   '.join(cells))
    args.out.mkdir(parents=True, exist_ok=True)
    result = {'novices': args.novices, 'trials': args.trials, 'stiffness': config.stiffness,
              'damping': config.damping,
              'pose_extrapolation': config.pose_extrapolation,
              'force_limit': config.force_limit, 'max_lag': config.max_lag,
              'training_max_lag': training.max_lag, 'timing_gain': config.timing_gain,
              'lead_out': args.lead_out,
              'integral_gain': config.integral_gain,
              'letters': letters,
              'seconds': round(time.perf_counter() - start, 1)}
    path = args.out / 'novice_population.json'
    write_json(path, result)
    print(f'wrote {path} ({result["seconds"]} s)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
