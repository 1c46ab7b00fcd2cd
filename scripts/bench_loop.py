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

Prints a table and writes bench_loop.json to ``--out``. Targets: period p99 <= 1 ms,
latency p99 <= 5 ms, >= 99 % of servo ticks within 0.5 ms.
"""

from __future__ import annotations

import argparse
import bisect
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

VENV_BIN = Path(sys.prefix) / 'bin'
TARGETS = {'period_p99_ms': 1.0, 'latency_p99_ms': 5.0, 'servo_within_fraction': 0.99}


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


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process (from /proc/<pid>/stat)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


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
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import String

        from haptic_teleop.ros_util import STREAM_QOS

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('bench_loop_probe', context=self.context)
        self.recording = False
        self.cmd_stamps: list[float] = []
        self.pose_stamps: list[float] = []
        self.servo_windows: list[dict] = []
        self.servo_last: dict = {}
        self.node.create_subscription(TwistStamped, '/arm/cmd_vel', self._on_cmd, STREAM_QOS)
        self.node.create_subscription(PoseStamped, '/arm/ee_pose', self._on_pose, STREAM_QOS)
        self.node.create_subscription(String, '/guidance/servo_stats', self._on_stats, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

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
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(5.0)


def analyse(probe: Probe) -> dict:
    """Period, latency and servo statistics from what the probe recorded."""
    cmd = np.array(probe.cmd_stamps)
    periods = np.diff(cmd)
    period_dev_ms = np.abs(periods - 0.01) * 1e3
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


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as JSON atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix='.json', dir=path.parent)
    with os.fdopen(fd, 'w') as handle:
        json.dump(data, handle, indent=2)
    os.replace(tmp, path)


def run_benchmark(args: argparse.Namespace) -> dict:
    """Start the graph, measure for ``args.seconds`` and stop it."""
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    logdir = Path(tempfile.mkdtemp(prefix='bench_loop_'))
    specs = {
        'omni_device': _command('omni_device_node', {'hand': 'novice', 'glyph': args.glyph}),
        'arm_sim': _command('arm_sim_node'),
        'guidance': _command('guidance_node', {'mode': 'active',
                                               'servo_priority': args.servo_priority}),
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
                procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                               stdin=subprocess.DEVNULL)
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
                      servo_priority=args.servo_priority)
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


def print_table(result: dict) -> None:
    """Print the measured figures against the targets."""
    period, latency, servo = (result['period_deviation_ms'], result['latency_ms'],
                              result['servo'])
    rows = [
        ('100 Hz command period |dev| (ms)', f'{period["p50"]:.3f}', f'{period["p99"]:.3f}',
         f'{period["max"]:.3f}', f'p99 <= {TARGETS["period_p99_ms"]}'),
        ('status-to-command latency (ms)', f'{latency["p50"]:.3f}', f'{latency["p99"]:.3f}',
         f'{latency["max"]:.3f}', f'p99 <= {TARGETS["latency_p99_ms"]}'),
        ('1 kHz servo tick |dev| (ms)', f'{servo["window_p50_ms_median"]:.3f}',
         f'{servo["window_p99_ms_max"]:.3f}', f'{servo["max_ms"]:.3f}',
         f'{100 * servo["within_0_5ms_fraction"]:.2f} % within 0.5 ms (target >= 99 %)'),
    ]
    print(f'{"measure":36s} {"p50":>8s} {"p99":>8s} {"max":>8s}  target / result')
    for row in rows:
        print(f'{row[0]:36s} {row[1]:>8s} {row[2]:>8s} {row[3]:>8s}  {row[4]}')
    print(f'commands {result["commands"]}, servo ticks {servo["ticks"]}, '
          f'{result["seconds"]:.1f} s, load {result["load_average"][0]:.2f} '
          f'on {result["cores"]} cores')
    print('CPU per node (fraction of one core):')
    for name, value in result['cpu_fraction_of_core'].items():
        print(f'  {name:16s} {value:6.3f}')
    for key, ok in result['pass'].items():
        print(f'  {key:24s} {"PASS" if ok else "FAIL"}')


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='measurement window (s)')
    parser.add_argument('--warmup', type=float, default=3.0, help='settling time first (s)')
    parser.add_argument('--glyph', default='3', help='what the novice hand writes')
    parser.add_argument('--learner-params', default='',
                        help='params YAML of skill_learner_node (with a trained model); '
                             'default: the built-in command publisher')
    parser.add_argument('--servo-priority', type=int, default=0,
                        help="SCHED_FIFO priority of guidance's servo thread (0 = normal)")
    parser.add_argument('--domain', type=int, default=90 + os.getpid() % 10,
                        help='ROS_DOMAIN_ID for the run')
    parser.add_argument('--out', default='', help='directory for bench_loop.json')
    parser.add_argument('--command-publisher', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.command_publisher:
        return run_command_publisher()
    if args.seconds <= 0.0:
        parser.error('--seconds must be positive')
    result = run_benchmark(args)
    result['targets'] = TARGETS
    result['pass'] = {
        'period_p99': result['period_deviation_ms']['p99'] <= TARGETS['period_p99_ms'],
        'latency_p99': result['latency_ms']['p99'] <= TARGETS['latency_p99_ms'],
        'servo_within': result['servo']['within_0_5ms_fraction']
        >= TARGETS['servo_within_fraction'],
    }
    print_table(result)
    if args.out:
        write_json(Path(args.out) / 'bench_loop.json', result)
        print(f'wrote {Path(args.out) / "bench_loop.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
