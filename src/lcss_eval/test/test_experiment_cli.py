"""skill_experiment fails loudly: non-zero exit naming the stage and the reason."""

import itertools
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from haptic_teleop.graph import GraphError, GraphTimeout, param_arg
from lcss_eval.experiment import (
    Experiment,
    checked_window,
    guidance_params,
    haptic_loop_priority,
    loop_priorities,
    parse_args,
    read_recorded,
    timing_params,
)

#: What a lost trial's note says of the machine's load (what the runner's own CPU makes vary).
LOAD = re.compile(r'; the graph used [0-9.]+ of [0-9]+ cores over [0-9.]+ s( \([^)]*\))?')


def test_arguments_and_parameter_rendering():
    args = parse_args(['--letters', '3', 'b', '--learners', 'svr', '--quick'])
    assert args.letters == ['3', 'b'] and args.learners == ['svr'] and args.quick
    assert args.rt_priority == 40 and parse_args(['--rt-priority', '0']).rt_priority == 0
    # learning over trials: 3 guided trials in the main job, 1 in a quick run, 0 for none
    assert args.training_trials == 1 and parse_args([]).training_trials == 3
    assert parse_args(['--quick', '--training-trials', '0']).training_trials == 0
    for bad in (['--letters', 'Q'], ['--rt-priority', '99'], ['--training-trials', '-1']):
        with pytest.raises(SystemExit):
            parse_args(bad)
    # guidance's servo thread runs above the rest of the haptic loop, or not real-time at all
    assert guidance_params(40)['servo_priority'] == 50
    assert guidance_params(0)['servo_priority'] == 0
    # the guided trials' centre waits for a lagging novice; the learning's is time-indexed
    assert (guidance_params()['timing_gain'], guidance_params()['max_lag']) == (5.0, 0.1)
    assert timing_params(training=True) == {'timing_gain': 0.0, 'max_lag': 0.0}
    assert guidance_params()['integral_gain'] == 3500.0
    # the field that bears the loop's delay: 5 N s/m, the pose taken as it arrives
    assert (guidance_params()['damping'], guidance_params()['pose_extrapolation']) == (5.0, 0.0)


def test_the_report_says_how_the_haptic_loop_was_scheduled():
    priority, note = haptic_loop_priority(40, permitted=lambda p: True)
    assert priority == 40 and 'SCHED_FIFO 40' in note and 'under 50' in note
    assert 'below them arm_sim 30, skill_learner 30, skill_experiment 25, bag_recorder 20.' \
        in note
    assert loop_priorities(40) == {'arm_sim_node': 30, 'skill_learner_node': 30,
                                   'skill_experiment': 25, 'bag_recorder_node': 20}
    assert loop_priorities(5) == dict.fromkeys(loop_priorities(40), 1)
    assert loop_priorities(0) == {}
    # the servo thread's 50 is what must be allowed (RLIMIT_RTPRIO 45 allows 40, not 50)
    priority, note = haptic_loop_priority(40, permitted=lambda p: p <= 45)
    assert priority == 0 and 'SCHED_FIFO 50 was refused' in note and 'normal scheduling' in note
    priority, note = haptic_loop_priority(0, permitted=lambda p: True)
    assert priority == 0 and 'normal scheduling' in note
    assert param_arg('bag_paths', ['a b', "c'd"]) == 'bag_paths:=["a b", "c\'d"]'
    assert param_arg('use_time', False) == 'use_time:=false'
    assert param_arg('rate', 1.0) == 'rate:=1.0'


@pytest.mark.ros
def test_missing_demo_bags_fail_the_replay_stage(tmp_path):
    (tmp_path / 'out' / 'figures').mkdir(parents=True)  # an earlier run's report
    for name in ('report.json', 'report.md', 'figures/letter_3.png'):
        (tmp_path / 'out' / name).write_text('earlier')
    done = subprocess.run(
        [sys.executable, '-m', 'lcss_eval.experiment', '--letters', '3', '--quick',
         '--bags', str(tmp_path / 'no_bags'), '--out', str(tmp_path / 'out')],
        capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL)
    assert done.returncode == 1, done.stdout + done.stderr
    assert 'FAILED: stage "\'3\': replay the expert demos through mapper and arm" failed' \
        in done.stdout
    assert 'no such trajectory file or bag' in done.stdout
    # no letter finished: no report, and the earlier one went with the data it scored
    assert not any((tmp_path / 'out' / name).exists()
                   for name in ('report.json', 'report.md', 'figures'))
    logs = {p.name for p in (tmp_path / 'out' / 'logs').iterdir()}
    assert {'arm_sim_node.log', 'skill_learner_node.log'} <= logs


class StubGraph:
    """Records the calls an Experiment makes to run and to clean up a lost trial."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def call(self, srv_type, service: str):
        self.calls.append(('call', service))

    def stop(self, exe: str):
        self.calls.append(('stop', exe))

    def trigger(self, service: str):
        self.calls.append(('trigger', service))

    def set_params(self, node: str, params: dict):
        self.calls.append(('set_params', node))

    def cpu_seconds(self) -> dict[str, float]:
        return {}


def test_a_lost_trial_is_cleaned_up_noted_and_repeated(tmp_path, monkeypatch):
    from lcss_eval.experiment import (
        SKILL_ATTEMPTS,
        MessagesLost,
        RecordingLate,
        SkillLost,
    )

    pauses = []
    monkeypatch.setattr('lcss_eval.experiment.time.sleep', pauses.append)
    run = Experiment(parse_args(['--letters', '3', '--out', str(tmp_path)]))
    run.graph = StubGraph()
    outcomes = [RecordingLate('the recorder heard the device 1.20 s after the writing onset'),
                SkillLost('stale arm status'), 'scores']
    assert SKILL_ATTEMPTS == 8

    def trial():
        outcome = outcomes.pop(0)
        if isinstance(outcome, Exception):
            raise outcome
        return outcome

    assert run.retrying("'3' novice_unguided", trial) == 'scores'
    assert run.graph.calls == [('trigger', '/skill_learner/stop'), ('call', '/bag_recorder/stop'),
                               ('stop', 'omni_device_node')] * 2
    notes = run.report['notes'][-2:]
    # each note says how loaded the machine was meanwhile
    assert re.search(r'1\.20 s after the writing onset; the graph used [0-9.]+ of \d+ cores'
                     r'.*; attempt 2 of', notes[0])
    assert LOAD.sub('', notes[1]).endswith(f'stale arm status; attempt 3 of {SKILL_ATTEMPTS}')

    # a recording that lost messages of a 100 Hz stream (an overloaded machine)
    outcomes.extend([MessagesLost('3_novice_guided_svr holds /skill/target at 34 Hz'), 'again'])
    assert run.retrying("'3' novice_guided_svr", trial) == 'again'
    assert f'at 34 Hz; attempt 2 of {SKILL_ATTEMPTS}' in LOAD.sub('', run.report['notes'][-1])

    def always_late():
        raise RecordingLate('late')

    with pytest.raises(RecordingLate):
        run.retrying('again', always_late)
    # each trial's next attempt after a pause that doubles up to 16 s: a host stalls in bursts
    assert pauses == [1, 2] + [1] + [1, 2, 4, 8, 16, 16, 16]

    # a node that did not answer in time (starved on a stalled host) is waited for as well,
    # but a node that died fails the stage at once
    outcomes.extend([GraphTimeout('timed out after 60 s waiting for the response of '
                                  '/bag_recorder/set_parameters'), 'answered',
                     GraphError('node bag_recorder_node exited with status 1'), 'never'])
    run.graph.calls.clear()
    assert run.retrying("'3' novice_unguided", trial) == 'answered'
    assert run.graph.calls == [('trigger', '/skill_learner/stop'), ('call', '/bag_recorder/stop'),
                               ('stop', 'omni_device_node')]
    assert re.search(f'/bag_recorder/set_parameters; .*; attempt 2 of {SKILL_ATTEMPTS}$',
                     run.report['notes'][-1])
    with pytest.raises(GraphError, match='exited'):
        run.retrying("'3' novice_unguided", trial)
    assert outcomes == ['never']


class StubDevice(StubGraph):
    """A stub graph whose novice device counts its lessons and forgets, as omni_device does."""

    def __init__(self) -> None:
        super().__init__()
        self.lessons = self.before = 0

    def trigger(self, service: str) -> dict:
        super().trigger(service)
        if service != '/omni_device/forget':
            return {}
        forgot, self.lessons = self.lessons != self.before, self.before
        return {'forgot': forgot, 'trials_learned': self.lessons}


def test_a_lost_trial_of_a_training_session_is_forgotten_and_repeated_alone(tmp_path,
                                                                         monkeypatch):
    from lcss_eval.experiment import MessagesLost, SkillLost

    monkeypatch.setattr('lcss_eval.experiment.time.sleep', lambda seconds: None)
    run = Experiment(parse_args(['--letters', '3', '--training-trials', '2',
                                 '--out', str(tmp_path)]))
    run.graph = device = StubDevice()
    monkeypatch.setattr(run, 'start_novice_device',
                        lambda letter, rate: device.calls.append(('start', letter, rate)))
    # per trial, each attempt: whether the novice learned from it, and how it was lost
    outcomes = {'novice_training_1_guided': [(True, MessagesLost('/skill/target at 34 Hz')),
                                             (True, None)],
                'novice_training_1_unguided': [(True, None), (False, None)],
                'novice_training_2_guided': [(False, None), (True, SkillLost('stale arm')),
                                             (True, None)],
                'novice_training_2_unguided': [(False, None)]}
    tried = []

    def novice_trial(letter, role, expert, learner, start, limit, fresh=True):
        assert not fresh and (learner is None) == role.endswith('_unguided')
        tried.append(role)
        learned, lost = outcomes[role].pop(0)
        device.before = device.lessons
        device.lessons += learned
        if lost is not None:
            raise lost
        return {'lcss_5': 0.9, 'learned': learned, 'trials_learned': device.before}

    monkeypatch.setattr(run, 'novice_trial', novice_trial)
    session = run.training_session('3', tmp_path / 'expert.npz', 'svr', None, 5.0)
    assert tried == ['novice_training_1_guided'] * 2 + ['novice_training_1_unguided'] * 2 \
        + ['novice_training_2_guided'] * 3 + ['novice_training_2_unguided']
    assert [(trial['guided']['trials_learned'], trial['unguided_after']['trials_learned'])
            for trial in session['trials']] == [(0, 1), (1, 2)]
    # one device throughout, but a fresh one for a first trial: a lost trial ends on it and
    # is forgotten
    forget = [('trigger', '/skill_learner/stop'), ('call', '/bag_recorder/stop'),
              ('trigger', '/omni_device/stop'), ('trigger', '/omni_device/forget')]
    fresh = [('stop', 'omni_device_node'), ('start', '3', 0.5)]
    assert device.calls == [('set_params', 'guidance'), fresh[1]] + forget + fresh \
        + forget * 3 + [('stop', 'omni_device_node')]
    notes = [LOAD.sub('', note) for note in run.report['notes'] if 'attempt' in note]
    assert notes == [
        "'3' novice_training_1_guided: /skill/target at 34 Hz; a fresh novice repeats it; "
        'attempt 2 of 8',
        "'3' novice_training_1_unguided: the novice learned from the unguided writing; the "
        'novice forgot what it taught; attempt 2 of 8',
        "'3' novice_training_2_guided: the novice learned nothing from the guided writing; "
        'it had taught the novice nothing; attempt 2 of 8',
        "'3' novice_training_2_guided: stale arm; the novice forgot what it taught; attempt 3 "
        'of 8']

    # a trial lost in every attempt fails the session; a novice that kept a lesson it should
    # not have (or lost one) fails it at once
    outcomes['novice_training_1_guided'] = [(True, MessagesLost('lost'))] * 8
    with pytest.raises(MessagesLost):
        run.training_session('3', tmp_path / 'expert.npz', 'svr', None, 5.0)
    assert tried.count('novice_training_1_guided') == 2 + 8
    device.lessons = 1
    outcomes['novice_training_1_guided'] = [(True, None)]
    with pytest.raises(GraphError, match='had learned from 1 trials, not 0'):
        run.training_session('3', tmp_path / 'expert.npz', 'svr', None, 5.0)


def test_a_saved_trajectory_keeps_its_rests_so_the_score_drops_them_once(tmp_path):
    from lcss_eval.metrics import score, trim_rest
    from lcss_eval.trajectory_io import save_npz

    # a rest, a stroke, then a slow settle (6 mm/s, above the 5 mm/s rest) cut by the window
    t = np.arange(0.0, 2.0, 0.002)
    x = np.where(t < 0.5, 0.0, 0.015 * (1.0 - np.cos(np.pi * np.clip(t - 0.5, 0.0, 1.0))))
    xyz = np.column_stack([x, np.zeros_like(x), -0.006 * np.clip(t - 1.5, 0.0, None)])
    recorded = tmp_path / 'recorded.npz'
    save_npz(recorded, t + 100.0, xyz)
    run = Experiment(parse_args(['--letters', '3', '--out', str(tmp_path / 'out')]))
    path = run.save('3', 'robot_svr', checked_window(read_recorded(recorded), (100.2, 101.65)))
    with np.load(path, allow_pickle=False) as saved:
        written = (saved['t'], saved['xyz'])
    inside = (t >= 0.2 - 1e-9) & (t <= 1.65 + 1e-9)
    assert len(written[0]) == inside.sum() and written[0][0] == 0.0
    np.testing.assert_allclose(written[1], xyz[inside])
    # Trimmed again, a trimmed trajectory loses its slow end (the smoothing meets a new edge),
    # so a file saved trimmed, as before, scored lower than its recording.
    once = trim_rest(*written)
    assert once[0][-1] > trim_rest(*once)[0][-1] + 0.05
    assert score((t, xyz), written)['lcss_5'] > score((t, xyz), once)['lcss_5']


def test_a_recording_that_lost_messages_is_told_from_a_whole_one():
    from lcss_eval.experiment import DEVICE_MAX_GAP_S, MessagesLost, check_stream

    t = np.arange(300) * 0.01 + 5.0  # 3 s of a 100 Hz stream
    check_stream(t, -np.inf, 'whole')
    check_stream(t, 4.95, 'whole, its window began 50 ms before its first sample')
    check_stream(np.delete(t, np.arange(10, 300, 20)), -np.inf, 'a twentieth lost: 95 Hz')
    for stamps, begin, limit in ((t[::3], -np.inf, '33 Hz'),
                                 # a sixth lost in gaps of 20 ms, each within the stale timeout
                                 (np.delete(t, np.arange(10, 300, 6)), -np.inf, '84 Hz'),
                                 (np.delete(t, np.s_[100:112]), -np.inf, 'gaps up to 130 ms'),
                                 (t[20:], 5.0, 'gaps up to 200 ms'),  # its head lost
                                 (t[:1], -np.inf, '1 samples')):
        with pytest.raises(MessagesLost, match=limit):
            check_stream(stamps, begin, 'lost')
    # the recording must reach the stream's last message sent (its tail lost: a stalled
    # recorder, while the skill streamed on)
    check_stream(t, -np.inf, 'whole to its last message', sent_until=t[-1])
    with pytest.raises(MessagesLost, match='gaps up to 780 ms'):
        check_stream(t[:-78], -np.inf, 'its tail lost', sent_until=t[-1])
    device = np.arange(1500) * 0.002 + 5.0  # 3 s of the simulated device's 500 Hz poses
    check_stream(device, 5.0, 'whole device stream', DEVICE_MAX_GAP_S)
    behind = np.delete(device, np.s_[700:742])  # its hand fell 84 ms behind real time
    check_stream(behind, 5.0, 'a 100 Hz stream could lose that')
    with pytest.raises(MessagesLost, match='gaps up to 86 ms .limits 90 Hz, 20 ms.'):
        check_stream(behind, 5.0, 'lost', DEVICE_MAX_GAP_S)


def test_the_stamps_of_a_recorded_force_stream_within_a_window(tmp_path):
    from haptic_teleop import bag_io
    from lcss_eval.experiment import MessagesLost, check_stream, stamps_within

    kind, types = 'geometry_msgs/msg/WrenchStamped', bag_io.TYPESTORE.types
    zero = types['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0)
    # the field's force at the device's 500 Hz: a 44 ms hole (the device holds the last
    # force), then one of 120 ms (the force went stale: the hand was unguided)
    stamps = np.delete(np.arange(1500) * 0.002 + 5.0, np.r_[600:621, 1000:1059])
    records = []
    for t_ns in np.round(stamps * 1e9).astype(int):
        stamp = types['builtin_interfaces/msg/Time'](sec=int(t_ns // 10**9),
                                                     nanosec=int(t_ns % 10**9))
        msg = types[kind](header=types['std_msgs/msg/Header'](stamp=stamp, frame_id='omni'),
                          wrench=types['geometry_msgs/msg/Wrench'](force=zero, torque=zero))
        records.append(bag_io.Record('/omni/force', kind, int(t_ns), bag_io.serialize(msg, kind)))
    bag_io.write_bag(tmp_path / 'forces', records)
    assert bag_io.read_stamps(tmp_path / 'forces', ['/omni/pose'])['/omni/pose'].size == 0
    held = stamps_within(tmp_path / 'forces', '/omni/force', (5.0, 6.9))
    np.testing.assert_allclose(held, stamps[stamps <= 6.9], atol=1e-9)
    check_stream(held, 5.0, 'a held force')
    unguided = stamps_within(tmp_path / 'forces', '/omni/force', (5.0, 7.5))
    with pytest.raises(MessagesLost, match='/omni/force at 4.. Hz with gaps up to 120 ms'):
        check_stream(unguided, 5.0, 'forces: /omni/force')


def test_a_failed_run_writes_what_it_finished_marked_incomplete(tmp_path, monkeypatch, capsys):
    run = Experiment(parse_args(['--letters', '3', 'b', '--out', str(tmp_path)]))
    scores = {'lcss_5': 0.95, 'lcss_2_5': 0.9, 'dtw': 0.001, 'frechet': 0.002,
              'endpoint_error_m': 0.0005, 'duration_s': 2.6}
    finished = {'expert': {'demos': 1, 'duration_s': 2.6, 'raw_bytes': 40960},
                'learners': {'svr': dict(scores, train_s=3.0, model_bytes=14336)}}

    def run_letter(letter: str) -> None:
        if letter == 'b':  # its expert recorded, its first training failed
            run.report['letters']['b'] = {'expert': finished['expert'], 'learners': {}}
            with run.progress("'b': train"):
                raise GraphError('skill_learner_node exited')
        run.report['letters'][letter] = finished

    monkeypatch.setattr(run, 'start_graph', lambda: None)
    monkeypatch.setattr(run, 'run_letter', run_letter)
    assert run.run() == 1
    said = capsys.readouterr().out
    assert 'FAILED: stage "\'b\': train" failed: GraphError: skill_learner_node exited' in said
    assert 'wrote the partial report (letters 3, b)' in said
    report = json.loads((tmp_path / 'report.json').read_text())
    assert list(report['letters']) == ['3', 'b'] and report['letters']['3'] == finished
    assert report['failed'].endswith('GraphError: skill_learner_node exited')
    markdown = (tmp_path / 'report.md').read_text()
    assert ('**Incomplete: the run failed** (stage "\'b\': train" failed: GraphError: '
            'skill_learner_node exited); this report holds only what it finished.') in markdown
    assert '| 3 | n/a | 2 | 14.0 | 17 | 40.0 | 27 |' in markdown  # Table I: the SVR finished
    assert '| b | n/a | 4 | n/a | 14 | 40.0 | 22 |' in markdown  # no model yet

    # a run that failed before any letter's expert recording writes no report
    (tmp_path / 'report.json').unlink()
    run = Experiment(parse_args(['--letters', '3', '--out', str(tmp_path)]))

    def replay_failed(letter: str) -> None:
        with run.progress(f"'{letter}': replay the expert demos through mapper and arm"):
            raise GraphError('bag_player_node exited')

    monkeypatch.setattr(run, 'start_graph', lambda: None)
    monkeypatch.setattr(run, 'run_letter', replay_failed)
    assert run.run() == 1 and not (tmp_path / 'report.json').exists()


class StubArm:
    """A client node and an arm: /arm/cmd_vel moves the pose that /arm/ee_pose delivers.

    Each command moves the pen for 10 ms and delivers its new pose to every pose subscriber;
    a new subscriber gets the current pose at once, as a running arm's next status.
    """

    def __init__(self, pose) -> None:
        self.pose = np.asarray(pose, dtype=float)
        self.subscriptions: dict[int, tuple[str, object]] = {}
        self.commands: list = []
        self._handles = itertools.count()

    def create_subscription(self, msg_type, topic: str, callback, qos) -> int:
        handle = next(self._handles)
        self.subscriptions[handle] = (topic, callback)
        if topic == '/arm/ee_pose':
            self._deliver()
        return handle

    def destroy_subscription(self, handle: int) -> None:
        del self.subscriptions[handle]

    def create_publisher(self, msg_type, topic: str, qos):
        assert topic == '/arm/cmd_vel'
        return self

    def get_clock(self):
        from rclpy.clock import Clock

        return Clock()

    def publish(self, msg) -> None:
        v = msg.twist.linear
        self.commands.append((v.x, v.y, v.z))
        self.pose = self.pose + 0.01 * np.array([v.x, v.y, v.z])
        self._deliver()

    def pose_subscribers(self) -> int:
        return sum(topic == '/arm/ee_pose' for topic, _ in self.subscriptions.values())

    def _deliver(self) -> None:
        from geometry_msgs.msg import PoseStamped

        msg = PoseStamped()
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = map(float, self.pose)
        for topic, callback in list(self.subscriptions.values()):
            if topic == '/arm/ee_pose':
                callback(msg)


def test_the_runner_hears_the_arm_pose_only_while_it_moves_the_arm(monkeypatch):
    from haptic_teleop.graph import Graph
    from lcss_eval import experiment
    from lcss_eval.experiment import MOVE_TOL, Topics

    monkeypatch.setattr(experiment.time, 'sleep', lambda seconds: None)
    arm = StubArm([0.30, 0.0, 0.05])
    graph = type('ArmGraph', (), {'node': arm, 'check_alive': lambda self: None,
                                  'wait': Graph.wait})()
    topics = Topics(graph)
    assert arm.pose_subscribers() == 0
    target = np.array([0.29, 0.01, 0.04])
    topics.move_to(target)
    assert np.linalg.norm(arm.pose - target) < MOVE_TOL
    assert arm.commands[-1] == (0.0, 0.0, 0.0)  # the arm is left with a halt
    assert arm.pose_subscribers() == 0
    assert len(arm.subscriptions) == len(Topics.STATE_TOPICS)
    # an arm that cannot get there: the runner gives up, halts it and stops listening
    arm.commands.clear()
    with pytest.raises(GraphTimeout, match='arm did not reach'):
        topics.move_to(np.array([0.5, 0.0, 0.04]), timeout=0.0)
    assert arm.commands[-1] == (0.0, 0.0, 0.0)
    assert arm.pose_subscribers() == 0


def test_a_load_is_the_cores_each_process_used_busiest_first():
    from lcss_eval.experiment import load_between

    before = {'omni_device_node': 1.0, 'guidance_node': 2.0, 'bag_recorder_node': 0.5}
    after = {'omni_device_node': 2.5, 'guidance_node': 3.0, 'bag_recorder_node': 0.5,
             'skill_learner_node': 0.4}  # started meanwhile
    load = load_between(before, after, 2.0)
    assert load.cores == {'omni_device': 0.75, 'guidance': 0.5, 'skill_learner': 0.2}
    assert list(load.cores) == ['omni_device', 'guidance', 'skill_learner']
    cpus = len(os.sched_getaffinity(0))
    assert load.describe() == (f'the graph used 1.45 of {cpus} cores over 2.0 s '
                               '(omni_device 0.75, guidance 0.50, skill_learner 0.20)')
    assert load_between(after, after, 1.0).describe() == (f'the graph used 0.00 of {cpus} '
                                                          'cores over 1.0 s')


def test_the_runner_measures_the_nodes_and_itself(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from lcss_eval import experiment

    run = Experiment(parse_args(['--letters', '3', '--out', str(tmp_path)]))
    used = {'guidance_node': 2.0}
    run.graph = type('LoadedGraph', (), {'cpu_seconds': lambda self: dict(used)})()
    runner = SimpleNamespace(ru_utime=3.0, ru_stime=1.0)
    monkeypatch.setattr(experiment.resource, 'getrusage', lambda who: runner)
    clock = iter([100.0, 104.0])
    monkeypatch.setattr(experiment.time, 'monotonic', lambda: next(clock))
    mark = run.cpu_mark()
    used['guidance_node'] = 4.0
    runner.ru_utime = 3.4
    load = run.load_since(mark)
    assert load.seconds == 4.0
    assert load.cores == {'guidance': 0.5, 'skill_experiment': 0.1}
