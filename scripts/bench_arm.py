"""Benchmark of the PyBullet writing arm: step cost, real-time factor, tracking error.

Tracks letter-like pen paths with the feed-forward + P command the teleop mapper sends
(``v = v_ref + kp (p_ref - p)`` at 100 Hz): a circle (r = 20 mm, 50 mm/s), a synthetic '3'
(two 240-degree bowls, 44 mm tall, 2.5 s) and, with ``--expert``, the expert hand model's
'3' (haptic_teleop.handwriting) mapped into arm_base by the default workspace map. Every
path starts at the home pose and ends with a 30 mm lift. The arm cannot go below the paper,
so the reference z is clamped at the paper top where the hand presses into it. Prints a
table, writes bench_arm.json and the tracking figure arm_tracking.png to ``--out``.
"""

import argparse
import json
import os
from pathlib import Path
import time

import numpy as np

from arm_sim.arm_model import PAPER_TOP_Z, TICK_DT, WritingArmSim
from arm_sim.tracking import (
    ReferencePath,
    TrackingResult,
    circle_test_path,
    figure_three_path,
    mapped_demo_path,
    track_path,
)


def expert_three_path(seed: int) -> ReferencePath:
    """Map the expert hand model's '3' into arm_base, preceded by a move from home."""
    from haptic_teleop.handwriting import expert_trajectory
    from haptic_teleop.workspace import default_map

    return mapped_demo_path(expert_trajectory('3', seed=seed), default_map())


def paced_ticks(seconds: float) -> dict[str, float]:
    """Hold the arm in real time (sleeping to each 10 ms deadline); lateness statistics."""
    late, overruns = [], 0
    with WritingArmSim() as sim:
        deadline = time.monotonic()
        for _ in range(int(seconds / TICK_DT)):
            deadline += TICK_DT
            started = time.perf_counter()
            sim.step([0.0, 0.0, 0.0])
            overruns += time.perf_counter() - started > TICK_DT
            time.sleep(max(0.0, deadline - time.monotonic()))
            late.append(max(0.0, time.monotonic() - deadline))
    late_ms = np.array(late) * 1e3
    return {'paced_seconds': seconds, 'late_p99_ms': float(np.percentile(late_ms, 99)),
            'late_max_ms': float(late_ms.max()), 'overruns': int(overruns)}


def figure(results: dict[str, TrackingResult], path: Path) -> None:
    """Plot reference vs pen tip (x-y) and the error over time for every path."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(results), figsize=(4.2 * len(results), 7.5), squeeze=False)
    for column, (name, result) in enumerate(results.items()):
        top, bottom = axes[0, column], axes[1, column]
        ref, act = result.reference * 1e3, result.actual * 1e3
        top.plot(ref[:, 0], ref[:, 1], color='0.6', lw=3, label='target')
        top.plot(act[:, 0], act[:, 1], color='C0', lw=1, label='pen tip')
        down = result.contact
        top.scatter(act[down, 0], act[down, 1], s=2, color='navy', label='ink (contact)')
        summary = result.summary()
        top.set_title(f'{name}: rms {summary["rms_error_mm"]:.2f} mm, '
                      f'max {summary["max_error_mm"]:.2f} mm', fontsize=9)
        top.set_xlabel('x [mm] (arm_base)')
        top.set_ylabel('y [mm] (arm_base)')
        top.set_aspect('equal')
        top.legend(fontsize=7)
        bottom.plot(result.t, result.error * 1e3, color='C3', label='|error|')
        bottom.plot(result.t, act[:, 2] - PAPER_TOP_Z * 1e3, color='C2', label='tip height')
        bottom.set_xlabel('t [s]')
        bottom.set_ylabel('mm')
        bottom.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    """Run the tracking paths, print a table and write JSON plus the figure."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', type=Path, default=Path('out/bench'))
    parser.add_argument('--kp', type=float, default=10.0, help='P gain of the command (1/s)')
    parser.add_argument('--repeats', type=int, default=3, help='runs per path (step cost)')
    parser.add_argument('--paced', type=float, default=5.0, help='seconds of paced ticks')
    parser.add_argument('--expert', action='store_true',
                        help="also track the expert hand model's '3' (needs haptic_teleop)")
    parser.add_argument('--seed', type=int, default=0, help='seed of the expert demo')
    args = parser.parse_args()
    paths = {'circle r20 50mm/s': circle_test_path(), 'synthetic 3': figure_three_path()}
    if args.expert:
        paths["expert '3'"] = expert_three_path(args.seed)
    rows, results = [], {}
    for name, path in paths.items():
        runs = []
        for _ in range(args.repeats):
            with WritingArmSim() as sim:
                runs.append(track_path(sim, path, kp=args.kp))
        results[name] = runs[0]
        summary = runs[0].summary()
        steps = np.concatenate([r.step_seconds for r in runs]) * 1e3
        summary.update(path=name, duration_s=path.duration, ticks=len(steps),
                       step_mean_ms=float(steps.mean()),
                       step_p99_ms=float(np.percentile(steps, 99)),
                       real_time_factor=float(TICK_DT * 1e3 / steps.mean()))
        rows.append(summary)
    paced = paced_ticks(args.paced)
    print(f'{"path":<20} {"dur s":>6} {"rms mm":>7} {"max mm":>7} {"step ms":>8} '
          f'{"p99 ms":>7} {"RTF":>6}')
    for row in rows:
        print(f'{row["path"]:<20} {row["duration_s"]:>6.2f} {row["rms_error_mm"]:>7.3f} '
              f'{row["max_error_mm"]:>7.3f} {row["step_mean_ms"]:>8.2f} '
              f'{row["step_p99_ms"]:>7.2f} {row["real_time_factor"]:>6.1f}')
    print(f'paced {paced["paced_seconds"]:.0f} s at 100 Hz: lateness p99 '
          f'{paced["late_p99_ms"]:.2f} ms, max {paced["late_max_ms"]:.2f} ms, '
          f'{paced["overruns"]} overruns')
    args.out.mkdir(parents=True, exist_ok=True)
    figure(results, args.out / 'arm_tracking.png')
    target = args.out / 'bench_arm.json'
    tmp = target.with_suffix('.json.tmp')
    tmp.write_text(json.dumps({'cpu_count': os.cpu_count(), 'kp': args.kp, 'tick_s': TICK_DT,
                               'rows': rows, 'paced': paced}, indent=2))
    os.replace(tmp, target)
    print(f'wrote {target} and {args.out / "arm_tracking.png"}')


if __name__ == '__main__':
    main()
