"""Loop-timing benchmark of the haptic training loop over the running node graph.

Starts omni_device_node (novice hand), arm_sim_node, guidance_node (active mode) and a
command source: skill_learner_node when ``--learner-params`` is given (its ~/load and
~/start services are called), else this script's own 100 Hz command publisher (a separate
process, ``--command-publisher``) that, like the learner, answers every /arm/ee_pose with
the next /arm/cmd_vel and /skill/target along the expert's letter. Over ``--seconds`` it
measures, from the message stamps:

- the 100 Hz command period (/arm/cmd_vel): p50 / p99 / max of |period - 10 ms|;
- status-to-command latency: cmd stamp minus the newest /arm/ee_pose stamp before it;
- the 1 kHz servo-tick deviation of guidance (its /guidance/servo_stats, per-second windows);
- CPU per node process from /proc/<pid>/stat (utime + stime over the window).

It measures each configuration of ``--configs`` in turn, side by side in one run:
``single`` (every node on rclpy's SingleThreadedExecutor), ``events`` (the default
EventsExecutor) and ``events+rt`` (as a lab machine runs a haptic loop: the 100 Hz chain,
arm_sim and the command source, under SCHED_FIFO 40 and guidance's servo thread under 50,
like the Omni driver's servo thread; skipped without CAP_SYS_NICE).

Prints a table and writes bench_loop.json to ``--out``. Targets: period p99 <= 1 ms,
latency p99 <= 5 ms, >= 99 % of servo ticks within 0.5 ms.
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

from haptic_teleop.files import write_text_atomically
from haptic_teleop.graph import (
    CLIENT_SETTLE_S,
    SERVO_PRIORITY_ABOVE,
    ClientNode,
    cpu_seconds,
    node_preexec,
    rt_permitted,
)
from haptic_teleop.ros_util import EXECUTOR_ENV
from haptic_teleop.sched import DEFAULT_SLICE_US, SLICE_ENV

VENV_BIN = Path(sys.prefix) / 'bin'
TARGETS = {'period_p99_ms': 1.0, 'latency_p99_ms': 5.0, 'servo_within_fraction': 0.99}
#: Measured configurations: (executor of every node, SCHED_FIFO priority of the 100 Hz chain;
#: guidance's servo thread gets that + 10, 0 = normal scheduling; the slice (us) of the nodes'
#: normal-scheduled threads, 0 = the kernel's, haptic_teleop.sched).
CONFIGS = {'single': ('single', 0, 0), 'events': ('events', 0, 0),
           'events+slice': ('events', 0, DEFAULT_SLICE_US),
           'events+rt': ('events', 40, DEFAULT_SLICE_US)}


# --------------------------------------------------------------------------------------
# the fallback command source (runs in its own process)
def run_command_publisher() -> int:
    """Emulate the learner: on each /arm/ee_pose, command the next point of the letter."""
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rclpy.node import Node

    from haptic_teleop import ros_util
    from haptic_teleop.handwriting import expert_trajectory
    from haptic_teleop.workspace import default_map

    class CommandPublisher(Node):
        def __init__(self) -> None:
            super().__init__('bench_commander')
            demo = expert_trajectory('3', 0, rate_hz=100.0)
            self.path = default_map().to_robot(demo.pos)
            self.path[:, 2] = np.maximum(self.path[:, 2], 0.001)
            self.k = 0
            qos = ros_util.STREAM_QOS
            self.cmd_pub = self.create_publisher(TwistStamped, '/arm/cmd_vel', qos)
            self.target_pub = self.create_publisher(PoseStamped, '/skill/target', qos)
            self.create_subscription(PoseStamped, '/arm/ee_pose', self._on_pose, qos)

        def _on_pose(self, msg: PoseStamped) -> None:
            p = msg.pose.position
            here = np.array([p.x, p.y, p.z])
            nxt = self.path[self.k % len(self.path)]
            self.k += 1
            vel = np.clip((nxt - here) / 0.01, -0.2, 0.2)
            stamp = self.get_clock().now().to_msg()
            cmd = TwistStamped()
            cmd.header.stamp = stamp
            cmd.header.frame_id = 'arm_base'
            cmd.twist.linear.x, cmd.twist.linear.y, cmd.twist.linear.z = map(float, vel)
            target = PoseStamped()
            target.header = cmd.header
            target.pose.position.x, target.pose.position.y, target.pose.position.z = map(
                float, nxt)
            target.pose.orientation.w = 1.0
            self.cmd_pub.publish(cmd)
            self.target_pub.publish(target)

    # On the executor skill_learner_node streams on, so the loop is timed with the command
    # source the real graph has.
    return ros_util.run_node(CommandPublisher)


# --------------------------------------------------------------------------------------
# process handling and CPU accounting
def _command(exe: str, params: dict | None = None, params_file: str | None = None) -> list[str]:
    path = VENV_BIN / exe
    cmd = [str(path) if path.exists() else shutil.which(exe) or exe, '--ros-args']
    if params_file:
        cmd += ['--params-file', params_file]
    for key, value in (params or {}).items():
        text = ('true' if value else 'false') if isinstance(value, bool) else repr(value)
        cmd += ['-p', f'{key}:={text}']
    return cmd


def _percentiles(values: list[float] | np.ndarray) -> dict[str, float]:
    data = np.asarray(values, dtype=float)
    if data.size == 0:
        return {'count': 0, 'p50': float('nan'), 'p99': float('nan'), 'max': float('nan')}
    return {'count': int(data.size), 'p50': float(np.percentile(data, 50)),
            'p99': float(np.percentile(data, 99)), 'max': float(data.max())}


# --------------------------------------------------------------------------------------
# measurement client
class Probe:
    """Client node recording stamps of the loop's topics."""

    def __init__(self) -> None:
        from geometry_msgs.msg import PoseStamped, TwistStamped
        from std_msgs.msg import String

        from haptic_teleop.ros_util import STREAM_QOS

        self.client = ClientNode('bench_loop_probe')
        self.node = self.client.node
        self.recording = False
        self.cmd_stamps: list[float] = []
        self.pose_stamps: list[float] = []
        self.servo_windows: list[dict] = []
        self.servo_last: dict = {}
        self.node.create_subscription(TwistStamped, '/arm/cmd_vel', self._on_cmd, STREAM_QOS)
        self.node.create_subscription(PoseStamped, '/arm/ee_pose', self._on_pose, STREAM_QOS)
        self.node.create_subscription(String, '/guidance/servo_stats', self._on_stats, 10)

    @staticmethod
    def _t(msg) -> float:
        return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def _on_cmd(self, msg) -> None:
        if self.recording:
            self.cmd_stamps.append(self._t(msg))

    def _on_pose(self, msg) -> None:
        if self.recording:
            self.pose_stamps.append(self._t(msg))

    def _on_stats(self, msg) -> None:
        data = json.loads(msg.data)
        self.servo_last = data
        if self.recording:
            self.servo_windows.append(data['window'])

    def call_trigger(self, service: str, timeout: float = 60.0) -> str:
        """Call a std_srvs/Trigger service; return its message (raises on failure)."""
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, service)
        if not client.wait_for_service(timeout_sec=timeout):
            raise RuntimeError(f'service {service} not available')
        time.sleep(CLIENT_SETTLE_S)  # until the server has discovered our response reader
        future = client.call_async(Trigger.Request())
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.05)
        result = future.result()
        if result is None or not result.success:
            raise RuntimeError(f'{service} failed: {getattr(result, "message", "timeout")}')
        return result.message

    def close(self) -> None:
        """Stop spinning and shut the probe's context down."""
        self.client.close()


def analyse(probe: Probe) -> dict:
    """Period, latency and servo statistics from what the probe recorded."""
    cmd = np.array(probe.cmd_stamps)
    periods = np.diff(cmd)
    period_dev_ms = np.abs(periods - 0.01) * 1e3
    status_periods = np.diff(np.sort(probe.pose_stamps))
    poses = sorted(probe.pose_stamps)
    latency_ms = []
    for stamp in cmd:
        i = bisect.bisect_right(poses, stamp) - 1
        if i >= 0:
            latency_ms.append((stamp - poses[i]) * 1e3)
    windows = probe.servo_windows
    ticks = sum(w['ticks'] for w in windows)
    within = sum(w['within_count'] for w in windows)
    return {
        'commands': int(cmd.size),
        'period_mean_ms': float(np.mean(periods) * 1e3) if periods.size else float('nan'),
        'period_deviation_ms': _percentiles(period_dev_ms),
        # Commands follow the arm status: its own period, and the gaps (> 1.5 periods) of
        # both streams tell a late or missing status from a late command.
        'status_period_deviation_ms': _percentiles(np.abs(status_periods - 0.01) * 1e3),
        'gaps': {'commands': int(np.sum(periods > 0.015)),
                 'status': int(np.sum(status_periods > 0.015))},
        'latency_ms': _percentiles(latency_ms),
        'servo': {
            'ticks': int(ticks),
            'within_0_5ms_fraction': within / ticks if ticks else float('nan'),
            'window_p50_ms_median': float(np.median([w['p50'] for w in windows]) * 1e3)
            if windows else float('nan'),
            'window_p99_ms_max': float(max(w['p99'] for w in windows) * 1e3)
            if windows else float('nan'),
            'max_ms': float(max(w['max'] for w in windows) * 1e3) if windows else float('nan'),
            'skipped_total': probe.servo_last.get('skipped'),
        },
    }


def run_benchmark(args: argparse.Namespace, config: str) -> dict:
    """Start the graph in ``config`` (see :data:`CONFIGS`), measure and stop it."""
    executor, rt_priority, slice_us = CONFIGS[config]
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    os.environ[EXECUTOR_ENV] = executor
    os.environ[SLICE_ENV] = str(slice_us)
    logdir = Path(tempfile.mkdtemp(prefix=f'bench_loop_{config}_'))
    specs = {
        'omni_device': _command('omni_device_node', {'hand': 'novice', 'glyph': args.glyph}),
        'arm_sim': _command('arm_sim_node'),
        'guidance': _command('guidance_node', {
            'mode': 'active',
            'servo_priority': rt_priority + SERVO_PRIORITY_ABOVE if rt_priority else 0}),
    }
    if args.learner_params:
        specs['skill_learner'] = _command('skill_learner_node',
                                          params_file=args.learner_params)
    else:
        specs['commander'] = [sys.executable, str(Path(__file__).resolve()),
                              '--command-publisher']
    procs: dict[str, subprocess.Popen] = {}
    probe = None
    try:
        for name, cmd in specs.items():
            with open(logdir / f'{name}.log', 'wb') as log:
                # The 100 Hz chain (arm status -> command) runs under SCHED_FIFO in the
                # real-time configuration; guidance raises only its servo thread.
                chain = name in ('arm_sim', 'skill_learner', 'commander')
                procs[name] = subprocess.Popen(
                    cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                    preexec_fn=node_preexec(rt_priority if chain else 0))
        probe = Probe()
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            dead = [n for n, p in procs.items() if p.poll() is not None]
            if dead:
                raise RuntimeError(f'{dead} exited early; logs in {logdir}')
            if (probe.node.count_publishers('/arm/cmd_vel') and probe.servo_last
                    and probe.node.count_publishers('/arm/ee_pose')):
                break
            time.sleep(0.2)
        else:
            raise RuntimeError(f'graph did not come up within 60 s; logs in {logdir}')
        probe.call_trigger('/omni_device/start')
        if args.learner_params:
            probe.call_trigger('/skill_learner/load')
            probe.call_trigger('/skill_learner/start')
        time.sleep(args.warmup)
        cpu0 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        t0 = time.monotonic()
        probe.recording = True
        time.sleep(args.seconds)
        probe.recording = False
        wall = time.monotonic() - t0
        cpu = {n: (cpu_seconds(p.pid) - cpu0[n]) / wall for n, p in procs.items()}
        result = analyse(probe)
        result.update(seconds=wall, cpu_fraction_of_core=cpu, logs=str(logdir),
                      command_source='skill_learner_node' if args.learner_params
                      else 'bench commander (event-driven on /arm/ee_pose)',
                      cores=os.cpu_count(), load_average=os.getloadavg(),
                      executor=executor, rt_priority=rt_priority, slice_us=slice_us)
        return result
    finally:
        for proc in reversed(list(procs.values())):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in procs.values():
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
        if probe is not None:
            probe.close()


def passes(result: dict) -> dict[str, bool]:
    """Which targets one configuration's measurement meets."""
    return {
        'period_p99': result['period_deviation_ms']['p99'] <= TARGETS['period_p99_ms'],
        'latency_p99': result['latency_ms']['p99'] <= TARGETS['latency_p99_ms'],
        'servo_within': result['servo']['within_0_5ms_fraction']
        >= TARGETS['servo_within_fraction'],
    }


def print_table(results: dict[str, dict]) -> None:
    """Print the measured figures of every configuration side by side with the targets."""
    names = list(results)
    rows = [('100 Hz command period |dev| p99 (ms)',
             lambda r: r['period_deviation_ms']['p99'], f'<= {TARGETS["period_p99_ms"]}'),
            ('100 Hz command period |dev| max (ms)',
             lambda r: r['period_deviation_ms']['max'], ''),
            ('status-to-command latency p99 (ms)', lambda r: r['latency_ms']['p99'],
             f'<= {TARGETS["latency_p99_ms"]}'),
            ('servo ticks within 0.5 ms (%)',
             lambda r: 100 * r['servo']['within_0_5ms_fraction'],
             f'>= {100 * TARGETS["servo_within_fraction"]:.0f}'),
            ('servo tick |dev| max (ms)', lambda r: r['servo']['max_ms'], ''),
            ('commands received', lambda r: r['commands'], ''),
            ('status gaps > 15 ms', lambda r: r['gaps']['status'], '')]
    nodes = sorted({n for r in results.values() for n in r['cpu_fraction_of_core']})
    rows += [(f'CPU {n} (core)', lambda r, n=n: r['cpu_fraction_of_core'].get(n, math.nan), '')
             for n in nodes]
    print(f'{"measure":40s}' + ''.join(f'{n:>12s}' for n in names) + '  target')
    for label, value, target in rows:
        print(f'{label:40s}' + ''.join(f'{value(results[n]):12.3f}' for n in names)
              + f'  {target}')
    print('pass: ' + '; '.join(
        f'{n}: ' + ', '.join(k for k, ok in results[n]['pass'].items() if ok) or 'none'
        for n in names))
    first = results[names[0]]
    print(f'{first["seconds"]:.0f} s per configuration, load {first["load_average"][0]:.2f} '
          f'on {first["cores"]} cores')


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=60.0,
                        help='measurement window per configuration (s)')
    parser.add_argument('--warmup', type=float, default=3.0, help='settling time first (s)')
    parser.add_argument('--glyph', default='3', help='what the novice hand writes')
    parser.add_argument('--learner-params', default='',
                        help='params YAML of skill_learner_node (with a trained model); '
                             'default: the built-in command publisher')
    parser.add_argument('--configs', nargs='+', default=list(CONFIGS), choices=list(CONFIGS),
                        help='configurations to measure, one after the other')
    parser.add_argument('--domain', type=int, default=90 + os.getpid() % 10,
                        help='ROS_DOMAIN_ID for the run')
    parser.add_argument('--out', default='', help='directory for bench_loop.json')
    parser.add_argument('--command-publisher', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.command_publisher:
        return run_command_publisher()
    if args.seconds <= 0.0:
        parser.error('--seconds must be positive')
    configs = list(args.configs)
    highest = max(CONFIGS[c][1] for c in configs) + SERVO_PRIORITY_ABOVE  # the servo thread
    if any(CONFIGS[c][1] for c in configs) and not rt_permitted(highest):
        print('SCHED_FIFO is not permitted for this user (needs CAP_SYS_NICE): skipping '
              + ', '.join(c for c in configs if CONFIGS[c][1]))
        configs = [c for c in configs if not CONFIGS[c][1]]
    results = {}
    for config in configs:
        print(f'measuring {config} ({args.seconds:.0f} s) ...', flush=True)
        results[config] = run_benchmark(args, config)
        results[config]['pass'] = passes(results[config])
    print_table(results)
    if args.out:
        write_text_atomically(Path(args.out) / 'bench_loop.json',
                              json.dumps({'targets': TARGETS, 'configs': results}, indent=2))
        print(f'wrote {Path(args.out) / "bench_loop.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
