"""Bag writing and reading: segments, atomicity, crash tolerance and the independent reader."""

from pathlib import Path
import shutil

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest

from haptic_teleop import bag_io
from haptic_teleop.bag_io import POSE_TYPE, TWIST_TYPE, BagError, BagWriter, Record


def pose_cdr(t: float, xyz: tuple[float, float, float]) -> bytes:
    types = bag_io.TYPESTORE.types
    stamp = types['builtin_interfaces/msg/Time'](sec=int(t), nanosec=int((t % 1) * 1e9))
    header = types['std_msgs/msg/Header'](stamp=stamp, frame_id='arm_base')
    pose = types['geometry_msgs/msg/Pose'](
        position=types['geometry_msgs/msg/Point'](x=xyz[0], y=xyz[1], z=xyz[2]),
        orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    return bag_io.serialize(types[POSE_TYPE](header=header, pose=pose), POSE_TYPE)


def twist_cdr(t: float, v: tuple[float, float, float]) -> bytes:
    types = bag_io.TYPESTORE.types
    stamp = types['builtin_interfaces/msg/Time'](sec=int(t), nanosec=int((t % 1) * 1e9))
    vec = types['geometry_msgs/msg/Vector3']
    twist = types['geometry_msgs/msg/Twist'](linear=vec(x=v[0], y=v[1], z=v[2]),
                                             angular=vec(x=0.0, y=0.0, z=0.0))
    header = types['std_msgs/msg/Header'](stamp=stamp, frame_id='arm_base')
    return bag_io.serialize(types[TWIST_TYPE](header=header, twist=twist), TWIST_TYPE)


def circle_records(seconds: float = 3.0, rate: float = 100.0) -> list[Record]:
    records = []
    for k in range(int(seconds * rate)):
        t = 100.0 + k / rate
        xyz = (0.3 + 0.02 * np.cos(t), 0.02 * np.sin(t), 0.001)
        vel = (-0.02 * np.sin(t), 0.02 * np.cos(t), 0.0)
        t_ns = int(t * 1e9)
        records.append(Record('/arm/ee_pose', POSE_TYPE, t_ns, pose_cdr(t, xyz)))
        records.append(Record('/arm/ee_twist', TWIST_TYPE, t_ns, twist_cdr(t, vel)))
    return records


def test_write_then_read_trajectory_round_trip(tmp_path: Path) -> None:
    path = bag_io.write_bag(tmp_path / 'demo', circle_records(), segment_s=1.0)
    assert len(list(path.glob('*.mcap'))) == 3
    traj = bag_io.read_trajectory(path)
    assert len(traj) == 300
    assert traj.t[0] == pytest.approx(100.0)
    np.testing.assert_allclose(traj.pos[:, 0], 0.3 + 0.02 * np.cos(traj.t), atol=1e-9)
    np.testing.assert_allclose(traj.vel[:, 1], 0.02 * np.cos(traj.t), atol=1e-9)
    assert bag_io.topics_in(path) == {'/arm/ee_pose': POSE_TYPE, '/arm/ee_twist': TWIST_TYPE}


def test_independent_mcap_reader_decodes_every_message(tmp_path: Path) -> None:
    path = bag_io.write_bag(tmp_path / 'demo', circle_records(1.0), segment_s=0.5)
    xs = []
    for file in sorted(path.glob('*.mcap')):
        with open(file, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages(topics=['/arm/ee_pose']):
                assert channel.topic == '/arm/ee_pose'
                xs.append(msg.pose.position.x)
    assert len(xs) == 100
    assert xs[0] == pytest.approx(0.3 + 0.02 * np.cos(100.0))


def test_killed_writer_leaves_finished_segments_readable(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / 'live', segment_s=1.0)
    for record in circle_records(2.5):
        writer.add_topic(record.topic, record.msgtype)
        writer.write(record.topic, record.t_ns, record.data)
    # no close(): the process "died" with half a segment open
    assert writer.finished_segments == 2  # 0-1 s and 1-2 s; 2-2.5 s is still open
    traj = bag_io.read_trajectory(tmp_path / 'live')
    assert len(traj) == 200


def test_refuses_to_overwrite_and_leaves_nothing_half_written(tmp_path: Path) -> None:
    target = tmp_path / 'demo'
    bag_io.write_bag(target, circle_records(0.5))
    with pytest.raises(BagError, match='exists already'):
        bag_io.write_bag(target, circle_records(0.5))

    def broken():
        yield from circle_records(0.2)
        raise RuntimeError('source failed')

    with pytest.raises(RuntimeError, match='source failed'):
        bag_io.write_bag(tmp_path / 'other', broken())
    assert sorted(p.name for p in tmp_path.iterdir()) == ['demo']


def test_missing_topic_empty_and_corrupt_bags_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(BagError, match='does not exist'):
        bag_io.read_trajectory(tmp_path / 'nothing')
    empty = bag_io.write_bag(tmp_path / 'empty', [])
    with pytest.raises(BagError, match='no /arm/ee_pose'):
        bag_io.read_trajectory(empty)
    one = bag_io.write_bag(tmp_path / 'one', circle_records(0.01))
    with pytest.raises(BagError, match='need at least 2'):
        bag_io.read_trajectory(one)
    corrupt = tmp_path / 'corrupt'
    shutil.copytree(bag_io.write_bag(tmp_path / 'ok', circle_records(0.5)), corrupt)
    mcap_file = next(corrupt.glob('*.mcap'))
    mcap_file.write_bytes(mcap_file.read_bytes()[:200])
    with pytest.raises(BagError):
        bag_io.read_trajectory(corrupt)
    with pytest.raises(BagError, match='unknown message type'):
        BagWriter(tmp_path / 'bad').add_topic('/x', 'not_a/msg/Type')


def test_reading_an_absent_topic_yields_nothing(tmp_path: Path) -> None:
    path = bag_io.write_bag(tmp_path / 'demo', circle_records(0.2))
    assert list(bag_io.read_records(path, ['/missing'])) == []
    assert len(list(bag_io.read_records(path, ['/arm/ee_pose']))) == 20
    assert (path / 'metadata.yaml').stat().st_mode & 0o777 == 0o644
