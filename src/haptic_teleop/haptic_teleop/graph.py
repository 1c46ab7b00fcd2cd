"""Run node executables as separate processes and talk to them from one client node.

Used by the experiment runner, make_expert_bags and the test harness. A run claims its own
ROS_DOMAIN_ID (an flock on one file per id in the temp directory, so concurrent runs and
test sessions never share a domain) and restricts discovery to localhost. Processes are
started from the console scripts in ``sys.prefix/bin`` with ``-p name:=value`` parameters.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import suppress
import ctypes
import fcntl
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any, TextIO

DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / 'skill_transfer_ros_domains'
BIN = Path(sys.prefix) / 'bin'
#: Pause after a new service client first sees its server (s); see :meth:`Graph.client`.
CLIENT_SETTLE_S = 0.3
_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """``preexec_fn`` of node processes: SIGTERM them when the starting process dies.

    A runner killed with SIGKILL (or crashing) cannot stop its nodes; on Linux the kernel
    then does (prctl PR_SET_PDEATHSIG), so no orphaned node keeps publishing. Elsewhere a
    no-op.
    """
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


#: How far a real-time node's servo thread runs above the rest of its process (SCHED_FIFO).
SERVO_PRIORITY_ABOVE = 10


def rt_permitted(priority: int = 1) -> bool:
    """Whether this user may run a process under SCHED_FIFO ``priority``.

    Root and CAP_SYS_NICE may; otherwise RLIMIT_RTPRIO bounds the priority.
    """
    probe = f'import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param({priority:d}))'
    return subprocess.run([sys.executable, '-c', probe], capture_output=True).returncode == 0


def node_preexec(priority: int = 0) -> Callable[[], None]:
    """``preexec_fn`` of a node process: :func:`die_with_parent`, then SCHED_FIFO ``priority``.

    ``priority`` 0 keeps normal scheduling. Every thread the node creates inherits the policy
    (its middleware threads too), as the servo thread of a haptic device driver needs; so do
    processes it starts (worker pools): keep busy workers out of real-time nodes.
    """
    def prepare() -> None:
        die_with_parent()
        if priority > 0:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    return prepare


class GraphError(RuntimeError):
    """A node died, a service failed or something did not appear in time."""


class GraphTimeout(GraphError):
    """Something did not appear, or a node did not answer, in time (a hung or starved node)."""


def set_process_priority(pid: int, priority: int, name: str = '') -> None:
    """Run every thread of process ``pid`` (``name``) under SCHED_FIFO ``priority`` (0: normal).

    A thread the process creates later inherits its creator's policy. Raises GraphError when
    refused (see :func:`rt_permitted`) or when the process is gone.
    """
    policy = os.SCHED_FIFO if priority > 0 else os.SCHED_OTHER
    try:
        for task in os.listdir(f'/proc/{pid}/task'):
            try:
                os.sched_setscheduler(int(task), policy, os.sched_param(max(priority, 0)))
            except ProcessLookupError:
                pass  # the thread ended meanwhile
    except OSError as error:
        raise GraphError(f'{name or pid}: SCHED_FIFO {priority} refused: {error}') from error


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process not yet reaped (from /proc/<pid>/stat).

    Its own threads count, its child processes do not.
    """
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class CpuLedger:
    """CPU seconds per executable of the processes a graph ran, the stopped ones' included."""

    def __init__(self) -> None:
        self._stopped: dict[str, float] = {}

    def stopping(self, exe: str, proc: subprocess.Popen) -> None:
        """Book what ``proc`` used until now, before it is signalled and reaped.

        A process already reaped is not booked, as in :meth:`totals`.
        """
        if proc.returncode is None:
            with suppress(OSError):  # gone already
                self._stopped[exe] = self._stopped.get(exe, 0.0) + cpu_seconds(proc.pid)

    def totals(self, running: dict[str, subprocess.Popen]) -> dict[str, float]:
        """CPU seconds per executable: the stopped processes' plus the ``running`` ones' now.

        A process already reaped (``check_alive`` found it dead) is left out: its pid may be
        another process's by now.
        """
        used = dict(self._stopped)
        for exe, proc in running.items():
            if proc.returncode is None:
                with suppress(OSError):  # it exited a moment ago
                    used[exe] = used.get(exe, 0.0) + cpu_seconds(proc.pid)
        return used


def claim_domain() -> tuple[int, TextIO]:
    """Lock a free ROS domain id in 1..100; keep the returned handle open while using it."""
    DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
    for offset in range(100):
        domain = 1 + (os.getpid() + 37 + offset) % 100
        handle = open(DOMAIN_LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    raise GraphError('no free ROS_DOMAIN_ID in 1..100')


def param_arg(name: str, value: Any) -> str:
    """One ``name:=value`` argument with the value as a YAML scalar or list."""
    return f'{name}:={json.dumps(value)}'


class ClientNode:
    """An rclpy node in its own context, spun by a background thread (runners, tests, benches).

    Its users create clients and subscriptions while it spins, which the EventsExecutor does
    not allow: it spins on the SingleThreadedExecutor. rclpy installs no signal handlers, so
    Ctrl-C raises KeyboardInterrupt in the caller, whose cleanup stops the node processes.
    """

    def __init__(self, name: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.exceptions import InvalidHandle
        from rclpy.executors import ExternalShutdownException

        while True:
            try:
                self._executor.spin()  # returns once the executor or the context shuts down
                return
            except ExternalShutdownException:
                return
            except InvalidHandle:
                # Another thread destroyed a subscription while this one built its wait set,
                # between taking its QoS event handler and adding it (rclpy issues 1142 and
                # 1284, seen on a loaded machine). The next wait set leaves it out.
                continue

    @property
    def spinning(self) -> bool:
        """Whether the spin thread still runs (it dies only on an unexpected error)."""
        return self._thread.is_alive()

    def close(self) -> None:
        """Stop spinning, destroy the node and shut its context down."""
        import rclpy

        self._executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(5)


class StartLog:
    """When each node process of a graph started, to tell which servers may have restarted."""

    def __init__(self) -> None:
        self._by_node: dict[str, float] = {}
        self.latest = 0.0

    def record(self, exe: str, at: float) -> None:
        """Console script ``exe`` (``X_node``, which runs node ``X``) started at ``at``."""
        self._by_node[exe.removesuffix('_node')] = at
        self.latest = max(self.latest, at)

    def server_of(self, service: str) -> float:
        """Start of the node serving ``/node/name``; of the latest process if not known."""
        return self._by_node.get(service.strip('/').split('/')[0], self.latest)


class Graph:
    """Node processes of one run plus an rclpy client node spun in a background thread."""

    def __init__(self, log_dir: Path, domain: int | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        if domain is None:
            self.domain, self._lock = claim_domain()
        else:
            self.domain, self._lock = domain, None
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
                        RCUTILS_COLORIZED_OUTPUT='0')
        self.env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
        os.environ.update({k: self.env[k] for k in ('ROS_DOMAIN_ID',
                                                    'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                    'AMENT_PREFIX_PATH')})
        self.procs: dict[str, subprocess.Popen] = {}
        self._cpu = CpuLedger()
        self._clients: dict[tuple, Any] = {}
        self._settled: dict[tuple, float] = {}
        self._starts = StartLog()
        self.client_node = ClientNode('skill_experiment')

    @property
    def node(self):
        """The client rclpy node (spun in a background thread)."""
        return self.client_node.node

    # processes -----------------------------------------------------------------
    def start(self, exe: str, params: dict[str, Any] | None = None,
              priority: int = 0) -> subprocess.Popen:
        """Start console script ``exe`` with parameters; its output goes to log_dir.

        ``priority`` > 0 runs the process under SCHED_FIFO (see :func:`rt_permitted`).
        """
        path = BIN / exe
        if not path.exists():
            raise GraphError(f'executable {exe} is not installed in {BIN}')
        cmd = [str(path), '--ros-args']
        for name, value in (params or {}).items():
            cmd += ['-p', param_arg(name, value)]
        with open(self.log_dir / f'{exe}.log', 'ab') as log:
            try:
                proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, env=self.env,
                                        preexec_fn=node_preexec(priority))
            except (OSError, subprocess.SubprocessError) as error:
                raise GraphError(f'{exe} did not start (SCHED_FIFO {priority}?): {error}'
                                 ) from error
        self.procs[exe] = proc
        self._starts.record(exe, time.monotonic())
        return proc

    def cpu_seconds(self) -> dict[str, float]:
        """CPU seconds each executable has used so far, its stopped processes' included."""
        return self._cpu.totals(self.procs)

    def set_priority(self, exe: str, priority: int) -> None:
        """Run the started process ``exe`` under SCHED_FIFO ``priority`` from now (0: normal).

        Every thread it has changes (its middleware threads too); a worker process it
        started earlier keeps its own policy.
        """
        proc = self.procs.get(exe)
        if proc is None or proc.poll() is not None:
            raise GraphError(f'{exe} is not running')
        set_process_priority(proc.pid, priority, exe)

    def log_tail(self, exe: str, chars: int = 3000) -> str:
        """Return the end of a process's log."""
        path = self.log_dir / f'{exe}.log'
        return path.read_text(errors='replace')[-chars:] if path.exists() else ''

    def check_alive(self) -> None:
        """Raise GraphError naming the first process that exited, or a dead client thread."""
        if not self.client_node.spinning:
            raise GraphError("the runner's client node stopped spinning (see the traceback "
                             'above): no replies or messages can arrive any more')
        for exe, proc in self.procs.items():
            if proc.poll() is not None:
                raise GraphError(f'node {exe} exited with status {proc.returncode}:\n'
                                 f'{self.log_tail(exe)}')

    def stop(self, exe: str, timeout: float = 10.0) -> int | None:
        """SIGINT one process, SIGKILL after ``timeout``; return its exit status."""
        proc = self.procs.pop(exe, None)
        if proc is None:
            return None
        self._cpu.stopping(exe, proc)  # what it used until its shutdown counts
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        return proc.returncode

    def close(self) -> None:
        """Stop every process (newest first) and the client node."""
        for exe in reversed(list(self.procs)):
            self.stop(exe)
        self.client_node.close()
        if self._lock is not None:
            self._lock.close()

    # waiting and calling -------------------------------------------------------------
    def wait(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Poll ``predicate`` (and the processes' health) until true or time out."""
        deadline = time.monotonic() + timeout
        while not predicate():
            self.check_alive()
            if time.monotonic() > deadline:
                raise GraphTimeout(f'timed out after {timeout:.0f} s waiting for {what}')
            time.sleep(0.02)

    def client(self, srv_type, service: str, timeout: float = 30.0):
        """Return a ready client of ``service`` (one per service, kept for the whole run).

        Whenever the service has to be waited for (a new client, or a server that was
        restarted) the client waits a moment more after it appears: ``service_is_ready`` only
        says this side discovered the server, and a request sent before the server has
        discovered the client's response reader gets its response dropped.
        """
        key = (srv_type, service)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, service)
        client = self._clients[key]
        # A server restarted since this client last settled may be discovered (ready) but may
        # not have discovered the client yet. Only that server's start counts: a wait after
        # every start would delay, say, a skill's start behind the novice device's.
        settled = self._settled.get(key, -1.0)
        if not client.service_is_ready() or settled < self._starts.server_of(service):
            self.wait(client.service_is_ready, timeout, f'service {service}')
            time.sleep(CLIENT_SETTLE_S)
            self._settled[key] = time.monotonic()
        return client

    def call(self, srv_type, service: str, request=None, timeout: float = 60.0):
        """Call a service and return the response."""
        client = self.client(srv_type, service)
        future = client.call_async(request if request is not None else srv_type.Request())
        self.wait(future.done, timeout, f'the response of {service}')
        return future.result()

    def trigger(self, service: str, timeout: float = 60.0) -> dict | str:
        """Call a std_srvs/Trigger service; return its JSON (or text) message on success."""
        from std_srvs.srv import Trigger

        response = self.call(Trigger, service, timeout=timeout)
        if not response.success:
            raise GraphError(f'{service} failed: {response.message}')
        try:
            return json.loads(response.message)
        except ValueError:
            return response.message

    def set_params(self, node_name: str, values: dict[str, Any]) -> None:
        """Set parameters of a running node through its set_parameters service."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        request = SetParameters.Request()
        request.parameters = [Parameter(k, value=v).to_parameter_msg()
                              for k, v in values.items()]
        response = self.call(SetParameters, f'/{node_name}/set_parameters', request)
        for name, result in zip(values, response.results):
            if not result.successful:
                raise GraphError(f'{node_name}: parameter {name} refused: {result.reason}')
