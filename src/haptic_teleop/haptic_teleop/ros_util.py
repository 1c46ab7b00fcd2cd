"""Small ROS helpers shared by every node of the project (the only shared ROS-side code).

Parameter declaration with descriptors and ranges, stamp ageing for the stale-command
rule, the QoS profiles of the topic contract and a uniform ``main`` for node executables.
"""

from collections.abc import Callable, Iterable, Sequence
from contextlib import suppress
import math
from operator import attrgetter
import os
import signal
import sys
import threading
import time
import traceback

import numpy as np
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
import rclpy
from rclpy.context import Context
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from haptic_teleop import sched
from haptic_teleop.cdr import stamped_vector

#: Commands and states older than this are stale (design brief, safety conventions).
STALE_AFTER_S = 0.1

#: 100 Hz streams: reliable, shallow queue, so a slow reader sees fresh data.
STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE
)

#: Latched topics (paths, models, experiment state) that late joiners must still receive.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def declare_float(
    node: Node, name: str, default: float, low: float, high: float, description: str
) -> float:
    """Declare a double parameter limited to [low, high] and return its value."""
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE, description=description,
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high, step=0.0)])
    return float(node.declare_parameter(name, float(default), descriptor).value)


def declare_int(node: Node, name: str, default: int, low: int, high: int, description: str) -> int:
    """Declare an integer parameter limited to [low, high] and return its value."""
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER, description=description,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)])
    return int(node.declare_parameter(name, int(default), descriptor).value)


def declare_choice(
    node: Node, name: str, default: str, choices: Sequence[str], description: str
) -> str:
    """Declare a string parameter restricted to ``choices`` (also at run time); return it."""
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_STRING,
        description=f'{description} One of: {", ".join(choices)}.',
        additional_constraints=f'one of {list(choices)}',
    )
    value = str(node.declare_parameter(name, default, descriptor).value)
    if value not in choices:
        raise ValueError(f'parameter {name!r} must be one of {list(choices)}, got {value!r}')

    def refuse_other_values(parameters) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == name and parameter.value not in choices:
                return SetParametersResult(
                    successful=False,
                    reason=f'{name} must be one of {list(choices)}, got {parameter.value!r}')
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(refuse_other_values)
    return value


def declare_str(node: Node, name: str, default: str, description: str) -> str:
    """Declare a free string parameter and return its value."""
    descriptor = ParameterDescriptor(type=ParameterType.PARAMETER_STRING, description=description)
    return str(node.declare_parameter(name, default, descriptor).value)


def declare_bool(node: Node, name: str, default: bool, description: str) -> bool:
    """Declare a boolean parameter and return its value."""
    descriptor = ParameterDescriptor(type=ParameterType.PARAMETER_BOOL, description=description)
    return bool(node.declare_parameter(name, default, descriptor).value)


def declare_str_list(
    node: Node, name: str, default: Sequence[str], description: str
) -> list[str]:
    """Declare a string-array parameter and return its value.

    An empty default is declared with an explicit STRING_ARRAY type (rclpy would infer a
    byte array from ``[]`` and then refuse strings).
    """
    descriptor = ParameterDescriptor(
        type=ParameterType.PARAMETER_STRING_ARRAY, description=description
    )
    if default:
        return list(node.declare_parameter(name, list(default), descriptor).value)
    value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor).value
    if value is None:
        node.set_parameters([Parameter(name, Parameter.Type.STRING_ARRAY, [])])
        value = []
    return list(value)


def freeze_parameters(node: Node, names: Sequence[str]) -> None:
    """Refuse run-time changes of parameters that are read only at start-up."""
    frozen = frozenset(names)

    def refuse(parameters) -> SetParametersResult:
        changed = sorted(p.name for p in parameters if p.name in frozen)
        if changed:
            return SetParametersResult(
                successful=False, reason=f'start-up only parameters: {", ".join(changed)}')
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(refuse)


class ThrottledWarnings:
    """Warn at most once per ``period`` s per kind through ``logger``.

    Cheaper than rclpy's ``throttle_duration_sec``, which inspects the caller's frame on every
    call: for warnings from a node's 100 Hz or 1 kHz paths.
    """

    def __init__(self, logger, period: float) -> None:
        self.logger, self.period = logger, period
        self._last: dict[str, float] = {}

    def __call__(self, kind: str, text: str) -> None:
        """Log ``text`` as a warning unless ``kind`` was warned within the period."""
        now = time.monotonic()
        if now - self._last.get(kind, -math.inf) >= self.period:
            self._last[kind] = now
            self.logger.warning(text)


class RawReader:
    """Raw subscriptions on a hidden node that no executor spins, taken by a loop of the caller.

    The executor's cost is per wake-up, not per byte: on the two shared cores each message it
    dispatched to a callback cost about 0.35 ms of CPU, a 500 Hz stream 0.17 cores, and a
    low-priority reader woken for every message fell seconds behind. A loop that takes what
    arrived since its last pass (as rclcpp's ``Subscription::take`` serves control loops)
    pays that once per pass. The hidden node (``_<node>_<suffix>``) shares the node's context,
    so nothing else takes its messages. Take from one thread at a time, and :meth:`destroy`
    the reader once its loop has stopped.
    """

    def __init__(self, node: Node, suffix: str) -> None:
        self.node = rclpy.create_node(
            f'_{node.get_name()}_{suffix}', namespace=node.get_namespace(),
            context=node.context, start_parameter_services=False, enable_rosout=False)

    def subscribe(self, msg_type: type, topic: str, qos: QoSProfile) -> Subscription:
        """Subscribe to ``topic`` raw, for :meth:`take`."""
        return self.node.create_subscription(msg_type, topic, _never_called, qos, raw=True)

    @staticmethod
    def take(subscription: Subscription, limit: int = 0) -> list[tuple[bytes, int]]:
        """Take the messages received since the last call, oldest first: (CDR, receive ns).

        At most ``limit`` of them (0: all): a loop that cannot keep up with a stream must
        still end its pass.
        """
        taken = []
        handle = subscription.handle
        with handle:
            while (message := handle.take_message(subscription.msg_type, True)) is not None:
                taken.append((message[0], message[1]['received_timestamp']))
                if len(taken) == limit:
                    break
        return taken

    def unsubscribe(self, subscription: Subscription) -> None:
        """Destroy one of the reader's subscriptions."""
        self.node.destroy_subscription(subscription)

    def destroy(self) -> None:
        """Destroy the hidden node (its subscriptions leave the graph)."""
        self.node.destroy_node()


class PolledStream:
    """A high-rate stamped-vector input taken by a servo loop that wakes anyway (RawReader).

    Only the stamp and the vector ``field`` names (for example ``pose.position``) are read,
    straight from the CDR (:func:`haptic_teleop.cdr.stamped_vector`).
    """

    def __init__(self, node: Node, msg_type: type, topic: str, field: str,
                 qos: QoSProfile = STREAM_QOS) -> None:
        self.msg_type = msg_type
        self._vector_of = attrgetter(field)
        self._reader = RawReader(node, topic.strip('/').replace('/', '_'))
        self._sub = self._reader.subscribe(msg_type, topic, qos)

    def take(self) -> list[tuple[int, tuple[float, float, float]]]:
        """Every sample received since the last call, oldest first: (stamp in ns, vector).

        A message that is not plain CDR is deserialised; one that cannot be read is skipped
        (rclpy would have dropped it too).
        """
        samples = []
        for data, _ in self._reader.take(self._sub):
            try:
                sample = stamped_vector(data)
            except ValueError:
                continue
            if sample is None:
                msg = deserialize_message(data, self.msg_type)
                v = self._vector_of(msg)
                sample = (stamp_ns(msg.header.stamp), (v.x, v.y, v.z))
            samples.append(sample)
        return samples

    def destroy(self) -> None:
        """Destroy the reader node (its subscription leaves the graph)."""
        self._reader.destroy()


def _never_called(_msg) -> None:
    """Do nothing: the callback of a :class:`RawReader` subscription, which no executor spins."""


def stamp_ns(stamp) -> int:
    """Convert a message header stamp to integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_age_s(node: Node, stamp) -> float:
    """Seconds between a message header stamp and the node clock's now (inf if unset)."""
    return ns_age_s(node, stamp_ns(stamp))


def ns_age_s(node: Node, t_ns: int) -> float:
    """Seconds between a stamp in integer nanoseconds and the node clock's now (inf if 0)."""
    if t_ns == 0:
        return math.inf
    return (node.get_clock().now().nanoseconds - t_ns) * 1e-9


def is_stale(node: Node, stamp, limit_s: float = STALE_AFTER_S) -> bool:
    """Whether a message header stamp is older than ``limit_s`` (or in the future by more)."""
    return ns_is_stale(node, stamp_ns(stamp), limit_s)


def ns_is_stale(node: Node, t_ns: int, limit_s: float = STALE_AFTER_S) -> bool:
    """:func:`is_stale` for a stamp in integer nanoseconds (0: unset, stale)."""
    return age_is_stale(ns_age_s(node, t_ns), limit_s)


def age_is_stale(age_s: float, limit_s: float = STALE_AFTER_S) -> bool:
    """Whether a stamp this many seconds old is stale (older than ``limit_s``, or as far ahead)."""
    return not -limit_s <= age_s <= limit_s


def age_summary_ms(ages_s: Iterable[float]) -> dict:
    """Count and p50 / p99 / max (ms, to 0.01 ms) of ages in seconds (zeros when there are none).

    The form of the loop's delays in service replies: omni_device's ``force_age_ms``,
    guidance's ``pose_age_ms``.
    """
    values = np.fromiter(ages_s, float) * 1e3
    if not values.size:
        return {'ticks': 0, 'p50': 0.0, 'p99': 0.0, 'max': 0.0}
    p50, p99 = np.percentile(values, [50, 99])
    return {'ticks': int(values.size), 'p50': round(float(p50), 2),
            'p99': round(float(p99), 2), 'max': round(float(values.max()), 2)}


def all_finite(values: Sequence[float]) -> bool:
    """Whether every value is a finite float (rejects NaN and inf in incoming messages)."""
    return all(math.isfinite(v) for v in values)


#: Environment variable choosing the executor of every node: ``events`` (default) or
#: ``single`` (rclpy's SingleThreadedExecutor, the fallback).
EXECUTOR_ENV = 'HAPTIC_EXECUTOR'


def make_executor(context: Context | None = None) -> Executor:
    """Return the executor a node spins on (see :data:`EXECUTOR_ENV`).

    rclpy's EventsExecutor (``rclpy.experimental``, C++ event queue and timers) halves the
    CPU of a 100 Hz node against the SingleThreadedExecutor, which rebuilds its wait set in
    Python on every spin, and fires timers on time (scripts/bench_loop.py measures both).
    In Jazzy (rclpy 7.1.6) it runs neither coroutine callbacks (ros2/rclpy#1473) nor guard
    conditions, and one thread runs every callback: a callback that works for seconds belongs
    on a helper node (``run_node``'s ``helper_nodes``).
    """
    choice = os.environ.get(EXECUTOR_ENV, 'events')
    if choice == 'events':
        return EventsExecutor(context=context)
    if choice == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'{EXECUTOR_ENV}={choice!r}: expected events or single')


def _request_short_slices(node: Node, slice_us: int) -> None:
    """Give the node's threads the slice ``slice_us`` (0: none); a refusal only warns."""
    if not slice_us:
        return
    try:
        sched.set_process_slices(slice_us)
    except OSError as error:
        node.get_logger().warning(f'scheduling slice of {slice_us} us refused: {error}')


def _spin_helpers(helpers: MultiThreadedExecutor) -> None:
    """Spin the helper nodes on the kernel's slice: their callbacks work for seconds.

    A process started under a real-time policy keeps it in this thread too (omni_device's
    services plan a hand while its real-time ticks wait for the GIL they hold).
    """
    tid = threading.get_native_id()
    with suppress(OSError):
        if os.sched_getscheduler(tid) == os.SCHED_OTHER:
            sched.set_thread_slice(tid, 0)
    helpers.spin()


def run_node(
    node_factory: Callable[[], Node],
    args: Sequence[str] | None = None,
    on_shutdown: Callable[[Node], None] | None = None,
    helper_nodes: Callable[[Node], Sequence[Node]] | None = None,
    short_slice: bool = True,
) -> int:
    """Create a node, spin it on a single-threaded executor and shut down cleanly.

    SIGINT and SIGTERM stop the spin while the context is still valid, so ``on_shutdown``
    can still publish (guidance sends an explicit zero force) before the node is destroyed.
    A node whose construction fails (for example an out-of-range parameter) logs the reason
    and the process exits with status 2. ``helper_nodes(node)``: nodes whose callbacks work
    for seconds (training), spun by a MultiThreadedExecutor in threads of their own so that
    the node's executor keeps its timing (see :func:`make_executor`). ``short_slice``: the
    node's threads, not the helpers', ask for the slice of :data:`sched.SLICE_ENV` (a node of
    the loop; not one that buffers or computes for long, such as the recorder).
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # A signal only sets a flag: raised inside a callback, KeyboardInterrupt would be caught
    # and logged by the executor instead of ending the spin.
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda signum, frame: stop.set())
    signal.signal(signal.SIGTERM, lambda signum, frame: stop.set())
    node = None
    helpers = MultiThreadedExecutor(num_threads=2)
    status = 0
    try:
        slice_us = sched.slice_from_env() if short_slice else 0
        node = node_factory()
        executor = make_executor()
        executor.add_node(node)
        for helper in helper_nodes(node) if helper_nodes is not None else ():
            helpers.add_node(helper)
        _request_short_slices(node, slice_us)
        if helpers.get_nodes():
            threading.Thread(target=_spin_helpers, args=(helpers,), name='helper-nodes',
                             daemon=True).start()
        while rclpy.ok() and not stop.is_set():
            # Bounded waits return to the interpreter, so a signal is seen even by a node
            # that has no timer.
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as error:
        traceback.print_exc(file=sys.stderr)
        print(f'[fatal] {type(error).__name__}: {error}', file=sys.stderr, flush=True)
        status = 2
    finally:
        if node is not None:
            if on_shutdown is not None:
                on_shutdown(node)
        helpers.shutdown(timeout_sec=1.0)
        for helper in helpers.get_nodes():
            helper.destroy_node()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
