"""Bag recorder: chosen topics, as serialised CDR straight off DDS, into a rosbag2 MCAP bag.

Subscriptions (raw, no deserialisation) are made at start-up for every topic in ``topics``
whose type is known (a publisher exists or it is a contract topic) and retried every 0.5 s for
the rest, so recording starts without a discovery gap. ``topics`` may change between bags:
the recorder then leaves the topics it no longer records (their publishers stop sending to
it). ~/start opens a new bag at ``bag_path`` (resolved inside ``data_root``; an existing bag
is never overwritten), ~/stop closes it. No executor callback sees a message: a recording
thread takes every ``poll_period`` what each subscription received
(:class:`haptic_teleop.ros_util.RawReader`), stamped with its DDS receive time, and writes
what came since the bag began. The subscriptions' deep queues hold the messages while a
segment is finished (file close, fsync). Bags are written in segments
(haptic_teleop.bag_io.BagWriter): a killed recorder leaves a readable bag up to its last
finished segment.
"""

from __future__ import annotations

from collections.abc import Callable
import json
import threading
import time

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from std_srvs.srv import Trigger

from haptic_teleop import ros_util
from haptic_teleop.bag_io import BagError, BagWriter
from haptic_teleop.paths import resolve_inside
from haptic_teleop.ros_msgs import message_class

#: Types of the contract's topics, so they can be subscribed before any publisher appears.
CONTRACT_TYPES = {
    '/omni/pose': 'geometry_msgs/msg/PoseStamped',
    '/omni/twist': 'geometry_msgs/msg/TwistStamped',
    '/omni/pen_down': 'std_msgs/msg/Bool',
    '/omni/force': 'geometry_msgs/msg/WrenchStamped',
    '/omni/state': 'std_msgs/msg/String',
    '/arm/cmd_vel': 'geometry_msgs/msg/TwistStamped',
    '/arm/ee_pose': 'geometry_msgs/msg/PoseStamped',
    '/arm/ee_twist': 'geometry_msgs/msg/TwistStamped',
    '/arm/joint_states': 'sensor_msgs/msg/JointState',
    '/arm/pen_contact': 'std_msgs/msg/Bool',
    '/skill/target': 'geometry_msgs/msg/PoseStamped',
}

#: The topics of an expert demonstration (the default of ``topics``).
DEMO_TOPICS = ['/omni/pose', '/omni/twist', '/omni/pen_down', '/arm/ee_pose', '/arm/ee_twist',
               '/arm/joint_states', '/arm/pen_contact', '/arm/cmd_vel']

#: Deep reliable queue: messages wait between the recording thread's passes and while it
#: finishes a segment, up to 5 s of a 500 Hz device stream. At 200 (0.4 s of it) a recorder
#: that two busy cores held back for up to 1.2 s lost that much of the device's pose.
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2500,
                        reliability=ReliabilityPolicy.RELIABLE)
#: Messages taken per topic and pass at most, so that a pass ends (and ~/stop gets its turn)
#: even when the recorder cannot keep up: 10 times a 500 Hz stream at the default period.
PASS_LIMIT = 100


def _topics_error(topics: list[str]) -> str:
    """Why ``topics`` cannot be recorded ('' if they can)."""
    if not topics or any(not t.startswith('/') for t in topics):
        return f'topics must be absolute topic names, got {topics}'
    return ''


class BagRecorderNode(Node):
    """Records ``topics`` between ~/start and ~/stop."""

    def __init__(self) -> None:
        super().__init__('bag_recorder')
        self.topics = ros_util.declare_str_list(self, 'topics', DEMO_TOPICS, 'Topics to record.')
        if _topics_error(self.topics):
            raise ValueError(_topics_error(self.topics))
        self.data_root = ros_util.declare_str(self, 'data_root', 'bags',
                                              'Directory bag paths must stay inside.')
        ros_util.declare_str(self, 'bag_path', '',
                             'Bag directory to write on ~/start (relative to data_root; '
                             'empty: a timestamped name).')
        self.segment_s = ros_util.declare_float(
            self, 'segment_s', 2.0, 0.2, 600.0,
            'Seconds per finished MCAP segment (what survives a crash).')
        poll_period = ros_util.declare_float(
            self, 'poll_period', 0.02, 0.001, 1.0,
            "Seconds between the recording thread's passes over the subscriptions.")
        ros_util.freeze_parameters(self, ['poll_period'])
        self.types: dict[str, str] = {}
        self.reader = ros_util.RawReader(self, 'recording')
        self.subscriptions_by_topic: dict[str, Subscription] = {}
        self.writer: BagWriter | None = None
        self.began_ns = 0
        self.counts: dict[str, int] = {}
        self.write_errors = 0
        # The writer, the subscriptions and the counts change under this lock only.
        self.lock = threading.Lock()
        self._closing = threading.Event()
        self.thread = threading.Thread(target=self._record_loop, args=(poll_period,),
                                       name='recording', daemon=True)
        self.create_service(Trigger, '~/start', self._on_start)
        self.create_service(Trigger, '~/stop', self._on_stop)
        # keeps looking for topics that appear later (and keeps the executor responsive)
        self.create_timer(0.5, self._subscribe_known)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._subscribe_known()
        self.thread.start()
        self.get_logger().info(f'recorder for {self.topics} under {self.data_root}')

    def _check_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult

        for param in params:
            if param.name != 'topics':
                continue
            topics = list(param.value or [])
            if self.writer is not None:
                return SetParametersResult(successful=False,
                                           reason='topics can change only between bags')
            if _topics_error(topics):
                return SetParametersResult(successful=False, reason=_topics_error(topics))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params) -> None:
        for param in params:
            if param.name == 'topics':
                self.topics = list(param.value)
                with self.lock:
                    for topic in set(self.subscriptions_by_topic) - set(self.topics):
                        self.reader.unsubscribe(self.subscriptions_by_topic.pop(topic))
                        del self.types[topic]
                self._subscribe_known()
                self.get_logger().info(f'now recording {self.topics}')

    def _subscribe_known(self) -> None:
        if len(self.types) == len(self.topics):
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in self.topics:
            if topic in self.types:
                continue
            found = graph.get(topic)
            msgtype = found[0] if found else CONTRACT_TYPES.get(topic)
            if msgtype is None:
                continue
            try:
                cls = message_class(msgtype)
            except ValueError as error:
                self.get_logger().error(f'cannot record {topic}: {error}',
                                        throttle_duration_sec=10.0)
                continue
            with self.lock:
                self.subscriptions_by_topic[topic] = self.reader.subscribe(cls, topic,
                                                                           RECORD_QOS)
                self.types[topic] = msgtype
                if self.writer is not None:
                    self._write(self.writer.add_topic, topic, msgtype)

    def _record_loop(self, period: float) -> None:
        """Take what arrived every ``period`` s until closed (the recording thread)."""
        while not self._closing.wait(period):
            with self.lock:
                self._take_all()

    def _take_all(self) -> bool:
        """Take and write one pass (under the lock); whether every queue was emptied.

        At most :data:`PASS_LIMIT` messages per topic; those received since the bag began are
        written.
        """
        emptied = True
        for topic, subscription in self.subscriptions_by_topic.items():
            taken = self.reader.take(subscription, PASS_LIMIT)
            emptied = emptied and len(taken) < PASS_LIMIT
            for data, received_ns in taken:
                if self.writer is not None and received_ns >= self.began_ns:
                    self._write(self.writer.write, topic, received_ns, data)
                    self.counts[topic] = self.counts.get(topic, 0) + 1
        return emptied

    def _write(self, method: Callable[..., None], *args: object) -> None:
        """Call ``method`` of the open writer; a failure is counted and logged."""
        try:
            method(*args)
        except (BagError, OSError) as error:
            self.write_errors += 1
            self.get_logger().error(f'write to {self.writer.path} failed: {error}',
                                    throttle_duration_sec=1.0)

    def _on_start(self, request, response):
        response.success = False
        if self.writer is not None:
            response.message = f'already recording to {self.writer.path}'
            return response
        name = str(self.get_parameter('bag_path').value) or time.strftime('rec_%Y%m%d_%H%M%S')
        try:
            path = resolve_inside(name, self.data_root)
            path.parent.mkdir(parents=True, exist_ok=True)
            writer = BagWriter(path, segment_s=self.segment_s)
            for topic, msgtype in self.types.items():
                writer.add_topic(topic, msgtype)
        except (ValueError, BagError, OSError) as error:
            response.message = str(error)
            return response
        with self.lock:  # what was received before this moment is not recorded
            self.writer, self.counts, self.write_errors = writer, {}, 0
            self.began_ns = time.time_ns()
        response.success = True
        response.message = json.dumps({
            'bag_path': str(path), 'topics': dict(self.types),
            'waiting_for': [t for t in self.topics if t not in self.types]})
        self.get_logger().info(f'recording to {path}')
        return response

    def _on_stop(self, request, response):
        if self.writer is None:
            response.success = False
            response.message = 'not recording'
            return response
        writer, counts, errors, close_error = self._finish()
        if close_error:
            response.success = False
            response.message = close_error
            return response
        response.success = True
        response.message = json.dumps({'bag_path': str(writer.path),
                                       'messages': writer.message_count,
                                       'per_topic': counts, 'write_errors': errors})
        self.get_logger().info(f'closed {writer.path}: {writer.message_count} messages')
        return response

    def _finish(self) -> tuple[BagWriter, dict[str, int], int, str]:
        """Write what has arrived and close the bag.

        Returns its writer, the counts per topic, the write errors and why closing failed
        ('' if it did not).
        """
        with self.lock:
            ended_ns = time.time_ns()
            while not self._take_all() and time.time_ns() - ended_ns < 1e9:
                pass  # what was received before ~/stop, for at most a second
            writer, self.writer = self.writer, None
            counts, errors = dict(self.counts), self.write_errors
        try:
            writer.close()
        except (BagError, OSError) as error:
            return writer, counts, errors, f'closing {writer.path} failed: {error}'
        return writer, counts, errors, ''

    def close(self) -> None:
        """Stop the recording thread and close an open bag (called on shutdown)."""
        self._closing.set()
        self.thread.join()
        if self.writer is not None:
            close_error = self._finish()[3]
            if close_error:
                self.get_logger().error(close_error)
        self.reader.destroy()


def main(args=None) -> int:
    """Console script ``bag_recorder_node``."""
    return ros_util.run_node(BagRecorderNode, args, on_shutdown=lambda node: node.close(),
                             short_slice=False)
