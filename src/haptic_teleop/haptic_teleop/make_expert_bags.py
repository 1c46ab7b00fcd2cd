"""Regenerate the expert demonstration bags by running the real human control loop.

For every demo the graph omni_device_node (hand=expert) -> workspace_mapper_node ->
arm_sim_node -> bag_recorder_node runs as separate processes on a private ROS domain
(localhost only). The arm is reset and follows the resting stylus; the recorder starts as
the hand starts writing and stops 0.3 s after /omni/state reports done. Demos: '3' (seed 1),
'b' (seeds 1, 2), 'ML' (seeds 1, 2), written to OUT/expert_<text>_<seed>. The hand's motion
is deterministic for a seed; message timing varies by a few ms from run to run.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable, Sequence
import json
import os
from pathlib import Path
import shutil
import sys
import tempfile
import time

import numpy as np

from haptic_teleop.bag_io import BagError, read_trajectory
from haptic_teleop.demo_quality import max_gap_s, tracking_error
from haptic_teleop.graph import Graph

#: (text, seeds) of the shipped demos.
DEMOS: tuple[tuple[str, tuple[int, ...]], ...] = (('3', (1,)), ('b', (1, 2)), ('ML', (1, 2)))
MAX_BAG_BYTES = 2 * 1024 * 1024
TAIL_S = 0.3
#: Quality bar of a demo: longest interval between two /omni/pose or /arm/ee_pose messages
#: (s) and the arm's tracking error of the mapped hand target (RMS and max, mm).
MAX_GAP_S = 0.1
MAX_RMS_MM = 1.0
MAX_ERROR_MM = 3.0
#: ... and the fraction of the expected 100 Hz /omni/pose messages the bag must hold.
MIN_COVERAGE = 0.95


def bag_name(text: str, seed: int) -> str:
    """Directory name of a demo bag."""
    return f'expert_{text}_{seed}'


def _latest(graph: Graph, topic: str, msg_type, qos) -> list:
    box: list = []
    graph.node.create_subscription(msg_type, topic, lambda m: box.append(m), qos)
    return box


def _acceptable(item: dict) -> bool:
    """Whether a recorded demo meets the quality bar (no stall, arm tracked the hand)."""
    return (item['max_gap_s'] <= MAX_GAP_S and item['tracking_rms_mm'] <= MAX_RMS_MM
            and item['tracking_max_mm'] <= MAX_ERROR_MM
            and item['coverage'] >= MIN_COVERAGE)


def _record_one(graph: Graph, staging: Path, text: str, seed: int, wmap, device_pose: list,
                ee_pose: list, states: list, log: Callable[[str], None], suffix: str) -> dict:
    """Record one demo into ``staging``/suffix; return its summary and quality figures."""
    name = bag_name(text, seed)
    staged = f'{suffix}/{name}'
    log(f'{name}: starting the expert hand')
    states.clear()
    graph.start('omni_device_node', {'hand': 'expert', 'glyph': text, 'seed': seed})
    try:
        graph.trigger('/arm_sim/reset')

        def settled() -> bool:
            if not device_pose or not ee_pose:
                return False
            target = wmap.to_robot(_xyz(device_pose[-1]))
            return float(np.linalg.norm(_xyz(ee_pose[-1]) - target)) < 0.001

        graph.wait(settled, 30.0, f'the arm to reach the resting stylus ({name})')
        graph.set_params('bag_recorder', {'bag_path': staged})
        graph.trigger('/bag_recorder/start')
        started = graph.trigger('/omni_device/start')
        graph.wait(lambda: bool(states) and json.loads(states[-1].data)['state'] == 'done',
                   started['duration'] + 20.0, f'the hand to finish {name}')
        time.sleep(TAIL_S)
        summary = graph.trigger('/bag_recorder/stop')
    finally:
        graph.stop('omni_device_node')
    bag = staging / staged
    size = sum(p.stat().st_size for p in bag.iterdir())
    if size >= MAX_BAG_BYTES:
        raise RuntimeError(f'{name} is {size} bytes, over the 2 MB budget')
    gap = max(max_gap_s(bag, topic) for topic in ('/omni/pose', '/arm/ee_pose'))
    tracking = tracking_error(bag, wmap)
    poses = summary['per_topic'].get('/omni/pose', 0)
    coverage = poses / ((started['duration'] + TAIL_S) * 100.0)
    log(f'{name}: {summary["messages"]} messages, {size / 1024:.0f} kB, max gap '
        f'{gap * 1e3:.0f} ms, coverage {coverage:.2f}, tracking RMS '
        f'{tracking["rms_m"] * 1e3:.2f} mm max {tracking["max_m"] * 1e3:.2f} mm')
    return {'bag': name, 'text': text, 'seed': seed, 'hand_duration_s': started['duration'],
            'messages': summary['messages'], 'bytes': size, 'max_gap_s': round(gap, 4),
            'tracking_rms_mm': round(tracking['rms_m'] * 1e3, 3),
            'tracking_max_mm': round(tracking['max_m'] * 1e3, 3),
            'coverage': round(coverage, 3), 'staged': staged}


def record_demos(out: Path, demos: Iterable[tuple[str, Sequence[int]]],
                 log: Callable[[str], None] = print, retries: int = 4,
                 domain: int | None = None) -> list[dict]:
    """Record each (text, seed) demo through the real graph into ``out``; return summaries.

    Bags are recorded into a staging directory inside ``out`` and moved into place only when
    every demo succeeded, replacing earlier bags of the same name. A demo below the quality
    bar (a stalled process on a busy machine) is recorded again, up to ``retries`` times, and
    the best attempt is kept.
    """
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String

    from haptic_teleop import ros_util
    from haptic_teleop.workspace import default_map

    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out, prefix='.make_expert_bags_'))
    log_dir = Path(tempfile.mkdtemp(prefix='make_expert_bags_logs_'))
    wmap = default_map()
    graph = Graph(log_dir, domain)
    summaries = []
    try:
        graph.start('arm_sim_node', {})
        graph.start('workspace_mapper_node', {})
        graph.start('bag_recorder_node', {'data_root': str(staging)})
        device_pose = _latest(graph, '/omni/pose', PoseStamped, ros_util.STREAM_QOS)
        ee_pose = _latest(graph, '/arm/ee_pose', PoseStamped, ros_util.STREAM_QOS)
        states = _latest(graph, '/omni/state', String, ros_util.LATCHED_QOS)
        for text, seeds in demos:
            for seed in seeds:
                attempts = []
                for attempt in range(retries + 1):
                    item = _record_one(graph, staging, text, int(seed), wmap, device_pose,
                                       ee_pose, states, log, f'try{attempt}')
                    attempts.append(item)
                    if _acceptable(item):
                        break
                    log(f'{item["bag"]}: below the quality bar (machine busy?); '
                        f'attempt {attempt + 1} of {retries + 1}')
                item = min(attempts, key=lambda a: (not _acceptable(a), a['tracking_rms_mm']))
                for other in attempts:
                    if other is not item:
                        shutil.rmtree(staging / other.pop('staged'))
                os.replace(staging / item.pop('staged'), staging / item['bag'])
                summaries.append(item)
    except BaseException:
        log(f'node logs kept in {log_dir}')
        shutil.rmtree(staging, ignore_errors=True)
        raise
    finally:
        graph.close()
    for item in summaries:
        target = out / item['bag']
        if target.exists():
            shutil.rmtree(target)
        os.replace(staging / item['bag'], target)
    shutil.rmtree(staging, ignore_errors=True)
    shutil.rmtree(log_dir, ignore_errors=True)
    return summaries


def _xyz(msg) -> np.ndarray:
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])


def plot_glyphs(bags: Sequence[Path], path: Path) -> Path:
    """Figure of recorded demos: device x-y (pen down dark) and z over time; written atomically."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(bags), figsize=(3.2 * len(bags), 5.6),
                             gridspec_kw={'height_ratios': [3, 1.3]}, squeeze=False)
    for k, bag in enumerate(bags):
        traj = read_trajectory(bag, '/omni/pose', '/omni/twist')
        pos, t = traj.pos * 1e3, traj.t - traj.t[0]
        down = pos[:, 2] <= 1.0
        top, bottom = axes[0, k], axes[1, k]
        top.plot(pos[:, 0], pos[:, 1], color='0.8', lw=0.8, label='pen up')
        top.plot(pos[:, 0], np.where(down, pos[:, 1], np.nan), color='k', lw=1.4,
                 label='pen down')
        top.set_aspect('equal')
        top.set_xlim(-45, 45)
        top.set_ylim(-35, 35)
        top.set_title(bag.name)
        top.set_xlabel('device x (mm)')
        bottom.plot(t, pos[:, 2], color='tab:blue')
        bottom.axhline(1.0, color='tab:red', lw=0.6, ls='--')
        bottom.set_xlabel('time (s)')
        if k == 0:
            top.set_ylabel('device y (mm)')
            bottom.set_ylabel('z (mm)')
            top.legend(loc='lower left', fontsize=7)
    fig.suptitle('Expert demonstrations recorded through the teleoperation graph (/omni/pose)')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f'.{path.name}.', suffix='.png')
    os.close(handle)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)
        plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """Console script ``make_expert_bags``."""
    parser = argparse.ArgumentParser(prog='make_expert_bags',
                                     description=__doc__.split('\n')[0])
    parser.add_argument('--out', default='bags', help='directory of the bags (default bags)')
    parser.add_argument('--figure', help='also write the expert glyph figure (PNG) here')
    parser.add_argument('--figure-only', action='store_true',
                        help='only draw the figure from the bags already in --out')
    parser.add_argument('--domain-id', type=int, help='ROS domain (default: a free one)')
    parser.add_argument('--only', nargs='+', metavar='BAG',
                        help='re-record only these demos (for example expert_ML_1)')
    args = parser.parse_args(argv)
    out = Path(args.out).resolve()
    names = [bag_name(text, seed) for text, seeds in DEMOS for seed in seeds]
    unknown = sorted(set(args.only or ()) - set(names))
    if unknown:
        parser.error(f'unknown demo(s) {unknown}; choose from {names}')
    demos = [(text, tuple(s for s in seeds if not args.only or bag_name(text, s) in args.only))
             for text, seeds in DEMOS]
    if not args.figure_only:
        try:
            summaries = record_demos(out, [(text, seeds) for text, seeds in demos if seeds],
                                     domain=args.domain_id)
        except (RuntimeError, OSError, BagError, KeyboardInterrupt) as error:
            print(f'make_expert_bags: error: {error}', file=sys.stderr)
            return 2
        print(json.dumps(summaries, indent=1))
    if args.figure or args.figure_only:
        figure = Path(args.figure or 'docs/expert_glyphs.png')
        try:
            plot_glyphs([out / name for name in names], figure)
        except BagError as error:
            print(f'make_expert_bags: error: {error}', file=sys.stderr)
            return 2
        print(f'wrote {figure}')
    return 0
