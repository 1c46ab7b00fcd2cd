"""Command line ``lcss_score``: score a candidate bag or .npz against an expert bag."""

from __future__ import annotations

import argparse
import json
import sys

from lcss_eval.metrics import RESAMPLE_MODES, score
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
    args = parser.parse_args(argv)
    try:
        result = score(load_trajectory(args.expert, args.topic),
                       load_trajectory(args.candidate, args.topic), args.resample)
    except Exception as error:
        print(f'lcss_score: {type(error).__name__}: {error}', file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(result))
    else:
        print(f'LCSS (5 %)      {100 * result["lcss_5"]:6.1f} %')
        print(f'LCSS (2.5 %)    {100 * result["lcss_2_5"]:6.1f} %')
        print(f'DTW / sample    {1e3 * result["dtw"]:6.2f} mm')
        print(f'Frechet         {1e3 * result["frechet"]:6.2f} mm')
        print(f'end-point error {1e3 * result["endpoint_error_m"]:6.2f} mm')
    return 0


if __name__ == '__main__':
    sys.exit(main())
