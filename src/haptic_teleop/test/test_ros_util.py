"""Parameter helpers: ranges, choices, string lists and start-up-only parameters."""

from collections.abc import Iterator
import time

import pytest
import rclpy
from rclpy.parameter import Parameter

from haptic_teleop import ros_util


@pytest.fixture
def node() -> Iterator:
    context = rclpy.Context()
    rclpy.init(context=context)
    created = rclpy.create_node('ros_util_test', context=context)
    yield created
    created.destroy_node()
    rclpy.try_shutdown(context=context)


def test_ranges_are_enforced_at_run_time(node) -> None:
    assert ros_util.declare_float(node, 'k', 2.0, 0.0, 5.0, 'gain') == 2.0
    assert not node.set_parameters([Parameter('k', value=9.0)])[0].successful
    assert node.set_parameters([Parameter('k', value=4.0)])[0].successful


def test_empty_string_list_accepts_strings_later(node) -> None:
    assert ros_util.declare_str_list(node, 'bags', [], 'bags') == []
    assert node.get_parameter('bags').value == []
    assert node.set_parameters([Parameter('bags', value=['a', 'b'])])[0].successful
    assert list(node.get_parameter('bags').value) == ['a', 'b']


def test_choice_and_frozen_parameters(node) -> None:
    assert ros_util.declare_choice(node, 'mode', 'a', ['a', 'b'], 'mode') == 'a'
    assert not node.set_parameters([Parameter('mode', value='c')])[0].successful
    assert node.set_parameters([Parameter('mode', value='b')])[0].successful
    ros_util.declare_int(node, 'rate', 100, 1, 1000, 'rate')
    ros_util.freeze_parameters(node, ['rate'])
    result = node.set_parameters([Parameter('rate', value=200)])[0]
    assert not result.successful and 'start-up only' in result.reason
    assert node.get_parameter('rate').value == 100


def test_executor_choice(monkeypatch) -> None:
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        monkeypatch.delenv(ros_util.EXECUTOR_ENV, raising=False)
        default = ros_util.make_executor(context)
        assert type(default).__name__ == 'EventsExecutor'
        monkeypatch.setenv(ros_util.EXECUTOR_ENV, 'single')
        assert isinstance(ros_util.make_executor(context), SingleThreadedExecutor)
        monkeypatch.setenv(ros_util.EXECUTOR_ENV, 'multi')
        with pytest.raises(ValueError, match='expected events or single'):
            ros_util.make_executor(context)
    finally:
        rclpy.try_shutdown(context=context)


def test_a_polled_stream_takes_what_arrived_in_order(node) -> None:
    from geometry_msgs.msg import WrenchStamped

    stream = ros_util.PolledStream(node, WrenchStamped, '/polled_test', 'wrench.force')
    publisher = node.create_publisher(WrenchStamped, '/polled_test', ros_util.STREAM_QOS)
    try:
        deadline = time.monotonic() + 10.0
        while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert stream.take() == []
        for k in range(3):
            msg = WrenchStamped()
            msg.header.stamp.sec, msg.header.stamp.nanosec = 5, k
            msg.wrench.force.x, msg.wrench.force.z = float(k), -1.0
            publisher.publish(msg)
        taken: list = []
        while len(taken) < 3 and time.monotonic() < deadline:
            taken += stream.take()
            time.sleep(0.01)
        assert taken == [(5 * 10**9 + k, (float(k), 0.0, -1.0)) for k in range(3)]
        # its reader is a hidden node of the same context, which no executor spins
        assert f'_{node.get_name()}_polled_test' in node.get_node_names()
    finally:
        stream.destroy()


def test_age_summary_in_milliseconds() -> None:
    ages = [0.001 * k for k in range(1, 101)]  # 1-100 ms
    assert ros_util.age_summary_ms(ages) == {'ticks': 100, 'p50': 50.5, 'p99': 99.01,
                                             'max': 100.0}
    assert ros_util.age_summary_ms([]) == {'ticks': 0, 'p50': 0.0, 'p99': 0.0, 'max': 0.0}
