"""Simulated Phantom Omni: a stylus integrated at 1 kHz, moved by a hand model and /omni/force.

Every publish tick (``publish_rate``, 100 Hz) the node integrates as many 1 ms substeps as wall
time has passed (so the simulation keeps real time) and publishes /omni/pose and (while
someone subscribes) /omni/twist and /omni/pen_down once per publish period of simulated time:
a late tick delivers the samples it caught up on, each stamped with the time it describes.

``hand`` chooses who holds the stylus: ``expert`` or ``novice`` write ``glyph`` after
~/start, ``none`` leaves the stylus to the device forces alone, and ``relay`` runs no
simulation but republishes a real driver's pose (``relay_topic``, by default /phantom/pose
of the ROS 2 Phantom Omni / Geomagic Touch drivers) as /omni/pose, with a finite-difference
twist, restamped and in the omni frame. /omni/state (latched JSON) says idle, writing or
done.

With ``learning_rate`` > 0 (read at each ~/start) the novice learns over trials
(:class:`hands.NoviceLearning`): a trial ends on ~/stop or the next ~/start, and if the
device's force guided the hand through at least half its letter, its plan of the letter moves
that fraction toward the path it felt from the letter's start to the trial's end (call
~/stop when the guidance ends). The plan is kept until the node restarts or
``glyph`` or ``seed`` change; ~/start's reply says how many trials it learned from, ~/stop's
whether it learned and from how many seconds of the letter (``felt_s``). ~/forget, after a
trial, undoes what that trial taught (an experiment repeats a trial whose recording was lost).
~/stop also says how old the /omni/force it applied was at its ticks since ~/start
(``force_age_ms``: ticks, p50, p99, max; fresh forces only): the guidance-to-device half of
the haptic loop's delay (guidance's ~/take_pose_age ``pose_age_ms`` is the other half).

The services run on a helper node's thread, so that planning a novice's hand (0.1-0.2 s) does
not stall the ticks: a stalled tick catches up on the poses of the stall, each stamped with the
moment it describes, and they reach guidance that much late.
"""

from __future__ import annotations

from collections import deque
import json
import sys
import threading
import time

from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.time import Time
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from haptic_teleop import ros_util
from haptic_teleop.hands import ExpertHand, ImpedanceHand, NoviceHand, NoviceLearning
from haptic_teleop.handwriting import PEN_DOWN_Z, check_text, expert_trajectory
from haptic_teleop.ros_msgs import json_msg, pose_msg, position_of, twist_msg
from haptic_teleop.stylus import OMNI_FORCE_LIMIT, StylusSim
from haptic_teleop.workspace import default_map

HANDS = ('expert', 'novice', 'none', 'relay')
#: Force ages kept per trial (a minute at 500 Hz; a longer trial reports its last minute).
FORCE_AGES_KEPT = 30_000
FRAME = 'omni'
#: Substeps integrated at most per tick: a stall of up to 0.25 s is caught up (real time).
MAX_SUBSTEPS = 250
#: GIL switch interval (s; Python's default 5 ms): while a service plans a hand, a 500 Hz
#: tick waiting for the GIL would wait up to 5 ms each time and fall behind by the plan's
#: length; at 0.5 ms it kept within 2 ms of its schedule.
SWITCH_INTERVAL_S = 0.0005


class OmniDeviceNode(Node):
    """The simulated device (or a relay of a real one); see the module docstring."""

    def __init__(self) -> None:
        super().__init__('omni_device')
        box = default_map()
        self.hand_kind = ros_util.declare_choice(
            self, 'hand', 'expert', HANDS, 'Who holds the stylus.')
        self.glyph = check_text(ros_util.declare_str(
            self, 'glyph', '3', 'Text the hand writes on ~/start (digits and Latin letters).'))
        self.seed = ros_util.declare_int(self, 'seed', 1, 0, 1_000_000, 'Repetition seed.')
        self.publish_rate = ros_util.declare_float(
            self, 'publish_rate', 100.0, 10.0, 1000.0, 'Pose/twist/pen publish rate (Hz).')
        sim_rate = ros_util.declare_float(
            self, 'sim_rate', 1000.0, 200.0, 5000.0, 'Stylus integration rate (Hz).')
        half = [ros_util.declare_float(
            self, f'box_half_{axis}', float(box.device_max[k]), 0.005, 0.3,
            f'Half size of the workspace box along {axis} (m), centred on the origin.')
            for k, axis in enumerate('xyz')]
        mass = ros_util.declare_float(self, 'mass', 0.05, 0.005, 1.0,
                                      'Effective stylus mass (kg).')
        damping = ros_util.declare_float(self, 'damping', 0.3, 0.0, 20.0,
                                         'Stylus viscous damping (N s/m).')
        self.force_limit = ros_util.declare_float(
            self, 'force_limit', OMNI_FORCE_LIMIT, 0.1, 10.0, 'Device force saturation (N).')
        start_at_glyph = ros_util.declare_bool(
            self, 'start_at_glyph', True,
            'Rest the stylus above the first stroke of glyph at start-up (else at the origin).')
        surface = ros_util.declare_bool(
            self, 'writing_surface', False,
            'A virtual paper: the stylus cannot go below the pen-down plane z = 0, which the '
            'workspace map takes onto the paper of the arm (hard wall, like the box).')
        ros_util.declare_float(
            self, 'learning_rate', 0.0, 0.0, 1.0,
            'hand=novice: after a guided trial the plan moves this fraction toward the path '
            'felt (0: the novice does not learn; read at each ~/start).')
        relay_topic = ros_util.declare_str(
            self, 'relay_topic', '/phantom/pose', 'Real driver pose topic (hand=relay).')
        self.add_on_set_parameters_callback(self._check_parameters)

        self.box_max = np.array(half)
        box_min = -self.box_max
        if surface:
            box_min[2] = 0.0
        self.sim = StylusSim(mass=mass, damping=damping, dt=1.0 / sim_rate,
                             box_min=box_min, box_max=self.box_max,
                             force_limit=self.force_limit)
        if start_at_glyph and self.hand_kind in ('expert', 'novice'):
            self.sim.reset(expert_trajectory(self.glyph, self.seed, rate_hz=100.0).pos[0])
        self.hand: ImpedanceHand | None = None
        self.learning: NoviceLearning | None = None
        self.trial_rate = 0.0
        self.hand_t0 = 0.0
        self.state = ''
        self.force = np.zeros(3)
        self.force_stamp_ns = 0
        #: Age (s) of the force applied at each tick of the trial (fresh forces only): the
        #: guidance-to-device half of the haptic loop's delay, reported by ~/stop.
        self.force_ages: deque[float] = deque(maxlen=FORCE_AGES_KEPT)
        self._warn = ros_util.ThrottledWarnings(self.get_logger(), 1.0)
        self.last_wall = time.monotonic()
        self.substeps = 0
        self.per_sample = max(1, int(round(sim_rate / self.publish_rate)))
        self.relay_last: tuple[int, np.ndarray] | None = None

        self._pose_out = pose_msg(Time().to_msg(), FRAME, np.zeros(3))
        self._twist_out = twist_msg(Time().to_msg(), FRAME, np.zeros(3))
        self.pose_pub = self.create_publisher(PoseStamped, '/omni/pose', ros_util.STREAM_QOS)
        self.twist_pub = self.create_publisher(TwistStamped, '/omni/twist', ros_util.STREAM_QOS)
        self.pen_pub = self.create_publisher(Bool, '/omni/pen_down', ros_util.STREAM_QOS)
        self.state_pub = self.create_publisher(String, '/omni/state', ros_util.LATCHED_QOS)
        # taken by each simulation tick, which reads the force once (500 Hz: no executor)
        self._forces = ros_util.PolledStream(self, WrenchStamped, '/omni/force', 'wrench.force')
        #: Held by each tick and by the services while they change the trial.
        self._trial_lock = threading.Lock()
        # The services take turns (the helper node's one callback group) on a thread of their
        # own (see main), beside this node's executor, which runs the ticks.
        self.service_node = Node('omni_device_services', context=self.context,
                                 start_parameter_services=False)
        for name, callback in (('~/start', self._on_start), ('~/stop', self._on_stop),
                               ('~/forget', self._on_forget)):
            self.service_node.create_service(Trigger, self.resolve_service_name(name), callback)
        if self.hand_kind in ('expert', 'novice'):  # the hands that ~/start plans
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        if self.hand_kind == 'relay':
            self.create_subscription(PoseStamped, relay_topic, self._on_relay,
                                     ros_util.STREAM_QOS)
        else:
            self.create_timer(1.0 / self.publish_rate, self._on_tick)
        self._set_state('idle')
        self.get_logger().info(
            f'hand={self.hand_kind} glyph={self.glyph!r} seed={self.seed} '
            f'{self.publish_rate:.0f} Hz publish, {sim_rate:.0f} Hz integration'
            + (f', relaying {relay_topic}' if self.hand_kind == 'relay' else ''))

    def destroy_node(self) -> None:
        """Destroy the node and the hidden reader of /omni/force."""
        self._forces.destroy()
        super().destroy_node()

    # parameters and state ------------------------------------------------------------
    def _check_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult

        for param in params:
            if param.name == 'glyph':
                try:
                    check_text(param.value)
                except ValueError as error:
                    return SetParametersResult(successful=False, reason=str(error))
            if param.name in ('hand', 'box_half_x', 'box_half_y', 'box_half_z', 'mass',
                              'damping', 'sim_rate', 'publish_rate', 'relay_topic',
                              'writing_surface'):
                return SetParametersResult(
                    successful=False, reason=f'{param.name} is fixed at start-up')
        return SetParametersResult(successful=True)

    def _set_state(self, state: str, **extra: object) -> None:
        if state != self.state:
            self.state = state
            self.state_pub.publish(json_msg({'state': state, 'hand': self.hand_kind,
                                             'glyph': self.glyph, 'seed': self.seed, **extra}))

    # services ------------------------------------------------------------------------
    def _on_start(self, request, response):
        if self.hand_kind not in ('expert', 'novice'):
            response.success = False
            response.message = f'hand is {self.hand_kind!r}: only expert or novice can write'
            return response
        if self.state == 'writing':
            response.success = False
            response.message = 'already writing; call ~/stop first'
            return response
        self._end_trial()
        with self._trial_lock:
            start = self.sim.pos.copy()
        glyph = str(self.get_parameter('glyph').value)
        seed = int(self.get_parameter('seed').value)
        try:
            # while the ticks go on: without a hand, the stylus rests under the device force
            hand = self._new_hand(glyph, seed, start)
        except ValueError as error:
            response.success = False
            response.message = str(error)
            return response
        with self._trial_lock:
            self.glyph, self.seed = glyph, seed
            learned = self.learning.trials if isinstance(hand, NoviceHand) else 0
            # The hand starts now, from where the stylus was when the plan began (it rested):
            # the simulation's clock lags by the time since its last tick.
            self.hand, self.hand_t0 = hand, self.sim.t + (time.monotonic() - self.last_wall)
            self.force_ages.clear()
            self._set_state('writing', duration=round(hand.duration, 3))
        response.success = True
        response.message = json.dumps({'hand': self.hand_kind, 'glyph': glyph, 'seed': seed,
                                       'duration': round(hand.duration, 3),
                                       'writing_onset': round(hand.writing_onset, 3),
                                       'letter_duration': round(
                                           hand.duration - hand.letter_start, 3),
                                       'trials_learned': learned,
                                       'started_at': self.get_clock().now().nanoseconds * 1e-9})
        return response

    def _on_stop(self, request, response):
        was, learned, felt = self._end_trial()
        self._set_state('idle')
        with self._trial_lock:
            # the trial's poses end with the last one sent (a late tick's catch-up comes
            # after): the refilled message holds its stamp (0 before the first)
            last_pose_ns = ros_util.stamp_ns(self._pose_out.header.stamp)
        response.success = True
        response.message = json.dumps({
            'stopped': was, 'learned': learned, 'felt_s': round(felt, 3),
            'last_pose_at': last_pose_ns * 1e-9,
            'force_age_ms': ros_util.age_summary_ms(self.force_ages)})
        return response

    def _on_forget(self, request, response):
        if self.hand is not None:
            response.success = False
            response.message = 'a trial is under way; call ~/stop first'
            return response
        forgot = self.learning is not None and self.learning.forget_trial()
        learned = 0 if self.learning is None else self.learning.trials
        if forgot:
            self.get_logger().info(f"the novice forgot its last trial's lesson; it has "
                                   f'learned from {learned} trials')
        response.success = True
        response.message = json.dumps({'forgot': forgot, 'trials_learned': learned})
        return response

    def _new_hand(self, glyph: str, seed: int, start: np.ndarray) -> ImpedanceHand:
        """Return the hand of a new trial, reaching from ``start`` (a novice: its plan)."""
        if self.hand_kind == 'expert':
            self.trial_rate = 0.0  # an expert's trial teaches the novice's memory nothing
            return ExpertHand(glyph, seed, start=start)
        if self.learning is None or (self.learning.text, self.learning.seed) != (glyph, seed):
            self.learning = NoviceLearning(glyph, seed)
        self.trial_rate = float(self.get_parameter('learning_rate').value)
        return self.learning.hand(start)

    def _end_trial(self) -> tuple[str, bool, float]:
        """Let go of the stylus; a learning novice learns.

        Returns the state the trial ended in, whether the novice learned and from how many
        seconds. The ticks go on while it learns: from the hand's release, they feel nothing
        more.
        """
        with self._trial_lock:
            hand, self.hand = self.hand, None
            state = self.state
        if not isinstance(hand, NoviceHand) or self.trial_rate <= 0.0:
            return state, False, 0.0
        learned, felt = self.learning.end_trial(self.trial_rate)
        if learned:
            self.get_logger().info(
                f'the novice learned from trial {self.learning.trials} ({felt:.2f} s felt): '
                f'its plan of {self.glyph!r} now lasts {self.learning.plan.duration:.2f} s')
        elif felt > 0.0:
            self.get_logger().info(
                f'the novice learned nothing: guided for {felt:.2f} s of its '
                f'{self.learning.plan.duration:.2f} s letter')
        return state, learned, felt

    # device force ----------------------------------------------------------------------
    def _take_force(self) -> None:
        """Keep the newest finite /omni/force that arrived since the last tick."""
        for stamp_ns, values in self._forces.take():
            if ros_util.all_finite(values):
                self.force, self.force_stamp_ns = np.array(values), stamp_ns
            else:
                self._warn('force', 'dropping /omni/force with NaN or inf')

    def _device_force(self) -> np.ndarray:
        age = ros_util.ns_age_s(self, self.force_stamp_ns)
        if ros_util.age_is_stale(age):
            return np.zeros(3)
        if self.hand is not None:
            self.force_ages.append(age)
        return self.force

    # simulation --------------------------------------------------------------------------
    def _on_tick(self) -> None:
        with self._trial_lock:
            self._tick()

    def _tick(self) -> None:
        now_wall = time.monotonic()
        steps = int(round((now_wall - self.last_wall) / self.sim.dt))
        if steps <= 0:
            return
        self.last_wall += steps * self.sim.dt
        if steps > MAX_SUBSTEPS:
            steps, self.last_wall = MAX_SUBSTEPS, now_wall
        self._take_force()
        device = self._device_force()
        hand = self.hand
        # the learning novice feels its trial (decided once per tick, not per substep)
        feel = self.learning.feel if hand is not None and self.trial_rate > 0.0 else None
        zero = np.zeros(3)
        # Like a device driver, deliver one sample per publish period of device time (every
        # per_sample substeps), even when this tick comes late; each is stamped with the
        # moment it describes.
        now = self.get_clock().now()
        for done in range(1, steps + 1):
            f_hand = zero if hand is None else hand.force(self.sim.t - self.hand_t0,
                                                          self.sim.pos, self.sim.vel)
            if feel is not None:
                feel(self.sim.t - self.hand_t0, self.sim.pos, device)
            self.sim.step(f_hand, device)
            self.substeps += 1
            if self.substeps % self.per_sample == 0:
                age_ns = int((steps - done) * self.sim.dt * 1e9)
                self._publish(self.sim.pos, self.sim.vel, now - Duration(nanoseconds=age_ns))
        if hand is not None and self.state == 'writing' and \
                self.sim.t - self.hand_t0 >= hand.duration:
            self._set_state('done', duration=round(hand.duration, 3))

    def _publish(self, pos: np.ndarray, vel: np.ndarray, at: Time | None = None) -> None:
        """Publish one sample; the twist and pen state only while someone listens (500 Hz).

        The messages are built once and refilled: publish serialises them at once.
        """
        stamp = (self.get_clock().now() if at is None else at).to_msg()
        pose, twist = self._pose_out, self._twist_out
        pose.header.stamp = twist.header.stamp = stamp
        p, v = pose.pose.position, twist.twist.linear
        p.x, p.y, p.z = pos.tolist()
        v.x, v.y, v.z = vel.tolist()
        self.pose_pub.publish(pose)
        if self.twist_pub.get_subscription_count():
            self.twist_pub.publish(twist)
        if self.pen_pub.get_subscription_count():
            self.pen_pub.publish(Bool(data=bool(pos[2] <= PEN_DOWN_Z)))

    # relay of a real device ----------------------------------------------------------------
    def _on_relay(self, msg: PoseStamped) -> None:
        pos = position_of(msg)
        if not np.all(np.isfinite(pos)):
            self.get_logger().warning('dropping relayed pose with NaN or inf',
                                      throttle_duration_sec=1.0)
            return
        if np.any(np.abs(pos) > self.box_max):
            self.get_logger().warning(
                f'relayed pose {np.round(pos, 4).tolist()} outside the workspace box; clamped',
                throttle_duration_sec=1.0)
            pos = np.clip(pos, -self.box_max, self.box_max)
        stamp = msg.header.stamp
        # Integer nanoseconds: an epoch stamp as float seconds keeps only 0.2 us, 2e-5 of a
        # 10 ms sample period.
        t_ns = ros_util.stamp_ns(stamp) or time.monotonic_ns()
        vel = np.zeros(3)
        if self.relay_last is not None and t_ns - self.relay_last[0] > 1000:
            dt = (t_ns - self.relay_last[0]) * 1e-9
            vel = (pos - self.relay_last[1]) / dt if dt < 0.5 else vel
        self.relay_last = (t_ns, pos)
        self._publish(pos, vel)


def main(args=None) -> int:
    """Console script ``omni_device_node``."""
    return ros_util.run_node(OmniDeviceNode, args, helper_nodes=lambda node: [node.service_node])
