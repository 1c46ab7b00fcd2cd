"""Bag player: replays a rosbag2 bag with its original timing, restamped to now.

~/play loads ``bag_path`` (inside ``data_root``), publishes every message (or only
``topics``) at its recorded receive time divided by ``rate``, optionally looping, with topic
names changed by ``remap`` rules such as ``/arm/ee_pose:=/expert/ee_pose``. Messages whose
first field is a header get the current time as stamp (``restamp``). Playback runs in a
thread so that timing does not depend on the executor; ~/stop ends it. /bag_player/state
(latched JSON) reports idle, playing or done.
"""

from __future__ import annotations

import json
import threading
import time

from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from haptic_teleop import ros_util
from haptic_teleop.bag_io import BagError, read_records, topics_in
from haptic_teleop.paths import resolve_inside
from haptic_teleop.playback import parse_remaps, replay_offsets, restamp_cdr
from haptic_teleop.ros_msgs import json_msg, message_class


def _ros_type(msgtype: str) -> str:
    """'geometry_msgs/msg/PoseStamped' as the graph names it (bags may omit the '/msg')."""
    package, *_, name = msgtype.split('/')
    return f'{package}/msg/{name}'


def _has_header(cls: type) -> bool:
    fields = list(cls.get_fields_and_field_types().items())
    return bool(fields) and fields[0] == ('header', 'std_msgs/Header')


class BagPlayerNode(Node):
    """Replays a bag on ~/play."""

    def __init__(self) -> None:
        super().__init__('bag_player')
        self.data_root = ros_util.declare_str(self, 'data_root', 'bags',
                                              'Directory bag paths must stay inside.')
        ros_util.declare_str(self, 'bag_path', '', 'Bag to play (relative to data_root).')
        ros_util.declare_float(self, 'rate', 1.0, 0.05, 20.0, 'Playback speed factor.')
        ros_util.declare_bool(self, 'loop', False, 'Start again at the end.')
        ros_util.declare_bool(self, 'restamp', True, 'Stamp headers with the current time.')
        ros_util.declare_str_list(self, 'topics', [''], 'Topics to play (empty: all).')
        parse_remaps([r for r in ros_util.declare_str_list(
            self, 'remap', [''], 'Rules /from:=/to applied to played topics.') if r])
        self.wait_s = ros_util.declare_float(
            self, 'wait_for_subscribers_s', 1.0, 0.0, 30.0,
            'Before playing, wait up to this long for every topic to have a subscriber.')
        self.publishers_by_topic: dict[str, tuple[object, bool]] = {}
        self.thread: threading.Thread | None = None
        self.stop_event = threading.Event()
        self.state_pub = self.create_publisher(String, '/bag_player/state', ros_util.LATCHED_QOS)
        self.create_service(Trigger, '~/play', self._on_play)
        self.create_service(Trigger, '~/stop', self._on_stop)
        self.create_timer(0.25, self._reap)
        self._state('idle')

    def _state(self, state: str, **extra: object) -> None:
        self.state_pub.publish(json_msg({'state': state, **extra}))

    def _reap(self) -> None:
        """Join a finished playback thread."""
        if self.thread is not None and not self.thread.is_alive():
            self.thread.join()
            self.thread = None

    def _param(self, name: str):
        return self.get_parameter(name).value

    def _on_play(self, request, response):
        response.success = False
        if self.thread is not None and self.thread.is_alive():
            response.message = 'already playing; call ~/stop first'
            return response
        try:
            path = resolve_inside(str(self._param('bag_path')), self.data_root)
            remaps = parse_remaps([r for r in self._param('remap') if r])
            wanted = [t for t in self._param('topics') if t] or None
            missing = sorted(set(wanted or ()) - set(topics_in(path)))
            if missing:
                raise BagError(f'bag {path} has no topic(s) {missing}')
            records = list(read_records(path, wanted))
            if not records:
                raise BagError(f'bag {path} holds no messages on the requested topics')
            plan = self._prepare(records, remaps)
        except (ValueError, BagError, OSError) as error:
            response.message = str(error)
            self.get_logger().error(f'play refused: {error}')
            return response
        rate, loop = float(self._param('rate')), bool(self._param('loop'))
        offsets = replay_offsets([r.t_ns for r in records], rate)
        self.stop_event.clear()
        self.thread = threading.Thread(target=self._play, args=(plan, offsets, loop, str(path)),
                                       daemon=True)
        self.thread.start()
        summary = {'bag_path': str(path), 'messages': len(records),
                   'duration': round(offsets[-1], 3), 'rate': rate, 'loop': loop,
                   'topics': sorted({topic for topic, *_ in plan})}
        self._state('playing', **summary)
        response.success = True
        response.message = json.dumps(summary)
        return response

    def _prepare(self, records, remaps: dict[str, str]) -> list[tuple[str, object, bool, bytes]]:
        """(output topic, publisher, restamp?, data) per record; publishers made on demand."""
        restamp = bool(self._param('restamp'))
        in_graph = dict(self.get_topic_names_and_types())
        plan = []
        for record in records:
            topic = remaps.get(record.topic, record.topic)
            cls = message_class(record.msgtype)
            # DDS never matches endpoints of different types: the messages would vanish.
            if topic in in_graph and _ros_type(record.msgtype) not in in_graph[topic]:
                raise BagError(f'{topic} is {", ".join(in_graph[topic])} in the running graph, '
                               f'the bag holds {record.msgtype}; remap it or fix the bag')
            if topic not in self.publishers_by_topic:
                publisher = self.create_publisher(cls, topic, ros_util.STREAM_QOS)
                self.publishers_by_topic[topic] = (publisher, _has_header(cls))
            publisher, has_header = self.publishers_by_topic[topic]
            if publisher.msg_type is not cls:
                raise ValueError(f'{topic} was played as {publisher.msg_type.__name__} before, '
                                 f'now {record.msgtype}')
            plan.append((topic, publisher, restamp and has_header, record.data))
        return plan

    def _wait_for_subscribers(self, publishers) -> None:
        deadline = time.monotonic() + self.wait_s
        while time.monotonic() < deadline and not self.stop_event.is_set():
            if all(p.get_subscription_count() > 0 for p in publishers):
                time.sleep(0.05)  # matched: give reliable readers a moment to settle
                return
            time.sleep(0.01)

    def _play(self, plan, offsets: list[float], loop: bool, path: str) -> None:
        self._wait_for_subscribers({id(p): p for _, p, _, _ in plan}.values())
        sent = 0
        try:
            while not self.stop_event.is_set():
                start = time.monotonic()
                for (_, publisher, restamp, data), due in zip(plan, offsets):
                    delay = start + due - time.monotonic()
                    if delay > 0.0 and self.stop_event.wait(delay):
                        break
                    if restamp:
                        now = self.get_clock().now().seconds_nanoseconds()
                        data = restamp_cdr(data, now[0], now[1])
                    publisher.publish(data)
                    sent += 1
                if not loop:
                    break
        except Exception as error:  # the context may go away at shutdown
            self.get_logger().error(f'playback of {path} ended: {error}')
        finally:
            stopped = self.stop_event.is_set()
            try:
                self._state('idle' if stopped else 'done', bag_path=path, sent=sent)
            except Exception:  # noqa: BLE001 - shutting down
                pass

    def _on_stop(self, request, response):
        playing = self.thread is not None and self.thread.is_alive()
        self.stop_event.set()
        if self.thread is not None:
            self.thread.join(2.0)
        response.success = True
        response.message = json.dumps({'stopped': playing})
        return response

    def close(self) -> None:
        """Stop playback (called on shutdown)."""
        self.stop_event.set()
        if self.thread is not None:
            self.thread.join(2.0)


def main(args=None) -> int:
    """Console script ``bag_player_node``."""
    return ros_util.run_node(BagPlayerNode, args, on_shutdown=lambda node: node.close())
