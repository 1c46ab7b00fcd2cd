"""Benchmark the human control loop: arm tracking, player timing and recorder keep rate.

1. the '3' expert demo is recorded through the real graph (device -> mapper -> arm ->
   recorder); the arm's end effector is compared with the mapped hand target (RMS, max);
2. that bag is replayed by bag_player_node and the inter-message intervals seen by a
   subscriber are compared with the recorded ones (median absolute error);
3. bag_recorder_node records a 100 Hz PoseStamped stream for ``--duration`` s (default 60);
   the fraction of published messages in the bag is the keep rate.

Prints a table and writes bench_teleop.json to --out.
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

from haptic_teleop.bag_io import read_records
from haptic_teleop.graph import Graph, claim_domain
from haptic_teleop.make_expert_bags import record_demos


def bench_tracking(work: Path) -> tuple[dict, Path]:
    """Record the '3' demo through the graph; return its tracking figures and the bag."""
    summary = record_demos(work, [('3', (1,))], log=lambda text: print(f'  {text}'),
                           domain=int(os.environ['ROS_DOMAIN_ID']))[0]
    bag = work / summary['bag']
    times = [r.t_ns for r in read_records(bag, ['/arm/ee_pose'])]
    return {
        'tracking_rms_mm': summary['tracking_rms_mm'],
        'tracking_max_mm': summary['tracking_max_mm'],
        'hand_duration_s': summary['hand_duration_s'],
        'arm_stream_duration_s': round((times[-1] - times[0]) * 1e-9, 3),
        'max_gap_ms': round(summary['max_gap_s'] * 1e3, 1),
    }, bag


def bench_player(graph: Graph, bag: Path, plays: int) -> dict:
    """Replay ``bag`` ``plays`` times; compare received with recorded intervals per topic."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from haptic_teleop.ros_msgs import message_class

    recorded: dict[str, list[int]] = {}
    types: dict[str, str] = {}
    for record in read_records(bag):
        recorded.setdefault(record.topic, []).append(record.t_ns)
        types[record.topic] = record.msgtype
    remap = [f'{topic}:=/replay{topic}' for topic in recorded]
    graph.start('bag_player_node', {
        'data_root': str(bag.parent), 'bag_path': bag.name, 'remap': remap})
    received: dict[str, list[float]] = {topic: [] for topic in recorded}
    for topic in recorded:
        graph.node.create_subscription(
            message_class(types[topic]), f'/replay{topic}',
            lambda msg, t=topic: received[t].append(time.monotonic()), 100)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    states: list = []
    graph.node.create_subscription(String, '/bag_player/state', states.append, latched)
    errors: list[float] = []
    kept = []
    for _ in range(plays):
        for stamps in received.values():
            stamps.clear()
        states.clear()
        graph.trigger('/bag_player/play')
        graph.wait(lambda: bool(states) and json.loads(states[-1].data)['state'] == 'done',
                   60.0, 'playback to finish')
        time.sleep(0.3)
        for topic, stamps in received.items():
            want = np.diff(np.asarray(recorded[topic], dtype=float) * 1e-9)
            got = np.diff(np.asarray(stamps))
            kept.append(len(stamps) / len(recorded[topic]))
            if len(got) == len(want):
                errors += list(np.abs(got - want))
    graph.stop('bag_player_node')
    err = np.asarray(errors)
    return {'player_interval_error_median_ms': round(float(np.median(err)) * 1e3, 3),
            'player_interval_error_p95_ms': round(float(np.percentile(err, 95)) * 1e3, 3),
            'player_delivered_fraction': round(float(np.mean(kept)), 5),
            'player_intervals_compared': int(err.size)}


def bench_recorder(graph: Graph, work: Path, duration: float) -> dict:
    """Record a 100 Hz stream for ``duration`` s; return the kept fraction."""
    from geometry_msgs.msg import PoseStamped

    from haptic_teleop import ros_util
    from haptic_teleop.ros_msgs import pose_msg

    graph.start('bag_recorder_node', {
        'topics': ['/bench/pose'], 'data_root': str(work), 'bag_path': 'keep_rate'})
    publisher = graph.node.create_publisher(PoseStamped, '/bench/pose', ros_util.STREAM_QOS)
    graph.wait(lambda: publisher.get_subscription_count() > 0, 30.0, 'recorder subscription')
    graph.trigger('/bag_recorder/start')
    sent = 0

    def tick() -> None:
        nonlocal sent
        publisher.publish(pose_msg(graph.node.get_clock().now().to_msg(), 'bench',
                                   [sent * 1e-6, 0.0, 0.0]))
        sent += 1

    timer = graph.node.create_timer(0.01, tick)
    time.sleep(duration)
    timer.cancel()
    time.sleep(0.5)
    reply = graph.trigger('/bag_recorder/stop')
    graph.stop('bag_recorder_node')
    in_bag = sum(1 for _ in read_records(work / 'keep_rate'))
    return {'recorder_published': sent, 'recorder_in_bag': in_bag,
            'recorder_reported': reply['messages'],
            'recorder_keep_rate': round(in_bag / max(sent, 1), 5),
            'recorder_duration_s': duration}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks, print a table and write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', default='out/bench', help='directory for bench_teleop.json')
    parser.add_argument('--duration', type=float, default=60.0, help='recorder test length (s)')
    parser.add_argument('--plays', type=int, default=3, help='replays of the demo bag')
    args = parser.parse_args(argv)
    domain, lock = claim_domain()
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    results: dict = {'ros_domain_id': domain, 'cpu_count': os.cpu_count(),
                     'load_average_1min': round(os.getloadavg()[0], 2)}
    with tempfile.TemporaryDirectory(prefix='bench_teleop_') as tmp:
        work = Path(tmp)
        print('arm tracking over the 3 demo ...')
        tracking, bag = bench_tracking(work / 'demo')
        results.update(tracking)
        graph = Graph(work, domain)
        try:
            print('player timing ...')
            results.update(bench_player(graph, bag, args.plays))
            print(f'recorder keep rate over {args.duration:.0f} s at 100 Hz ...')
            results.update(bench_recorder(graph, work, args.duration))
        finally:
            graph.close()
            lock.close()
    width = max(len(k) for k in results)
    print(f'\n{"figure".ljust(width)}  value')
    for key, value in results.items():
        print(f'{key.ljust(width)}  {value}')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'bench_teleop.json').write_text(json.dumps(results, indent=1) + '\n')
    print(f'wrote {out / "bench_teleop.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
