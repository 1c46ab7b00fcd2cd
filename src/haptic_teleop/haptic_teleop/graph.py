"""Run node executables as separate processes and talk to them from one client node.

Used by make_expert_bags and the teleop benchmark. Processes are started from the console
scripts in ``sys.prefix/bin`` (or PATH) with ``-p name:=value`` parameters, their output goes
to a log directory, and a client node in its own rclpy context is spun in a thread.
"""

from __future__ import annotations

from collections.abc import Callable
import fcntl
import json
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time


def claim_domain(low: int = 101, high: int = 200) -> tuple[int, object]:
    """Claim a ROS domain id no other make_expert_bags/bench run holds (flock), and its lock."""
    lock_dir = Path(tempfile.gettempdir()) / 'skill_transfer_ros_domains'
    lock_dir.mkdir(parents=True, exist_ok=True)
    for domain in range(low, high + 1):
        handle = open(lock_dir / f'{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError(f'no free ROS domain in {low}..{high}')


def _executable(name: str) -> str:
    candidate = Path(sys.prefix) / 'bin' / name
    found = str(candidate) if candidate.exists() else shutil.which(name)
    if found is None:
        raise FileNotFoundError(f'executable {name!r} not found (is its package installed?)')
    return found


class Graph:
    """Node processes plus a client node (own rclpy context, spun in a thread)."""

    def __init__(self, log_dir: Path) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.log_dir = log_dir
        self.processes: dict[str, subprocess.Popen] = {}
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('make_expert_bags', context=self.context)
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

    def start(self, label: str, exe: str, params: dict[str, object]) -> None:
        """Start ``exe`` with ``-p`` parameters, its output in the log directory."""
        cmd = [_executable(exe), '--ros-args']
        for key, value in params.items():
            text = json.dumps(value) if not isinstance(value, str) else f"'{value}'"
            cmd += ['-p', f'{key}:={text}']
        with open(self.log_dir / f'{label}.log', 'ab') as log:
            self.processes[label] = subprocess.Popen(
                cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    def stop(self, label: str, timeout: float = 10.0) -> None:
        """SIGINT a process, SIGKILL it after ``timeout``."""
        proc = self.processes.pop(label, None)
        if proc is None or proc.poll() is not None:
            return
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)

    def wait(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Poll until ``predicate`` holds; raise RuntimeError naming ``what`` otherwise."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            for label, proc in self.processes.items():
                if proc.poll() is not None:
                    raise RuntimeError(f'{label} exited with {proc.returncode} while waiting '
                                       f'for {what}; see {self.log_dir / label}.log')
            time.sleep(0.02)
        raise RuntimeError(f'timed out after {timeout:.0f} s waiting for {what}')

    def call(self, service: str, srv_type=None, request=None, timeout: float = 30.0):
        """Call a service (std_srvs/Trigger by default) and return the response."""
        from std_srvs.srv import Trigger

        srv_type = srv_type or Trigger
        client = self.node.create_client(srv_type, service)
        try:
            self.wait(client.service_is_ready, timeout, f'service {service}')
            future = client.call_async(request or srv_type.Request())
            self.wait(future.done, timeout, f'response of {service}')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def trigger(self, service: str, timeout: float = 30.0) -> dict:
        """Call a Trigger service that must succeed; return its JSON reply."""
        reply = self.call(service, timeout=timeout)
        if not reply.success:
            raise RuntimeError(f'{service} failed: {reply.message}')
        return json.loads(reply.message) if reply.message.startswith('{') else {}

    def set_string(self, node: str, name: str, value: str) -> None:
        """Set a string parameter of a running node."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        request = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=value))])
        result = self.call(f'/{node}/set_parameters', SetParameters, request).results[0]
        if not result.successful:
            raise RuntimeError(f'setting {node}.{name} failed: {result.reason}')

    def close(self) -> None:
        """Stop every process and the client node."""
        import rclpy

        for label in list(self.processes)[::-1]:
            self.stop(label)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(5)
