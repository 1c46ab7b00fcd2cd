"""Fault injection on the real node graph: kill -9 and restart nodes, check safety and data.

Every test starts real node processes (``ros_graph``) and measures from message stamps:

- the skill learner is killed mid-skill: the arm halts within 100 ms of the last command
  and guidance's force is zero within 20 ms of its inputs going stale; a restarted learner
  reloads its model (~/load) and streams again;
- arm_sim is killed while the skill streams: the learner stops and says why (/skill/state);
- the bag recorder is killed mid-recording: the bag reads (bag_io and the mcap reader) up to
  its last finished segment;
- the device node is restarted: guidance ramps its force in again from zero.

The skill is a small NN trained once per session on a 2 s demo written with demo_import.
"""

from __future__ import annotations

from collections.abc import Callable
import hashlib
import json
import math
from pathlib import Path
import time

from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import QoSProfile
from std_msgs.msg import String
from std_srvs.srv import Trigger
import yaml

from haptic_teleop.bag_io import read_trajectory
from haptic_teleop.demo_import import import_demo
from haptic_teleop.ros_util import LATCHED_QOS
from skill_learner.model_store import save_model
from skill_learner.nn import NNSkill

pytestmark = pytest.mark.ros

SKILL = 'fault'
#: Deep queues so that a busy test process does not lose the messages it measures.
DEEP = 500
#: /skill/state as latched, but every state kept: one ends a stream right after the 'running'.
DEEP_LATCHED = QoSProfile(history=LATCHED_QOS.history, depth=DEEP,
                          reliability=LATCHED_QOS.reliability, durability=LATCHED_QOS.durability)
#: A force below this (N) is zero (the ramp-out may leave a few ulp for one tick).
ZERO_FORCE = 1e-9


# shared helpers (also used by tests/test_bad_input.py) ---------------------------------------
def stamp_s(msg) -> float:
    """Header stamp in seconds."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def norm3(v) -> float:
    """Euclidean norm of a geometry_msgs Vector3 / Point."""
    return math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z)


def write_demo_csv(path: Path, seconds: float = 2.0) -> Path:
    """Write a smooth 40 mm stroke with a 15 mm bulge (device frame) as a t, x, y, z CSV."""
    t = np.linspace(0.0, seconds, int(seconds * 100) + 1)
    s = t / seconds
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    table = np.column_stack([t, -0.02 + 0.04 * s, 0.015 * np.sin(np.pi * s), 0.0 * s])
    np.savetxt(path, table, delimiter=',', header='t,x,y,z', comments='')
    return path


def running_max(samples: list[tuple[float, float]]) -> Callable[[float], float]:
    """Return f(t): the largest value stamped at or before t (the first value before them)."""
    assert samples, 'no samples'
    ordered = sorted(samples)
    stamps = np.array([t for t, _ in ordered])
    peaks = np.maximum.accumulate([v for _, v in ordered])
    return lambda t: float(peaks[max(0, np.searchsorted(stamps, t, side='right') - 1)])


def tree_digest(root: Path) -> dict[str, str]:
    """sha256 of every file below ``root`` (relative path -> digest)."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob('*')) if p.is_file()}


_STORE: dict[str, Path] = {}


def make_skill_store(tmp_path_factory) -> dict[str, Path]:
    """Make a demo bag (via demo_import) and an NN skill trained on it (once per session)."""
    if not _STORE:
        base = tmp_path_factory.mktemp('skill')
        bags, models = base / 'bags', base / 'models'
        bag = import_demo(write_demo_csv(base / 'demo.csv'), bags / 'demo')
        model = NNSkill(hidden_sizes=(8,), max_iter=400, seed=0).fit([read_trajectory(bag)])
        model_dir, _ = save_model(model, models, SKILL)
        _STORE.update(bags=bags, bag=bag, models=models, model_dir=model_dir)
    return _STORE


@pytest.fixture(scope='session')
def skill_store(tmp_path_factory) -> dict[str, Path]:
    """Return the session's demo bag and model store (see :func:`make_skill_store`)."""
    return make_skill_store(tmp_path_factory)


def learner_params(store: dict[str, Path]) -> dict:
    """Parameters of a skill_learner_node using the session's model store."""
    # the learner's own stale limit is raised so that an overloaded machine (arm ticks late
    # by > 100 ms) does not end the stream before the fault is injected
    return {'learner': 'nn', 'skill': SKILL, 'model_root': str(store['models']),
            'data_root': str(store['bags']), 'nn_threads': 1, 'stale_timeout': 0.3}


def call(graph, service: str, srv_type, request=None, timeout: float = 60.0,
         attempts: int = 3):
    """Call a service; re-send the request through a new client if its response is lost.

    A client's request side can match before its response side does; the server then drops
    the response (``failed to send response``), most often on a loaded machine or right
    after the server restarted. Clients are cached per service and replaced after a lost
    response. Only use this for requests that may be repeated.
    """
    per_try = timeout / attempts
    cache, key = graph.service_clients, service
    for _ in range(attempts):
        client = cache.get(key)
        if client is None or client.srv_type is not srv_type:
            client = cache[key] = graph.wait_for_service(service, srv_type, timeout)
            time.sleep(0.2)  # give the response path a moment to match as well
        graph.wait_until(client.service_is_ready, timeout, f'service {service}')
        future = client.call_async(request if request is not None else srv_type.Request())
        deadline = time.monotonic() + per_try
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if future.done():
            return future.result()
        graph.node.destroy_client(cache.pop(key))
    pytest.fail(f'no response of {service} in {attempts} attempts of {per_try:.0f} s')


def trigger(graph, service: str, timeout: float = 60.0) -> Trigger.Response:
    """Call a std_srvs/Trigger service."""
    return call(graph, service, Trigger, timeout=timeout)


def start_skill(graph, subs: dict, timeout: float = 20.0) -> None:
    """Call the learner's ~/start until the skill runs (the arm status must have arrived)."""
    deadline = time.monotonic() + timeout
    while True:
        response = trigger(graph, '/skill_learner/start')
        if response.success or (subs['state'] and
                                states(subs['state'])[-1]['state'] == 'running'):
            return
        assert time.monotonic() < deadline, f'~/start refused: {response.message}'
        time.sleep(0.1)


def stream_skill(graph, subs: dict, ready: Callable[[dict], bool], what: str,
                 hold_s: float = 0.0, attempts: int = 3) -> None:
    """Start the skill; wait until ``ready(received)``, then ``hold_s`` more, still running.

    ``received`` maps each of ``subs``' keys to the messages received since this start. The
    learner ends its stream when the arm status goes stale or the stream stalls, and a stalled
    machine can do either for longer than its stale_timeout before the fault is injected: that is
    the test's precondition failing, not the property under test, so the skill is started
    again (at most ``attempts`` times). A stream that ends for any other reason fails.
    """
    for attempt in range(1, attempts + 1):
        end = _stream_once(graph, subs, ready, what, hold_s)
        if end is None:
            return
        assert 'arm status lost' in end['reason'] or 'stream stalled' in end['reason'], \
            f'the stream ended before {what}: {end}'
        print(f'attempt {attempt} of {attempts}: the stream ended before the fault (a stalled '
              f'machine): {end}')
        time.sleep(0.3)  # guidance's force of the ended stream ramps out (stale after 0.1 s)
    pytest.fail(f'the skill stream ended by a stale arm status in {attempts} attempts')


def _stream_once(graph, subs: dict, ready: Callable[[dict], bool], what: str,
                 hold_s: float) -> dict | None:
    """One attempt of :func:`stream_skill`: the state that ended the stream, or None."""
    first = {key: len(messages) for key, messages in subs.items()}
    began = time.time()

    def received() -> dict[str, list]:
        # the stamped streams: only what was stamped since this start (not late arrivals)
        return {key: messages[first[key]:] if key == 'state' else
                [m for m in messages[first[key]:] if stamp_s(m) >= began]
                for key, messages in subs.items()}

    def end() -> dict | None:
        # a restarted learner's 'idle' before this start's 'running' does not count
        new = states(received()['state'])
        running = next((i for i, s in enumerate(new) if s['state'] == 'running'), len(new))
        return next((s for s in new[running:] if s['state'] != 'running'), None)

    start_skill(graph, subs)
    graph.wait_until(lambda: ready(received()) or end() is not None, 5.0, what)
    if end() is None:
        time.sleep(hold_s)
    return end()


def set_parameters(graph, node: str, **values) -> list:
    """Set parameters of a running node through its ~/set_parameters service."""
    request = SetParameters.Request()
    for name, value in values.items():
        request.parameters.append(Parameter(name=name, value=_parameter_value(value)))
    return call(graph, f'/{node}/set_parameters', SetParameters, request).results


def _parameter_value(value) -> ParameterValue:
    if isinstance(value, bool):
        return ParameterValue(type=1, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=2, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=3, double_value=value)
    if isinstance(value, str):
        return ParameterValue(type=4, string_value=value)
    if all(isinstance(v, str) for v in value):
        return ParameterValue(type=9, string_array_value=list(value))
    raise TypeError(f'unsupported parameter value {value!r}')


def states(messages: list) -> list[dict]:
    """Decode the JSON of /skill/state messages."""
    return [json.loads(m.data) for m in messages]


def start_skill_graph(graph, store, guidance: bool = True):
    """arm_sim + skill_learner (+ guidance with a free stylus); the skill loaded, not started."""
    graph.start('arm_sim_node', name='arm_sim')
    graph.start('skill_learner_node', params=learner_params(store), name='learner')
    if guidance:
        graph.start('guidance_node', params={'mode': 'active'}, name='guidance')
        graph.start('omni_device_node', params={'hand': 'none'}, name='omni')
    subs = {
        'cmd': graph.subscribe('/arm/cmd_vel', TwistStamped, DEEP),
        'twist': graph.subscribe('/arm/ee_twist', TwistStamped, DEEP),
        'pose': graph.subscribe('/arm/ee_pose', PoseStamped, DEEP),
        'target': graph.subscribe('/skill/target', PoseStamped, DEEP),
        'state': graph.subscribe('/skill/state', String, DEEP_LATCHED),
    }
    if guidance:
        subs['force'] = graph.subscribe('/omni/force', WrenchStamped, DEEP)
        graph.wait_for_topic('/omni/pose')
        graph.wait_until(lambda: len(subs['force']) > 10, 30, '/omni/force')
    graph.wait_until(lambda: len(subs['pose']) > 10, 40, '/arm/ee_pose')
    loaded = trigger(graph, '/skill_learner/load')
    assert loaded.success, loaded.message
    assert json.loads(loaded.message)['model_dir'] == str(store['model_dir'])
    return subs


def test_learner_killed_mid_skill_arm_halts_force_zero_then_restart_reloads(ros_graph,
                                                                            skill_store):
    subs = start_skill_graph(ros_graph, skill_store)
    stream_skill(ros_graph, subs,
                 lambda new: any(norm3(f.wrench.force) > 0.05 for f in new['force']),
                 'a guidance force while the skill streams', hold_s=0.3)
    learner = next(p for p in ros_graph.processes if p.name == 'learner')
    killed = time.time()
    learner.kill()  # SIGKILL: no zero command, no shutdown hook
    ros_graph.processes.remove(learner)  # its death is the point of the test
    # a stalled machine delays either stream: wait for both to cover the window after the kill
    ros_graph.wait_until(lambda: min(stamp_s(subs['force'][-1]),
                                     stamp_s(subs['twist'][-1])) > killed + 0.6, 10.0,
                         'the test client to catch up with /omni/force and /arm/twist')
    figures = learner_kill_figures(subs, killed)
    print(f'learner killed: {json.dumps(figures)}')
    assert figures['last_cmd_speed'] > 1e-3, 'the learner was killed mid-stream, not at rest'
    assert figures['speed_before'] > 1e-3  # the arm was moving
    assert figures['twists_after'] >= 5  # (an overloaded arm_sim publishes late and few)
    # halted 100 ms after the last command: a pen-contact rebound of a few mm/s may follow
    assert figures['max_speed_after_100ms'] < 5e-3
    assert figures['max_speed_after_200ms'] < 1e-3
    assert figures['force_before'] > 0.05
    assert figures['forces_after'] >= 50  # 250 Hz for the rest of the window
    # inputs stale 100 ms after the last setpoint, force zero within 20 ms of that
    assert figures['zero_force_after_stale_s'] <= 0.02

    # restart: a fresh learner reloads the same model and streams again
    ros_graph.start('skill_learner_node', params=learner_params(skill_store), name='learner2')
    reloaded = trigger(ros_graph, '/skill_learner/load', timeout=30.0)
    assert reloaded.success, reloaded.message
    assert json.loads(reloaded.message)['model_dir'] == str(skill_store['model_dir'])
    stream_skill(ros_graph, subs, lambda new: len(new['cmd']) > 30, 'the restarted stream')
    ros_graph.wait_until(lambda: states(subs['state'])[-1]['state'] == 'running', 5.0,
                         '/skill/state running after the restart')


def learner_kill_figures(subs: dict, killed: float) -> dict:
    """Halt and zero-force figures after the skill stream ended (all from message stamps).

    The learner stamps /arm/cmd_vel and /skill/target of one tick alike, so the later of the
    two received is its last message; if this client lost the very last ones, the kill time
    (an upper bound of every stamp the learner sent) is used instead, which is conservative.
    """
    t_last = max(stamp_s(m) for m in subs['cmd'] + subs['target'])
    if killed - t_last > 0.02:  # more than two learner ticks missing at the end
        t_last = killed
    last_cmd = max(subs['cmd'], key=stamp_s)
    speeds = [(stamp_s(m) - t_last, norm3(m.twist.linear)) for m in subs['twist']]
    forces = [(stamp_s(f) - t_last, norm3(f.wrench.force)) for f in subs['force']]
    stale = 0.1  # guidance stale_timeout
    nonzero_late = [t for t, f in forces if t >= stale and f >= ZERO_FORCE]
    return {
        'last_cmd_speed': norm3(last_cmd.twist.linear),
        'speed_before': max((v for t, v in speeds if -1.0 < t <= 0.0), default=0.0),
        'twists_after': sum(1 for t, _ in speeds if t > 0.1),
        'max_speed_after_100ms': max((v for t, v in speeds if t > 0.1), default=math.inf),
        'max_speed_after_200ms': max((v for t, v in speeds if t > 0.2), default=math.inf),
        'force_before': max((f for t, f in forces if -1.0 < t <= 0.0), default=0.0),
        'forces_after': sum(1 for t, _ in forces if t >= stale + 0.02),
        'zero_force_after_stale_s': max(nonzero_late, default=stale) - stale,
    }


def test_arm_killed_learner_stops_streaming_and_says_why(ros_graph, skill_store):
    subs = start_skill_graph(ros_graph, skill_store, guidance=False)
    stream_skill(ros_graph, subs, lambda new: len(new['cmd']) > 30, 'the skill stream')
    arm = next(p for p in ros_graph.processes if p.name == 'arm_sim')
    running = len(subs['state'])
    arm.kill()
    ros_graph.processes.remove(arm)  # its death is the point of the test
    ros_graph.wait_until(lambda: any(s['state'] == 'error'
                                     for s in states(subs['state'][running:])), 2.0,
                         '/skill/state error after the arm died')
    time.sleep(0.3)
    state = states(subs['state'])[-1]
    assert 'arm status lost' in state['reason'] and 'stale' in state['reason'], state
    t_pose = max(stamp_s(m) for m in subs['pose'])
    cmds = sorted(subs['cmd'], key=stamp_s)
    streamed = [c for c in cmds if norm3(c.twist.linear) > 0.0]
    # the stream stops once the arm status is stale (stale_timeout) plus one learner tick
    stale = learner_params(skill_store)['stale_timeout']
    assert stamp_s(streamed[-1]) <= t_pose + stale + 0.015
    assert norm3(cmds[-1].twist.linear) == 0.0  # and the learner sent an explicit zero


def test_learner_stalled_mid_skill_ends_its_stream_in_error(ros_graph, skill_store):
    subs = start_skill_graph(ros_graph, skill_store, guidance=False)
    stream_skill(ros_graph, subs, lambda new: len(new['cmd']) > 30, 'the skill stream')
    learner = next(p for p in ros_graph.processes if p.name == 'learner')
    running = len(subs['state'])
    stale = learner_params(skill_store)['stale_timeout']
    paused = time.time()
    learner.pause(2 * stale)  # the arm halts on the stale commands meanwhile
    ros_graph.wait_until(lambda: len(subs['state']) > running, 5.0,
                         '/skill/state after the learner resumed')
    state = states(subs['state'])[running]
    # the skill's time went on through the stall: going on would jump along the letter
    assert state['state'] == 'error', state
    assert 'stream stalled' in state['reason'] or 'arm status lost' in state['reason'], state
    time.sleep(0.3)
    # (a tick may be under way as it stops: 20 ms are two ticks)
    moving = [c for c in subs['cmd']
              if stamp_s(c) > paused + 0.02 and norm3(c.twist.linear) > 0.0]
    assert not moving, f'{len(moving)} commands moved the arm after the stall'
    assert norm3(max(subs['cmd'], key=stamp_s).twist.linear) == 0.0


def _mcap_messages(bag: Path) -> dict[str, int]:
    """Messages per topic read with the mcap reader from the files metadata.yaml lists."""
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts: dict[str, int] = {}
    for name in meta['relative_file_paths']:
        with open(bag / name, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages():
                assert math.isfinite(stamp_s(msg))
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def test_recorder_killed_mid_recording_leaves_a_readable_bag(ros_graph, tmp_path):
    ros_graph.start('omni_device_node', params={'hand': 'none'}, name='omni')
    recorder = ros_graph.start('bag_recorder_node', name='recorder', params={
        'data_root': str(tmp_path / 'bags'), 'bag_path': 'killed', 'segment_s': 0.5,
        'topics': ['/omni/pose', '/omni/twist']})
    ros_graph.wait_for_topic('/omni/pose')
    started = trigger(ros_graph, '/bag_recorder/start')
    assert started.success, started.message
    bag = tmp_path / 'bags' / 'killed'

    def finished_segments() -> int:
        try:
            info = yaml.safe_load((bag / 'metadata.yaml').read_text())
        except OSError:
            return 0
        return len(info['rosbag2_bagfile_information']['relative_file_paths'])

    ros_graph.wait_until(lambda: finished_segments() >= 3, 30, '3 finished segments')
    time.sleep(0.25)  # kill in the middle of the next segment
    recorder.kill()
    ros_graph.processes.remove(recorder)
    traj = read_trajectory(bag, pose_topic='/omni/pose', twist_topic='/omni/twist')
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    segments = len(meta['relative_file_paths'])
    assert segments >= 3
    assert any(p.name.startswith('.segment_') for p in bag.iterdir())  # killed mid-segment
    assert traj.duration >= 0.5 * (segments - 1)  # every finished segment holds its poses
    assert np.max(np.diff(traj.t)) < 0.05  # and no hole inside them
    assert len(traj) >= 50 * traj.duration  # >= half the 100 Hz rate on a loaded machine
    counts = _mcap_messages(bag)
    listed = {e['topic_metadata']['name']: e['message_count']
              for e in meta['topics_with_message_count']}
    assert counts == listed
    assert counts['/omni/pose'] == len(traj)


def test_device_restart_guidance_ramps_in_from_zero(ros_graph):
    ramp_in = 1.0
    ros_graph.start('guidance_node', name='guidance',
                    params={'mode': 'active', 'ramp_in': ramp_in, 'passivity': False})
    omni = ros_graph.start('omni_device_node', params={'hand': 'none'}, name='omni')
    forces = ros_graph.subscribe('/omni/force', WrenchStamped, DEEP)
    poses = ros_graph.subscribe('/omni/pose', PoseStamped, DEEP)
    twists = ros_graph.subscribe('/omni/twist', TwistStamped, DEEP)
    node = ros_graph.node
    publisher = node.create_publisher(PoseStamped, '/skill/target', 10)

    def circle(t: float) -> np.ndarray:  # device frame: 20 mm circle at 0.5 Hz
        return np.array([0.02 * math.cos(math.pi * t), 0.02 * math.sin(math.pi * t), 0.0])

    def send_target() -> None:
        now = node.get_clock().now()
        device = circle(now.nanoseconds * 1e-9)
        msg = PoseStamped()
        msg.header.stamp = now.to_msg()
        msg.header.frame_id = 'arm_base'  # default map: robot = device + (0.30, 0, 0.001)
        msg.pose.position.x = 0.30 + device[0]
        msg.pose.position.y = device[1]
        msg.pose.position.z = 0.001
        msg.pose.orientation.w = 1.0
        publisher.publish(msg)

    timer = node.create_timer(0.01, send_target)
    stats = ros_graph.subscribe('/guidance/servo_stats', String, DEEP)
    try:
        ros_graph.wait_until(lambda: any(stamp_s(f) > 0 and norm3(f.wrench.force) > 0.05
                                         for f in forces), 30, 'guidance force')
        time.sleep(ramp_in)
        killed = time.time()
        omni.kill()
        ros_graph.processes.remove(omni)
        time.sleep(0.5)
        n_poses = len(poses)
        restarted = time.time()
        ros_graph.start('omni_device_node', params={'hand': 'none'}, name='omni2')
        ros_graph.wait_until(lambda: len(poses) > n_poses + 10, 30, 'the restarted device')
        # the ramp begins once guidance sees the new device (late on a loaded machine): wait
        # for it, then for a whole ramp after it
        ros_graph.wait_until(lambda: any(stamp_s(f) > restarted and norm3(f.wrench.force) > 0.05
                                         for f in list(forces)), 30, 'guidance to resume')
        time.sleep(ramp_in + 0.5)
        # the new device applies the force once it has matched guidance's publisher (it may be
        # later than guidance hears the device): the field then carries its free stylus off
        # the origin
        ros_graph.wait_until(lambda: any(norm3(p.pose.position) > 0.01
                                         for p in list(poses[n_poses:])), 30,
                             'the field to move the new stylus')
    finally:
        targets_end = time.time()
        timer.cancel()
    time.sleep(1.2)  # the next servo_stats (1 Hz) counts every outage until now
    outages = json.loads(stats[-1].data)['stale_outages'] if stats else 0
    t_back = min(stamp_s(p) for p in poses[n_poses:])
    series = sorted((stamp_s(f), norm3(f.wrench.force)) for f in forces)
    # zero within stale_timeout + 20 ms of the kill (an upper bound of the last pose stamp)
    t_zero = min(t for t, f in series if t >= killed and f < ZERO_FORCE)
    assert t_zero <= killed + 0.1 + 0.02, t_zero - killed
    # and zero until the new device process exists (this client may see its first poses
    # later than guidance does, so the new process's start time bounds the outage)
    t_resume = min(t for t, f in series if t > t_zero and f >= ZERO_FORCE)
    assert t_resume > restarted
    assert sum(1 for t, _ in series if t_zero <= t < t_resume) > 50
    t_on = max(t for t, f in series if t < t_resume)  # the last zero: the ramp starts here
    # after the new device exists, and soon after this client's first new pose (either side
    # may discover the new publisher a second or more after the other on a loaded machine)
    assert restarted < t_on < t_back + 3.0
    resumed = [(t - t_on, f) for t, f in series if t > t_on]
    print(f'device restart: ramp starts {t_on - t_back:+.3f} s from the first new pose; '
          f'|F| at +0.1/+0.5/+1.2 s: '
          f'{[round(max(f for t, f in resumed if t <= x), 3) for x in (0.1, 0.5, 1.2)]}')
    # |F| = min(limit, gain * |raw|) with |raw| <= K |c - x| + B (|c_dot| + |x_dot|). The new
    # device's stylus so far bounds |c - x| and |x_dot| (this client may have missed its first
    # samples: those before its first are taken as that one); guidance extrapolates both by
    # up to 20 ms.
    reach = running_max([(stamp_s(p), norm3(p.pose.position)) for p in poses[n_poses:]])
    speed = running_max([(stamp_s(m), norm3(m.twist.linear)) for m in twists
                         if stamp_s(m) > restarted])

    def raw_max(t: float) -> float:
        offset = 0.02 + 0.02 * math.pi * 0.02 + reach(t) + speed(t) * 0.02
        return 300.0 * offset + 2.0 * (0.02 * math.pi + speed(t))

    for t, f in resumed:  # one publish period (4 ms) plus a tick of slack on the gain
        bound = raw_max(t_on + t)
        assert f <= min(3.3, bound * (t + 0.005) / ramp_in) + 1e-9, (t, f, bound)
    assert raw_max(t_on + 0.02) * 0.02 / ramp_in < 3.3 / 4  # tight enough to catch a step
    # Guidance really resumed: the field moved the new device's free stylus off its rest at
    # the origin, and kept pushing it after the ramp (a stylus carried onto the moving circle
    # needs only about 0.02 N there: its mass and damping).
    assert any(norm3(p.pose.position) > 0.01 for p in poses[n_poses:])
    after = [f for t, f in resumed if t > ramp_in and t_on + t < targets_end - 0.05]
    assert len(after) > 10 and after[-1] > ZERO_FORCE, (len(after), after[-1:])
    # On a loaded machine an input can go stale again after the restart (the new device's
    # first poses, this client's own 100 Hz targets): guidance then zeroes the force and ramps
    # in again, as it should. Each such drop must be one guidance counted as stale inputs
    # (besides the kill), not a force lost while its inputs were fresh.
    until_end = [f for t, f in resumed if t_on + t < targets_end - 0.05]
    drops = sum(1 for a, b in zip(until_end, until_end[1:]) if a > ZERO_FORCE >= b)
    assert outages >= 1 + drops, (outages, drops)
