"""Replay the main job's guided trials in the pure loop: the field's gains and delay, offline.

A main job (``skill_experiment --out DIR``) saves each guided trial's guidance path, the
skill's /skill/target as the recorder heard it (``DIR/trajectories/<letter>_<role>_target.npz``),
beside the novice's writing and the expert's demo. This script guides the same novice
(haptic_teleop.hands.NoviceHand, the main job's seed) along those recorded targets in
guidance.novice_trial's closed loop (the guidance node's very servo computation, on the main
job's writing surface), so that a field's gains (``--set stiffness=900``: any numeric
guidance.renderer.RendererConfig field, repeatable) can be asked of the skills the node graph
learned without running it. ``--force-delay`` is how many milliseconds late the stylus feels the
force, as over the graph's DDS hops (several values: one replay each). ``--device-rate 500``
gives the field the stylus's pose at 500 Hz only, differentiated as guidance does, and
``--pose-delay`` milliseconds late (the graph's /omni/pose; by default the field gets the
stylus's own pose and velocity at every 1 ms tick). As in the node graph the
stylus starts where a fresh novice device rests, the hand reaches from there, and the skill's
first target comes ``lcss_eval.experiment.GUIDED_LEAD_IN_S`` before the hand's writing onset
(the graph's request adds a few ms: ``skill_start_after_onset_s``), with no force before it.
The writing scored is the stylus from its onset (LCSS 5 % against the run's expert).

Prints per letter and learner the mean and lowest replayed LCSS beside the recorded ones,
and writes replay_guided.json to ``--out``. On 60 guided trials of 14 past main jobs the replay
at 2 ms was within 0.7 points of the recorded mean on every letter and learner but the NN's
'b' (docs/RESULTS.md, "The guided trials replayed").
"""

import argparse
import dataclasses
from multiprocessing import Pool
from pathlib import Path
import time

import numpy as np

from guidance.novice_trial import SERVO_RATE, SETPOINT_RATE, TRIAL_CONFIG, run_trial
from guidance.renderer import RendererConfig
from haptic_teleop.hands import NoviceHand
from haptic_teleop.handwriting import expert_trajectory
from haptic_teleop.trajectory import Trajectory
from haptic_teleop.workspace import WorkspaceMap, default_map
from lcss_eval.experiment import DEMOS, GUIDED_LEAD_IN_S, NOVICE_SEED
from lcss_eval.metrics import score
from lcss_eval.report import LEARNERS
from lcss_eval.trajectory_io import load_trajectory, write_json


def guided_trials(run_dirs: list[Path]) -> list[tuple[Path, str, str]]:
    """Every (run directory, letter, learner) whose guided trial and target were saved."""
    found = []
    for run in run_dirs:
        for letter in DEMOS:
            for learner in LEARNERS:
                saved = run / 'trajectories' / f'{letter}_novice_guided_{learner}'
                if all(Path(f'{saved}{end}.npz').exists() for end in ('', '_target')) and \
                        (run / 'trajectories' / f'{letter}_expert.npz').exists():
                    found.append((run, letter, learner))
    return found


def device_target(t: np.ndarray, xyz: np.ndarray, wmap: WorkspaceMap) -> Trajectory:
    """Return the recorded targets (arm frame) at 100 Hz in the device frame, from time 0.

    The recorder's stamps jitter: the path is interpolated onto the learner's 100 Hz clock.
    """
    clock = np.arange(0.0, t[-1] - t[0] + 1e-9, 1.0 / SETPOINT_RATE)
    robot = np.column_stack([np.interp(clock, t - t[0], xyz[:, axis]) for axis in range(3)])
    device = wmap.to_device(robot)
    return Trajectory(clock, device, np.gradient(device, clock, axis=0))


def ticks(ms: float) -> int:
    """Whole servo ticks of ``ms`` milliseconds."""
    return int(round(ms * 1e-3 * SERVO_RATE))


def replay(run: Path, letter: str, learner: str, config: RendererConfig,
           force_delay_ms: float, device_rate: float = 0.0, pose_delay_ms: float = 0.0
           ) -> float:
    """LCSS 5 % (%) of the novice guided along the run's recorded targets of ``learner``."""
    saved = run / 'trajectories'
    expert = load_trajectory(saved / f'{letter}_expert.npz')
    t, xyz = load_trajectory(saved / f'{letter}_novice_guided_{learner}_target.npz')
    # A fresh novice device rests above the glyph's first stroke, and its hand reaches from
    # there to where it remembers the letter's start.
    rest = expert_trajectory(letter, NOVICE_SEED, rate_hz=100.0).pos[0]
    hand = NoviceHand(letter, NOVICE_SEED, start=rest)
    wmap = default_map()
    stylus = run_trial(hand, device_target(t, xyz, wmap), config, start=rest,
                       force_delay=ticks(force_delay_ms), writing_surface=True,
                       device_rate=device_rate, pose_delay=ticks(pose_delay_ms),
                       target_at=max(0.0, hand.writing_onset - GUIDED_LEAD_IN_S)).trajectory
    writing = stylus.t >= hand.writing_onset
    robot = wmap.to_robot(stylus.pos[writing])
    return 100.0 * score(expert, (stylus.t[writing], robot))['lcss_5']


def recorded(run: Path, letter: str, learner: str) -> float:
    """LCSS 5 % (%) of the run's own guided trial (as the main job scores it)."""
    saved = run / 'trajectories'
    return 100.0 * score(load_trajectory(saved / f'{letter}_expert.npz'),
                         load_trajectory(saved / f'{letter}_novice_guided_{learner}.npz')
                         )['lcss_5']


def summary(scores: list[float]) -> dict:
    """Count, mean and lowest of scores (%)."""
    return {'n': len(scores), 'mean': round(float(np.mean(scores)), 1),
            'min': round(float(np.min(scores)), 1)}


def parse_setting(text: str) -> tuple[str, float]:
    """``name=value`` of a numeric RendererConfig field (argparse type)."""
    name, _, value = text.partition('=')
    numeric = {f.name for f in dataclasses.fields(RendererConfig) if f.type in ('float', float)}
    if name not in numeric:
        raise argparse.ArgumentTypeError(f'{name!r} is not one of {sorted(numeric)}')
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r}: the value is not a number') from None


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('runs', nargs='+', type=Path, help='output directories of main jobs')
    parser.add_argument('--set', dest='settings', action='append', type=parse_setting,
                        default=[], metavar='NAME=VALUE', help='a field parameter other than '
                        "the main job's (guidance.novice_trial.TRIAL_CONFIG); repeatable")
    parser.add_argument('--force-delay', nargs='+', type=float, default=[2.0], metavar='MS',
                        help='milliseconds from the force to the stylus, in whole servo ticks '
                        '(1 ms; default: 2)')
    parser.add_argument('--device-rate', type=float, default=0.0, metavar='HZ',
                        help="the rate of the stylus's poses the field gets, differentiated "
                        'for its velocity (default 0: its own pose and velocity every tick)')
    parser.add_argument('--pose-delay', type=float, default=0.0, metavar='MS',
                        help='milliseconds from the pose to the field, in whole servo ticks')
    parser.add_argument('--out', type=Path, default=Path('out/replay'))
    args = parser.parse_args(argv)
    if not 0.0 <= args.device_rate <= SERVO_RATE or args.pose_delay < 0.0:
        parser.error(f'--device-rate must be within 0-{SERVO_RATE:g} Hz and --pose-delay >= 0')
    trials = guided_trials(args.runs)
    if not trials:
        parser.error('no saved guided trial with its target in the given directories')
    config = dataclasses.replace(TRIAL_CONFIG, **dict(args.settings))
    began = time.monotonic()
    per_trial = [{'run': str(run), 'letter': letter, 'learner': learner,
                  'recorded': round(recorded(run, letter, learner), 1), 'replayed': {}}
                 for run, letter, learner in trials]
    with Pool() as pool:  # one trial a process: each is a 1 kHz loop of several seconds
        for delay in args.force_delay:
            scores = pool.starmap(replay, [(run, letter, learner, config, delay,
                                            args.device_rate, args.pose_delay)
                                           for run, letter, learner in trials])
            for entry, value in zip(per_trial, scores):
                entry['replayed'][f'{delay:g} ms'] = round(value, 1)

    def by_letter(value) -> dict:
        groups = {}
        for entry in per_trial:
            groups.setdefault(f"{entry['letter']} {entry['learner']}", []).append(value(entry))
        return {key: summary(scores) for key, scores in groups.items()}

    result = {'settings': dict(args.settings), 'device_rate_hz': args.device_rate,
              'pose_delay_ms': args.pose_delay, 'runs': [str(run) for run in args.runs],
              'recorded': by_letter(lambda entry: entry['recorded']),
              'replayed': {f'{delay:g} ms': by_letter(lambda entry, d=f'{delay:g} ms':
                                                      entry['replayed'][d])
                           for delay in args.force_delay},
              'trials': per_trial}
    result['seconds'] = round(time.monotonic() - began, 1)
    poses = (f'poses at {args.device_rate:g} Hz, {args.pose_delay:g} ms late'
             if args.device_rate else f'poses every tick, {args.pose_delay:g} ms late')
    print(f'{len(trials)} guided trials of {len(args.runs)} runs, field '
          f'{dict(args.settings) or "of the main job"}, {poses} ({result["seconds"]} s)')
    print('letter learner   recorded mean / min   ' + '   '.join(
        f'replayed at {delay} mean / min' for delay in result['replayed']))
    for key, rec in result['recorded'].items():
        cells = [f"{rep[key]['mean']:5.1f} / {rep[key]['min']:5.1f}"
                 for rep in result['replayed'].values()]
        print(f"{key:14s} n={rec['n']:2d}  {rec['mean']:5.1f} / {rec['min']:5.1f}       "
              + '            '.join(cells))
    path = args.out / 'replay_guided.json'
    write_json(path, result)
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
