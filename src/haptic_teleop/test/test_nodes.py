"""Real node processes over DDS (ros_graph fixture)."""

from collections.abc import Callable
import json
import math
from pathlib import Path
import time

from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from haptic_teleop.hands import ExpertHand

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def xyz(msg) -> np.ndarray:
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def now_stamp(node):
    return node.get_clock().now().to_msg()


@pytest.mark.ros
def test_device_writes_a_glyph_at_100_hz(ros_graph) -> None:
    ros_graph.start('omni_device_node', {'hand': 'expert', 'glyph': 'L', 'seed': 2})
    ros_graph.wait_for_topic('/omni/pose')
    states = ros_graph.subscribe('/omni/state', String, LATCHED)
    poses = ros_graph.collect('/omni/pose', PoseStamped, 100)
    ros_graph.wait_until(lambda: states, 10, 'latched idle state')
    assert json.loads(states[-1].data)['state'] == 'idle'
    # at rest above the first stroke of 'L' (top of the stem), 12 mm up
    rest = xyz(poses[-1])
    assert rest[2] == pytest.approx(0.012, abs=0.001)
    assert rest[1] > 0.015
    intervals = np.diff([stamp_s(m) for m in poses[-80:]])
    assert np.median(intervals) == pytest.approx(0.010, abs=0.002)

    pens = ros_graph.subscribe('/omni/pen_down', Bool)
    reply = ros_graph.call('/omni_device/start', Trigger)
    assert reply.success, reply.message
    started = json.loads(reply.message)
    duration = started['duration']
    assert 2.0 < duration < 6.0
    ros_graph.wait_until(lambda: json.loads(states[-1].data)['state'] == 'writing', 5, 'writing')
    again = ros_graph.call('/omni_device/start', Trigger)
    assert not again.success and 'already writing' in again.message
    ros_graph.wait_until(lambda: json.loads(states[-1].data)['state'] == 'done',
                         duration + 10, 'done')
    written = [xyz(m) for m in poses[100:]]
    xs = np.array(written)
    # The hand starts its plan when ~/start is handled: the stylus leaves its rest (by 2 mm)
    # when the plan does, on the device's clock, and the reported onset comes before that.
    moved = [stamp_s(m) for m in poses[100:] if np.linalg.norm(xyz(m) - rest) > 0.002]
    plan = ExpertHand('L', 2, start=rest).template
    leaves = plan.t[np.argmax(np.linalg.norm(plan.pos - rest, axis=1) > 0.002)]
    assert moved[0] - started['started_at'] == pytest.approx(leaves, abs=0.03)
    assert started['writing_onset'] < leaves
    assert np.ptp(xs[:, 1]) > 0.035 and np.ptp(xs[:, 0]) > 0.02  # stem and baseline of 'L'
    assert any(p.data for p in pens) and not pens[0].data
    stop = ros_graph.call('/omni_device/stop', Trigger)
    stopped = json.loads(stop.message)
    assert stop.success and stopped['stopped'] == 'done'
    # the stamp of the last pose sent before the stop, after the hand's end
    assert stopped['last_pose_at'] > started['started_at'] + duration
    # no force was sent: the hand wrote without one
    assert stopped['force_age_ms'] == {'ticks': 0, 'p50': 0.0, 'p99': 0.0, 'max': 0.0}
    ros_graph.wait_until(lambda: any(abs(stamp_s(m) - stopped['last_pose_at']) < 1e-6
                                     for m in poses), 5, 'the last pose before the stop')


@pytest.mark.ros
def test_device_force_nan_and_stale_handling(ros_graph) -> None:
    proc = ros_graph.start('omni_device_node', {'hand': 'none', 'start_at_glyph': False})
    ros_graph.wait_for_topic('/omni/pose')
    node = ros_graph.node
    pub = node.create_publisher(WrenchStamped, '/omni/force', 10)
    poses = ros_graph.subscribe('/omni/pose', PoseStamped)
    ros_graph.wait_until(lambda: pub.get_subscription_count() > 0, 10, 'force subscriber')

    def send(fx: float, stamp=None) -> None:
        msg = WrenchStamped()
        msg.header.stamp = stamp or now_stamp(node)
        msg.wrench.force.x = fx
        pub.publish(msg)

    def nan_refused() -> bool:
        # The node may not have matched this publisher yet (discovery is slower under load)
        # and a volatile message sent before that is lost: send until one is refused.
        send(math.nan)
        time.sleep(0.02)
        return 'NaN' in proc.log()

    ros_graph.wait_until(nan_refused, 10, 'the NaN force refused')
    old = now_stamp(node)
    old.sec -= 1
    for _ in range(10):
        send(1.0, old)  # stale by 1 s: ignored
        time.sleep(0.02)
    ros_graph.wait_until(lambda: len(poses) > 30, 10, 'poses')
    assert np.abs(xyz(poses[-1])).max() < 1e-6  # nothing moved the stylus
    start_reply = ros_graph.call('/omni_device/start', Trigger)
    assert not start_reply.success and 'none' in start_reply.message
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        send(0.5)
        time.sleep(0.01)
    time.sleep(0.1)
    x = xyz(poses[-1])[0]
    assert x > 0.005  # 0.5 N on 0.05 kg with 0.3 N s/m damping for 0.3 s: about 12 mm
    assert proc.alive()


@pytest.mark.ros
def test_learning_novice_learns_from_a_guided_trial_only_and_forgets_on_request(ros_graph) -> None:
    ros_graph.start('omni_device_node', {'hand': 'novice', 'glyph': '3', 'seed': 1,
                                         'learning_rate': 0.5})
    ros_graph.wait_for_topic('/omni/pose')
    node = ros_graph.node
    pub = node.create_publisher(WrenchStamped, '/omni/force', 10)
    ros_graph.wait_until(lambda: pub.get_subscription_count() > 0, 10, 'force subscriber')

    def guide(trial: dict) -> dict:
        """Guide the hand for 3 s of its letter (well beyond half its plan); end the trial."""
        deadline = time.monotonic() + trial['writing_onset'] + 3.0
        msg = WrenchStamped()
        msg.wrench.force.y = 0.5
        while time.monotonic() < deadline:
            msg.header.stamp = now_stamp(node)
            pub.publish(msg)
            time.sleep(0.01)
        return json.loads(ros_graph.call('/omni_device/stop', Trigger).message)

    nothing = json.loads(ros_graph.call('/omni_device/forget', Trigger).message)
    assert nothing == {'forgot': False, 'trials_learned': 0}  # no trial yet
    first = json.loads(ros_graph.call('/omni_device/start', Trigger).message)
    assert first['trials_learned'] == 0
    # the plan moves halfway to what the hand felt from the letter's start to ~/stop
    stopped = guide(first)
    assert stopped['learned'] is True
    # the age of the force the device applied at each of its 100 Hz ticks: a force sent every
    # 10 ms is 0-10 ms old at the median (this test's publishing loop may stall now and then)
    ages = stopped['force_age_ms']
    assert ages['ticks'] > 250, ages
    assert 0.0 < ages['p50'] < 10.0 and ages['p50'] <= ages['p99'] <= ages['max'], ages
    rest = first['writing_onset'] - (first['duration'] - first['letter_duration'])
    # the node starts its hand when the request arrives, a little before this client sees the
    # reply; the test harness's ~/stop call takes 0.3 s and more
    assert rest + 3.25 < stopped['felt_s'] < rest + 3.0 + 1.0, (first, stopped)
    second = json.loads(ros_graph.call('/omni_device/start', Trigger).message)
    assert second['trials_learned'] == 1
    assert second['letter_duration'] == pytest.approx(
        0.5 * (first['letter_duration'] + stopped['felt_s']), abs=0.01)
    time.sleep(0.5)  # unguided: nothing to learn
    assert json.loads(ros_graph.call('/omni_device/stop', Trigger).message)['learned'] is False
    third = json.loads(ros_graph.call('/omni_device/start', Trigger).message)
    assert third['trials_learned'] == 1
    # ~/forget undoes the last trial's lesson, once the trial has ended
    refused = ros_graph.call('/omni_device/forget', Trigger)
    assert not refused.success and 'call ~/stop first' in refused.message
    assert guide(third)['learned'] is True
    forgot = [json.loads(ros_graph.call('/omni_device/forget', Trigger).message)
              for _ in range(2)]
    assert forgot == [{'forgot': True, 'trials_learned': 1},
                      {'forgot': False, 'trials_learned': 1}]
    fourth = json.loads(ros_graph.call('/omni_device/start', Trigger).message)
    assert fourth['trials_learned'] == 1
    assert fourth['letter_duration'] == second['letter_duration']


@pytest.mark.ros
def test_poses_keep_their_time_while_the_device_plans_a_hand(ros_graph) -> None:
    # Planning the novice's 'ML' takes 0.17-0.2 s; a tick stalled meanwhile would send the
    # poses of the stall at once when it ends, each stamped when it describes: that late
    # (184 ms before the services had a thread of their own; 5-7 ms since, as this client
    # receives them, its own delays included).
    ros_graph.start('omni_device_node', {'hand': 'novice', 'glyph': 'ML', 'seed': 1,
                                         'publish_rate': 500.0})
    ros_graph.wait_for_topic('/omni/pose')
    arrivals: list[tuple[float, float]] = []  # (arrived, stamp), both s
    ros_graph.node.create_subscription(
        PoseStamped, '/omni/pose', lambda msg: arrivals.append((time.time(), stamp_s(msg))),
        500)
    ros_graph.wait_until(lambda: len(arrivals) > 100, 10, 'poses')
    asked = time.time()
    reply = ros_graph.call('/omni_device/start', Trigger)
    assert reply.success, reply.message
    answered = time.time()
    time.sleep(0.2)
    around = [arrived - stamp for arrived, stamp in list(arrivals)
              if asked - 0.1 <= stamp <= answered]
    assert len(around) > 100
    assert max(around) < 0.1, f'a pose came {max(around) * 1e3:.0f} ms late'


@pytest.mark.ros
def test_writing_surface_holds_the_stylus_on_the_paper(ros_graph) -> None:
    ros_graph.start('omni_device_node', {'hand': 'none', 'start_at_glyph': False,
                                         'writing_surface': True, 'publish_rate': 500.0})
    ros_graph.wait_for_topic('/omni/pose')
    pub = ros_graph.node.create_publisher(WrenchStamped, '/omni/force', 10)
    # a late tick delivers the samples it caught up on at once: a queue deeper than such a
    # burst keeps them all (depth 10 lost samples in one CI run, a median period of 3.5 ms)
    poses = ros_graph.subscribe('/omni/pose', PoseStamped, 500)
    ros_graph.wait_until(lambda: pub.get_subscription_count() > 0, 10, 'force subscriber')
    deadline = time.monotonic() + 0.4
    while time.monotonic() < deadline:  # pressing down and sideways
        msg = WrenchStamped()
        msg.header.stamp = now_stamp(ros_graph.node)
        msg.wrench.force.x, msg.wrench.force.z = 0.5, -2.0
        pub.publish(msg)
        time.sleep(0.01)
    time.sleep(0.05)
    stamps = [p.header.stamp.sec + 1e-9 * p.header.stamp.nanosec for p in poses[-101:]]
    assert np.median(np.diff(stamps)) == pytest.approx(0.002, abs=5e-4)  # 500 Hz
    assert min(xyz(p)[2] for p in poses) == 0.0 and xyz(poses[-1])[0] > 0.005  # it slides


@pytest.mark.ros
def test_device_rejects_unknown_glyph_parameter_and_keeps_running(ros_graph) -> None:
    proc = ros_graph.start('omni_device_node', {'hand': 'expert', 'glyph': 'b'})
    reply = ros_graph.set_parameter('omni_device', 'glyph', 'b#')
    assert not reply.successful
    assert "unknown glyph(s) ['#']" in reply.reason
    assert proc.alive()
    bad = ros_graph.start('omni_device_node', {'glyph': 'é'}, name='bad_device')
    bad.popen.wait(30)
    assert bad.popen.returncode == 2 and 'unknown glyph' in bad.log()


@pytest.mark.ros
def test_mapper_commands_toward_mapped_target(ros_graph) -> None:
    proc = ros_graph.start('workspace_mapper_node', {'kp': 10.0, 'lead_s': 0.0})
    node = ros_graph.node
    device = node.create_publisher(PoseStamped, '/omni/pose', 10)
    twist = node.create_publisher(TwistStamped, '/omni/twist', 10)
    ee = node.create_publisher(PoseStamped, '/arm/ee_pose', 10)
    cmds = ros_graph.subscribe('/arm/cmd_vel', TwistStamped)
    ros_graph.wait_until(lambda: device.get_subscription_count() > 0
                         and ee.get_subscription_count() > 0, 15, 'mapper subscriptions')

    def pose(x, y, z):
        msg = PoseStamped()
        msg.header.stamp = now_stamp(node)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
        return msg

    def drive(until: Callable[[], bool], what: str) -> None:
        """Stream arm, twist and device poses until ``until()``.

        Under load the mapper's /arm/cmd_vel may match this client's subscription only after
        its first commands.
        """
        deadline = time.monotonic() + 15.0
        while not until():
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            ee.publish(pose(0.30, 0.0, 0.011))
            t = TwistStamped()
            t.header.stamp = now_stamp(node)
            t.twist.linear.x = 0.02
            twist.publish(t)
            device.publish(pose(0.01, 0.02, 0.0))  # maps to (0.31, 0.02, 0.001)
            time.sleep(0.01)

    drive(lambda: len(cmds) >= 10, 'commands')
    # and on, so that the last commands come after the mapper heard /arm/ee_pose too
    first = len(cmds)
    drive(lambda: len(cmds) >= first + 20, 'commands with a fresh arm pose')
    v = cmds[-1].twist.linear
    # feed-forward 0.02 in x plus kp * (target - ee) = 10 * (0.01, 0.02, -0.01)
    np.testing.assert_allclose([v.x, v.y, v.z], [0.12, 0.2, -0.1], atol=1e-6)
    assert cmds[-1].header.frame_id == 'arm_base'
    count = len(cmds)
    stale = pose(0.0, 0.0, 0.0)
    stale.header.stamp.sec -= 1
    bad = pose(math.nan, 0.0, 0.0)
    for _ in range(10):
        device.publish(stale)
        device.publish(bad)
        time.sleep(0.01)
    time.sleep(0.3)
    assert len(cmds) == count  # stale and NaN poses produce no command
    assert 'NaN' in proc.log() and proc.alive()
    # Disabled, the mapper leaves the streams (a 500 Hz device would cost it CPU for nothing)
    assert ros_graph.set_parameter('workspace_mapper', 'enabled', False).successful
    ros_graph.wait_until(lambda: device.get_subscription_count() == 0
                         and ee.get_subscription_count() == 0, 15, 'mapper unsubscribed')
    count = len(cmds)
    for _ in range(20):
        ee.publish(pose(0.30, 0.0, 0.011))
        device.publish(pose(0.01, 0.02, 0.0))
        time.sleep(0.01)
    time.sleep(0.2)
    assert len(cmds) == count and 'disabled' in proc.log()
    assert ros_graph.set_parameter('workspace_mapper', 'enabled', True).successful
    ros_graph.wait_until(lambda: device.get_subscription_count() > 0, 15, 'mapper subscribed')
    count = len(cmds)
    drive(lambda: len(cmds) > count, 'commands after re-enabling')


def mcap_messages(bag: Path) -> list:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = []
    for path in sorted(bag.glob('*.mcap')):
        with open(path, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            out += [(channel.topic, message.log_time, msg)
                    for _, channel, message, msg in reader.iter_decoded_messages()]
    return out


@pytest.mark.ros
def test_recorder_and_player_round_trip(ros_graph, tmp_path: Path) -> None:
    root = tmp_path / 'data'
    ros_graph.start('bag_recorder_node', {
        'topics': ['/test/pose', '/test/flag'], 'data_root': str(root), 'bag_path': 'rt',
        'segment_s': 0.5})
    node = ros_graph.node
    pub = node.create_publisher(PoseStamped, '/test/pose', 10)
    flag = node.create_publisher(Bool, '/test/flag', 10)
    ros_graph.wait_until(lambda: pub.get_subscription_count() > 0
                         and flag.get_subscription_count() > 0, 15, 'recorder subscriptions')
    reply = ros_graph.call('/bag_recorder/start', Trigger)
    assert reply.success, reply.message
    for k in range(60):
        msg = PoseStamped()
        msg.header.stamp = now_stamp(node)
        msg.pose.position.x = k * 0.001
        pub.publish(msg)
        flag.publish(Bool(data=k % 2 == 0))
        time.sleep(0.02)
    time.sleep(0.2)
    reply = ros_graph.call('/bag_recorder/stop', Trigger)
    assert reply.success, reply.message
    assert json.loads(reply.message)['per_topic'] == {'/test/pose': 60, '/test/flag': 60}
    again = ros_graph.call('/bag_recorder/start', Trigger)
    assert not again.success and 'exists already' in again.message

    decoded = mcap_messages(root / 'rt')
    poses = [m for topic, _, m in decoded if topic == '/test/pose']
    assert [round(p.pose.position.x, 6) for p in poses] == [round(k * 0.001, 6)
                                                             for k in range(60)]
    log_times = np.array([t for topic, t, _ in decoded if topic == '/test/pose'])
    assert np.all(np.diff(log_times) > 0)

    ros_graph.start('bag_player_node', {'data_root': str(root), 'bag_path': 'rt',
                                        'remap': ['/test/pose:=/replay/pose'],
                                        'topics': ['/test/pose']})
    replayed = ros_graph.subscribe('/replay/pose', PoseStamped)
    states = ros_graph.subscribe('/bag_player/state', String, LATCHED)
    reply = ros_graph.call('/bag_player/play', Trigger)
    assert reply.success, reply.message
    assert json.loads(reply.message)['messages'] == 60
    ros_graph.wait_until(lambda: json.loads(states[-1].data)['state'] == 'done'
                         if states else False, 20, 'playback done')
    time.sleep(0.2)
    assert [round(p.pose.position.x, 6) for p in replayed] == [round(k * 0.001, 6)
                                                               for k in range(60)]
    now = node.get_clock().now().nanoseconds * 1e-9
    assert now - stamp_s(replayed[-1]) < 2.0  # restamped to the time of replay
    recorded_span = (log_times[-1] - log_times[0]) * 1e-9
    assert stamp_s(replayed[-1]) - stamp_s(replayed[0]) == pytest.approx(recorded_span, abs=0.15)


@pytest.mark.ros
def test_the_recorder_changes_its_topics_between_bags_and_leaves_the_old_ones(
        ros_graph, tmp_path: Path) -> None:
    root = tmp_path / 'data'
    ros_graph.start('bag_recorder_node', {'topics': ['/test/pose'], 'data_root': str(root),
                                          'bag_path': 'flags'})
    node = ros_graph.node
    pub = node.create_publisher(PoseStamped, '/test/pose', 10)
    flag = node.create_publisher(Bool, '/test/flag', 10)
    ros_graph.wait_until(lambda: pub.get_subscription_count() > 0, 15, 'recorder on /test/pose')
    result = ros_graph.set_parameter('bag_recorder', 'topics', ['no_slash'])
    assert not result.successful and 'absolute topic names' in result.reason
    assert ros_graph.set_parameter('bag_recorder', 'topics', ['/test/flag']).successful
    ros_graph.wait_until(lambda: pub.get_subscription_count() == 0
                         and flag.get_subscription_count() > 0, 15, 'recorder on /test/flag')
    assert ros_graph.call('/bag_recorder/start', Trigger).success
    refused = ros_graph.set_parameter('bag_recorder', 'topics', ['/test/pose'])
    assert not refused.successful and 'only between bags' in refused.reason
    for k in range(20):
        pub.publish(PoseStamped())
        flag.publish(Bool(data=k % 2 == 0))
        time.sleep(0.01)
    time.sleep(0.2)
    reply = ros_graph.call('/bag_recorder/stop', Trigger)
    assert json.loads(reply.message)['per_topic'] == {'/test/flag': 20}
    assert {topic for topic, _, _ in mcap_messages(root / 'flags')} == {'/test/flag'}


@pytest.mark.ros
def test_player_and_recorder_refuse_bad_paths(ros_graph, tmp_path: Path) -> None:
    from haptic_teleop.demo_import import import_demo

    root = tmp_path / 'data'
    corrupt = root / 'corrupt'
    corrupt.mkdir(parents=True)
    (corrupt / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    (corrupt / 'corrupt_0.mcap').write_bytes(b'\x89MCAP0\r\ngarbage')
    source = tmp_path / 'line.csv'
    source.write_text('t,x,y\n0,0,0\n0.5,0.01,0\n')
    import_demo(source, root / 'good')
    player = ros_graph.start('bag_player_node', {'data_root': str(root), 'bag_path': 'corrupt',
                                                 'topics': ['/omni/pose']})
    reply = ros_graph.call('/bag_player/play', Trigger)
    assert not reply.success and 'not a readable rosbag2 bag' in reply.message
    recorder = ros_graph.start('bag_recorder_node', {'data_root': str(root),
                                                     'bag_path': '../escape'})
    reply = ros_graph.call('/bag_recorder/start', Trigger)
    assert not reply.success and 'outside the data root' in reply.message
    assert player.alive() and recorder.alive()
    ros_graph.start('bag_player_node', {'data_root': str(root), 'bag_path': 'good',
                                        'topics': ['/nope']}, remap={'__node': 'filtered'})
    reply = ros_graph.call('/filtered/play', Trigger)
    assert not reply.success and "no topic(s) ['/nope']" in reply.message


@pytest.mark.ros
def test_killed_recorder_leaves_a_readable_bag(ros_graph, tmp_path: Path) -> None:
    root = tmp_path / 'data'
    recorder = ros_graph.start('bag_recorder_node', {
        'topics': ['/test/pose'], 'data_root': str(root), 'bag_path': 'killed',
        'segment_s': 0.5})
    node = ros_graph.node
    pub = node.create_publisher(PoseStamped, '/test/pose', 10)
    ros_graph.wait_until(lambda: pub.get_subscription_count() > 0, 15, 'recorder subscription')
    assert ros_graph.call('/bag_recorder/start', Trigger).success
    for k in range(100):
        msg = PoseStamped()
        msg.header.stamp = now_stamp(node)
        msg.pose.position.y = float(k)
        pub.publish(msg)
        time.sleep(0.02)
    recorder.kill()
    values = [m.pose.position.y for topic, _, m in mcap_messages(root / 'killed')]
    # every finished 0.5 s segment survives: all but the last (unfinished) one
    assert 60 <= len(values) < 100
    assert values == [float(k) for k in range(len(values))]


@pytest.mark.ros
def test_relay_republishes_a_real_driver_pose(ros_graph) -> None:
    proc = ros_graph.start('omni_device_node', {'hand': 'relay'})
    node = ros_graph.node
    driver = node.create_publisher(PoseStamped, '/phantom/pose', 10)
    poses = ros_graph.subscribe('/omni/pose', PoseStamped)
    twists = ros_graph.subscribe('/omni/twist', TwistStamped)
    ros_graph.wait_until(lambda: driver.get_subscription_count() > 0, 15, 'relay subscription')
    ros_graph.wait_for_topic('/omni/pose')
    time.sleep(0.5)  # let our subscription match the relay's publisher
    t0 = node.get_clock().now().nanoseconds
    for k in range(20):
        msg = PoseStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t0 + k * 10_000_000, 10**9)
        msg.header.frame_id = 'phantom'
        msg.pose.position.x = 0.001 * k  # 0.1 m/s
        driver.publish(msg)
        time.sleep(0.01)
    bad = PoseStamped()
    bad.pose.position.x = math.nan
    driver.publish(bad)
    far = PoseStamped()
    far.header.stamp = now_stamp(node)
    far.pose.position.y = 0.5
    driver.publish(far)
    ros_graph.wait_until(lambda: len(poses) >= 21, 10, 'relayed poses')
    time.sleep(0.2)
    assert len(poses) == 21  # the NaN pose was dropped
    assert poses[10].header.frame_id == 'omni'
    assert poses[10].pose.position.x == pytest.approx(0.010)
    assert twists[10].twist.linear.x == pytest.approx(0.1, rel=1e-6)
    assert poses[-1].pose.position.y == pytest.approx(0.060)  # clamped to the box
    log = proc.log()
    assert 'NaN' in log and 'outside the workspace box' in log
