"""arm_sim_node as a real process: follows fresh commands, halts, rejects bad input, services."""

import json
import math
import time

from geometry_msgs.msg import PoseStamped, TwistStamped
import numpy as np
import pytest
from rclpy.time import Time
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker

from arm_sim.arm_model import HOME_TIP, PAPER_TOP_Z
from arm_sim.arm_sim_node import INK_QOS

pytestmark = pytest.mark.ros


def seconds(stamp) -> float:
    return Time.from_msg(stamp).nanoseconds * 1e-9


def speed(msg: TwistStamped) -> float:
    v = msg.twist.linear
    return math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z)


def position(msg: PoseStamped) -> np.ndarray:
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])


@pytest.fixture
def arm(ros_graph, tmp_path):
    """Start arm_sim_node; return it, a command publisher and status subscriptions."""
    proc = ros_graph.start('arm_sim_node', params={'data_root': str(tmp_path / 'data')},
                           name='arm_sim')
    ros_graph.wait_for_topic('/arm/ee_pose')
    poses = ros_graph.subscribe('/arm/ee_pose', PoseStamped)
    twists = ros_graph.subscribe('/arm/ee_twist', TwistStamped)
    contacts = ros_graph.subscribe('/arm/pen_contact', Bool)
    publisher = ros_graph.node.create_publisher(TwistStamped, '/arm/cmd_vel', 10)
    ros_graph.wait_until(lambda: publisher.get_subscription_count() >= 1 and len(poses) > 5,
                         30, 'arm_sim to subscribe /arm/cmd_vel and publish /arm/ee_pose')
    return proc, publisher, poses, twists, contacts


def send(ros_graph, publisher, velocity, duration, age=0.0, frame='arm_base') -> float:
    """Publish ``velocity`` at 100 Hz for ``duration`` s, stamped ``age`` s in the past.

    Returns the stamp (s) of the last command sent.
    """
    clock = ros_graph.node.get_clock()
    next_time = time.monotonic()
    end = next_time + duration
    stamp = 0.0
    while next_time < end:
        msg = TwistStamped()
        now = clock.now()
        stamped = Time(nanoseconds=now.nanoseconds - int(age * 1e9))
        msg.header.stamp = stamped.to_msg()
        msg.header.frame_id = frame
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = velocity
        publisher.publish(msg)
        stamp = stamped.nanoseconds * 1e-9
        next_time += 0.01
        time.sleep(max(0.0, next_time - time.monotonic()))
    return stamp


def test_arm_moves_with_fresh_commands_and_halts_within_100_ms(ros_graph, arm) -> None:
    proc, publisher, poses, twists, _ = arm
    start = position(poses[-1])
    assert np.linalg.norm(start - HOME_TIP) < 1e-3
    last = send(ros_graph, publisher, (0.03, 0.0, 0.0), 1.0)
    time.sleep(0.5)
    moved = position(poses[-1]) - start
    assert moved[0] == pytest.approx(0.03, abs=0.006)  # 1 s at 30 mm/s, +- stream jitter
    assert abs(moved[1]) < 5e-4 and abs(moved[2]) < 5e-4
    after = [m for m in twists if seconds(m.header.stamp) > last]
    moving_after = [m for m in after if speed(m) > 1e-3]
    halt_at = max((seconds(m.header.stamp) for m in moving_after), default=last)
    # the arm stops once the last command would turn 100 ms old (one 10 ms tick of slack
    # for the executor's timer jitter on a loaded machine)
    assert halt_at - last <= 0.11
    settled = [m for m in after if seconds(m.header.stamp) > halt_at]
    assert len(settled) > 20 and max(speed(m) for m in settled) < 1e-3
    assert proc.alive()


def test_stale_non_finite_foreign_and_huge_commands_are_rejected(ros_graph, arm) -> None:
    proc, publisher, poses, twists, _ = arm
    start = position(poses[-1])
    send(ros_graph, publisher, (0.05, 0.0, 0.0), 0.5, age=0.5)  # stale
    send(ros_graph, publisher, (math.nan, 0.0, 0.0), 0.2)
    send(ros_graph, publisher, (0.0, math.inf, 0.0), 0.2)
    send(ros_graph, publisher, (50.0, 0.0, 0.0), 0.2)  # far above reject_speed
    send(ros_graph, publisher, (0.05, 0.0, 0.0), 0.2, frame='omni')
    time.sleep(0.2)
    assert np.linalg.norm(position(poses[-1]) - start) < 1e-4
    assert proc.alive()
    log = proc.log()
    for reason in ('stale: stamp age', 'non-finite', 'reject_speed', "frame 'omni'"):
        assert reason in log
    # the node still follows a good command afterwards
    send(ros_graph, publisher, (0.0, 0.04, 0.0), 0.5)
    time.sleep(0.3)
    assert position(poses[-1])[1] - start[1] == pytest.approx(0.02, abs=0.005)


def set_ink_path(ros_graph, path: str) -> None:
    assert ros_graph.set_parameter('arm_sim', 'ink_path', path).successful


def inked(markers: list[Marker]) -> np.ndarray:
    """Return the ink a viewer shows: the points of every chunk since the last DELETEALL."""
    shown: list[tuple[float, float, float]] = []
    for marker in markers:
        if marker.action == Marker.DELETEALL:
            shown.clear()
        else:
            shown.extend((p.x, p.y, p.z) for p in marker.points)
    return np.array(shown).reshape(-1, 3)


def test_pen_down_inks_save_ink_and_reset(ros_graph, arm, tmp_path) -> None:
    proc, publisher, poses, _, contacts = arm
    ink = ros_graph.subscribe('/arm/ink', Marker)
    send(ros_graph, publisher, (0.0, 0.0, -0.06), 0.6)  # 19 mm down onto the paper, pressing
    assert position(poses[-1])[2] == pytest.approx(PAPER_TOP_Z, abs=3e-4)
    assert contacts[-1].data
    send(ros_graph, publisher, (0.04, 0.0, -0.01), 0.5)  # a 20 mm stroke
    ros_graph.wait_until(lambda: len(inked(ink)) > 40, 5, 'ink markers')
    chunks = [m for m in ink if m.action == Marker.ADD]
    assert all(m.type == Marker.POINTS and m.header.frame_id == 'arm_base' for m in chunks)
    assert len({m.id for m in chunks}) == len(chunks)  # every chunk keeps its own id
    set_ink_path(ros_graph, '../outside.npy')
    refused = ros_graph.call('/arm_sim/save_ink', Trigger)
    assert not refused.success and 'outside the data root' in refused.message
    set_ink_path(ros_graph, 'trials/stroke.npy')
    saved = ros_graph.call('/arm_sim/save_ink', Trigger)
    assert saved.success, saved.message
    info = json.loads(saved.message)
    points = np.load(info['path'], allow_pickle=False)
    assert info['path'] == str(tmp_path / 'data' / 'trials' / 'stroke.npy')
    assert points.shape == (info['points'], 3) and info['points'] > 40
    ros_graph.wait_until(lambda: len(inked(ink)) == info['points'], 5, 'all ink published')
    assert np.allclose(inked(ink), points)
    late = ros_graph.subscribe('/arm/ink', Marker, INK_QOS)  # a viewer started late
    ros_graph.wait_until(lambda: len(inked(late)) == len(points), 5, 'ink history')
    assert np.allclose(points[:, 2], PAPER_TOP_Z)
    assert np.ptp(points[:, 0]) == pytest.approx(0.02, abs=0.004)
    reset = ros_graph.call('/arm_sim/reset', Trigger)
    assert reset.success
    assert json.loads(reset.message)['tip_position'] == pytest.approx(HOME_TIP, abs=1e-4)
    time.sleep(0.2)
    assert np.linalg.norm(position(poses[-1]) - HOME_TIP) < 1e-4
    ros_graph.wait_until(lambda: ink[-1].action == Marker.DELETEALL, 5, 'ink cleared')
    assert len(inked(ink)) == 0
    assert proc.alive()
