"""Reading and writing rosbag2 bags (MCAP storage) without rclpy, through ``rosbags``.

Bags are written in segments: every ``segment_s`` seconds of message time the current MCAP
file is finalised and ``metadata.yaml`` is rewritten atomically to list it. A recorder that is
killed therefore leaves a bag that standard readers open, holding everything up to the last
finished segment. Messages travel as serialised CDR bytes, exactly as they came off DDS.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
import os
from pathlib import Path
import shutil
import tempfile

import numpy as np
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.typesys import Stores, get_typestore
import yaml

from haptic_teleop.files import write_text_atomically
from haptic_teleop.trajectory import Trajectory

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
TWIST_TYPE = 'geometry_msgs/msg/TwistStamped'


class BagError(RuntimeError):
    """A bag is missing, unreadable, or lacks what was asked of it."""


@dataclass(frozen=True)
class Record:
    """One serialised message: topic, ROS type name, receive time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    t_ns: int
    data: bytes


def _metadata_of(bag_dir: Path) -> dict:
    return yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


class BagWriter:
    """Incremental, crash-tolerant rosbag2 writer (MCAP files, one per finished segment)."""

    def __init__(self, path: str | os.PathLike, segment_s: float = 2.0) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path} exists already; refusing to overwrite a bag')
        if segment_s <= 0.0:
            raise ValueError('segment_s must be positive')
        self.path.mkdir(parents=True)
        self.segment_ns = int(segment_s * 1e9)
        self._topics: dict[str, str] = {}
        self._segments: list[dict] = []
        self._writer: Writer | None = None
        self._connections: dict[str, object] = {}
        self._segment_start_ns: int | None = None
        self._segment_dir: Path | None = None
        self.message_count = 0

    @property
    def finished_segments(self) -> int:
        """How many segments have been finished (renamed into the bag as MCAP files)."""
        return len(self._segments)

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare a topic and its ROS type (for example ``geometry_msgs/msg/PoseStamped``)."""
        if topic in self._topics:
            if self._topics[topic] != msgtype:
                raise BagError(f'{topic} already declared as {self._topics[topic]}')
            return
        if msgtype not in TYPESTORE.types:
            raise BagError(f'unknown message type {msgtype!r}')
        self._topics[topic] = msgtype
        if self._writer is not None:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=TYPESTORE
            )

    def write(self, topic: str, t_ns: int, data: bytes) -> None:
        """Append one serialised message received at ``t_ns``."""
        if topic not in self._topics:
            raise BagError(f'topic {topic} was not declared with add_topic')
        if self._writer is None:
            self._open_segment(t_ns)
        elif t_ns - self._segment_start_ns >= self.segment_ns:
            self._finish_segment()
            self._open_segment(t_ns)
        self._writer.write(self._connections[topic], int(t_ns), bytes(data))
        self.message_count += 1

    def _open_segment(self, t_ns: int) -> None:
        index = len(self._segments)
        self._segment_dir = self.path / f'.segment_{index}'
        self._writer = Writer(self._segment_dir, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections = {
            topic: self._writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            for topic, msgtype in self._topics.items()
        }
        self._segment_start_ns = int(t_ns)

    def _finish_segment(self) -> None:
        self._writer.close()
        info = _metadata_of(self._segment_dir)
        index = len(self._segments)
        name = f'{self.path.name}_{index}.mcap'
        os.replace(self._segment_dir / info['relative_file_paths'][0], self.path / name)
        shutil.rmtree(self._segment_dir)
        info['relative_file_paths'] = [name]
        info['files'][0]['path'] = name
        self._segments.append(info)
        self._writer = None
        self._write_metadata()

    def _write_metadata(self) -> None:
        segments = self._segments
        counts: dict[str, int] = {}
        topic_meta: dict[str, dict] = {}
        for info in segments:
            for entry in info['topics_with_message_count']:
                name = entry['topic_metadata']['name']
                topic_meta[name] = entry['topic_metadata']
                counts[name] = counts.get(name, 0) + entry['message_count']
        start = min((s['starting_time']['nanoseconds_since_epoch'] for s in segments), default=0)
        end = max(
            (s['starting_time']['nanoseconds_since_epoch'] + s['duration']['nanoseconds']
             for s in segments),
            default=0,
        )
        merged = dict(segments[0]) if segments else {}
        merged.update(
            relative_file_paths=[s['relative_file_paths'][0] for s in segments],
            files=[s['files'][0] for s in segments],
            duration={'nanoseconds': end - start},
            starting_time={'nanoseconds_since_epoch': start},
            message_count=sum(counts.values()),
            topics_with_message_count=[
                {'topic_metadata': topic_meta[name], 'message_count': counts[name]}
                for name in topic_meta
            ],
        )
        text = yaml.safe_dump({'rosbag2_bagfile_information': merged}, sort_keys=False)
        write_text_atomically(self.path / 'metadata.yaml', text)

    def close(self) -> None:
        """Finish the open segment and write the final metadata (an empty bag stays valid)."""
        if self._writer is not None:
            self._finish_segment()
        elif not self._segments:
            self._open_segment(0)
            self._finish_segment()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_bag(
    path: str | os.PathLike, records: Iterable[Record], segment_s: float = 3600.0
) -> Path:
    """Write records to a new bag atomically: built beside ``path``, then renamed into place."""
    path = Path(path)
    if path.exists():
        raise BagError(f'{path} exists already; refusing to overwrite a bag')
    path.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=path.parent, prefix=f'.{path.name}.')) / path.name
    try:
        with BagWriter(staging, segment_s=segment_s) as writer:
            for record in records:
                writer.add_topic(record.topic, record.msgtype)
                writer.write(record.topic, record.t_ns, record.data)
        os.replace(staging, path)
    finally:
        shutil.rmtree(staging.parent, ignore_errors=True)
    return path


def serialize(msg: object, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (see :data:`TYPESTORE`)."""
    return bytes(TYPESTORE.serialize_cdr(msg, msgtype))


def deserialize(data: bytes, msgtype: str) -> object:
    """Decode CDR bytes into a rosbags message object."""
    return TYPESTORE.deserialize_cdr(data, msgtype)


def _open(path: Path) -> Reader:
    if not path.exists():
        raise BagError(f'bag {path} does not exist')
    try:
        reader = Reader(path)
        reader.open()
    except Exception as error:
        raise BagError(f'bag {path} is not a readable rosbag2 bag: {error}') from error
    return reader


def topics_in(path: str | os.PathLike) -> dict[str, str]:
    """Topic name to ROS type name for every topic a bag holds."""
    reader = _open(Path(path))
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def read_records(path: str | os.PathLike, topics: Iterable[str] | None = None) -> Iterator[Record]:
    """Yield the bag's messages in time order, optionally only those on ``topics``."""
    reader = _open(Path(path))
    try:
        wanted = None if topics is None else set(topics)
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not connections:
            return  # rosbags reads every connection when given none: nothing was asked for
        try:
            for connection, t_ns, data in reader.messages(connections=connections):
                yield Record(connection.topic, connection.msgtype, int(t_ns), bytes(data))
        except Exception as error:
            raise BagError(f'bag {path} is corrupt: {error}') from error
    finally:
        reader.close()


def _stamp_s(header: object) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def read_stamps(path: str | os.PathLike, topics: Iterable[str]) -> dict[str, np.ndarray]:
    """Header stamps (s) of each of ``topics``' messages, in the bag's order (empty if none)."""
    stamps: dict[str, list[float]] = {topic: [] for topic in topics}
    for record in read_records(path, stamps):
        stamps[record.topic].append(_stamp_s(deserialize(record.data, record.msgtype).header))
    return {topic: np.asarray(values, dtype=float) for topic, values in stamps.items()}


def read_trajectory(
    path: str | os.PathLike,
    pose_topic: str = '/arm/ee_pose',
    twist_topic: str | None = '/arm/ee_twist',
) -> Trajectory:
    """Positions (and velocities, when ``twist_topic`` is present) from a bag, by header stamp.

    Velocities are matched to poses by nearest stamp; without a twist topic they are finite
    differences of the positions. Raises :class:`BagError` for missing topics or data.
    """
    available = topics_in(path)
    if pose_topic not in available:
        raise BagError(f'bag {path} has no {pose_topic} topic (topics: {sorted(available)})')
    if available[pose_topic] != POSE_TYPE:
        raise BagError(f'{pose_topic} in {path} is {available[pose_topic]}, not {POSE_TYPE}')
    use_twist = twist_topic is not None and available.get(twist_topic) == TWIST_TYPE
    wanted = [pose_topic, twist_topic] if use_twist else [pose_topic]
    pose_t, pose_xyz, twist_t, twist_v = [], [], [], []
    for record in read_records(path, wanted):
        msg = deserialize(record.data, record.msgtype)
        if record.topic == pose_topic:
            p = msg.pose.position
            pose_t.append(_stamp_s(msg.header))
            pose_xyz.append((p.x, p.y, p.z))
        else:
            v = msg.twist.linear
            twist_t.append(_stamp_s(msg.header))
            twist_v.append((v.x, v.y, v.z))
    if len(pose_t) < 2:
        raise BagError(f'bag {path} holds {len(pose_t)} {pose_topic} messages; need at least 2')
    t = np.asarray(pose_t)
    xyz = np.asarray(pose_xyz)
    order = np.argsort(t, kind='stable')
    t, xyz = t[order], xyz[order]
    keep = np.concatenate([[True], np.diff(t) > 0.0])
    t, xyz = t[keep], xyz[keep]
    if not np.all(np.isfinite(xyz)):
        raise BagError(f'bag {path} has NaN or inf positions on {pose_topic}')
    vel = None
    if use_twist and len(twist_t) >= 1:
        tt = np.asarray(twist_t)
        tv = np.asarray(twist_v)
        index = np.clip(np.searchsorted(tt, t), 0, len(tt) - 1)
        earlier = np.clip(index - 1, 0, len(tt) - 1)
        nearest = np.where(np.abs(tt[earlier] - t) < np.abs(tt[index] - t), earlier, index)
        vel = tv[nearest]
        if not np.all(np.isfinite(vel)):
            raise BagError(f'bag {path} has NaN or inf velocities on {twist_topic}')
    return Trajectory(t, xyz, vel).with_finite_velocity()
