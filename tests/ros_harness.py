"""Pytest plugin that runs real node executables as processes and talks to them over DDS.

Each pytest session claims a free ROS_DOMAIN_ID (an flock on a file per id, so parallel runs
on one machine never see each other) and restricts discovery to localhost. The ``ros_graph``
fixture starts executables with parameters, waits for their topics and services, offers a
client node spun in a background thread, and stops the processes with SIGINT (then SIGKILL
after a timeout). When a test fails, the logs of its processes are printed.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time
from typing import Any

import pytest

from haptic_teleop.graph import CLIENT_SETTLE_S, ClientNode, claim_domain, die_with_parent

_domain_lock_file = None
VENV_BIN = Path(sys.prefix) / 'bin'


def claim_domain_id() -> int:
    """Lock and return a ROS domain id in 1..100 that no other live run holds."""
    global _domain_lock_file
    domain, _domain_lock_file = claim_domain()
    return domain


def pytest_configure(config: pytest.Config) -> None:
    """Isolate this run's DDS traffic before any test or node process starts."""
    if 'ROS_DOMAIN_ID' not in os.environ or os.environ.get('SKILL_TRANSFER_KEEP_DOMAIN') != '1':
        os.environ['ROS_DOMAIN_ID'] = str(claim_domain_id())
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ['PYTHONUNBUFFERED'] = '1'
    os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')


def pytest_report_header(config: pytest.Config) -> str:
    """Show the isolated domain in the pytest header."""
    return f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID")} (localhost-only discovery)'


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """Remember each phase's outcome on the item so fixtures can print logs on failure."""
    report = yield
    setattr(item, f'rep_{report.when}', report)
    return report


def executable(name: str) -> str:
    """Path of a console script in the active virtual environment (or on PATH)."""
    candidate = VENV_BIN / name
    if candidate.exists():
        return str(candidate)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f'executable {name!r} not found in {VENV_BIN} or on PATH')
    return found


def ros_value(value: Any) -> str:
    """Render a Python value as a ``-p name:=value`` YAML scalar."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(ros_value(v) for v in value) + ']'
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    return repr(value)


@dataclass
class NodeProcess:
    """One started executable and where its output goes."""

    name: str
    popen: subprocess.Popen
    log_path: Path

    def alive(self) -> bool:
        """Whether the process is still running."""
        return self.popen.poll() is None

    def log(self) -> str:
        """Everything the process printed so far."""
        return self.log_path.read_text(errors='replace') if self.log_path.exists() else ''

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT, wait ``timeout`` seconds, then SIGKILL; return the exit status."""
        if self.alive():
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(5)
        return self.popen.returncode

    def pause(self, seconds: float) -> None:
        """SIGSTOP, sleep ``seconds``, SIGCONT: a stall as on an overloaded machine."""
        self.popen.send_signal(signal.SIGSTOP)
        try:
            time.sleep(seconds)
        finally:
            self.popen.send_signal(signal.SIGCONT)

    def kill(self) -> None:
        """SIGKILL at once (fault injection)."""
        if self.alive():
            self.popen.kill()
            self.popen.wait(5)


@dataclass
class RosGraph:
    """Processes of one test plus a client node in its own rclpy context."""

    workdir: Path
    processes: list[NodeProcess] = field(default_factory=list)
    #: Service clients cached by callers, per service name (they die with this graph).
    service_clients: dict[str, Any] = field(default_factory=dict)
    _client: ClientNode | None = None

    # processes ---------------------------------------------------------------
    def start(
        self,
        exe: str,
        params: dict[str, Any] | None = None,
        params_file: str | Path | None = None,
        remap: dict[str, str] | None = None,
        args: list[str] | None = None,
        name: str | None = None,
    ) -> NodeProcess:
        """Start a node executable with ``-p`` parameters, a params file and remappings."""
        cmd = [executable(exe), *(args or []), '--ros-args']
        if params_file is not None:
            cmd += ['--params-file', str(params_file)]
        for key, value in (params or {}).items():
            cmd += ['-p', f'{key}:={ros_value(value)}']
        for src, dst in (remap or {}).items():
            cmd += ['-r', f'{src}:={dst}']
        label = name or f'{exe}_{len(self.processes)}'
        log_path = self.workdir / f'{label}.log'
        with open(log_path, 'wb') as log:
            popen = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, preexec_fn=die_with_parent)
        proc = NodeProcess(label, popen, log_path)
        self.processes.append(proc)
        return proc

    def run(
        self, exe: str, args: list[str], timeout: float = 300.0
    ) -> subprocess.CompletedProcess:
        """Run a command-line tool to completion and return its result (text output)."""
        return subprocess.run(
            [executable(exe), *args], capture_output=True, text=True, timeout=timeout,
            stdin=subprocess.DEVNULL,
        )

    def stop_all(self) -> None:
        """Stop every process this test started, newest first."""
        for proc in reversed(self.processes):
            proc.stop()

    # client node ---------------------------------------------------------------
    @property
    def node(self):
        """A client rclpy node, spun in a background thread, created on first use."""
        if self._client is None:
            self._client = ClientNode('test_client')
        return self._client.node

    def wait_until(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Poll ``predicate`` until true, failing the test with ``what`` after ``timeout``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            for proc in self.processes:
                if not proc.alive():
                    pytest.fail(f'{proc.name} exited with {proc.popen.returncode} while '
                                f'waiting for {what}:\n{proc.log()[-4000:]}')
            time.sleep(0.05)
        pytest.fail(f'timed out after {timeout:.0f} s waiting for {what}')

    def wait_for_topic(self, topic: str, timeout: float = 30.0, publishers: int = 1) -> None:
        """Wait until ``topic`` has at least ``publishers`` publishers."""
        self.wait_until(
            lambda: self.node.count_publishers(topic) >= publishers, timeout, f'topic {topic}'
        )

    def wait_for_service(self, service: str, srv_type, timeout: float = 30.0):
        """Wait for a service and return a client for it."""
        client = self.node.create_client(srv_type, service)
        self.wait_until(client.service_is_ready, timeout, f'service {service}')
        time.sleep(CLIENT_SETTLE_S)  # let the server discover this client's response reader
        return client

    def call(self, service: str, srv_type, request=None, timeout: float = 60.0):
        """Call a service and return its response."""
        client = self.wait_for_service(service, srv_type, timeout)
        future = client.call_async(request if request is not None else srv_type.Request())
        self.wait_until(future.done, timeout, f'response of {service}')
        return future.result()

    def set_parameter(self, node_name: str, name: str, value: Any):
        """Set one parameter of a running node; return its SetParametersResult."""
        from rcl_interfaces.msg import Parameter
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter as RclpyParameter

        request = SetParameters.Request()
        request.parameters = [Parameter(name=name, value=RclpyParameter(
            name, value=value).get_parameter_value())]
        return self.call(f'/{node_name}/set_parameters', SetParameters, request).results[0]

    def subscribe(self, topic: str, msg_type, qos=10) -> list:
        """Subscribe and return the list that incoming messages are appended to."""
        received: list = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def collect(self, topic: str, msg_type, count: int, timeout: float = 30.0) -> list:
        """Subscribe and wait for ``count`` messages."""
        received = self.subscribe(topic, msg_type)
        self.wait_until(lambda: len(received) >= count, timeout, f'{count} msgs on {topic}')
        return received

    def close(self) -> None:
        """Stop processes and the client node."""
        self.stop_all()
        if self._client is not None:
            self._client.close()


@pytest.fixture
def ros_graph(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[RosGraph]:
    """Start node processes for one test and stop them (printing logs if the test failed)."""
    graph = RosGraph(workdir=tmp_path)
    try:
        yield graph
    finally:
        graph.close()
        failed = any(
            getattr(request.node, f'rep_{phase}', None) is not None
            and getattr(request.node, f'rep_{phase}').failed
            for phase in ('setup', 'call')
        )
        if failed:
            for proc in graph.processes:
                sys.stderr.write(f'\n----- log of {proc.name} -----\n{proc.log()[-8000:]}\n')
