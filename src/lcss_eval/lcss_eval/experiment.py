"""``skill_experiment``: the paper's whole experiment through the real node graph, headless.

Every node runs as its own process in a private ROS domain (:mod:`lcss_eval.graph`). For each
letter: the shipped expert bags are replayed (bag_player -> /omni/pose -> workspace_mapper ->
arm_sim) and the arm's motion is recorded by bag_recorder as this run's expert demos; the
learners are trained on those bags through skill_learner's ~/train (with and without the time
input); the arm writes the letter with each learner (skill_learner ~/start, recorded); the
simulated novice (omni_device hand=novice) writes it unguided and guided by the learned skill
(guidance_node mode=active), then learns over trials: a novice device with ``learning_rate``
alternates guided trials, after each of which its plan moves toward what it felt, with
unguided ones (``--training-trials``); lcss_evaluator's ~/evaluate scores every recording
against the expert. Then out/report.json, out/report.md, out/figures/ and out/trajectories/
are written and Tables I-III are printed beside the paper's numbers. Any dead node or failed
stage stops the run with a non-zero exit and says which stage failed and why; the report of
what it finished is still written, marked incomplete (:meth:`Experiment.write_partial_report`).
"""

from __future__ import annotations

import argparse
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import resource
import shutil
import sys
import threading
import time
from typing import Any, NamedTuple, TypeVar

import numpy as np

from guidance.novice_trial import GUIDED_LEAD_OUT_S
from haptic_teleop.bag_io import read_stamps
from haptic_teleop.graph import (
    SERVO_PRIORITY_ABOVE,
    Graph,
    GraphError,
    GraphTimeout,
    rt_permitted,
    set_process_priority,
)
from lcss_eval import report as rep
from lcss_eval.trajectory_io import load_as_scored, load_trajectory, save_npz

#: The shipped bags of the repository (src/lcss_eval/lcss_eval/ -> repository root).
REPO_BAGS = Path(__file__).resolve().parents[3] / 'bags'
#: The shipped expert demos per letter (directory names under bags/).
DEMOS = {'3': ['expert_3_1'], 'b': ['expert_b_1', 'expert_b_2'],
         'ML': ['expert_ML_1', 'expert_ML_2']}
#: What bag_recorder records in the bags of a run: the arm's status and commands, the device
#: pose and force, the skill's targets. Not /omni/twist and /omni/pen_down, which no score
#: reads: at the novice device's 500 Hz they would double the recorder's load on the two cores
#: the haptic loop needs.
RECORD_TOPICS = ['/arm/ee_pose', '/arm/ee_twist', '/arm/pen_contact', '/arm/cmd_vel',
                 '/omni/pose', '/omni/force', '/skill/target']
#: ... and in the novice trials, where the recorder leaves the arm's streams (400 messages a
#: second that no novice score reads): the device's pose and force, the guiding skill's path.
NOVICE_RECORD_TOPICS = ['/omni/pose', '/omni/force', '/skill/target']
SCORE_KEYS = ('lcss_5', 'lcss_2_5', 'dtw', 'frechet', 'endpoint_error_m')
#: /skill/state values after which a started skill has ended.
SKILL_ENDED = {'finished', 'idle', 'error'}
NOVICE_SEED = 1
#: The simulated device of the novice trials: writing on a virtual paper, pose streamed at
#: 500 Hz (as Omni drivers do) so the guidance loop over DDS is not a 100 Hz sampled one.
DEVICE_RATE_HZ = 500.0
NOVICE_DEVICE = {'hand': 'novice', 'seed': NOVICE_SEED, 'writing_surface': True,
                 'publish_rate': DEVICE_RATE_HZ}
#: SCHED_FIFO priority of the novice trials' haptic loop (omni_device and guidance): on two
#: shared cores the graph's other nodes delayed the guidance force by up to 20 ms under normal
#: scheduling, and the guided hand fell into bursts of oscillation. Lab machines run the
#: device driver's servo thread real-time; ours gets :data:`SERVO_PRIORITY_ABOVE` more.
HAPTIC_PRIORITY = 40
RUNNER = 'skill_experiment'
#: In the novice trials the rest of the loop runs under SCHED_FIFO this far below the haptic
#: loop: the 100 Hz chain (arm_sim's tick and the learner's answer to it), this runner (it
#: starts a guiding skill at the hand's writing onset), then the recorder, which buffers. At
#: normal priority they got what the haptic loop left of two cores: on a slowed host the arm
#: status stalled for over 100 ms (the learner gave the skill up), the recorder lost messages,
#: and a guiding skill started 0.18 s after the onset. Raised for the novice trials only: the
#: learner's training (worker processes inherit the policy) runs at normal priority.
BELOW_HAPTIC_LOOP = {'arm_sim_node': 10, 'skill_learner_node': 10, RUNNER: 15,
                     'bag_recorder_node': 20}
#: Learning over trials: guided trials of the training session (each followed by an unguided
#: one), and how far the novice's plan moves toward what it felt after each (omni_device's
#: learning_rate; guidance.novice_trial.training_session's alpha).
TRAINING_TRIALS, TRAINING_RATE = 3, 0.5
#: Seconds the guiding skill holds the expert's start before it moves, in the novice's rest
#: before its writing onset (0.42 s): the field leads the hand to the start first. Without it
#: the guided hand began where it remembered the start, 3 mm off the expert's on 'b', and the
#: first 5-10 samples of the letter went unmatched (1.9-3.7 % of its LCSS). After the motion
#: it holds the letter's end for guidance.novice_trial.GUIDED_LEAD_OUT_S (0.1 s), which the pure
#: loop shares.
GUIDED_LEAD_IN_S = 0.3
#: ... started this late (s) into its lead-in, the trial is repeated (:class:`GuidanceLate`):
#: the hand's rest is 0.12 s longer than the lead-in.
LEAD_IN_SLACK_S = 0.05
#: A /skill/target this far (m) from the held start is the skill's motion (the held targets
#: are the resting arm's pose, still to a few um).
HELD_TOL_M = 1e-5
#: Rest recorded before each motion starts (trimmed later): the recorder is surely running.
RECORD_LEAD_S = 0.5
#: The recorder's segment (s): longer than any trial, so a trial's bag is finished once, after
#: its streams end, and the recorder, lowest in the real-time loop, does no file work while
#: a trial's streams run (a finish takes 26-38 ms, scripts/bench_bag_writer.py). In one main
#: job with 2 s segments the recorder of each of the four lost trials stopped receiving for
#: 0.2-0.7 s around its first segment's end; that the finish caused it is not shown (the next
#: main job, on a host whose steal time rose, lost all attempts of a training session anyway).
#: A killed recorder loses the trial either way.
RECORD_SEGMENT_S = 60.0
#: Attempts of a trial that was lost (:class:`TrialLost`: a stale arm status, lost messages):
#: on a host that slowed 1.5-2 times up to half the guided trials were, and a fresh-clone CI
#: run lost all 5 attempts of one.
SKILL_ATTEMPTS = 8
#: Pause (s) before a lost trial's second attempt, doubled before each next one up to
#: :data:`RETRY_PAUSE_MAX_S`: a host stalls in bursts (a main job lost all 8 attempts of a
#: trial, 12 s apart, to stalls of up to 2 s), so the attempts spread over a minute more.
RETRY_PAUSE_S = 1.0
RETRY_PAUSE_MAX_S = 16.0
#: A recorded 100 Hz stream below this mean rate lost messages (over a tenth of them): the
#: trial is repeated, a stage fails. Of 216 robot and guided trials accepted in eight main jobs
#: on a stalling host one streamed its skill at 81.6 Hz (17 gaps of 20-53 ms, the skill's time
#: jumping on at each): its guided 'b' wrote 83.1 %, the other trials of the session 97.5-97.8 %;
#: the others streamed at 95.0 Hz and more, 99.3 Hz and more but four.
MIN_RATE_HZ = 90.0
#: ... as did one with a longer gap, within or at the head of the scored window (s): the
#: graph's stale timeout. With the head of a letter missing, its time base is shifted.
MAX_GAP_S = 0.1
#: ... and a novice trial's /omni/pose with a gap longer than this (s). The simulated device
#: delivers a pose per 2 ms of device time and catches up on a stall of up to 0.25 s, so a gap
#: in its stamps means its hand fell behind real time or messages were lost: the recorded
#: writing is stretched in time. The 81 novice recordings of three main jobs kept gaps of
#: 2.4-3.8 ms but one, 85 ms, whose unguided 'b' was scored 61.7 % against 69.7-71.3 % in the
#: two others. (A guided trial's /omni/force keeps the stale timeout: the device holds a force
#: until it is stale, as the real driver holds its last, and then lets the hand go unguided.)
DEVICE_MAX_GAP_S = 0.02
NOTES = [
    "The expert of each letter is this run's recording of the arm (/arm/ee_pose) while the "
    "shipped demo's /omni/pose and /omni/twist were replayed through workspace_mapper; "
    'letters with two demos train on both and are scored against the first.',
    'Novice trajectories are /omni/pose mapped into the arm frame with the workspace map.',
    "raw data (Table I) = the demos' arm status as the learners read it: t, position and "
    'velocity as 7 float64 per /arm/ee_pose sample.',
]
NODES = ['arm_sim_node', 'workspace_mapper_node', 'bag_recorder_node', 'bag_player_node',
         'skill_learner_node', 'lcss_evaluator_node', 'omni_device_node', 'guidance_node']
#: Positioning the arm at a start point before a replay or a skill: gain (1/s), speed cap
#: (m/s) and tolerance (m; at 1 mm the replays of one demo began up to 0.8 mm apart).
MOVE_GAIN, MOVE_SPEED, MOVE_TOL = 4.0, 0.08, 0.0002


#: What a trial returns (its scores).
Scores = TypeVar('Scores')
#: A moment (time.monotonic()) and the CPU seconds each process had used by then.
CpuMark = tuple[float, dict[str, float]]


class StageError(RuntimeError):
    """A stage of the experiment failed."""


class SkillRun(NamedTuple):
    """A skill streamed by skill_learner (:meth:`Experiment.run_skill`)."""

    duration_s: float
    #: Whether it ended (finished, left its region, or stopped), not at the time limit.
    ended: bool
    #: Stamp (s) of its last /skill/target (-inf if unknown: it was stopped at the limit).
    last_target_s: float


class Recorded(NamedTuple):
    """A pose topic's samples as recorded in a trial's bag: stamps (s) and positions (m)."""

    t: np.ndarray
    xyz: np.ndarray
    bag: Path
    topic: str


class TrialLost(GraphError):
    """A trial was not measured as run: it is repeated (:meth:`Experiment.retrying`)."""


class SkillLost(TrialLost):
    """The learner refused or stopped a skill: the arm status went stale, or its stream stalled."""


class RecordingLate(TrialLost):
    """The recorder heard the novice's new device only after its writing had begun."""


class GuidanceLate(TrialLost):
    """The guiding skill could not start its lead-in before the hand's writing onset."""


class MessagesLost(TrialLost):
    """A trial's recording lost messages of a 100 Hz stream (an overloaded machine)."""


class LessonLost(TrialLost):
    """A learning novice learned from an unguided trial, or not from a guided one."""


@dataclass
class Progress:
    """Stage lines with the elapsed time since the start of the run."""

    start: float = field(default_factory=time.monotonic)
    stage: str = 'start-up'

    def say(self, text: str) -> None:
        """Print one progress line."""
        print(f'[{time.monotonic() - self.start:7.1f} s] {text}', flush=True)

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        """Run one named stage; any error becomes a StageError naming it."""
        self.stage = name
        began = time.monotonic()
        self.say(f'{name} ...')
        try:
            yield
        except StageError:
            raise
        except Exception as error:
            raise StageError(f'stage "{name}" failed: {type(error).__name__}: {error}') from error
        self.say(f'{name} done ({time.monotonic() - began:.1f} s)')


class Topics:
    """Client-side subscriptions: the nodes' latched JSON states, the arm pose while it moves."""

    STATE_TOPICS = ('/skill/state', '/bag_player/state', '/omni/state')

    def __init__(self, graph: Graph) -> None:
        from geometry_msgs.msg import TwistStamped
        from std_msgs.msg import String

        from haptic_teleop.ros_util import LATCHED_QOS, STREAM_QOS

        self.graph = graph
        self._lock = threading.Lock()
        self._states: dict[str, tuple[int, dict]] = {t: (0, {}) for t in self.STATE_TOPICS}
        self._twist_type = TwistStamped
        node = graph.node
        for topic in self.STATE_TOPICS:
            node.create_subscription(String, topic, lambda m, t=topic: self._on_state(t, m),
                                     LATCHED_QOS)
        self.cmd_pub = node.create_publisher(TwistStamped, '/arm/cmd_vel', STREAM_QOS)

    @contextmanager
    def _subscribed(self, msg_type: type, topic: str,
                    callback: Callable[[Any], None]) -> Iterator[None]:
        """Keep a stream subscription of this client only while the context lasts.

        The runner's node spins on the SingleThreadedExecutor, which rebuilds its wait set in
        Python on each message: the 100 Hz arm pose, once kept for the whole run, took the
        runner from 0.05-0.09 to 0.21 of a core in a guided trial, on the 2 cores its haptic
        loop needs (the 500 Hz device pose would take more).
        """
        from haptic_teleop.ros_util import STREAM_QOS

        node = self.graph.node
        sub = node.create_subscription(msg_type, topic, callback, STREAM_QOS)
        try:
            yield
        finally:
            node.destroy_subscription(sub)

    def wait_device_poses(self, count: int, timeout: float) -> None:
        """Wait until ``count`` /omni/pose messages of the running device reach this client."""
        from geometry_msgs.msg import PoseStamped

        received = []
        with self._subscribed(PoseStamped, '/omni/pose', lambda msg: received.append(None)):
            self.graph.wait(lambda: len(received) >= count, timeout,
                            "the new omni_device's /omni/pose")

    def _on_state(self, topic: str, msg) -> None:
        try:
            state = json.loads(msg.data)
        except ValueError:
            return
        with self._lock:
            self._states[topic] = (self._states[topic][0] + 1, state)

    def state(self, topic: str) -> tuple[int, dict]:
        """Return (messages received so far, latest state) of a JSON state topic."""
        with self._lock:
            return self._states[topic]

    def wait_state(self, topic: str, after: int, done: set[str], timeout: float) -> dict:
        """Wait for a state in ``done`` received after message number ``after``."""
        def reached() -> bool:
            seq, state = self.state(topic)
            return seq > after and state.get('state') in done

        self.graph.wait(reached, timeout, f'{topic} to become {"/".join(sorted(done))}')
        return self.state(topic)[1]

    def move_to(self, target: np.ndarray, timeout: float = 30.0) -> None:
        """Drive the arm to ``target`` (arm_base) with a proportional /arm/cmd_vel stream."""
        from geometry_msgs.msg import PoseStamped

        poses: deque[np.ndarray] = deque(maxlen=1)  # the spin thread appends, this reads

        def on_pose(msg) -> None:
            p = msg.pose.position
            poses.append(np.array([p.x, p.y, p.z]))

        msg = self._twist_type()
        msg.header.frame_id = 'arm_base'
        with self._subscribed(PoseStamped, '/arm/ee_pose', on_pose):
            try:
                self.graph.wait(lambda: bool(poses), 30.0, 'the first /arm/ee_pose')
                deadline = time.monotonic() + timeout
                while True:
                    self.graph.check_alive()
                    error = np.asarray(target) - poses[-1]
                    if np.linalg.norm(error) < MOVE_TOL:
                        break
                    if time.monotonic() > deadline:
                        raise GraphTimeout(f'arm did not reach {np.round(target, 4).tolist()} '
                                           f'(at {np.round(poses[-1], 4).tolist()})')
                    vel = MOVE_GAIN * error
                    speed = np.linalg.norm(vel)
                    if speed > MOVE_SPEED:
                        vel *= MOVE_SPEED / speed
                    self._publish(vel, msg)
                    time.sleep(0.01)
            finally:
                self._publish(np.zeros(3), msg)  # halted, reached or not

    def _publish(self, vel: np.ndarray, msg) -> None:
        msg.header.stamp = self.graph.node.get_clock().now().to_msg()
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in vel)
        self.cmd_pub.publish(msg)


class Experiment:
    """State of one run: the graph, the output directory and the report being filled in."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.out = Path(args.out).resolve()
        self.bags = Path(args.bags).resolve()
        self.progress = Progress()
        self.report: dict = {'letters': {}, 'notes': list(NOTES), 'protocol': {
            'lcss_threshold': 'per axis 5 % (2.5 %) of the expert range, floor 1 mm',
            'lcss_window': '5 % (2.5 %) of the expert length', 'resample': 'time, 100 Hz',
            'normalisation': 'LCSS length / expert length'}}
        self.graph: Graph | None = None
        self.topics: Topics | None = None
        self.haptic_priority = 0

    # helpers --------------------------------------------------------------------------
    def rel(self, path: Path) -> str:
        """Return ``path`` relative to the data root (the output directory) for parameters."""
        return str(path.relative_to(self.out))

    def record(self, name: str) -> Path:
        """Start bag_recorder into out/bags/<name>."""
        bag, attempt = self.out / 'bags' / name, 1
        while bag.exists():  # a repeated trial
            attempt += 1
            bag = self.out / 'bags' / f'{name}_{attempt}'
        self.graph.set_params('bag_recorder', {'bag_path': self.rel(bag)})
        self.graph.trigger('/bag_recorder/start')
        time.sleep(RECORD_LEAD_S)
        return bag

    def evaluate(self, expert: Path, candidate: Path) -> dict:
        """Score ``candidate`` against ``expert`` through lcss_evaluator's ~/evaluate."""
        self.graph.set_params('lcss_evaluator', {'expert_bag': self.rel(expert),
                                                 'candidate_bag': self.rel(candidate),
                                                 'live': False})
        result = self.graph.trigger('/lcss_evaluator/evaluate')
        return {k: result[k] for k in SCORE_KEYS}

    def save(self, letter: str, role: str, recorded: Recorded) -> Path:
        """Write a recording's samples to trajectories/<l>_<role>.npz, its rests kept.

        Device poses (/omni/pose) are mapped into the arm frame; time starts at 0. The score
        drops the resting head and tail, once: the rest rule applied to a trimmed trajectory
        again would take a slow end for rest (the smoothing sees a new edge).
        """
        xyz = recorded.xyz
        if recorded.topic.startswith('/omni/'):
            xyz = _workspace_map().to_robot(xyz)
        path = self.out / 'trajectories' / f'{letter}_{role}.npz'
        save_npz(path, recorded.t - recorded.t[0], xyz)
        return path

    def reset_arm(self, start: np.ndarray) -> None:
        """Arm home (ink cleared), then to ``start``."""
        self.graph.trigger('/arm_sim/reset')
        self.topics.move_to(start)

    def load_skill(self, letter: str, learner: str, use_time: bool) -> None:
        """Make a trained skill the learner's current model (skill_learner ~/load)."""
        self.graph.set_params('skill_learner', {'skill': letter, 'learner': learner,
                                                'use_time': use_time})
        self.graph.trigger('/skill_learner/load')

    def run_skill(self, limit_s: float) -> SkillRun:
        """Start the loaded skill and wait for its end.

        Raises :class:`SkillLost` when the learner stopped in error (a stale arm status, a stalled
        stream).
        """
        from std_srvs.srv import Trigger

        seq, _ = self.topics.state('/skill/state')
        began = time.monotonic()
        started = self.graph.call(Trigger, '/skill_learner/start')
        if not started.success:  # e.g. the arm status is stale: repeat the trial
            raise SkillLost(f'skill_learner did not start: {started.message}')
        try:
            state = self.topics.wait_state('/skill/state', seq, SKILL_ENDED, limit_s)
            ended = True
        except GraphTimeout:
            state, ended = {}, False
        duration = time.monotonic() - began
        self.graph.trigger('/skill_learner/stop')
        if state.get('state') == 'error':
            raise SkillLost(f'skill_learner stopped with an error: {state.get("reason")}')
        return SkillRun(duration, ended, float(state.get('last_target_s', -np.inf)))

    def retrying(self, what: str, trial: Callable[[], Scores],
                 recover: Callable[[], str] | None = None) -> Scores:
        """Run ``trial()``, repeated when it was lost (:class:`TrialLost`) or timed out.

        A node that did not answer in time (:class:`GraphTimeout`) was most likely starved on
        a stalled host: a fresh-clone CI run's recorder, lowest in the real-time loop, left a
        request unanswered for 60 s after a lost attempt, and the stage failed. At most
        :data:`SKILL_ATTEMPTS` attempts, the next after a pause that doubles
        (:data:`RETRY_PAUSE_S`); every repetition is noted in the report. A lost trial's skill
        and recording are stopped (a request that timed out may still be served: the node serves
        a service's requests in order), then ``recover()`` runs (by default
        :meth:`stop_device`); what it says, if anything, joins the note.
        """
        from std_srvs.srv import Trigger

        attempt = 1
        while True:
            mark = self.cpu_mark()
            try:
                return trial()
            except (TrialLost, GraphTimeout) as error:
                load = self.load_since(mark).describe()
                try:
                    self.graph.trigger('/skill_learner/stop')  # succeeds when none runs
                    # Not a trigger: the recording may already be stopped ('not recording').
                    self.graph.call(Trigger, '/bag_recorder/stop')
                    done = (recover or self.stop_device)()
                    said = f'; {done}' if done else ''
                except GraphError as cleanup:
                    raise GraphError(f'{cleanup} (cleaning up after a lost trial: {error})'
                                     ) from error
                if attempt == SKILL_ATTEMPTS:
                    raise
                pause = min(RETRY_PAUSE_S * 2.0 ** (attempt - 1), RETRY_PAUSE_MAX_S)
                attempt += 1
                note = (f'{what}: {error}{said}; {load}; attempt {attempt} of '
                        f'{SKILL_ATTEMPTS}')
                self.report['notes'].append(note)
                self.progress.say(f'{note}, in {pause:g} s')
                time.sleep(pause)

    def cpu_mark(self) -> CpuMark:
        """Now and the CPU seconds each node of the graph and this runner have used so far."""
        usage = resource.getrusage(resource.RUSAGE_SELF)
        return time.monotonic(), {**self.graph.cpu_seconds(),
                                  RUNNER: usage.ru_utime + usage.ru_stime}

    def load_since(self, mark: CpuMark) -> Load:
        """Measure the load of the graph and this runner since ``mark`` (:meth:`cpu_mark`)."""
        now, after = self.cpu_mark()
        return load_between(mark[1], after, now - mark[0])

    def stop_device(self) -> str:
        """Stop the novice's device (a lost trial's; the next starts a fresh one); says nothing."""
        self.graph.stop('omni_device_node')
        return ''

    # stages ---------------------------------------------------------------------------
    def start_graph(self) -> None:
        """Start the nodes that run for the whole experiment."""
        from std_srvs.srv import Trigger

        missing = [exe for exe in NODES if not (Path(sys.prefix) / 'bin' / exe).exists()]
        if missing:
            raise GraphError(f'node executables not installed: {", ".join(missing)}')
        # this runner's own output: an earlier run's report would outlive the data it scored
        for name in ('bags', 'trajectories', 'models', 'figures'):
            shutil.rmtree(self.out / name, ignore_errors=True)
        for name in ('report.json', 'report.md'):
            (self.out / name).unlink(missing_ok=True)
        self.graph = Graph(self.out / 'logs')
        self.progress.say(f'ROS_DOMAIN_ID={self.graph.domain}, logs in {self.out / "logs"}')
        self.haptic_priority, note = haptic_loop_priority(self.args.rt_priority)
        self.report['notes'].append(note)
        data = str(self.out)
        self.graph.start('arm_sim_node', {'data_root': data})
        self.graph.start('workspace_mapper_node', {'enabled': False})
        self.graph.start('bag_recorder_node', {'data_root': data, 'topics': RECORD_TOPICS,
                                               'segment_s': RECORD_SEGMENT_S})
        self.graph.start('bag_player_node', {'data_root': str(self.bags),
                                             'topics': ['/omni/pose', '/omni/twist']})
        self.graph.start('skill_learner_node', {'data_root': data,
                                                'model_root': str(self.out / 'models')})
        self.graph.start('lcss_evaluator_node', {'data_root': data})
        for service in ('/arm_sim/reset', '/bag_recorder/start', '/bag_player/play',
                        '/skill_learner/train', '/lcss_evaluator/evaluate'):
            self.graph.client(Trigger, service, timeout=120.0)
        self.topics = Topics(self.graph)

    def replay_expert(self, letter: str) -> list[Path]:
        """Replay the shipped demos through mapper and arm; record the arm's motion."""
        demos = DEMOS[letter][:1] if self.args.quick else DEMOS[letter]
        recorded = []
        for index, name in enumerate(demos, start=1):
            _, device = load_trajectory(self.bags / name, '/omni/pose')
            self.reset_arm(_workspace_map().to_robot(device[0]))
            self.enable_mapper()
            bag = self.record(f'{letter}_expert_{index}')
            seq, _ = self.topics.state('/bag_player/state')
            self.graph.set_params('bag_player', {'bag_path': name})
            played = self.graph.trigger('/bag_player/play')
            self.topics.wait_state('/bag_player/state', seq, {'done'},
                                   float(played['duration']) + 10.0)
            time.sleep(0.3)  # the arm settles on the last mapped point
            self.graph.trigger('/bag_recorder/stop')
            self.graph.set_params('workspace_mapper', {'enabled': False})
            recorded.append(bag)
        return recorded

    def enable_mapper(self) -> None:
        """Enable workspace_mapper and wait until it subscribes to /omni/pose again.

        Disabled, the mapper leaves the device streams, which the novice trials send at 500 Hz.
        """
        self.graph.set_params('workspace_mapper', {'enabled': True})
        node = self.graph.node
        self.graph.wait(lambda: any(info.node_name == 'workspace_mapper' for info in
                                    node.get_subscriptions_info_by_topic('/omni/pose')),
                        30.0, "workspace_mapper's /omni/pose subscription")

    def train(self, letter: str, learner: str, use_time: bool, bags: list[Path]) -> dict:
        """Train one learner through skill_learner's ~/train; return its JSON summary."""
        self.graph.set_params('skill_learner', {
            'learner': learner, 'use_time': use_time, 'skill': letter,
            'bag_paths': [self.rel(b) for b in bags]})
        return self.graph.trigger('/skill_learner/train', timeout=300.0)

    def run_letter(self, letter: str) -> None:
        """All stages of one letter."""
        p = self.progress
        with p(f"'{letter}': replay the expert demos through mapper and arm"):
            demos = self.replay_expert(letter)
            expert = self.save(letter, 'expert', checked_window(read_recorded(demos[0])))
            t, xyz = load_as_scored(expert)
            t = t - t[0]
            entry = self.report['letters'][letter] = {
                'expert': {'demos': len(demos), 'duration_s': float(t[-1]),
                           'raw_bytes': sum(_raw_bytes(b) for b in demos)},
                'learners': {}}
        start, limit = xyz[0], 2.0 * float(t[-1]) + 3.0
        for learner in self.args.learners:
            result: dict = {}
            for use_time in (True,) if self.args.quick else (True, False):
                tag = f"'{letter}' {learner.upper()}{'' if use_time else ' without time'}"
                with p(f'{tag}: train'):
                    summary = self.train(letter, learner, use_time, demos)
                with p(f'{tag}: the arm writes'):
                    role = f'robot_{learner}' + ('' if use_time else '_notime')
                    self.load_skill(letter, learner, use_time)
                    written, run = self.retrying(
                        f'{tag} writing', lambda r=role: self.robot_trial(letter, r, start,
                                                                          limit))
                    scores = self.evaluate(expert, written)
                    p.say(f'{tag}: LCSS {100 * scores["lcss_5"]:.1f} % (5 %), '
                          f'{100 * scores["lcss_2_5"]:.1f} % (2.5 %), end point '
                          f'{1e3 * scores["endpoint_error_m"]:.2f} mm, {run.duration_s:.1f} s')
                if use_time:
                    result.update(scores, duration_s=run.duration_s,
                                  train_s=summary['training_time_s'],
                                  model_bytes=summary['model_bytes'],
                                  training=summary)
                else:
                    result['no_time'] = dict(scores, duration_s=run.duration_s, stopped=run.ended)
            entry['learners'][learner] = result
        self.run_novice(letter, expert, start, limit)

    def robot_trial(self, letter: str, role: str, start: np.ndarray, limit: float
                    ) -> tuple[Path, SkillRun]:
        """Let the arm write with the loaded skill from ``start``: its trajectory, its run."""
        self.reset_arm(start)
        bag = self.record(f'{letter}_{role}')
        run = self.run_skill(limit)
        self.graph.trigger('/bag_recorder/stop')
        # the arm's writing is recorded until the skill's last command at least
        arm = checked_window(read_recorded(bag), sent_until=run.last_target_s)
        return self.save(letter, role, arm), run

    def start_novice_device(self, letter: str, learning_rate: float = 0.0) -> None:
        """Start omni_device with the novice hand writing ``letter``; wait until it is heard."""
        from std_srvs.srv import Trigger

        self.graph.start('omni_device_node', dict(NOVICE_DEVICE, glyph=letter,
                                                  learning_rate=learning_rate),
                         self.haptic_priority)
        # A loaded machine can take seconds to match a new publisher: the recorder must hear
        # the new device before its hand moves, or the bag misses the head of the letter.
        # Waiting until this process hears it makes that likely; novice_trial checks the bag.
        self.topics.wait_device_poses(10, 30.0)
        # Settle the new device's ~/stop client now, not when a trial ends: a learning novice
        # learns from what it feels until ~/stop, and the first call after a server starts
        # waits CLIENT_SETTLE_S (every first trial of a session felt 0.3 s more of its end).
        self.graph.client(Trigger, '/omni_device/stop')

    def novice_trial(self, letter: str, role: str, expert: Path, learner: str | None,
                     start: np.ndarray, limit: float, fresh: bool = True) -> dict:
        """Run one novice trial on omni_device (guided by ``learner``'s skill); its scores.

        ``fresh``: on a new device, stopped afterwards; else on the running one, whose hand
        keeps what it learned. The novice's writing is scored from its writing onset, which
        omni_device's ~/start reports: the reach from where the stylus rested to the letter's
        start is not writing. The scores include ``trials_learned`` (by the trial's start) and
        ``learned`` (from this trial).
        """
        from std_srvs.srv import Trigger

        if fresh:
            self.start_novice_device(letter)
        if learner is not None:
            self.load_skill(letter, learner, True)
            self.reset_arm(start)
            # Settle the client now: only the request may stand between onset and skill.
            self.graph.client(Trigger, '/skill_learner/start')
            self.graph.trigger('/guidance/take_pose_age')  # from here on: this trial's
        bag = self.record(f'{letter}_{role}')
        seq, _ = self.topics.state('/omni/state')
        mark = self.cpu_mark()
        hand = self.graph.trigger('/omni_device/start')
        # The hand's writing starts after its reach and rest, on the device's clock.
        onset = float(hand['started_at']) + float(hand['writing_onset'])
        run = None
        if learner is None:
            self.topics.wait_state('/omni/state', seq, {'done'}, float(hand['duration']) + 10.0)
        else:
            # The novice first reaches the letter's start as it remembers it (when the stylus
            # is elsewhere) and rests. The guiding skill holds the expert's start for its
            # lead-in while the hand rests, so the field leads the hand there first, and
            # moves at the hand's writing onset: guidance leads the hand along the path
            # instead of dragging it through its approach.
            # As in guidance.novice_trial, the guided trial lasts as long as the guidance:
            # the hand, led to the letter's end and held there for the skill's lead-out, is
            # done with the guiding skill's last target.
            wait = onset - GUIDED_LEAD_IN_S - time.time()
            if wait < -LEAD_IN_SLACK_S:
                raise GuidanceLate(f'the guiding skill would hold the start {-wait:.2f} s into '
                                   'the lead-in, while the hand writes')
            time.sleep(max(0.0, wait))
            run = self.run_skill(limit + GUIDED_LEAD_IN_S + GUIDED_LEAD_OUT_S)
        # The trial ends with its guidance: a learning hand learns from the letter until now.
        ended = self.graph.trigger('/omni_device/stop')
        pose_age = None if learner is None else self.graph.trigger('/guidance/take_pose_age')
        load = self.load_since(mark)
        self.graph.trigger('/bag_recorder/stop')
        if fresh:
            self.graph.stop('omni_device_node')
        poses = read_recorded(bag, '/omni/pose')
        if poses.t[0] > onset:
            # Discovery of the new device can take seconds on a loaded machine; the experiment
            # heard the device, the recorder (another process) had not yet.
            raise RecordingLate(f'the recorder heard the device {poses.t[0] - onset:.2f} s '
                                'after the writing onset')
        # The novice writes from its onset (its reach to the letter's start is not writing);
        # a guided trial is the time the guidance ran. Nothing is saved before every check.
        window, timing, target = (onset, np.inf), {}, None
        if run is not None:
            # The recording must hold the guidance from its lead-in, which began before the
            # onset (GuidanceLate), to its end: the window ends there.
            target = checked_window(read_recorded(bag, '/skill/target'),
                                    sent_until=run.last_target_s)
            if target.t[0] > onset:
                raise MessagesLost(f'{bag.name}: /skill/target begins {target.t[0] - onset:.2f} '
                                   's after the writing onset: the recording lost its head')
            window = (onset, target.t[-1])
            check_stream(stamps_within(bag, '/omni/force', window), window[0],
                         f'{bag.name}: /omni/force', sent_until=window[1])
            # How late the guiding skill moved (its first target off the held start) after
            # the hand's writing onset (aim: the request's latency, a few ms; the skill's
            # pen-lowering follows about 0.1 s later); None if it never moved.
            off = np.linalg.norm(target.xyz - target.xyz[0], axis=1) > HELD_TOL_M
            # The haptic loop's delay (ticks, p50 / p99 / max, ms): how old the force the
            # device applied was, and how old the newest device pose was when guidance
            # computed each force.
            timing = {'skill_start_after_onset_s':
                      round(float(target.t[np.argmax(off)]) - onset, 3) if off.any() else None,
                      'force_age_ms': ended['force_age_ms'],
                      'pose_age_ms': pose_age['pose_age_ms']}
        # the device's poses are recorded until the last one it sent before its stop
        poses = checked_window(poses, window, DEVICE_MAX_GAP_S,
                               sent_until=min(window[1], float(ended['last_pose_at'])))
        if target is not None:
            self.save(letter, f'{role}_target', target)
        written = self.save(letter, role, poses)
        scores = {**self.evaluate(expert, written),
                  **timing, 'trials_learned': int(hand['trials_learned']),
                  'learned': bool(ended['learned']), 'cpu_cores': load.cores,
                  'cpu_window_s': round(load.seconds, 2)}
        self.progress.say(f"'{letter}' {role.replace('_', ' ')}: LCSS "
                          f"{100 * scores['lcss_5']:.1f} % (5 %); {load.describe()}")
        return scores

    def run_novice(self, letter: str, expert: Path, start: np.ndarray, limit: float
                   ) -> None:
        """Run the simulated novice: unguided, guided by each skill, learning over trials.

        The rest of the loop runs real-time below the haptic loop meanwhile.
        """
        with (self.realtime_loop(),
              self.params_meanwhile('bag_recorder', {'topics': NOVICE_RECORD_TOPICS},
                                    {'topics': RECORD_TOPICS}),
              self.params_meanwhile('skill_learner', {'lead_in': GUIDED_LEAD_IN_S,
                                                      'lead_out': GUIDED_LEAD_OUT_S},
                                    {'lead_in': 0.0, 'lead_out': 0.0})):
            self.novice_trials(letter, expert, start, limit)

    @contextmanager
    def params_meanwhile(self, node: str, during: dict[str, Any], after: dict[str, Any]
                         ) -> Iterator[None]:
        """Set ``node``'s parameters to ``during`` meanwhile, then to ``after``."""
        self.graph.set_params(node, during)
        try:
            yield
        finally:
            with suppress(GraphError):  # a node that died: check_alive reports it
                self.graph.set_params(node, after)

    @contextmanager
    def realtime_loop(self) -> Iterator[None]:
        """Run the rest of the loop under SCHED_FIFO below the haptic loop (if that is)."""
        priorities = loop_priorities(self.haptic_priority)
        for exe, priority in priorities.items():
            self.set_priority(exe, priority)
        try:
            yield
        finally:
            for exe in priorities:
                with suppress(GraphError):  # a node that died: check_alive reports it
                    self.set_priority(exe, 0)

    def set_priority(self, exe: str, priority: int) -> None:
        """SCHED_FIFO ``priority`` (0: normal) for a node of the graph or this runner."""
        if exe == RUNNER:
            set_process_priority(os.getpid(), priority, RUNNER)
        else:
            self.graph.set_priority(exe, priority)

    def novice_trials(self, letter: str, expert: Path, start: np.ndarray, limit: float
                      ) -> None:
        """Run the novice trials of :meth:`run_novice`."""
        learners = self.report['letters'][letter]['learners']
        with self.progress(f"'{letter}': novice unguided"):
            unguided = self.retrying(f"'{letter}' novice_unguided", lambda: self.novice_trial(
                letter, 'novice_unguided', expert, None, start, limit))
        self.graph.start('guidance_node', guidance_params(self.haptic_priority),
                         self.haptic_priority)
        for learner in self.args.learners:
            with self.progress(f"'{letter}': novice guided by {learner.upper()}"):
                role = f'novice_guided_{learner}'
                guided = self.retrying(f"'{letter}' {role}", lambda r=role, n=learner:
                                       self.novice_trial(letter, r, expert, n, start, limit))
                learners[learner].update(novice_unguided=unguided, novice_guided=guided)
        if self.args.training_trials:
            skill = 'svr' if 'svr' in self.args.learners else self.args.learners[0]
            with self.progress(f"'{letter}': novice learning over "
                               f'{self.args.training_trials} trials ({skill.upper()})'):
                self.report['letters'][letter]['novice_training'] = self.training_session(
                    letter, expert, skill, start, limit)
        self.graph.stop('guidance_node')

    def training_session(self, letter: str, expert: Path, skill: str, start: np.ndarray,
                         limit: float) -> dict:
        """Learning over trials: guided by ``skill``, then unguided, ``--training-trials`` times.

        One novice device learns throughout (:data:`TRAINING_RATE`); its first guided trial is
        that of a fresh novice, as in :meth:`run_novice`, but the field is time-indexed
        (:func:`timing_params`). A lost trial is repeated on its own, once the novice forgot
        what it taught (:meth:`forget_lost_trial`).
        """
        self.graph.set_params('guidance', timing_params(training=True))
        self.start_novice_device(letter, TRAINING_RATE)
        trials = []
        for number in range(1, self.args.training_trials + 1):
            trial = {}
            # the guided trial teaches the novice its lesson, the unguided one after it shows it
            for key, kind, learner, lessons in (('guided', 'guided', skill, number - 1),
                                                ('unguided_after', 'unguided', None, number)):
                role = f'novice_training_{number}_{kind}'
                trial[key] = self.retrying(
                    f"'{letter}' {role}", lambda r=role, n=learner, k=lessons:
                    self.training_trial(letter, r, expert, n, start, limit, k),
                    recover=lambda: self.forget_lost_trial(letter))
            trials.append(trial)
        self.graph.stop('omni_device_node')
        return {'skill': skill, 'learning_rate': TRAINING_RATE, 'trials': trials}

    def training_trial(self, letter: str, role: str, expert: Path, learner: str | None,
                       start: np.ndarray, limit: float, lessons: int) -> dict:
        """Run a trial of the training session on a novice that has had ``lessons`` so far.

        It is lost (:class:`LessonLost`) if it was guided and taught nothing, or unguided and
        taught. A novice with other than ``lessons`` lessons fails the stage.
        """
        scores = self.novice_trial(letter, role, expert, learner, start, limit, fresh=False)
        if scores['trials_learned'] != lessons:
            raise GraphError(f'{role}: the novice had learned from {scores["trials_learned"]}'
                             f' trials, not {lessons}')
        if scores['learned'] != (learner is not None):
            taught = 'from the unguided' if scores['learned'] else 'nothing from the guided'
            raise LessonLost(f'the novice learned {taught} writing')
        return scores

    def forget_lost_trial(self, letter: str) -> str:
        """End the session's lost trial on its device, which forgets what the trial taught.

        A novice that had learned nothing before it starts afresh, on a new device, as the
        session's first trial does. Returns what was done, for the report.
        """
        self.graph.trigger('/omni_device/stop')  # the trial may still run
        forgot = self.graph.trigger('/omni_device/forget')
        if forgot['trials_learned'] == 0:
            self.graph.stop('omni_device_node')
            self.start_novice_device(letter, TRAINING_RATE)
            return 'a fresh novice repeats it'
        return ('the novice forgot what it taught' if forgot['forgot']
                else 'it had taught the novice nothing')

    def run(self) -> int:
        """Run the whole experiment; 0 on success, 1 (naming the failed stage) on failure."""
        p = self.progress
        failure = ''
        try:
            with p('start the node graph'):
                self.start_graph()
            for letter in self.args.letters:
                self.run_letter(letter)
            with p('write the report'):
                written = self.write_report()
        except (StageError, GraphError) as error:
            p.say(f'FAILED: {error}')
            failure = str(error)
        finally:
            if self.graph is not None:
                self.graph.close()
        if failure:
            self.write_partial_report(failure)  # the nodes are stopped: this may take a while
            return 1
        print()
        print(rep.tables_markdown(self.report))
        p.say(f'finished; wrote {", ".join(str(w.relative_to(self.out)) for w in written[:2])}'
              f' and {len(written) - 2} figures in {self.out}')
        return 0

    def write_report(self) -> list[Path]:
        """Write the report and its figures as they stand (with the run's elapsed time)."""
        self.report['elapsed_s'] = round(time.monotonic() - self.progress.start, 1)
        return rep.write_report(self.report, self.out)

    def write_partial_report(self, failure: str) -> None:
        """After ``failure``, write what the run finished, the report marked incomplete.

        Nothing is written if no letter got as far as its expert recording. The run has
        failed either way: a report that cannot be written is only said, and the exit status
        stays the failure's.
        """
        if not self.report['letters']:
            return
        self.report['failed'] = failure
        try:
            written = self.write_report()
        except Exception as error:  # the failure above stays the run's outcome
            self.progress.say(f'the partial report could not be written: '
                              f'{type(error).__name__}: {error}')
            return
        self.progress.say(f'wrote the partial report (letters {", ".join(self.report["letters"])})'
                          f' in {written[1]}')


class Load(NamedTuple):
    """Cores each process used on average over ``seconds``, most first (idle ones left out)."""

    seconds: float
    cores: dict[str, float]

    def describe(self) -> str:
        """Say how many of the usable cores the graph used, and its three busiest processes."""
        busiest = ', '.join(f'{exe} {used:.2f}' for exe, used in list(self.cores.items())[:3])
        return (f'the graph used {sum(self.cores.values()):.2f} of '
                f'{len(os.sched_getaffinity(0))} cores over {self.seconds:.1f} s'
                + (f' ({busiest})' if busiest else ''))


def load_between(before: dict[str, float], after: dict[str, float], seconds: float) -> Load:
    """Turn the CPU seconds per process ``before`` and ``after`` ``seconds`` into a Load.

    Each process's cores are rounded to 0.01; a process that was started meanwhile counts from
    zero, an executable's ``_node`` suffix is dropped.
    """
    wall = max(seconds, 1e-6)
    cores = {exe.removesuffix('_node'): round((used - before.get(exe, 0.0)) / wall, 2)
             for exe, used in after.items()}
    return Load(seconds, dict(sorted(((exe, c) for exe, c in cores.items() if c > 0.0),
                                     key=lambda item: -item[1])))


def haptic_loop_priority(requested: int, permitted: Callable[[int], bool] = rt_permitted
                         ) -> tuple[int, str]:
    """SCHED_FIFO priority of the novice trials' haptic loop (0: normal) and the report's note.

    ``permitted(p)`` tells whether SCHED_FIFO ``p`` is allowed; the servo thread needs the
    highest, ``requested + SERVO_PRIORITY_ABOVE``.
    """
    if not requested:
        return 0, 'The haptic loop ran under normal scheduling (--rt-priority 0).'
    if not permitted(requested + SERVO_PRIORITY_ABOVE):
        return 0, (f'SCHED_FIFO {requested + SERVO_PRIORITY_ABOVE} was refused (needs '
                   'CAP_SYS_NICE or RLIMIT_RTPRIO): the haptic loop ran under normal '
                   'scheduling, where a loaded machine delays forces.')
    return requested, (f'The haptic loop ran as a haptic lab runs it: omni_device and guidance '
                       f"under SCHED_FIFO {requested}, guidance's servo thread under "
                       f'{requested + SERVO_PRIORITY_ABOVE}; in the novice trials below them '
                       + ', '.join(f'{exe.removesuffix("_node")} {priority}' for exe, priority
                                   in loop_priorities(requested).items()) + '.')


def read_recorded(bag: Path, topic: str = '/arm/ee_pose') -> Recorded:
    """Read the samples of the pose ``topic`` in ``bag``."""
    return Recorded(*load_trajectory(bag, topic), bag, topic)


def checked_window(recorded: Recorded, window: tuple[float, float] = (-np.inf, np.inf),
                   max_gap: float = MAX_GAP_S, sent_until: float = -np.inf) -> Recorded:
    """Return the samples of ``recorded`` stamped within ``window`` (first, last; s), checked.

    A recording that lost messages (:func:`check_stream`, gaps up to ``max_gap`` s, also
    before ``sent_until``) raises :class:`MessagesLost`: a trial is repeated, a stage (the
    expert's replay) fails.
    """
    inside = within(recorded.t, window)
    checked = recorded._replace(t=recorded.t[inside], xyz=recorded.xyz[inside])
    check_stream(checked.t, window[0], f'{recorded.bag.name}: {recorded.topic}', max_gap,
                 sent_until)
    return checked


def within(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """Which of the stamps ``t`` lie within ``window`` (first, last; s)."""
    return (t >= window[0]) & (t <= window[1])


def stamps_within(bag: Path, topic: str, window: tuple[float, float]) -> np.ndarray:
    """Header stamps (s) of ``topic``'s messages in ``bag`` within ``window`` (first, last)."""
    t = np.sort(read_stamps(bag, [topic])[topic])
    return t[within(t, window)]


def check_stream(t: np.ndarray, begin: float, what: str, max_gap: float = MAX_GAP_S,
                 sent_until: float = -np.inf) -> None:
    """Raise :class:`MessagesLost` if a recorded stream lost messages.

    ``t``: its stamps (s) kept from ``begin`` on (-inf: all). Lost: a mean rate below
    :data:`MIN_RATE_HZ`, or a gap longer than ``max_gap`` s between samples, after ``begin``
    or before ``sent_until`` (the stamp of the last message sent; -inf: unknown).
    """
    if len(t) < 2:
        raise MessagesLost(f'{what}: {len(t)} samples')
    rate = (len(t) - 1) / max(t[-1] - t[0], 1e-9)
    gap = max(float(np.max(np.diff(t))), t[0] - begin if np.isfinite(begin) else 0.0,
              sent_until - t[-1] if np.isfinite(sent_until) else 0.0)
    if rate < MIN_RATE_HZ or gap > max_gap:
        raise MessagesLost(f'{what} at {rate:.0f} Hz with gaps up to {1e3 * gap:.0f} ms (limits '
                           f'{MIN_RATE_HZ:.0f} Hz, {1e3 * max_gap:.0f} ms): messages were '
                           'lost, is the machine overloaded?')


def loop_priorities(haptic_priority: int) -> dict[str, int]:
    """SCHED_FIFO priorities of the novice trials' other nodes (none: normal scheduling)."""
    if not haptic_priority:
        return {}
    return {exe: max(1, haptic_priority - below) for exe, below in BELOW_HAPTIC_LOOP.items()}


#: guidance_node parameters the novice study takes from guidance.novice_trial's configs (the
#: node's parameters bear the names of RendererConfig's fields): the field, and its timing,
#: which differs between the guided trials and the learning over trials.
FIELD_PARAMS = ('stiffness', 'damping', 'pose_extrapolation', 'ramp_in', 'integral_gain',
                'integral_leak', 'integral_limit')
TIMING_PARAMS = ('timing_gain', 'max_lag')


def _config_params(names: tuple[str, ...], training: bool = False) -> dict:
    from guidance.novice_trial import TRAINING_CONFIG, TRIAL_CONFIG

    config = TRAINING_CONFIG if training else TRIAL_CONFIG
    return {name: getattr(config, name) for name in names}


def timing_params(training: bool = False) -> dict:
    """Return guidance_node's timing of the guided trials or (``training``) of the learning.

    They are those of guidance.novice_trial's TRIAL_CONFIG and TRAINING_CONFIG (time-indexed).
    """
    return _config_params(TIMING_PARAMS, training)


def guidance_params(priority: int = 0) -> dict:
    """guidance_node parameters of the novice study: the gains of guidance.novice_trial.

    Under SCHED_FIFO ``priority`` (> 0) the servo thread runs :data:`SERVO_PRIORITY_ABOVE`
    above the rest of the node.
    """
    return {'mode': 'active', **_config_params(FIELD_PARAMS), **timing_params(),
            'publish_rate': DEVICE_RATE_HZ,
            'servo_priority': priority + SERVO_PRIORITY_ABOVE if priority else 0}


def _raw_bytes(bag: Path) -> int:
    return 7 * 8 * len(load_trajectory(bag)[0])


def _workspace_map():
    from haptic_teleop.workspace import default_map

    return default_map()


def _int_in(low: int, high: int) -> Callable[[str], int]:
    """Return an argparse type: an integer from ``low`` to ``high``."""
    def parse(text: str) -> int:
        value = int(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f'{value} is not in {low}..{high}')
        return value

    return parse


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command line of ``skill_experiment``."""
    parser = argparse.ArgumentParser(
        prog='skill_experiment', description="Run the paper's experiment through the node "
        'graph (headless) and write out/report.md, out/report.json, figures, trajectories.')
    parser.add_argument('--out', default='out', help='output directory (default: out)')
    parser.add_argument('--letters', nargs='+', default=list(DEMOS), choices=list(DEMOS))
    parser.add_argument('--learners', nargs='+', default=list(rep.LEARNERS),
                        choices=list(rep.LEARNERS))
    parser.add_argument('--bags', default=str(REPO_BAGS),
                        help='directory of the expert demo bags (default: the shipped bags/)')
    parser.add_argument('--rt-priority', type=_int_in(0, 99 - SERVO_PRIORITY_ABOVE),
                        default=HAPTIC_PRIORITY,
                        metavar='0..89',
                        help='SCHED_FIFO priority of the haptic loop (omni_device, guidance; '
                        f'its servo thread +{SERVO_PRIORITY_ABOVE}) in the novice trials; 0: '
                        f'normal scheduling (default: {HAPTIC_PRIORITY}, normal when refused)')
    parser.add_argument('--training-trials', type=_int_in(0, 20), default=None, metavar='N',
                        help='guided trials (each followed by an unguided one) of the '
                        'novice learning over trials, guided by the SVR skill (else the first '
                        f'learner); 0: none (default: {TRAINING_TRIALS}, 1 with --quick)')
    parser.add_argument('--quick', action='store_true',
                        help='one demo per letter, no without-time ablation (the CI test)')
    args = parser.parse_args(argv)
    if args.training_trials is None:
        args.training_trials = 1 if args.quick else TRAINING_TRIALS
    return args


def main(argv: list[str] | None = None) -> int:
    """Console script ``skill_experiment``."""
    return Experiment(parse_args(argv)).run()


if __name__ == '__main__':
    sys.exit(main())
