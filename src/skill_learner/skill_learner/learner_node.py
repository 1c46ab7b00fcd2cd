"""skill_learner node: trains NN / SVR skills from bags and streams them at 100 Hz.

Services (std_srvs/Trigger, inputs are parameters): ``~/train`` reads ``bag_paths`` (inside
``data_root``), fits ``learner`` on a helper node's thread (the node keeps serving; progress
on /skill/progress) and answers with a JSON summary or success=false and the reason; ``~/load``
loads the stored model of ``skill``; ``~/start`` streams the skill from the live arm status
(/arm/ee_pose, /arm/ee_twist) as /arm/cmd_vel and /skill/target, after holding the start for
``lead_in`` seconds (zero commands, the arm's pose as the target: a guided hand is led to the
letter's start before the letter moves), and then holds its end for ``lead_out`` seconds (a
guided hand that lags is led to the letter's end); ``~/stop`` stops it.
/skill/state (latched JSON) says idle | training | running | finished | error and why (at a
stream's end also ``last_target_s``, the stamp of its last /skill/target).

Each command answers one arm status (pose and twist of one stamp), as a controller that runs
in step with its hardware: the arm applies it at its next tick whatever the two clocks'
phase, so the delay the learned field sees is always the same. A watchdog ends the stream
when the arm status goes stale, and the tick when the stream itself stalled (no command for
longer than the stale timeout: the arm halted); it also ends after the skill's end and its
lead-out, or on ~/stop.
"""

from __future__ import annotations

from collections import deque
import json
from pathlib import Path
import tempfile
import threading
import time

from geometry_msgs.msg import PoseStamped, TwistStamped
import numpy as np
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.time import Time
from std_msgs.msg import String
from std_srvs.srv import Trigger

from haptic_teleop import ros_util
from haptic_teleop.bag_io import BagError, read_trajectory
from haptic_teleop.paths import resolve_inside
from haptic_teleop.ros_msgs import json_msg, linear_of, pose_msg, position_of, twist_msg
from skill_learner.model_store import LEARNERS, load_model, model_dir, train_and_store
from skill_learner.policy import MAX_HOLD_S, SkillPolicy

FRAME = 'arm_base'
#: At most this many progress messages per second during training.
PROGRESS_RATE = 5.0


class SkillLearnerNode(Node):
    """Thin ROS shell around the estimators, the model store and :class:`SkillPolicy`."""

    def __init__(self) -> None:
        super().__init__('skill_learner')
        ros_util.declare_str(self, 'learner', 'svr', 'Learner: nn or svr (checked by ~/train).')
        ros_util.declare_bool(self, 'use_time', True, 'Use the normalised timestep input.')
        ros_util.declare_str_list(self, 'bag_paths', ['expert_3_1'],
                                  'Demo bags (relative to or inside data_root).')
        ros_util.declare_str(self, 'skill', 'skill', 'Skill name (model store directory).')
        ros_util.declare_choice(self, 'search', 'fast', ['fast', 'exhaustive'],
                                'SVR C / gamma search mode.')
        ros_util.declare_choice(self, 'kernel', 'rbf', ['rbf', 'linear'], 'SVR kernel.')
        ros_util.declare_str(self, 'model_root', 'models', 'Root directory of the model store.')
        ros_util.declare_str(self, 'data_root', 'bags', 'Bags must lie inside this directory.')
        ros_util.declare_int(self, 'n_jobs', 2, 1, 64, 'Parallel jobs of the SVR search.')
        ros_util.declare_int(self, 'nn_threads', 1, 1, 16, 'torch threads of NN training.')
        ros_util.declare_int(self, 'seed', 0, 0, 2**31 - 1, 'Seed of augmentation and init.')
        ros_util.declare_bool(
            self, 'lead_compensation', True,
            'Feed the field the position predicted for when the command acts (Smith '
            'predictor over the commands sent after the arm status was measured).')
        ros_util.declare_choice(
            self, 'previous_velocity', 'command', ['command', 'measured'],
            'V_prev input of the field: the last command sent (as in training and rollouts, '
            'where the motion is the command) or the measured /arm/ee_twist.')
        ros_util.declare_float(
            self, 'lead_in', 0.0, 0.0, MAX_HOLD_S,
            'Seconds the stream holds the start before the skill moves: zero commands, the '
            "arm's pose as /skill/target, so the guidance field leads a hand to the start.")
        ros_util.declare_float(
            self, 'lead_out', 0.0, 0.0, MAX_HOLD_S,
            'Seconds the stream holds the end after the skill moved, as the lead-in holds the '
            'start, so the guidance field leads a lagging hand to the end.')
        self.stale_s = ros_util.declare_float(
            self, 'stale_timeout', ros_util.STALE_AFTER_S, 0.02, 1.0,
            'Arm status older than this (s), or a stream without a command as long, is stale: '
            'the stream stops.')
        self.cmd_pub = self.create_publisher(TwistStamped, '/arm/cmd_vel', ros_util.STREAM_QOS)
        self.target_pub = self.create_publisher(PoseStamped, '/skill/target',
                                                ros_util.STREAM_QOS)
        self.state_pub = self.create_publisher(String, '/skill/state', ros_util.LATCHED_QOS)
        self.progress_pub = self.create_publisher(String, '/skill/progress', 10)
        self.create_subscription(PoseStamped, '/arm/ee_pose', self._on_pose, ros_util.STREAM_QOS)
        self.create_subscription(TwistStamped, '/arm/ee_twist', self._on_twist,
                                 ros_util.STREAM_QOS)
        for name, callback in (('~/load', self._on_load), ('~/start', self._on_start),
                               ('~/stop', self._on_stop)):
            self.create_service(Trigger, name, callback)
        # ~/train trains in its callback, for seconds: a helper node serves it on threads of
        # its own (see main), so this node's executor keeps the 100 Hz stream on time and the
        # other services answering. Reentrant: a second ~/train meanwhile is refused at once.
        self.trainer = Node('skill_learner_trainer', context=self.context,
                            start_parameter_services=False)
        self.trainer.create_service(Trigger, self.resolve_service_name('~/train'),
                                    self._on_train, callback_group=ReentrantCallbackGroup())
        #: Held while a service checks and changes what the node is busy with.
        self._busy = threading.Lock()
        self.pose: PoseStamped | None = None
        #: Stamp (ns) of the arm status the last command answered.
        self._answered_ns = 0
        #: (stamp, velocity) of the last commands, for the lead compensation.
        self._sent: deque[tuple[float, np.ndarray]] = deque(maxlen=10)
        self.twist: TwistStamped | None = None
        self.policy: SkillPolicy | None = None
        self.model_info: dict = {}
        #: Watchdog of a running stream (None when no skill streams).
        self.watchdog = None
        self._lead = True
        self._vprev_measured = False
        self._lead_in = self._lead_out = 0.0
        #: Skill time at which the running skill's motion ended (None while it moves).
        self._motion_end: float | None = None
        self.t_start = 0.0
        self._last_progress = 0.0
        self._publish_state('idle', 'no skill running')

    # state / input -------------------------------------------------------------------
    def _publish_state(self, state: str, reason: str, **extra: object) -> None:
        self.state = state
        self.state_pub.publish(json_msg({'state': state, 'reason': reason, **extra}))
        self.get_logger().info(f'state {state}: {reason}')

    def _on_pose(self, msg: PoseStamped) -> None:
        if ros_util.all_finite(position_of(msg)):
            self.pose = msg
            self._answer_status()

    def _on_twist(self, msg: TwistStamped) -> None:
        if ros_util.all_finite(linear_of(msg)):
            self.twist = msg
            self._answer_status()

    def _answer_status(self) -> None:
        """Tick once per arm status: when its pose and twist (one stamp) have both arrived."""
        if self.watchdog is None or self.pose is None or self.twist is None:
            return
        if self.pose.header.stamp != self.twist.header.stamp:
            return
        stamp_ns = Time.from_msg(self.pose.header.stamp).nanoseconds
        if stamp_ns <= self._answered_ns:
            return
        self._answered_ns = stamp_ns
        self._tick()

    def _arm_state_problem(self) -> str:
        """Why the arm status is unusable now ('' if it is fresh)."""
        for name, msg in (('/arm/ee_pose', self.pose), ('/arm/ee_twist', self.twist)):
            if msg is None:
                return f'no {name} received'
            if ros_util.is_stale(self, msg.header.stamp, self.stale_s):
                age = ros_util.stamp_age_s(self, msg.header.stamp)
                return f'{name} is stale ({age:.3f} s old)'
        return ''

    def _param(self, name: str):
        return self.get_parameter(name).value

    # training ------------------------------------------------------------------------
    def _train_request(self) -> dict:
        """Check the training parameters; raise ValueError with the reason."""
        learner = self._param('learner')
        if learner not in LEARNERS:
            raise ValueError(f'unknown learner {learner!r}; use one of {sorted(LEARNERS)}')
        paths = list(self._param('bag_paths'))
        if not paths:
            raise ValueError('parameter bag_paths is empty')
        data_root = Path(self._param('data_root')).expanduser()
        bags = [resolve_inside(p, data_root) for p in paths]
        for bag in bags:
            if not bag.exists():
                raise ValueError(f'bag {bag} does not exist')
        root = Path(self._param('model_root')).expanduser().resolve()
        target = model_dir(root, self._param('skill'), learner, self._param('use_time'))
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=target.parent):
                pass
        except OSError as error:
            raise ValueError(f'model directory {target.parent} is not writable: {error}') \
                from error
        return {'learner': learner, 'bags': bags, 'root': root, 'skill': self._param('skill'),
                'use_time': bool(self._param('use_time'))}

    def _make_model(self, learner: str, use_time: bool):
        seed = int(self._param('seed'))
        if learner == 'nn':
            return LEARNERS['nn'](use_time=use_time, n_threads=int(self._param('nn_threads')),
                                  seed=seed)
        return LEARNERS['svr'](kernel=self._param('kernel'), search=self._param('search'),
                               n_jobs=int(self._param('n_jobs')), use_time=use_time, seed=seed)

    def _progress(self, stage: str, fraction: float, detail: dict) -> None:
        now = time.monotonic()
        if now - self._last_progress < 1.0 / PROGRESS_RATE and fraction < 1.0:
            return
        self._last_progress = now
        self.progress_pub.publish(json_msg({'stage': stage, 'fraction': round(fraction, 4),
                                            **detail}))
        self.get_logger().info(f'training {stage}: {100 * fraction:.0f} % {detail}',
                               throttle_duration_sec=2.0)

    def _train(self, req: dict, model) -> tuple[bool, dict | str, object]:
        """Read the bags and fit ``model``: (True, summary, model) or (False, reason, None)."""
        try:
            start = time.perf_counter()
            self._progress('reading', 0.0, {'bags': [str(b) for b in req['bags']]})
            demos = []
            for bag in req['bags']:
                try:
                    demos.append(read_trajectory(bag))
                except (BagError, ValueError) as error:
                    raise ValueError(f'bag {bag.name}: {error}') from error
            read_s = time.perf_counter() - start
            model.progress = self._progress
            path, meta = train_and_store(model, demos, req['root'], req['skill'])
            summary = {
                'model_dir': str(path), 'learner': meta['learner'], 'skill': req['skill'],
                'use_time': req['use_time'], 'demos': len(demos), 'samples': meta['n_samples'],
                'read_time_s': round(read_s, 3), 'training_time_s': meta['training_time_s'],
                'cv_error': meta['cv_error'], 'train_rmse_mps': meta['train_rmse_mps'],
                'model_bytes': meta['model_bytes'], 'duration_s': meta['duration_s'],
            }
            for key in ('hidden', 'best', 'n_sv'):
                if key in meta:
                    summary[key] = meta[key]
            return True, summary, model
        except Exception as error:  # the node must survive any failure of a training run
            names = ', '.join(bag.name for bag in req['bags'])
            return False, f'training on {names} failed: {type(error).__name__}: {error}', None

    def _on_train(self, request: Trigger.Request, response: Trigger.Response):
        with self._busy:
            if self.state in ('running', 'training'):
                response.success, response.message = False, f'busy ({self.state})'
                return response
            try:
                req = self._train_request()
                model = self._make_model(req['learner'], req['use_time'])
            except ValueError as error:
                response.success, response.message = False, str(error)
                self.get_logger().warning(f'~/train refused: {error}')
                return response
            self._publish_state('training', f'{req["learner"]} on {len(req["bags"])} bag(s)')
        ok, payload, fitted = self._train(req, model)  # on a thread of the helper node
        if ok:
            self.policy = SkillPolicy(fitted)
            self.model_info = payload
            self._publish_state('idle', 'trained', model=payload['model_dir'])
            response.success, response.message = True, json.dumps(payload)
        else:
            self._publish_state('error', f'training failed: {payload}')
            response.success, response.message = False, payload
        return response

    # load / start / stop -------------------------------------------------------------
    def _on_load(self, request: Trigger.Request, response: Trigger.Response):
        with self._busy:
            return self._load(response)

    def _on_start(self, request: Trigger.Request, response: Trigger.Response):
        with self._busy:
            return self._start(response)

    def _load(self, response: Trigger.Response) -> Trigger.Response:
        if self.state in ('running', 'training'):
            response.success, response.message = False, f'busy ({self.state})'
            return response
        try:
            root = Path(self._param('model_root')).expanduser().resolve()
            path = model_dir(root, self._param('skill'), self._param('learner'),
                             self._param('use_time'))
            model = load_model(path)
        except (ValueError, OSError, KeyError) as error:
            response.success, response.message = False, f'cannot load: {error}'
            return response
        self.policy = SkillPolicy(model)
        meta = model.metadata()
        self.model_info = {'model_dir': str(path), 'learner': meta['learner'],
                           'duration_s': meta['duration_s'], 'cv_error': meta['cv_error']}
        response.success, response.message = True, json.dumps(self.model_info)
        return response

    def _start(self, response: Trigger.Response) -> Trigger.Response:
        problem = ''
        if self.policy is None:
            problem = 'no model: call ~/train or ~/load first'
        elif self.state in ('running', 'training'):
            problem = f'busy ({self.state})'
        else:
            problem = self._arm_state_problem()
        if problem:
            response.success, response.message = False, problem
            return response
        self.policy.reset()
        self._sent.clear()
        # Read once per run: the 100 Hz tick does not look parameters up.
        self._lead = bool(self._param('lead_compensation'))
        self._vprev_measured = self._param('previous_velocity') == 'measured'
        self._lead_in = float(self._param('lead_in'))
        self._lead_out = float(self._param('lead_out'))
        self._motion_end = None
        self.t_start = self.get_clock().now().nanoseconds * 1e-9
        self._answered_ns = Time.from_msg(self.pose.header.stamp).nanoseconds
        # The stream itself follows the arm status; the watchdog only notices its loss.
        self.watchdog = self.create_timer(self.stale_s / 5.0, self._watchdog)
        self._publish_state('running', 'streaming the skill', **self.model_info)
        response.success = True
        response.message = json.dumps({'duration_s': self.policy.duration,
                                       'lead_in_s': self._lead_in,
                                       'lead_out_s': self._lead_out,
                                       'start': position_of(self.pose).tolist()})
        return response

    def _halt(self, state: str, reason: str) -> None:
        if self.watchdog is not None:
            self.destroy_timer(self.watchdog)
            self.watchdog = None
        stamp = self.get_clock().now().to_msg()
        self.cmd_pub.publish(twist_msg(stamp, FRAME, np.zeros(3)))
        # A recording can check that it holds the stream's end (its tail was not lost).
        last = {'last_target_s': self._sent[-1][0]} if self._sent else {}
        self._publish_state(state, reason, **last)

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response):
        if self.state != 'running':
            response.success, response.message = True, f'nothing running ({self.state})'
            return response
        self._halt('idle', 'stopped by ~/stop')
        response.success, response.message = True, 'stopped'
        return response

    def _watchdog(self) -> None:
        problem = self._arm_state_problem()
        if problem:
            self._halt('error', f'arm status lost: {problem}')

    def _tick(self) -> None:
        now = self.get_clock().now()
        now_s = now.nanoseconds * 1e-9
        silent = now_s - (self._sent[-1][0] if self._sent else self.t_start)
        if silent > self.stale_s:
            # The arm halted on the stale commands, and the skill's time went on: going on
            # would jump along the letter (or past its end), not write it.
            self._halt('error', f'the stream stalled: no command for {silent:.3f} s '
                                f'(stale after {self.stale_s:.3f} s)')
            return
        # The skill's time: negative during the lead-in, which holds the start; past the
        # motion's end during the lead-out, which holds the end.
        t = now_s - self.t_start - self._lead_in
        if self._motion_end is None and self.policy.finished(t):
            self._motion_end = t
        if self._motion_end is not None and t - self._motion_end >= self._lead_out:
            held = f', its end held {t - self._motion_end:.2f} s' if self._lead_out else ''
            self._halt('finished', f'skill ended after {self._motion_end:.2f} s{held}')
            return
        pos = position_of(self.pose)
        if self._motion_end is None and self.policy.off_course(pos):
            # Ended, not failed: a diverging field is a (bad) result to be scored.
            self._halt('finished', f'skill stopped after {t:.2f} s: it left the letter region')
            return
        if self._lead:
            measured_at = Time.from_msg(self.pose.header.stamp).nanoseconds * 1e-9
            pos = self.policy.lead_compensated(pos, measured_at, self._sent)
        if t < 0.0 or self._motion_end is not None:
            vel = np.zeros(3)  # the lead-in and the lead-out hold still
        elif self._vprev_measured:
            vel = self.policy.step(pos, linear_of(self.twist), t)
        else:
            vel = self.policy.step(pos, self._sent[-1][1] if self._sent else np.zeros(3), t)
        stamp = now.to_msg()
        self._sent.append((now_s, vel))
        self.cmd_pub.publish(twist_msg(stamp, FRAME, vel))
        self.target_pub.publish(pose_msg(stamp, FRAME, self.policy.target(pos, vel)))

    def shutdown(self) -> None:
        """Send a zero command if a skill is streaming."""
        if self.watchdog is not None:
            self._halt('idle', 'node shutting down')


def main(args: list[str] | None = None) -> int:
    """Console script ``skill_learner_node``."""
    return ros_util.run_node(SkillLearnerNode, args, on_shutdown=lambda n: n.shutdown(),
                             helper_nodes=lambda n: [n.trainer])


if __name__ == '__main__':
    raise SystemExit(main())
