#!/usr/bin/env python3
"""Cost of bag_io.BagWriter: the mean write and the write that finishes a segment.

bag_recorder writes on one thread; while it finishes a segment (the MCAP file closed, its
metadata read back and the bag's rewritten) nothing else is recorded, and under real-time
scheduling the recorder runs below the rest of the loop. This script writes ``--seconds`` of a
novice trial's streams (500 Hz /omni/pose and /omni/force, 100 Hz /skill/target, real CDR) in
2 s segments, ``--repeats`` times, with PyYAML's libyaml parser and emitter (what bag_io uses
when PyYAML has them) and with its pure-Python ones, side by side. Prints a table and writes
``bench_bag_writer.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import tempfile
import time

import numpy as np
import yaml

from haptic_teleop import bag_io
from haptic_teleop.files import write_text_atomically

RATES_HZ = {'/omni/pose': 500, '/omni/force': 500, '/skill/target': 100}
YAML_CODECS = {'libyaml': (getattr(yaml, 'CSafeLoader', None), getattr(yaml, 'CSafeDumper', None)),
               'python': (yaml.SafeLoader, yaml.SafeDumper)}


def pose_cdr() -> bytes:
    """One serialised geometry_msgs/PoseStamped."""
    types = bag_io.TYPESTORE.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id='omni')
    pose = types['geometry_msgs/msg/Pose'](
        position=types['geometry_msgs/msg/Point'](x=0.1, y=0.2, z=0.0),
        orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
    msg = types[bag_io.POSE_TYPE](header=header, pose=pose)
    return bytes(bag_io.TYPESTORE.serialize_cdr(msg, bag_io.POSE_TYPE))


def write_once(seconds: float, data: bytes) -> dict:
    """Write one bag; the per-write times (s) of ordinary writes and of segment finishes."""
    step_ns = 2_000_000  # the fastest stream's period
    start_ns, steps = 10**18, int(seconds * 500)
    plain, finishing = [], []
    with tempfile.TemporaryDirectory() as tmp:
        writer = bag_io.BagWriter(Path(tmp) / 'bag', segment_s=2.0)
        for topic in RATES_HZ:
            writer.add_topic(topic, bag_io.POSE_TYPE)
        for k in range(steps):
            for topic, rate in RATES_HZ.items():
                if k % (500 // rate):
                    continue
                segments = len(writer._segments)
                began = time.perf_counter()
                writer.write(topic, start_ns + k * step_ns, data)
                took = time.perf_counter() - began
                (finishing if len(writer._segments) > segments else plain).append(took)
        began = time.perf_counter()
        writer.close()
        finishing.append(time.perf_counter() - began)
    return {'plain': plain, 'finishing': finishing}


def main() -> int:
    """Run the comparison and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=8.0, help='message time per bag')
    parser.add_argument('--repeats', type=int, default=5, help='bags per YAML codec')
    parser.add_argument('--out', default='out/bench', help='directory of the JSON')
    args = parser.parse_args()
    data = pose_cdr()
    codecs = {name: pair for name, pair in YAML_CODECS.items() if None not in pair}
    runs: dict[str, dict[str, list[float]]] = {name: {'plain': [], 'finishing': []}
                                               for name in codecs}
    for _ in range(args.repeats):  # interleaved: a noisy machine slows both alike
        for name, (loader, dumper) in codecs.items():
            bag_io.YAML_LOADER, bag_io.YAML_DUMPER = loader, dumper
            for key, times in write_once(args.seconds, data).items():
                runs[name][key] += times
    result = {name: {'write_mean_us': 1e6 * float(np.mean(r['plain'])),
                     'finish_median_ms': 1e3 * float(np.median(r['finishing'])),
                     'finish_max_ms': 1e3 * float(np.max(r['finishing'])),
                     'finishes': len(r['finishing'])} for name, r in runs.items()}
    print('| YAML | write mean (us) | segment finish median / max (ms) | finishes |')
    print('|---|---|---|---|')
    for name, r in result.items():
        print(f"| {name} | {r['write_mean_us']:.1f} | {r['finish_median_ms']:.1f} / "
              f"{r['finish_max_ms']:.1f} | {r['finishes']} |")
    out = Path(args.out)
    write_text_atomically(out / 'bench_bag_writer.json', json.dumps(
        {'seconds': args.seconds, 'repeats': args.repeats, 'result': result}, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
