import pytest

from haptic_teleop.bag_io import TYPESTORE, deserialize, serialize
from haptic_teleop.playback import parse_remaps, replay_offsets, restamp_cdr


def test_parse_remaps() -> None:
    assert parse_remaps(['/arm/ee_pose:=/expert/ee_pose', '/a:=/b']) == {
        '/arm/ee_pose': '/expert/ee_pose', '/a': '/b'}
    for bad in ['/a=/b', 'a:=/b', '/a:=b', '/a :=/b']:
        with pytest.raises(ValueError, match='must look like'):
            parse_remaps([bad])


def test_restamp_keeps_everything_but_the_stamp() -> None:
    types = TYPESTORE.types
    msg = types['geometry_msgs/msg/PoseStamped'](
        header=types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=5, nanosec=7), frame_id='omni'),
        pose=types['geometry_msgs/msg/Pose'](
            position=types['geometry_msgs/msg/Point'](x=0.1, y=0.2, z=0.3),
            orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)))
    data = serialize(msg, 'geometry_msgs/msg/PoseStamped')
    again = deserialize(restamp_cdr(data, 1_800_000_000, 123_456_789),
                        'geometry_msgs/msg/PoseStamped')
    assert (again.header.stamp.sec, again.header.stamp.nanosec) == (1_800_000_000, 123_456_789)
    assert again.header.frame_id == 'omni' and again.pose.position.y == 0.2
    with pytest.raises(ValueError, match='encapsulation'):
        restamp_cdr(b'\x07\x07' + data[2:], 0, 0)
    with pytest.raises(ValueError, match='too short'):
        restamp_cdr(b'\x00\x01\x00\x00', 0, 0)


def test_replay_offsets_scale_with_rate() -> None:
    times = [1_000_000_000, 1_010_000_000, 1_030_000_000]
    assert replay_offsets(times, 1.0) == pytest.approx([0.0, 0.01, 0.03])
    assert replay_offsets(times, 2.0) == pytest.approx([0.0, 0.005, 0.015])
    assert replay_offsets([], 1.0) == []
    with pytest.raises(ValueError):
        replay_offsets(times, 0.0)
