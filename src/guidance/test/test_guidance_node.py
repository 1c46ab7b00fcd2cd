import json
import math
import threading
import time

from geometry_msgs.msg import PoseStamped, WrenchStamped
import pytest
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from haptic_teleop.ros_util import STREAM_QOS

pytestmark = pytest.mark.ros


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _norm(msg) -> float:
    f = msg.wrench.force
    return math.sqrt(f.x * f.x + f.y * f.y + f.z * f.z)


class InputStreamer:
    """Publish /skill/target and /omni/pose at 100 Hz from the test's client node."""

    def __init__(self, node, target_xyz, device_xyz):
        self.node = node
        self.target_pub = node.create_publisher(PoseStamped, '/skill/target', STREAM_QOS)
        self.pose_pub = node.create_publisher(PoseStamped, '/omni/pose', STREAM_QOS)
        self.target_xyz, self.device_xyz = target_xyz, device_xyz
        self.last_sent = 0.0
        self.nan_pose = False
        self._lock = threading.Lock()
        self.timer = node.create_timer(0.01, self._send)

    def _send(self) -> None:
        now = self.node.get_clock().now()
        for pub, xyz, frame in ((self.target_pub, self.target_xyz, 'arm_base'),
                                (self.pose_pub, self.device_xyz, 'omni')):
            msg = PoseStamped()
            msg.header.stamp = now.to_msg()
            msg.header.frame_id = frame
            if self.nan_pose and frame == 'omni':
                xyz = (math.nan, 0.0, 0.0)
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = xyz
            msg.pose.orientation.w = 1.0
            pub.publish(msg)
        self.last_sent = now.nanoseconds * 1e-9

    def stop(self) -> None:
        self.timer.cancel()


def test_force_toward_target_then_zero_on_stale_and_on_sigint(ros_graph):
    proc = ros_graph.start('guidance_node', params={'stiffness': 300.0, 'damping': 0.0,
                                                    'ramp_in': 0.05, 'passivity': False})
    ros_graph.wait_for_topic('/omni/force')
    forces = ros_graph.subscribe('/omni/force', WrenchStamped, STREAM_QOS)
    # target 10 mm to the device's +x (robot x = 0.30 + 0.01), the stylus at the origin
    streamer = InputStreamer(ros_graph.node, (0.31, 0.0, 0.001), (0.0, 0.0, 0.0))
    ros_graph.wait_until(lambda: forces and abs(_norm(forces[-1]) - 3.0) < 0.05, 20.0,
                         'guidance force after the ramp-in')
    f = forces[-1].wrench.force
    assert forces[-1].header.frame_id == 'omni'
    assert f.x == pytest.approx(3.0, abs=0.05)  # K (c - x) = 300 N/m * 10 mm, toward +x
    assert abs(f.y) < 0.05 and abs(f.z) < 0.05
    # servo_stats: how old the newest device pose was at each published force (the poses come
    # every 10 ms here, so 0-10 ms and the hop over DDS), over the run and the last second
    stats = ros_graph.subscribe('/guidance/servo_stats', String)
    ros_graph.wait_until(lambda: stats, 5.0, 'servo stats')
    summary = json.loads(stats[-1].data)
    for ages in (summary['pose_age'], summary['pose_age_window']):
        assert ages['ticks'] > 100, ages
        assert 0.0 < ages['p50'] < 0.012 and ages['p50'] <= ages['p99'] <= ages['max']
    # ~/take_pose_age: the same ages (ms) since its previous call, as a trial's share
    taken = json.loads(ros_graph.call('/guidance/take_pose_age', Trigger).message)['pose_age_ms']
    assert taken['ticks'] > 100 and 0.0 < taken['p50'] < 12.0, taken
    assert taken['p50'] <= taken['p99'] <= taken['max']
    again = json.loads(ros_graph.call('/guidance/take_pose_age', Trigger).message)['pose_age_ms']
    assert again['ticks'] < taken['ticks'], (taken, again)  # only those since the first call
    # For RViz and Foxglove (built while someone subscribes): the learned path, mapped into
    # the device frame (+10 mm x), and the force as an arrow from the stylus, 20 mm per N.
    markers = ros_graph.subscribe('/guidance/markers', MarkerArray)
    ros_graph.wait_until(lambda: markers and len(markers[-1].markers[0].points) >= 2, 20.0,
                         'guidance markers')
    path, arrow = markers[-1].markers
    assert (path.type, path.header.frame_id, arrow.type) == (Marker.LINE_STRIP, 'omni',
                                                             Marker.ARROW)
    assert path.points[-1].x == pytest.approx(0.01, abs=1e-6)
    tail, head = arrow.points
    assert (tail.x, head.x) == pytest.approx((0.0, 0.06), abs=0.002)

    streamer.stop()
    time.sleep(0.05)  # a callback that was running when the timer was cancelled is done
    stopped_at = streamer.last_sent
    time.sleep(0.5)
    late = [m for m in list(forces) if _stamp(m) >= stopped_at + 0.1 + 0.02]
    assert len(late) > 20  # the node keeps publishing (250 Hz) after the inputs stop
    assert max(_norm(m) for m in late) == 0.0

    streamer = InputStreamer(ros_graph.node, (0.31, 0.0, 0.001), (0.0, 0.0, 0.0))
    ros_graph.wait_until(lambda: _norm(forces[-1]) > 2.5, 20.0, 'force again')
    streamer.nan_pose = True
    time.sleep(0.3)
    streamer.stop()
    assert 'dropping /omni/pose with NaN' in proc.log()
    streamer = InputStreamer(ros_graph.node, (0.31, 0.0, 0.001), (0.0, 0.0, 0.0))
    ros_graph.wait_until(lambda: _norm(forces[-1]) > 2.5, 20.0, 'force after NaN')
    count = len(forces)
    assert proc.stop() == 0  # SIGINT
    time.sleep(0.3)
    streamer.stop()
    assert len(forces) > count
    assert _norm(forces[-1]) == 0.0
    assert 'servo stats' in proc.log()


def test_out_of_range_parameter_refused(ros_graph):
    proc = ros_graph.start('guidance_node', params={'force_limit': 5.0})
    assert proc.popen.wait(30) == 2
    assert 'force_limit out of range' in proc.log()


def test_runtime_parameters_ranges_and_mode_switch(ros_graph):
    ros_graph.start('guidance_node', params={'stiffness': 100.0, 'damping': 0.0,
                                             'ramp_in': 0.02, 'passivity': False})
    ros_graph.wait_for_topic('/omni/force')
    forces = ros_graph.subscribe('/omni/force', WrenchStamped, STREAM_QOS)
    streamer = InputStreamer(ros_graph.node, (0.31, 0.0, 0.001), (0.0, 0.0, 0.0))
    ros_graph.wait_until(lambda: forces and abs(_norm(forces[-1]) - 1.0) < 0.02, 20.0,
                         '1 N force')
    assert _norm(forces[-1]) == pytest.approx(1.0, abs=0.02)  # 100 N/m * 10 mm

    refused = ros_graph.set_parameter('guidance', 'stiffness', 5000.0)
    assert not refused.successful
    assert 'range' in refused.reason.lower()
    # start-up only
    assert not ros_graph.set_parameter('guidance', 'servo_rate', 500.0).successful
    assert not ros_graph.set_parameter('guidance', 'mode', 'wild').successful

    assert ros_graph.set_parameter('guidance', 'stiffness', 250.0).successful
    ros_graph.wait_until(lambda: abs(_norm(forces[-1]) - 2.5) < 0.05, 20.0, '2.5 N force')
    # the centre's adaptive timing is live and ranged; a resting target keeps the stream's time
    assert not ros_graph.set_parameter('guidance', 'max_lag', 0.2).successful
    assert not ros_graph.set_parameter('guidance', 'integral_gain', 20000.0).successful
    assert ros_graph.set_parameter('guidance', 'timing_gain', 5.0).successful
    assert ros_graph.set_parameter('guidance', 'max_lag', 0.1).successful
    changed = len(forces)
    ros_graph.wait_until(lambda: len(forces) > changed + 50
                         and abs(_norm(forces[-1]) - 2.5) < 0.05, 20.0,
                         '2.5 N force with adaptive timing')
    assert ros_graph.set_parameter('guidance', 'mode', 'off').successful
    switched = len(forces)
    time.sleep(0.3)
    assert max(_norm(m) for m in list(forces)[switched + 10:]) == 0.0
    streamer.stop()
