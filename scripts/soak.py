"""Soak benchmark: the full teleoperation graph at 100 Hz for a long run (not part of CI).

Runs omni_device (expert hand writing ``--glyph`` over and over), workspace_mapper, arm_sim,
guidance (passive centring), bag_recorder (recording the demo topics in segments),
lcss_evaluator (live) and an idle skill_learner for ``--seconds``, and measures

- message loss per topic from the header stamps: the periods the stamps span minus the
  messages received (limit 0.1 %; a burst after a late tick is no loss);
- resident memory per node from /proc/<pid>/status VmRSS every 10 s; growth = last - first
  sample after the warm-up (limit 10 MB);
- period jitter: the p99 of |period - nominal| in the first and in the last minute after the
  warm-up (drift = last - first; limit: the last p99 at most 2 ms above the first).

Loss is measured twice: by this script's own subscriber (``monitor``) and from the stamps in
the bag the recorder wrote (``recorder``, the consumer whose data must not be lost). A loss
in both is a message that was never published (a publisher tick overran); one only in the
monitor's is a message the monitor dropped (column ``in 1 only``: messages one receiver got
and the other did not). The load average is recorded with the figures: on an overloaded
machine the 100 Hz publishers themselves fall behind.

Prints a table and writes ``soak.json`` to ``--out``. Exit status 1 when a limit is broken.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import threading
import time

import numpy as np

from haptic_teleop.bag_io import read_stamps

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.ros_harness import RosGraph, pytest_configure  # noqa: E402

LOSS_LIMIT = 0.001
RSS_LIMIT_MB = 10.0
JITTER_DRIFT_LIMIT_S = 0.002
#: topic -> (message type module, class name, nominal rate in Hz)
TOPICS = {
    '/omni/pose': ('geometry_msgs.msg', 'PoseStamped', 100.0),
    '/omni/twist': ('geometry_msgs.msg', 'TwistStamped', 100.0),
    '/arm/cmd_vel': ('geometry_msgs.msg', 'TwistStamped', 100.0),
    '/arm/ee_pose': ('geometry_msgs.msg', 'PoseStamped', 100.0),
    '/arm/ee_twist': ('geometry_msgs.msg', 'TwistStamped', 100.0),
    '/arm/joint_states': ('sensor_msgs.msg', 'JointState', 100.0),
    '/omni/force': ('geometry_msgs.msg', 'WrenchStamped', 250.0),
}
RECORDED = ['/omni/pose', '/omni/twist', '/omni/pen_down', '/arm/ee_pose', '/arm/ee_twist',
            '/arm/joint_states', '/arm/pen_contact', '/arm/cmd_vel']


def rss_mb(pid: int) -> float:
    """Resident set size (MB) of a process from /proc/<pid>/status."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f'no VmRSS for pid {pid}')


def loss_of(stamps: np.ndarray, rate: float) -> tuple[int, int]:
    """(lost, expected) messages of a ``rate`` Hz stream from its stamps.

    Expected is the number of periods the stamps span; lost is how many of them are
    missing. A late message followed by an early one (a burst after a stall) is no loss,
    which counting every long gap would make it.
    """
    if len(stamps) < 2:
        return 0, len(stamps)
    stamps = np.sort(stamps)
    expected = int(round((stamps[-1] - stamps[0]) * rate)) + 1
    return max(0, expected - len(stamps)), expected


def jitter_p99(stamps: np.ndarray, rate: float) -> float:
    """p99 of |period - nominal| (s) over consecutive stamps."""
    if len(stamps) < 3:
        return float('nan')
    return float(np.percentile(np.abs(np.diff(np.sort(stamps)) - 1.0 / rate), 99))


def start_graph(graph: RosGraph, data: Path, glyph: str, servo_priority: int = 0) -> None:
    """Start every node of the teleoperation graph."""
    graph.start('arm_sim_node', name='arm_sim', params={'data_root': str(data / 'ink')})
    graph.start('omni_device_node', name='omni_device', params={'hand': 'expert',
                                                                'glyph': glyph})
    graph.start('workspace_mapper_node', name='workspace_mapper')
    graph.start('guidance_node', name='guidance', params={'mode': 'passive',
                                                          'servo_priority': servo_priority})
    graph.start('bag_recorder_node', name='bag_recorder', params={
        'data_root': str(data / 'bags'), 'bag_path': 'soak', 'topics': RECORDED,
        'segment_s': 10.0})
    graph.start('lcss_evaluator_node', name='lcss_evaluator', params={'live': True})
    graph.start('skill_learner_node', name='skill_learner', params={
        'model_root': str(data / 'models'), 'data_root': str(data / 'bags')})


def keep_writing(graph: RosGraph, stop: threading.Event) -> None:
    """Restart the expert's writing whenever it is done (the hand writes all the time)."""
    from std_srvs.srv import Trigger

    start = graph.wait_for_service('/omni_device/start', Trigger)
    halt = graph.wait_for_service('/omni_device/stop', Trigger)
    while not stop.is_set():
        future = start.call_async(Trigger.Request())
        stop.wait(6.0)
        if future.done() and not future.result().success:
            halt.call_async(Trigger.Request())
            stop.wait(0.2)


def main(argv: list[str] | None = None) -> int:
    """Run the soak and report; exit 1 when a limit is broken."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=600.0, help='measured run time')
    parser.add_argument('--warmup', type=float, default=30.0, help='warm-up before measuring')
    parser.add_argument('--glyph', default='3', help='what the expert hand writes')
    parser.add_argument('--out', default='out/soak', help='directory for soak.json')
    parser.add_argument('--servo-priority', type=int, default=0,
                        help="SCHED_FIFO priority of guidance's servo thread (0: normal)")
    args = parser.parse_args(argv)
    pytest_configure(None)
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    import importlib

    from std_srvs.srv import Trigger

    work = Path(tempfile.mkdtemp(prefix='soak_'))
    graph = RosGraph(workdir=work)
    stamps: dict[str, list[float]] = {topic: [] for topic in TOPICS}
    rss: dict[str, list[tuple[float, float]]] = {}
    stop = threading.Event()
    load_start = os.getloadavg()
    try:
        start_graph(graph, work, args.glyph, args.servo_priority)
        for topic, (module, name, _) in TOPICS.items():
            cls = getattr(importlib.import_module(module), name)
            sink = stamps[topic]
            graph.node.create_subscription(
                cls, topic, lambda m, s=sink: s.append(
                    m.header.stamp.sec + m.header.stamp.nanosec * 1e-9), 1000)
        for topic in TOPICS:
            graph.wait_for_topic(topic, timeout=60.0)
        recording = graph.call('/bag_recorder/start', Trigger)
        if not recording.success:
            raise RuntimeError(f'recorder refused: {recording.message}')
        writer = threading.Thread(target=keep_writing, args=(graph, stop), daemon=True)
        writer.start()
        t0 = time.time()
        measure_from = t0 + args.warmup
        end = measure_from + args.seconds
        next_sample = measure_from
        while time.time() < end:
            for proc in graph.processes:
                if not proc.alive():
                    raise RuntimeError(f'{proc.name} died:\n{proc.log()[-3000:]}')
            if time.time() >= next_sample:
                for proc in graph.processes:
                    rss.setdefault(proc.name, []).append((time.time() - measure_from,
                                                          rss_mb(proc.popen.pid)))
                next_sample += 10.0
            time.sleep(0.5)
        stop.set()
        stopped = graph.call('/bag_recorder/stop', Trigger)
        snapshot = {topic: np.array(values) for topic, values in stamps.items()}
        load_end = os.getloadavg()
    finally:
        stop.set()
        graph.close()
    recorded_topics = [t for t in TOPICS if t in RECORDED]
    recorded = read_stamps(work / 'bags' / 'soak', recorded_topics) if stopped.success else {}

    window = min(60.0, args.seconds / 2.0)
    report: dict = {'seconds': args.seconds, 'warmup_s': args.warmup, 'window_s': window,
                    'servo_priority': args.servo_priority,
                    'limits': {'loss': LOSS_LIMIT, 'rss_growth_mb': RSS_LIMIT_MB,
                               'jitter_p99_drift_s': JITTER_DRIFT_LIMIT_S},
                    'load_average_start': load_start, 'load_average_end': load_end,
                    'cpus': os.cpu_count(),
                    'topics': {}, 'nodes': {}, 'recorder': json.loads(stopped.message)
                    if stopped.success else stopped.message}
    ok = True
    for topic, (_, _, rate) in TOPICS.items():
        s = np.sort(snapshot[topic])
        s = s[(s >= measure_from) & (s <= end)]
        lost, expected = loss_of(s, rate)
        first = jitter_p99(s[s < measure_from + window], rate)
        last = jitter_p99(s[s > end - window], rate)
        loss = lost / expected if expected else 1.0
        row = {'rate_hz': rate, 'received': len(s), 'lost': lost, 'loss': loss,
               'jitter_p99_first_s': first, 'jitter_p99_last_s': last}
        if topic in recorded:
            r = np.sort(recorded[topic])
            r = r[(r >= measure_from) & (r <= end)]
            r_lost, r_expected = loss_of(r, rate)
            row.update(recorded=len(r), recorder_lost=r_lost,
                       recorder_loss=r_lost / r_expected if r_expected else 1.0,
                       seen_only_by_recorder=int(len(np.setdiff1d(np.round(r, 6),
                                                                  np.round(s, 6)))),
                       seen_only_by_monitor=int(len(np.setdiff1d(np.round(s, 6),
                                                                 np.round(r, 6)))))
        row['ok'] = bool(loss <= LOSS_LIMIT and last - first <= JITTER_DRIFT_LIMIT_S)
        ok &= row['ok']
        report['topics'][topic] = row
    for name, samples in rss.items():
        growth = samples[-1][1] - samples[0][1]
        report['nodes'][name] = {'rss_first_mb': samples[0][1], 'rss_last_mb': samples[-1][1],
                                 'rss_growth_mb': growth, 'samples': len(samples),
                                 'ok': bool(growth <= RSS_LIMIT_MB)}
        ok &= growth <= RSS_LIMIT_MB
    report['ok'] = bool(ok)

    print(f'soak: {args.seconds:.0f} s measured after {args.warmup:.0f} s warm-up, '
          f'jitter windows {window:.0f} s, load average {load_start[0]:.1f} -> '
          f'{load_end[0]:.1f} on {os.cpu_count()} CPUs')
    print(f'{"topic":18s} {"Hz":>4s} {"received":>8s} {"lost":>5s} {"loss %":>7s} '
          f'{"bag loss %":>10s} {"in 1 only":>9s} {"p99 first ms":>12s} {"p99 last ms":>11s}'
          '  ok')
    for topic, row in report['topics'].items():
        bag, only = ' ' * 10, ' ' * 9
        if 'recorder_loss' in row:
            bag = f'{100 * row["recorder_loss"]:10.3f}'
            only = f'{row["seen_only_by_recorder"] + row["seen_only_by_monitor"]:9d}'
        print(f'{topic:18s} {row["rate_hz"]:4.0f} {row["received"]:8d} {row["lost"]:5d} '
              f'{100 * row["loss"]:7.3f} {bag} {only} {1e3 * row["jitter_p99_first_s"]:12.2f} '
              f'{1e3 * row["jitter_p99_last_s"]:11.2f}  {row["ok"]}')
    print(f'{"node":20s} {"RSS first MB":>12s} {"RSS last MB":>11s} {"growth MB":>9s}  ok')
    for name, row in report['nodes'].items():
        print(f'{name:20s} {row["rss_first_mb"]:12.1f} {row["rss_last_mb"]:11.1f} '
              f'{row["rss_growth_mb"]:9.2f}  {row["ok"]}')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'soak.json').write_text(json.dumps(report, indent=1))
    print(f'wrote {out / "soak.json"}; all limits met: {report["ok"]}')
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(main())
