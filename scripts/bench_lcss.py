"""Benchmark of lcss_eval.metrics on long 3-D trajectories (prints a table, writes JSON)."""

import argparse
from functools import partial
import json
import os
from pathlib import Path
import time

import numpy as np

from lcss_eval import metrics


def best_of(repeats: int, fn) -> float:
    """Minimum wall time of ``repeats`` calls (seconds)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    """Time LCSS (5 % window), banded DTW and Frechet on synthetic letter-like paths."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--out', type=Path, default=Path('out/bench'))
    parser.add_argument('--repeats', type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    for n in (1000, 10000):
        t = np.linspace(0.0, 10.0, n)
        a = np.column_stack([0.02 * np.sin(t), 0.03 * np.cos(2 * t), 0.001 * t])
        b = a + rng.normal(scale=5e-4, size=a.shape)
        delta = metrics.protocol_delta(a, 0.05)
        window = metrics.protocol_window(n, 0.05)
        rows.append({'n': n, 'window': window,
                     'lcss_s': best_of(args.repeats, partial(metrics.lcss, a, b, delta, window)),
                     'dtw_banded_s': best_of(3, partial(metrics.dtw, a, b, window)),
                     'frechet_s': best_of(3, partial(metrics.frechet, a[:2000], b[:2000]))})
    print(f'{"n":>6} {"window":>6} {"lcss ms":>9} {"dtw(band) ms":>13} {"frechet(2k) ms":>15}')
    for row in rows:
        print(f'{row["n"]:>6} {row["window"]:>6} {1e3 * row["lcss_s"]:>9.1f} '
              f'{1e3 * row["dtw_banded_s"]:>13.1f} {1e3 * row["frechet_s"]:>15.1f}')
    args.out.mkdir(parents=True, exist_ok=True)
    target = args.out / 'bench_lcss.json'
    tmp = target.with_suffix('.json.tmp')
    tmp.write_text(json.dumps({'cpu_count': os.cpu_count(), 'rows': rows}, indent=2))
    os.replace(tmp, target)


if __name__ == '__main__':
    main()
