"""Command line ``lcss_score``: score a candidate bag or .npz against an expert bag."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from lcss_eval.metrics import DEFAULT_RATE_HZ, RESAMPLE_MODES, score, unmatched_expert_samples
from lcss_eval.trajectory_io import load_trajectory


def main(argv: list[str] | None = None) -> int:
    """Print the default-protocol metrics (exit 1 with a message on bad input)."""
    parser = argparse.ArgumentParser(
        prog='lcss_score', description='Score a trajectory against an expert with the default '
        'protocol (LCSS at 5 %% and 2.5 %%, DTW, Frechet, end-point error).')
    parser.add_argument('--expert', required=True, help='expert bag directory or .npz')
    parser.add_argument('--candidate', required=True, help='candidate bag directory or .npz')
    parser.add_argument('--topic', default='/arm/ee_pose', help='pose topic read from bags')
    parser.add_argument('--resample', choices=RESAMPLE_MODES, default='time')
    parser.add_argument('--json', action='store_true', help='print JSON')
    parser.add_argument('--where', action='store_true',
                        help="also how many of the expert's samples the LCSS (5 %%) lost, and "
                        'among which')
    args = parser.parse_args(argv)
    try:
        expert = load_trajectory(args.expert, args.topic)
        candidate = load_trajectory(args.candidate, args.topic)
        result: dict[str, Any] = dict(score(expert, candidate, args.resample))
        if args.where:
            count, among = unmatched_expert_samples(expert, candidate,
                                                    resample_mode=args.resample)
            result.update(unmatched_5=count, unmatched_5_among=among.tolist())
    except Exception as error:
        print(f'lcss_score: {type(error).__name__}: {error}', file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(result))
        return 0
    print(f'LCSS (5 %)      {100 * result["lcss_5"]:6.1f} %')
    print(f'LCSS (2.5 %)    {100 * result["lcss_2_5"]:6.1f} %')
    print(f'DTW / sample    {1e3 * result["dtw"]:6.2f} mm')
    print(f'Frechet         {1e3 * result["frechet"]:6.2f} mm')
    print(f'end-point error {1e3 * result["endpoint_error_m"]:6.2f} mm')
    if args.where:
        print(describe_unmatched(result['unmatched_5'], result['unmatched_5_among'],
                                 args.resample))
    return 0


def describe_unmatched(count: int, among: list[int], resample_mode: str) -> str:
    """One line: how many of the expert's samples the LCSS (5 %) lost, and among which."""
    text = f'unmatched (5 %) {count} samples'
    if not count:
        return text
    timed = resample_mode == 'time'
    step = 1.0 / DEFAULT_RATE_HZ if timed else 1.0
    indices = np.asarray(among)
    breaks = np.flatnonzero(np.diff(indices) != 1)  # runs of consecutive samples
    runs = [f'{a * step:g}' if a == b else f'{a * step:g}-{b * step:g}'
            for a, b in zip(indices[np.r_[0, breaks + 1]], indices[np.r_[breaks, -1]])]
    where = 's after the writing began' if timed else "(the expert's resampled samples)"
    return (f'{text}, among the {len(among)} at {", ".join(runs)} {where}: every longest '
            'common subsequence holds the others')

if __name__ == '__main__':
    sys.exit(main())
