from pathlib import Path

import numpy as np
import pytest

from haptic_teleop.bag_io import read_trajectory, topics_in
from haptic_teleop.demo_import import DemoImportError, import_demo, main
from haptic_teleop.handwriting import expert_trajectory
from haptic_teleop.workspace import default_map


def mcap_decoded(bag: Path) -> dict:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict = {}
    for path in sorted(bag.glob('*.mcap')):
        with open(path, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages():
                out.setdefault(channel.topic, []).append(msg)
    return out


def write_csv(path: Path, traj, header: bool = True) -> None:
    lines = ['t,x,y,z'] if header else []
    lines += [f'{t:.4f},{p[0]:.6f},{p[1]:.6f},{p[2]:.6f}' for t, p in zip(traj.t, traj.pos)]
    path.write_text('\n'.join(lines) + '\n')


def test_csv_device_demo_is_readable_by_mcap(tmp_path: Path) -> None:
    traj = expert_trajectory('3', 1, rate_hz=200)
    source = tmp_path / 'three.csv'
    write_csv(source, traj)
    bag = import_demo(source, tmp_path / 'bag', start_ns=1_700_000_000 * 10**9)
    assert set(topics_in(bag)) == {'/omni/pose', '/omni/twist', '/omni/pen_down',
                                   '/arm/ee_pose', '/arm/ee_twist', '/arm/pen_contact'}
    decoded = mcap_decoded(bag)
    poses = decoded['/arm/ee_pose']
    assert len(poses) == int(traj.duration * 100) + 1
    first = poses[0].pose.position
    expected = default_map().to_robot(traj.pos[0])
    np.testing.assert_allclose([first.x, first.y, first.z], expected, atol=1e-6)
    assert poses[0].header.stamp.sec == 1_700_000_000 and poses[0].header.frame_id == 'arm_base'
    assert sum(m.data for m in decoded['/omni/pen_down']) == pytest.approx(
        traj.pen.mean() * len(poses), rel=0.05)
    # the shared reader recovers the trajectory and its velocities
    arm = read_trajectory(bag)
    np.testing.assert_allclose(arm.duration, traj.duration, atol=0.01)
    vmax = np.abs(arm.vel).max()
    assert vmax == pytest.approx(np.abs(traj.vel).max(), rel=0.2)


def test_npy_robot_frame_in_mm_without_z(tmp_path: Path) -> None:
    t = np.linspace(0.0, 2.0, 201)
    table = np.column_stack([t, 300.0 + 20.0 * np.cos(t), 10.0 * np.sin(t)])
    np.save(tmp_path / 'circle.npy', table)
    bag = import_demo(tmp_path / 'circle.npy', tmp_path / 'bag', frame='robot', units='mm')
    device = read_trajectory(bag, '/omni/pose', '/omni/twist')
    np.testing.assert_allclose(device.pos[0], [0.02, 0.0, 0.0], atol=1e-9)
    robot = read_trajectory(bag)
    np.testing.assert_allclose(robot.pos[:, 2], 0.001)
    assert all(m.data for m in mcap_decoded(bag)['/arm/pen_contact'])


@pytest.mark.parametrize('content, reason', [
    ('t,x,y\n0,0,0\n0.1,0.01\n', ':3: expected 3 values, got 2'),
    ('t,x,y\n0,0,0\n0.1,abc,0\n', ':3: not a number'),
    ('time,a,b\n0,0,0\n', "lacks column(s) ['t', 'x', 'y']"),
    ('t,x,y\n0,0,0\n0,0.01,0\n', 'time must increase strictly (sample 1)'),
    ('t,x,y\n0,0,0\n0.1,0.5,0\n', 'outside the device box'),
    ('t,x,y\n0,0,0\n0.1,nan,0\n', 'sample 1 holds NaN'),
    ('', 'empty file'),
])
def test_malformed_input_is_refused_and_nothing_written(tmp_path: Path, content: str,
                                                        reason: str, capsys) -> None:
    source = tmp_path / 'bad.csv'
    source.write_text(content)
    out = tmp_path / 'bag'
    with pytest.raises(DemoImportError) as info:
        import_demo(source, out)
    assert reason in str(info.value) and str(source) in str(info.value)
    assert main([str(source), '--out', str(out)]) == 2
    assert 'demo_import: error:' in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [source]


def test_existing_bag_is_not_overwritten(tmp_path: Path) -> None:
    source = tmp_path / 'ok.csv'
    write_csv(source, expert_trajectory('l', 1, rate_hz=100), header=False)
    out = tmp_path / 'bag'
    assert main([str(source), '--out', str(out)]) == 0
    assert main([str(source), '--out', str(out)]) == 2
