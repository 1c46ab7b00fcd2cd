"""skill_learner node over DDS: ~/train refuses bad input and trains on a good bag; streaming."""

import json
import time

from geometry_msgs.msg import PoseStamped, TwistStamped
import pytest
from std_msgs.msg import String
from std_srvs.srv import Trigger

from haptic_teleop import bag_io
from haptic_teleop.demo_import import demo_records
from haptic_teleop.handwriting import expert_trajectory
from haptic_teleop.workspace import default_map

#: The arm's status rate in this test: not the skill's 100 Hz, to see the stream follow it.
ARM_RATE = 50.0


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def write_bags(root):
    records = demo_records(expert_trajectory('3', 1), default_map(), 10**18, 100.0)
    bag_io.write_bag(root / 'good', records)
    bag_io.write_bag(root / 'no_arm', [r for r in records if not r.topic.startswith('/arm')])
    arm = [r for r in records if r.topic.startswith('/arm/ee')]
    bag_io.write_bag(root / 'one', arm[:2])
    nan_records = list(records)
    first_pose = [k for k, r in enumerate(records) if r.topic == '/arm/ee_pose'][100]
    nan_records[first_pose] = record_with_nan(records[first_pose])
    bag_io.write_bag(root / 'nan', nan_records)


def record_with_nan(record):
    msg = bag_io.deserialize(record.data, record.msgtype)
    msg.pose.position.x = float('nan')
    return bag_io.Record(record.topic, record.msgtype, record.t_ns,
                         bag_io.serialize(msg, record.msgtype))


def set_params(graph, **values):
    for name, value in values.items():
        result = graph.set_parameter('skill_learner', name, value)
        assert result.successful, (name, result.reason)


def start_skill(graph):
    """Call ~/start until the arm status is fresh (the shared test machine is slow)."""
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        response = graph.call('/skill_learner/start', Trigger)
        if response.success:
            return json.loads(response.message)
        time.sleep(0.2)
    raise AssertionError(response.message)


def wait_skill_end(graph, states, seen):
    graph.wait_until(
        lambda: any(json.loads(m.data)['state'] in ('finished', 'error') for m in states[seen:]),
        30, 'skill end')
    final = json.loads(states[-1].data)
    assert final['state'] == 'finished', final


@pytest.mark.ros
def test_train_bad_inputs_then_good_bag_then_stream(ros_graph, tmp_path):
    bags = tmp_path / 'bags'
    bags.mkdir()
    write_bags(bags)
    (tmp_path / 'outside').mkdir()
    models = tmp_path / 'models'
    ros_graph.start('arm_sim_node', name='arm', params={'rate': ARM_RATE})
    node = ros_graph.start('skill_learner_node', params={
        'learner': 'nn', 'skill': '3', 'data_root': str(bags), 'model_root': str(models),
        'bag_paths': ['good'], 'stale_timeout': 0.5,  # the shared test machine is slow
    }, name='learner')
    ros_graph.wait_for_service('/skill_learner/train', Trigger, timeout=180)
    states = ros_graph.subscribe('/skill/state', String, qos=10)
    progress = ros_graph.subscribe('/skill/progress', String)
    train = '/skill_learner/train'

    for params, reason in [
        ({'bag_paths': ['../outside']}, 'outside the data root'),
        ({'bag_paths': ['missing']}, 'does not exist'),
        ({'bag_paths': ['good'], 'learner': 'knn'}, 'unknown learner'),
        ({'learner': 'nn', 'bag_paths': ['no_arm']}, '/arm/ee_pose'),
        ({'bag_paths': ['one']}, 'need at least'),
        ({'bag_paths': ['nan']}, 'NaN'),
    ]:
        set_params(ros_graph, **params)
        response = ros_graph.call(train, Trigger, timeout=120)
        assert not response.success and reason in response.message, response.message
        assert node.alive()
    assert not (models / '3' / 'nn').exists()

    response = ros_graph.call('/skill_learner/start', Trigger)
    assert not response.success and 'no model' in response.message

    set_params(ros_graph, bag_paths=['good'])
    training = ros_graph.wait_for_service(train, Trigger).call_async(Trigger.Request())
    ros_graph.wait_until(lambda: json.loads(states[-1].data)['state'] == 'training', 60,
                         'training')
    # While it trains, the node answers at once: a second ~/train is refused as busy, and
    # ~/stop (on the streaming node's own executor) has nothing to stop.
    busy = ros_graph.call(train, Trigger, timeout=10)
    assert not busy.success and 'busy (training)' in busy.message, busy.message
    idle = ros_graph.call('/skill_learner/stop', Trigger, timeout=10)
    assert idle.success and 'nothing running (training)' in idle.message, idle.message
    ros_graph.wait_until(training.done, 300, 'the response of ~/train')
    response = training.result()
    assert response.success, response.message
    summary = json.loads(response.message)
    assert summary['learner'] == 'nn' and summary['demos'] == 1
    assert 0 < summary['model_bytes'] < 4096 and summary['training_time_s'] > 0
    assert all(h in (4, 8, 12, 16) for h in summary['hidden'])
    meta = json.loads((models / '3' / 'nn' / 'metadata.json').read_text())
    assert meta['data_sha256'] and meta['model_bytes'] == summary['model_bytes']
    assert any(json.loads(m.data)['stage'] == 'nn' for m in progress)

    set_params(ros_graph, bag_paths=['nan'])
    assert not ros_graph.call(train, Trigger, timeout=120).success
    assert json.loads((models / '3' / 'nn' / 'metadata.json').read_text()) == meta
    assert ros_graph.call('/skill_learner/load', Trigger).success

    ros_graph.wait_for_topic('/arm/ee_pose')
    cmds = ros_graph.subscribe('/arm/cmd_vel', TwistStamped)
    targets = ros_graph.subscribe('/skill/target', PoseStamped)
    poses = ros_graph.subscribe('/arm/ee_pose', PoseStamped)
    seen = len(states)
    assert start_skill(ros_graph)['lead_in_s'] == 0.0
    wait_skill_end(ros_graph, states, seen)
    # the end state says when the last target was sent: a recording checks it holds it
    ros_graph.wait_until(lambda: len(targets) and max(map(stamp_s, targets)) >= json.loads(
        states[-1].data)['last_target_s'] - 1e-6, 5, 'the last /skill/target')
    assert max(map(stamp_s, targets)) == pytest.approx(
        json.loads(states[-1].data)['last_target_s'], abs=1e-6)
    duration = summary['duration_s']
    assert len(cmds) > 0.6 * duration * ARM_RATE and len(targets) > 0.6 * duration * ARM_RATE
    assert all(c.header.frame_id == 'arm_base' for c in cmds)
    # one command per arm status (plus the final zero), not a rate of the learner's own
    first, last = min(map(stamp_s, cmds)), max(map(stamp_s, cmds))
    answered = [p for p in poses if first - 1.5 / ARM_RATE <= stamp_s(p) <= last]
    assert abs(len(cmds) - len(answered)) <= 0.1 * len(answered) + 2, (len(cmds), len(answered))

    # With a lead-in the stream first holds the start: zero commands, the arm's pose as target.
    assert not ros_graph.set_parameter('skill_learner', 'lead_in', 2.5).successful
    set_params(ros_graph, lead_in=0.4)
    seen, called = len(states), time.time()
    assert start_skill(ros_graph)['lead_in_s'] == 0.4
    wait_skill_end(ros_graph, states, seen)
    begin = min(stamp_s(c) for c in cmds if stamp_s(c) >= called)
    held = [c for c in cmds if begin <= stamp_s(c) < begin + 0.35]
    moving = [c for c in cmds if begin + 0.45 < stamp_s(c) < begin + 0.45 + duration / 2]
    speed = [abs(c.twist.linear.x) + abs(c.twist.linear.y) + abs(c.twist.linear.z)
             for c in held + moving]
    assert len(held) >= 0.5 * 0.35 * ARM_RATE and max(speed[:len(held)]) == 0.0
    assert max(speed[len(held):]) > 0.01
    # the skill's own time starts after the lead-in: the stream lasts that much longer
    span = max(stamp_s(c) for c in cmds) - begin
    assert abs(span - (last - first) - 0.4) < 0.1, (span, last - first)
    start = max((p for p in poses if stamp_s(p) < begin), key=stamp_s).pose.position
    held_targets = [t.pose.position for t in targets if begin <= stamp_s(t) < begin + 0.35]
    assert len(held_targets) == len(held)
    assert all(abs(p.x - start.x) + abs(p.y - start.y) + abs(p.z - start.z) < 2e-5
               for p in held_targets)

    # With a lead-out the stream holds the end after the motion, as long: zero commands, the
    # arm's pose (where the motion left it) as the target.
    set_params(ros_graph, lead_in=0.0, lead_out=0.4)
    seen, called = len(states), time.time()
    assert start_skill(ros_graph)['lead_out_s'] == 0.4
    wait_skill_end(ros_graph, states, seen)
    assert ', its end held 0.4' in json.loads(states[-1].data)['reason']
    assert not ros_graph.set_parameter('skill_learner', 'lead_out', 2.5).successful
    ours = [c for c in cmds if stamp_s(c) >= called]
    begin, end = min(map(stamp_s, ours)), max(map(stamp_s, ours))
    assert abs(end - begin - (last - first) - 0.4) < 0.1, (end - begin, last - first)
    held = [c for c in ours if end - 0.35 <= stamp_s(c)]
    assert len(held) >= 0.5 * 0.35 * ARM_RATE
    assert max(abs(c.twist.linear.x) + abs(c.twist.linear.y) + abs(c.twist.linear.z)
               for c in held) == 0.0
    held_targets = [t.pose.position for t in targets if end - 0.35 <= stamp_s(t) <= end]
    final = max((p for p in poses if stamp_s(p) <= end), key=stamp_s).pose.position
    assert len(held_targets) >= len(held) - 2
    assert all(abs(p.x - final.x) + abs(p.y - final.y) + abs(p.z - final.z) < 2e-4
               for p in held_targets)
