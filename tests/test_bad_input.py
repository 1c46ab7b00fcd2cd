"""Bad input to the real nodes and tools: a clear error, the node keeps running, nothing lost.

- empty, truncated and corrupt bags, bags with wrong types or missing topics, given to
  ~/train (skill_learner), ~/play (bag_player) and ~/evaluate (lcss_evaluator): refused with
  the reason, the node keeps serving and the previous model directory is byte-identical;
- NaN, inf and huge values in poses, twists, targets and commands published to arm_sim,
  workspace_mapper and guidance: they keep publishing finite, bounded values;
- out-of-range parameters at start-up (exit status 2 and the parameter named) and through
  ~/set_parameters at runtime (refused, old value kept);
- malformed CSV / .npy to the demo_import console script (exit 2, nothing written);
- "../" and absolute paths outside the data roots in parameters and services.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import shutil
import subprocess
import time

from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters
from std_msgs.msg import String

from haptic_teleop.bag_io import BagWriter, Record, read_records, write_bag
from haptic_teleop.demo_import import main as demo_import_main
from haptic_teleop.ros_util import LATCHED_QOS
from tests.ros_harness import executable
from tests.test_faults import (
    DEEP,
    call,
    learner_params,
    make_skill_store,
    norm3,
    set_parameters,
    states,
    tree_digest,
    trigger,
    write_demo_csv,
)


@pytest.fixture(scope='session')
def skill_store(tmp_path_factory) -> dict[str, Path]:
    """Return the demo bag and model store shared with tests/test_faults.py."""
    return make_skill_store(tmp_path_factory)


SVC = {'learner': '/skill_learner', 'player': '/bag_player', 'evaluator': '/lcss_evaluator'}


# bad bags ------------------------------------------------------------------------------------
def make_bad_bags(root: Path, good: Path) -> dict[str, str]:
    """Write every kind of broken bag below ``root``; return name -> expected reason text."""
    root.mkdir(parents=True, exist_ok=True)
    (root / 'empty_dir').mkdir()
    with BagWriter(root / 'no_messages'):
        pass
    records = list(read_records(good))
    truncated = shutil.copytree(good, root / 'truncated')
    mcap = next(truncated.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    corrupt = shutil.copytree(good, root / 'corrupt')
    mcap = next(corrupt.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    rng = np.random.default_rng(7)
    data[200:-200] = rng.integers(0, 256, len(data) - 400, dtype=np.uint8).tobytes()
    mcap.write_bytes(bytes(data))
    garbage = shutil.copytree(good, root / 'garbage_metadata')
    (garbage / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    # /arm/ee_pose recorded with the wrong type (the twists' bytes under the pose topic)
    twists = [r for r in records if r.topic == '/arm/ee_twist']
    write_bag(root / 'wrong_type', [Record('/arm/ee_pose', r.msgtype, r.t_ns, r.data)
                                    for r in twists])
    write_bag(root / 'missing_topic', [r for r in records if r.topic.startswith('/omni/')])
    write_bag(root / 'one_pose', [r for r in records if r.topic == '/arm/ee_pose'][:1])
    # readable, but too short to learn from: fails inside fit(), after reading
    write_bag(root / 'too_short', [r for r in records if r.topic.startswith('/arm/')][:10])
    return {'empty_dir': 'not a readable rosbag2 bag', 'no_messages': 'no /arm/ee_pose',
            'truncated': '', 'corrupt': '', 'garbage_metadata': 'not a readable',
            'wrong_type': 'not geometry_msgs/msg/PoseStamped',
            'missing_topic': 'no /arm/ee_pose', 'one_pose': 'need at least 2',
            'too_short': 'ValueError',
            'does_not_exist': 'does not exist'}


@pytest.mark.ros
def test_bad_bags_are_refused_nodes_keep_serving_and_the_model_is_untouched(ros_graph,
                                                                            skill_store):
    bags = skill_store['bags']
    shutil.rmtree(bags / 'bad', ignore_errors=True)
    expected = make_bad_bags(bags / 'bad', skill_store['bag'])
    before = tree_digest(skill_store['models'])
    ros_graph.start('skill_learner_node', params=learner_params(skill_store), name='learner')
    ros_graph.start('bag_player_node', params={'data_root': str(bags)}, name='player')
    ros_graph.start('lcss_evaluator_node', name='evaluator', params={
        'data_root': str(bags), 'expert_bag': str(skill_store['bag'])})
    state = ros_graph.subscribe('/skill/state', String, LATCHED_QOS)
    for name, reason in expected.items():
        bag = f'bad/{name}'
        assert all(r.successful for r in set_parameters(ros_graph, 'skill_learner',
                                                        bag_paths=[bag]))
        answer = trigger(ros_graph, f'{SVC["learner"]}/train')
        assert not answer.success and reason in answer.message, (name, answer.message)
        assert name in answer.message, answer.message  # the reason names the bag
        assert set_parameters(ros_graph, 'bag_player', bag_path=bag)[0].successful
        answer = trigger(ros_graph, f'{SVC["player"]}/play')
        # bags of other topics or of too few samples to learn from are valid bags: the player
        # plays them; a TwistStamped under /arm/ee_pose clashes with the learner's reader
        if name == 'wrong_type':
            assert not answer.success and 'in the running graph' in answer.message, answer
        elif name not in ('missing_topic', 'one_pose', 'too_short'):
            assert not answer.success and answer.message, (name, answer.message)
        else:
            assert answer.success, answer.message
            trigger(ros_graph, f'{SVC["player"]}/stop')
        assert set_parameters(ros_graph, 'lcss_evaluator', candidate_bag=bag)[0].successful
        answer = trigger(ros_graph, f'{SVC["evaluator"]}/evaluate')
        if name == 'too_short':  # 4 poses are a valid (if useless) candidate: see the report
            assert answer.success, answer.message
        else:
            assert not answer.success and answer.message, (name, answer.message)
    # every node still answers, the stored model is byte-identical, no half-written model
    assert trigger(ros_graph, f'{SVC["learner"]}/load').success
    assert tree_digest(skill_store['models']) == before
    leftovers = [p.name for p in skill_store['model_dir'].parent.iterdir()
                 if p.name.startswith('.')]
    assert leftovers == []
    assert all(p.alive() for p in ros_graph.processes)
    last = states(state)[-1]
    assert last['state'] in ('idle', 'error')


def _publish_for(graph, publisher, make, seconds: float) -> None:
    """Publish ``make()`` at 100 Hz for ``seconds``."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        publisher.publish(make())
        time.sleep(0.01)


def _pose(graph, frame: str, xyz) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = graph.node.get_clock().now().to_msg()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in xyz)
    msg.pose.orientation.w = 1.0
    return msg


def _twist(graph, frame: str, xyz) -> TwistStamped:
    msg = TwistStamped()
    msg.header.stamp = graph.node.get_clock().now().to_msg()
    msg.header.frame_id = frame
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in xyz)
    return msg


BAD_VALUES = [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf),
              (1e300, -1e300, 1e300), (1.7e308, 1.7e308, -1.7e308), (1e6, 0.0, 0.0)]


@pytest.mark.ros
def test_nan_inf_and_huge_values_keep_every_node_publishing_sane_values(ros_graph):
    ros_graph.start('arm_sim_node', name='arm_sim')
    ros_graph.start('workspace_mapper_node', name='mapper',
                    remap={'/arm/cmd_vel': '/mapper/cmd_vel'})
    ros_graph.start('guidance_node', name='guidance', params={'ramp_in': 0.0})
    node = ros_graph.node
    omni_pose = node.create_publisher(PoseStamped, '/omni/pose', 10)
    omni_twist = node.create_publisher(TwistStamped, '/omni/twist', 10)
    target = node.create_publisher(PoseStamped, '/skill/target', 10)
    cmds = ros_graph.subscribe('/mapper/cmd_vel', TwistStamped, DEEP)
    poses = ros_graph.subscribe('/arm/ee_pose', PoseStamped, DEEP)
    twists = ros_graph.subscribe('/arm/ee_twist', TwistStamped, DEEP)
    forces = ros_graph.subscribe('/omni/force', WrenchStamped, DEEP)
    ros_graph.wait_until(lambda: len(poses) > 10 and len(forces) > 10
                         and omni_pose.get_subscription_count() >= 2, 40, 'the graph')
    for bad in BAD_VALUES:
        n_forces, n_poses = len(forces), len(poses)

        def burst(bad=bad):
            # a sane device pose and target, then the bad one on every input stream
            for pub, msg in ((omni_pose, _pose(ros_graph, 'omni', (0.01, 0.0, 0.0))),
                             (omni_twist, _twist(ros_graph, 'omni', (0.0, 0.0, 0.0))),
                             (target, _pose(ros_graph, 'arm_base', (0.31, 0.0, 0.001))),
                             (omni_pose, _pose(ros_graph, 'omni', bad)),
                             (omni_twist, _twist(ros_graph, 'omni', bad)),
                             (target, _pose(ros_graph, 'arm_base', bad))):
                pub.publish(msg)
            return _twist(ros_graph, 'arm_base', bad)

        _publish_for(ros_graph, ros_graph.node.create_publisher(TwistStamped, '/arm/cmd_vel',
                                                                10), burst, 0.3)
        ros_graph.wait_until(lambda n=n_forces, m=n_poses: len(forces) > n + 20
                             and len(poses) > m + 10, 10, f'output after {bad}')
    time.sleep(0.3)
    assert all(p.alive() for p in ros_graph.processes)
    assert len(cmds) > 50
    for msg in cmds:
        v = msg.twist.linear
        assert all(math.isfinite(c) for c in (v.x, v.y, v.z))
        assert norm3(v) <= 0.5 + 1e-9  # mapper max_speed
    for msg in poses:
        p = msg.pose.position
        assert all(math.isfinite(c) for c in (p.x, p.y, p.z))
        assert 0.0 < p.x < 0.5 and abs(p.y) < 0.3 and -0.01 < p.z < 0.5
    assert max(norm3(m.twist.linear) for m in twists) <= 0.25 + 1e-6  # arm max_speed
    for msg in forces:
        f = msg.wrench.force
        assert all(math.isfinite(c) for c in (f.x, f.y, f.z))
        assert norm3(f) <= 3.3 + 1e-9


# parameters ----------------------------------------------------------------------------------
START_UP_BAD = [  # one process per executable, started all at once
    ('arm_sim_node', {'reject_speed': 0.1, 'max_speed': 0.5}, 'reject_speed'),
    ('guidance_node', {'force_limit': 10.0}, 'force_limit'),
    ('omni_device_node', {'publish_rate': 1.0}, 'publish_rate'),
    ('workspace_mapper_node', {'kp': -1.0}, 'kp'),
    ('skill_learner_node', {'kernel': 'poly'}, 'kernel'),
    ('bag_recorder_node', {'topics': ['no_slash']}, 'topics'),
    ('bag_player_node', {'rate': 100.0}, 'rate'),
    ('lcss_evaluator_node', {'live_max_samples': 1}, 'live_max_samples'),
]


def test_out_of_range_parameters_at_start_up_exit_2_and_name_the_parameter(tmp_path):
    from tests.ros_harness import ros_value

    running = []
    for exe, params, name in START_UP_BAD:
        cmd = [executable(exe), '--ros-args']
        for key, value in params.items():
            cmd += ['-p', f'{key}:={ros_value(value)}']
        running.append((exe, name, subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            stdin=subprocess.DEVNULL, cwd=tmp_path)))
    for exe, name, proc in running:
        try:
            out, _ = proc.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f'{exe} with a bad {name} did not exit')
        assert proc.returncode == 2, (exe, name, out)
        assert '[fatal]' in out and name in out, (exe, name, out)


RUNTIME_BAD = {
    # node: (executable, params, [(parameter, bad value)])
    'arm_sim': ('arm_sim_node', {}, [('max_speed', 5.0), ('stale_timeout', 0.0),
                                     ('rate', 1.0)]),
    'workspace_mapper': ('workspace_mapper_node', {}, [('kp', 1e6), ('max_speed', -1.0)]),
    'skill_learner': ('skill_learner_node', {}, [('stale_timeout', 0.0), ('n_jobs', 0)]),
    'bag_recorder': ('bag_recorder_node', {}, [('segment_s', 1e9)]),
    'omni_device': ('omni_device_node', {'hand': 'none'}, [('seed', -5),
                                                           ('force_limit', 100.0)]),
}


def _get(graph, node: str, name: str):
    request = GetParameters.Request(names=[name])
    value = call(graph, f'/{node}/get_parameters', GetParameters, request).values[0]
    return (value.double_value, value.integer_value, value.string_value)


@pytest.mark.ros
def test_out_of_range_parameters_at_runtime_are_refused_and_the_old_value_kept(ros_graph):
    for node, (exe, params, _) in RUNTIME_BAD.items():
        ros_graph.start(exe, params=params, name=node)
    for node, (_, _, cases) in RUNTIME_BAD.items():
        for name, value in cases:
            before = _get(ros_graph, node, name)
            result = set_parameters(ros_graph, node, **{name: value})[0]
            assert not result.successful and result.reason, (node, name, value)
            assert _get(ros_graph, node, name) == before
    assert all(p.alive() for p in ros_graph.processes)


REFUSE_AT_RUNTIME = [
    pytest.param('skill_learner_node', 'skill_learner', {'search': 'bogus', 'kernel': 'poly'},
                 id='learner-choices'),
    pytest.param('arm_sim_node', 'arm_sim', {'rate': 200.0, 'max_speed': 0.5},
                 id='arm-start-up-only'),
]


@pytest.mark.ros
@pytest.mark.parametrize('exe, node, values', REFUSE_AT_RUNTIME)
def test_invalid_or_start_up_only_parameters_are_refused_at_runtime(ros_graph, exe, node,
                                                                    values):
    ros_graph.start(exe, name=node)
    results = set_parameters(ros_graph, node, **values)
    assert not any(r.successful for r in results)


# demo_import ----------------------------------------------------------------------------------
BAD_SOURCES = {
    'binary.csv': (b'\x89PNG\r\n\x1a\n\x00\xff\xfe' * 40, 'cannot read CSV'),
    'header_only.csv': (b't,x,y,z\n', 'need at least 2 samples'),
    'inf.csv': (b't,x,y\n0,0,0\n0.1,inf,0\n', 'holds NaN or inf'),
    'huge.csv': (b't,x,y\n0,0,0\n0.1,1e308,0\n', 'outside the device box'),
    'one_column.csv': (b'1\n2\n3\n', 'lacks column'),
    'two_d.npy': (None, 'need a numeric N x 3 or N x 4'),
    'semicolons.csv': (b't;x;y\n0;0;0\n1;0;0\n', 'lacks column'),
    'backwards.csv': (b't,x,y\n1,0,0\n0.5,0,0\n', 'time must increase'),
    'objects.npy': (None, 'not a numeric .npy'),
}


def test_malformed_demo_sources_are_refused_and_nothing_is_written(tmp_path, capsys):
    for name, (content, reason) in BAD_SOURCES.items():
        source = tmp_path / name
        if name == 'objects.npy':  # a pickled object array: np.load refuses it
            np.save(source, np.array([{'t': 0}, {'t': 1}], dtype=object), allow_pickle=True)
        elif content is None:
            np.save(source, np.zeros((5, 2)))
        else:
            source.write_bytes(content)
        out = tmp_path / 'out' / name
        assert demo_import_main([str(source), '--out', str(out)]) == 2, name
        err = capsys.readouterr().err
        assert err.startswith('demo_import: error:') and reason in err, (name, err)
        assert not out.exists() and not (tmp_path / 'out').exists()
    # the console script itself: exit 2, message on stderr
    result = subprocess.run([executable('demo_import'), str(tmp_path / 'inf.csv'), '--out',
                             str(tmp_path / 'out' / 'x')], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2 and 'holds NaN or inf' in result.stderr
    good = demo_import_main([str(write_demo_csv(tmp_path / 'ok.csv')), '--out',
                             str(tmp_path / 'ok_bag')])
    assert good == 0 and (tmp_path / 'ok_bag' / 'metadata.yaml').is_file()


# paths outside the data roots -------------------------------------------------------------------
@pytest.mark.ros
def test_paths_outside_the_data_roots_are_refused(ros_graph, skill_store, tmp_path):
    outside = tmp_path / 'outside'
    shutil.copytree(skill_store['bag'], outside / 'demo')
    escapes = ['../outside/demo', str(outside / 'demo'), 'ok/../../../outside/demo']
    bags = skill_store['bags']
    (bags / 'link').unlink(missing_ok=True)
    (bags / 'link').symlink_to(outside)
    ink_root = tmp_path / 'ink'
    ink_root.mkdir()
    (ink_root / 'link').symlink_to(outside)  # the same escape inside arm_sim's data root
    escapes.append('link/demo')
    ros_graph.start('skill_learner_node', params=learner_params(skill_store), name='learner')
    ros_graph.start('bag_recorder_node', params={'data_root': str(bags)}, name='recorder')
    ros_graph.start('bag_player_node', params={'data_root': str(bags)}, name='player')
    ros_graph.start('lcss_evaluator_node', name='evaluator', params={
        'data_root': str(bags), 'expert_bag': str(skill_store['bag'])})
    ros_graph.start('arm_sim_node', params={'data_root': str(ink_root)}, name='arm')
    # node, path parameter, how the escaping path is given, service that uses it
    uses = [('skill_learner', 'bag_paths', lambda p: [p], '/skill_learner/train'),
            ('bag_player', 'bag_path', str, '/bag_player/play'),
            ('bag_recorder', 'bag_path', lambda p: p + '_new', '/bag_recorder/start'),
            ('lcss_evaluator', 'candidate_bag', str, '/lcss_evaluator/evaluate'),
            ('arm_sim', 'ink_path', lambda p: p + '.npy', '/arm_sim/save_ink')]
    for path in escapes:
        for node, name, value, service in uses:
            assert set_parameters(ros_graph, node, **{name: value(path)})[0].successful
            answer = trigger(ros_graph, service)
            assert not answer.success and 'outside the data root' in answer.message, \
                (node, path, answer.message)
    for skill in ('../evil', '/tmp/evil', 'a/b', '..'):
        set_parameters(ros_graph, 'skill_learner', skill=skill)
        answer = trigger(ros_graph, '/skill_learner/load')
        assert not answer.success and 'skill name' in answer.message, answer
    assert sorted(p.name for p in outside.iterdir()) == ['demo']  # nothing written outside
    assert all(p.alive() for p in ros_graph.processes)
    # a config outside the guidance config root stops the node at start-up with the reason
    result = ros_graph.run('guidance_node', ['--ros-args', '-p',
                                             'workspace_config:=../../../../etc/hostname'])
    assert result.returncode == 2 and 'outside the data root' in result.stderr


def test_mapper_confines_its_workspace_config(tmp_path):
    outside = tmp_path / 'elsewhere.yaml'
    outside.write_text(json.dumps({'scale': [1.0, 1.0, 1.0], 'offset': [0.3, 0.0, 0.001]}))
    proc = subprocess.Popen([executable('workspace_mapper_node'), '--ros-args', '-p',
                             f'workspace_config:={outside}'], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL)
    try:
        out, _ = proc.communicate(timeout=8)
    except subprocess.TimeoutExpired:  # it is running on a config outside any root
        proc.send_signal(2)
        out, _ = proc.communicate(timeout=10)
        pytest.fail(f'workspace_mapper_node started with {outside}:\n{out}')
    assert proc.returncode == 2 and 'outside' in out
