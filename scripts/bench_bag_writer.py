#!/usr/bin/env python3
"""Cost of bag_io.BagWriter: the mean write and the write that finishes a segment.

bag_recorder writes on one thread; while it finishes a segment (the MCAP file closed, its
metadata read back, the bag's rewritten and synced) it writes nothing else (its subscriptions'
queues hold what arrives), and under real-time scheduling the recorder runs below the rest of
the loop. This script writes ``--seconds`` of a novice trial's streams (500 Hz /omni/pose and
/omni/force, 100 Hz /skill/target, real CDR) in 2 s segments into the temporary directory,
``--repeats`` times, and times each write (wall clock). Prints the figures and writes
``bench_bag_writer.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import tempfile
import time

import numpy as np

from haptic_teleop import bag_io
from haptic_teleop.files import write_text_atomically

WRENCH_TYPE = 'geometry_msgs/msg/WrenchStamped'

#: Topic: (rate, type) of a novice trial's recorded streams.
STREAMS = {'/omni/pose': (500, bag_io.POSE_TYPE), '/omni/force': (500, WRENCH_TYPE),
           '/skill/target': (100, bag_io.POSE_TYPE)}


def stream_cdr() -> dict[str, bytes]:
    """One serialised message per topic of :data:`STREAMS`."""
    types = bag_io.TYPESTORE.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id='omni')
    vector = types['geometry_msgs/msg/Vector3'](x=0.1, y=0.2, z=0.3)
    messages = {
        bag_io.POSE_TYPE: types[bag_io.POSE_TYPE](header=header, pose=types[
            'geometry_msgs/msg/Pose'](
            position=types['geometry_msgs/msg/Point'](x=0.1, y=0.2, z=0.0),
            orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))),
        WRENCH_TYPE: types[WRENCH_TYPE](header=header, wrench=types['geometry_msgs/msg/Wrench'](
            force=vector, torque=vector)),
    }
    return {topic: bag_io.serialize(messages[msgtype], msgtype)
            for topic, (_, msgtype) in STREAMS.items()}


def write_once(seconds: float, data: dict[str, bytes]) -> dict[str, list[float]]:
    """Write one bag; the per-write times (s) of ordinary writes and of segment finishes."""
    step_ns = 2_000_000  # the fastest stream's period
    start_ns, steps = 10**18, int(seconds * 500)
    plain, finishing = [], []
    with tempfile.TemporaryDirectory() as tmp:
        writer = bag_io.BagWriter(Path(tmp) / 'bag', segment_s=2.0)
        for topic, (_, msgtype) in STREAMS.items():
            writer.add_topic(topic, msgtype)
        for k in range(steps):
            for topic, (rate, _) in STREAMS.items():
                if k % (500 // rate):
                    continue
                segments = writer.finished_segments
                began = time.perf_counter()
                writer.write(topic, start_ns + k * step_ns, data[topic])
                took = time.perf_counter() - began
                (finishing if writer.finished_segments > segments else plain).append(took)
        began = time.perf_counter()
        writer.close()
        finishing.append(time.perf_counter() - began)
    return {'plain': plain, 'finishing': finishing}


def main() -> int:
    """Write the bags and the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=8.0, help='message time per bag')
    parser.add_argument('--repeats', type=int, default=5, help='bags written')
    parser.add_argument('--out', default='out/bench', help='directory of the JSON')
    args = parser.parse_args()
    data = stream_cdr()
    runs: dict[str, list[float]] = {'plain': [], 'finishing': []}
    for _ in range(args.repeats):
        for key, times in write_once(args.seconds, data).items():
            runs[key] += times
    result = {'write_mean_us': 1e6 * float(np.mean(runs['plain'])),
              'finish_median_ms': 1e3 * float(np.median(runs['finishing'])),
              'finish_max_ms': 1e3 * float(np.max(runs['finishing'])),
              'finishes': len(runs['finishing'])}
    print(f"write mean {result['write_mean_us']:.1f} us; segment finish median "
          f"{result['finish_median_ms']:.1f} ms, max {result['finish_max_ms']:.1f} ms "
          f"({result['finishes']} finishes)")
    out = Path(args.out)
    write_text_atomically(out / 'bench_bag_writer.json', json.dumps(
        {'seconds': args.seconds, 'repeats': args.repeats, 'result': result}, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
