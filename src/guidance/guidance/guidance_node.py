"""Guidance node: renders the learned skill (or passive centring) as a force on the Omni.

Inputs: /skill/target (PoseStamped, arm_base) with /arm/cmd_vel (TwistStamped, arm_base),
mapped into the device frame with the inverse workspace map; /omni/pose, taken by the servo
thread at each tick (:class:`haptic_teleop.ros_util.PolledStream`) and differentiated for the
device's velocity (:class:`guidance.device_input.PoseVelocity`).
A servo thread runs :class:`guidance.renderer.ForceRenderer` at ``servo_rate`` (1 kHz) and
publishes on /omni/force (WrenchStamped, omni) at ``publish_rate`` (at most ``servo_rate``),
from the servo tick that starts each period (:class:`guidance.servo.RateDivider`: skipped
servo ticks lose no message).
Servo timing goes to /guidance/servo_stats (JSON at 1 Hz: totals and the last second, with
the count of stale-input outages, and ``pose_age``: how old the newest /omni/pose was when
each force was published, the device-to-guidance half of the haptic loop's delay);
~/take_pose_age (std_srvs/Trigger) replies with those ages since its previous call
(``pose_age_ms``: ticks, p50, p99, max), a trial's share when called around it. The learned path
and the current force go to /guidance/markers (MarkerArray, 10 Hz, while someone subscribes). A
zero force is published on shutdown.
"""

from __future__ import annotations

from collections import deque
import json
import math
import sys
import time

from geometry_msgs.msg import Point, PoseStamped, TwistStamped, WrenchStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from guidance.device_input import PoseVelocity
from guidance.renderer import MODES, ForceRenderer, RendererConfig, plausible
from guidance.servo import RateDivider, ServoLoop, StreamAges
from haptic_teleop import ros_util
from haptic_teleop.paths import resolve_inside
from haptic_teleop.workspace import WorkspaceMap, default_config_path

#: Marker arrow length per newton of force (m/N).
ARROW_SCALE = 0.02
#: Learned-path points kept for the marker (15 s at 100 Hz).
PATH_POINTS = 1500

_FLOAT_PARAMS = {
    # name: (default, low, high, description)
    # The Phantom Omni's rated stiffness is at least 1.02 N/mm on its weakest axis.
    'stiffness': (300.0, 0.0, 1000.0, 'Guidance spring stiffness K (N/m).'),
    'damping': (2.0, 0.0, 10.0, 'Guidance damping B on c_dot - x_dot (N s/m).'),
    'deadband': (0.0, 0.0, 0.01, 'Guidance deadband radius (m); 0 = none.'),
    'centring_stiffness': (40.0, 0.0, 200.0, 'Passive centring stiffness (N/m).'),
    'centring_damping': (0.5, 0.0, 5.0, 'Passive centring damping (N s/m).'),
    'centring_lag': (0.15, 0.01, 2.0, 'Lag of the centring centre behind the hand (s).'),
    'force_limit': (3.3, 0.0, 3.3, 'Peak force saturation (N); Omni peak 3.3 N.'),
    'continuous_limit': (0.0, 0.0, 0.88, 'RMS force limit (N) via a thermal model; 0 = off.'),
    'thermal_tau': (10.0, 0.5, 120.0, 'Time constant of the thermal model (s).'),
    'ramp_in': (0.3, 0.0, 5.0, 'Force ramp-in time when inputs become fresh (s).'),
    'ramp_out': (0.015, 0.0, 0.02, 'Force ramp-out time on stale inputs or off (s).'),
    'stale_timeout': (0.1, 0.01, 0.1, 'Inputs older than this are stale (s).'),
    'max_extrapolation': (0.02, 0.0, 0.05, 'Longest extrapolation of the setpoint path past '
                          'its last setpoint (s).'),
    'pose_extrapolation': (0.02, 0.0, 0.05, 'Longest extrapolation of the device pose over '
                           'its age (s); 0 = the newest pose as it is.'),
    'interpolation_delay': (0.01, 0.0, 0.05, 'Render the setpoint path this late (s).'),
    'timing_gain': (0.0, 0.0, 50.0, 'Gain (1/s) by which the centre slows for a stylus '
                    'that lags along the path: rate 1 - gain x lag (guidance.timing); 0 = '
                    'time-indexed.'),
    # at most the stale timeout's bound: the letter's end is rendered before the force ramps out
    'max_lag': (0.0, 0.0, 0.1, 'Longest the centre may wait behind the skill stream (s).'),
    'integral_gain': (0.0, 0.0, 10000.0, 'Leaky integral of the guidance error, N/(m s): '
                      'stiffer below 1/integral_leak rad/s only (guidance.fields); 0 = off.'),
    'integral_leak': (0.5, 0.05, 5.0, 'Leak time constant of the integral (s).'),
    'integral_limit': (1.5, 0.0, 3.3, 'Largest integral force (N).'),
    'max_damping': (5.0, 0.0, 20.0, 'Cap of the passivity controller damping (N s/m).'),
    'servo_rate': (1000.0, 100.0, 2000.0, 'Servo loop rate (Hz).'),
    'publish_rate': (250.0, 10.0, 1000.0, 'Rate of /omni/force messages (Hz).'),
    'marker_rate': (10.0, 0.0, 30.0, 'Rate of /guidance/markers (Hz); 0 = off.'),
    'servo_spin': (0.0, 0.0, 0.0005, 'Busy-wait before each servo deadline (s).'),
    'velocity_cutoff': (0.0, 0.0, 200.0, 'Low-pass cutoff of the velocity differentiated from '
                        '/omni/pose (Hz); 0 = none (a real encoder: about 20).'),
}
#: Longest time step a late servo tick may advance the ramps and filters by (s).
_MAX_TICK_GAP_S = 0.005
#: Parameters that may change while the node runs (the servo rates may not).
_LIVE = {'mode', 'passivity', *(set(_FLOAT_PARAMS) - {'servo_rate', 'publish_rate',
                                                    'marker_rate', 'servo_spin'})}
# servo_priority, workspace_config and config_root are start-up only as well.


def _stamp_s(stamp) -> float:
    return ros_util.stamp_ns(stamp) * 1e-9


class GuidanceNode(Node):
    """ROS shell around the force renderer and its servo thread."""

    def __init__(self) -> None:
        super().__init__('guidance')
        values = {name: ros_util.declare_float(self, name, *spec)
                  for name, spec in _FLOAT_PARAMS.items()}
        mode = ros_util.declare_choice(self, 'mode', 'active', MODES,
                                       'active: learned-path guidance; passive: centring '
                                       'during teleoperation; off: zero force.')
        priority = ros_util.declare_int(self, 'servo_priority', 0, 0, 99,
                                        'SCHED_FIFO priority of the servo thread (0: normal '
                                        'scheduling; > 0 needs CAP_SYS_NICE).')
        passivity = ros_util.declare_bool(self, 'passivity', True,
                                          'Time-domain passivity controller on.')
        config_root = ros_util.declare_str(
            self, 'config_root', str(default_config_path().parent),
            'Directory that workspace_config must lie in.')
        workspace_config = ros_util.declare_str(
            self, 'workspace_config', 'workspace.yaml',
            'Workspace map YAML (relative to config_root).')
        self.workspace = WorkspaceMap.from_yaml(resolve_inside(workspace_config, config_root))
        self._values = {**values, 'mode': mode, 'passivity': passivity}
        self.renderer = ForceRenderer(self._config())

        self._cmd_vel: tuple[float, np.ndarray] | None = None
        self._last_target: tuple[float, np.ndarray] | None = None
        self._path: deque[Point] = deque(maxlen=PATH_POINTS)
        self._warn = ros_util.ThrottledWarnings(self.get_logger(), 1.0)
        self._velocity = PoseVelocity(cutoff_hz=values['velocity_cutoff'])
        self._rejected_forces = 0

        self._force_out = WrenchStamped()  # refilled by the servo: publish serialises at once
        self._force_out.header.frame_id = 'omni'
        qos = ros_util.STREAM_QOS
        self.force_pub = self.create_publisher(WrenchStamped, '/omni/force', qos)
        self.stats_pub = self.create_publisher(String, '/guidance/servo_stats', 10)
        self.marker_pub = self.create_publisher(MarkerArray, '/guidance/markers', 10)
        self.create_subscription(PoseStamped, '/skill/target', self._on_target, qos)
        self.create_subscription(TwistStamped, '/arm/cmd_vel', self._on_cmd_vel, qos)
        self._poses = ros_util.PolledStream(self, PoseStamped, '/omni/pose', 'pose.position',
                                            qos)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        servo_rate = values['servo_rate']
        self._dt = 1.0 / servo_rate
        self._force_rate = RateDivider(1.0 / values['publish_rate'], self._dt)
        self._last_tick_time = time.time()
        # A 1 kHz thread beside the executor: hand the GIL over quickly (default 5 ms).
        sys.setswitchinterval(0.0001)
        self.servo = ServoLoop(servo_rate, self._servo_tick, spin=values['servo_spin'],
                               priority=priority)
        #: Age (s) of the newest /omni/pose at each published force (the last 60 000 forces:
        #: 2 min at the novice study's 500 Hz): the device-to-guidance half of the loop's delay.
        self.pose_ages = StreamAges(self.renderer.config.stale_timeout)
        self.create_service(Trigger, '~/take_pose_age', self._on_take_pose_age)
        self.create_timer(1.0, self._publish_stats)
        if values['marker_rate'] > 0.0:
            self.create_timer(1.0 / values['marker_rate'], self._publish_markers)
        self.servo.start()
        time.sleep(0.01)
        if self.servo.priority_error:
            self.get_logger().warning(f'{self.servo.priority_error}; normal scheduling')
        self.get_logger().info(
            f'guidance: mode {mode}, K {values["stiffness"]} N/m, B {values["damping"]} N s/m, '
            f'limit {values["force_limit"]} N, servo {servo_rate:.0f} Hz, '
            f'/omni/force at {min(values["publish_rate"], servo_rate):.0f} Hz')

    def destroy_node(self) -> None:
        """Stop the servo, then destroy the node and the servo's hidden reader of /omni/pose."""
        self.servo.stop()
        self._poses.destroy()
        super().destroy_node()

    # parameters ------------------------------------------------------------------------
    def _config(self) -> RendererConfig:
        v = self._values
        return RendererConfig(**{k: v[k] for k in RendererConfig.__dataclass_fields__})

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        frozen = sorted(set(changes) - _LIVE - {'use_sim_time'})
        if frozen:
            return SetParametersResult(successful=False,
                                       reason=f'{frozen} can only be set at start-up')
        if 'mode' in changes and changes['mode'] not in MODES:
            return SetParametersResult(successful=False,
                                       reason=f'mode must be one of {list(MODES)}')
        self._values.update({k: v for k, v in changes.items() if k in _LIVE})
        self._velocity.cutoff_hz = float(self._values['velocity_cutoff'])
        self.renderer.apply_config(self._config())
        # a wait longer than the stale timeout is an outage, not a pose's age
        self.pose_ages.limit = self.renderer.config.stale_timeout
        self.get_logger().info(f'guidance parameters changed: {changes}')
        return SetParametersResult(successful=True)

    # inputs ----------------------------------------------------------------------------
    def _on_cmd_vel(self, msg: TwistStamped) -> None:
        v = msg.twist.linear
        vel = np.array([v.x, v.y, v.z])
        if not np.all(np.isfinite(vel)):
            self._warn('cmd_vel', 'dropping /arm/cmd_vel with NaN or inf')
            return
        self._cmd_vel = (_stamp_s(msg.header.stamp), self.workspace.velocity_to_device(vel))

    def _on_target(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        robot = np.array([p.x, p.y, p.z])
        t = _stamp_s(msg.header.stamp)
        if not (np.all(np.isfinite(robot)) and math.isfinite(t)):
            self._warn('target', 'dropping /skill/target with NaN or inf')
            return
        device = self.workspace.to_device(robot)
        if not self.workspace.in_device_box(device):
            self._warn('box', f'/skill/target {np.round(robot, 4).tolist()} maps outside the '
                              'device box; clamped')
            device = self.workspace.clamp_device(device)
        vel = None
        if self._cmd_vel is not None and abs(self._cmd_vel[0] - t) <= 0.05:
            vel = self._cmd_vel[1]
        elif self._last_target is not None and 0.0 < t - self._last_target[0] <= 0.05:
            vel = (device - self._last_target[1]) / (t - self._last_target[0])
        self._last_target = (t, device)
        if self.renderer.update_setpoint(t, device, vel):
            self._path.append(Point(x=float(device[0]), y=float(device[1]), z=float(device[2])))
        else:
            self._warn('order', '/skill/target not newer than the previous one; dropped')

    def _on_device_sample(self, stamp_ns: int, pos: np.ndarray) -> None:
        # an impossible pose is dropped by the renderer and must not enter the difference
        vel = self._velocity.on_pose(stamp_ns, pos) if plausible(pos, None) else np.zeros(3)
        if not self.renderer.update_device(stamp_ns * 1e-9, pos, vel):
            self._warn('pose', 'dropping /omni/pose with NaN, inf or an impossible value')

    # servo -----------------------------------------------------------------------------
    def _servo_tick(self, deadline: float) -> None:
        # Ramps and filters advance by the time that really passed, so skipped (late) ticks
        # cannot stretch the 20 ms ramp-out.
        poses = self._poses.take()
        for stamp_ns, position in poses:
            self._on_device_sample(stamp_ns, np.array(position))
        if poses:
            self.pose_ages.arrived()
        now = time.time()
        elapsed = min(max(now - self._last_tick_time, 0.0), _MAX_TICK_GAP_S)
        self._last_tick_time = now
        force = self.renderer.tick(now, elapsed if elapsed > 0.0 else self._dt)
        if self._force_rate.due(deadline):
            self._publish_force(force, computed_at=now)
            self.pose_ages.seen(self.renderer.device_age)

    def _publish_force(self, force: np.ndarray, computed_at: float | None = None) -> None:
        """Publish ``force``, stamped when it was computed (``computed_at``, time.time())."""
        stamp_ns = self.get_clock().now().nanoseconds
        if computed_at is not None:  # a thread preempted before it stamps must not date it later
            stamp_ns -= round(max(0.0, time.time() - computed_at) * 1e9)
        msg = self._force_out
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(f) for f in force)
        self.force_pub.publish(msg)

    def servo_summary(self) -> dict:
        """Servo timing summary (seconds) plus error and rejection counters."""
        summary = self.servo.stats.summary()
        summary.update(pose_age=_ages(self.pose_ages.stats.summary()),
                       errors=self.servo.errors, last_error=self.servo.last_error,
                       rejected_inputs=self.renderer.rejected_inputs,
                       stale_outages=self.renderer.stale_outages,
                       rejected_forces=self.renderer.safety.rejected,
                       passivity_energy=self.renderer.passivity.energy,
                       passivity_dissipated=self.renderer.passivity.dissipated,
                       timing_lag=self.renderer.timing.lag)
        return summary

    def _on_take_pose_age(self, request: Trigger.Request, response: Trigger.Response):
        ages = self.pose_ages.stats.take('take_pose_age')
        response.success = True
        response.message = json.dumps({'pose_age_ms': ros_util.age_summary_ms(ages)})
        return response

    def _publish_stats(self) -> None:
        summary = self.servo_summary()
        summary['window'] = self.servo.stats.take_window()
        summary['pose_age_window'] = _ages(self.pose_ages.stats.take_window())
        self.stats_pub.publish(String(data=json.dumps(summary)))
        if self.servo.errors:
            self._warn('servo', f'servo tick errors: {self.servo.errors} '
                                f'(last: {self.servo.last_error})')
        if summary['rejected_forces'] > self._rejected_forces:
            self._rejected_forces = summary['rejected_forces']
            self._warn('force', 'dropped non-finite field forces (total '
                                f'{self._rejected_forces}); published zero instead')

    def _publish_markers(self) -> None:
        if not self.marker_pub.get_subscription_count():
            return  # the path's 1500 points cost the 1 kHz servo its GIL for milliseconds
        stamp = self.get_clock().now().to_msg()
        path = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns='guidance', id=0)
        path.header.frame_id = 'omni'
        path.header.stamp = stamp
        path.scale.x = 0.001
        path.color.g, path.color.b, path.color.a = 0.6, 1.0, 1.0
        path.pose.orientation.w = 1.0
        path.points = list(self._path)
        arrow = Marker(type=Marker.ARROW, action=Marker.ADD, ns='guidance', id=1)
        arrow.header = path.header
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.002, 0.004, 0.004
        arrow.color.r, arrow.color.g, arrow.color.a = 1.0, 0.3, 1.0
        arrow.pose.orientation.w = 1.0
        tail = self.renderer.position
        head = tail + self.renderer.force * ARROW_SCALE
        arrow.points = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in (tail, head)]
        if len(path.points) < 2:
            path.action = Marker.DELETE
        self.marker_pub.publish(MarkerArray(markers=[path, arrow]))

    # shutdown --------------------------------------------------------------------------
    def shutdown(self) -> None:
        """Stop the servo, publish an explicit zero force and log the servo statistics."""
        self.servo.stop()
        for _ in range(3):
            self._publish_force(np.zeros(3))
        self.force_pub.wait_for_all_acked(Duration(seconds=0.5))
        self.get_logger().info(f'servo stats: {json.dumps(self.servo_summary())}')


def _ages(stats: dict) -> dict:
    """Keep the count and p50 / p99 / max (s) of a :class:`TickStats` summary of ages."""
    return {key: stats[key] for key in ('ticks', 'p50', 'p99', 'max')}


def _shutdown(node: Node) -> None:
    if isinstance(node, GuidanceNode):
        node.shutdown()


def main(args: list[str] | None = None) -> int:
    """Console script ``guidance_node``."""
    return ros_util.run_node(GuidanceNode, args, on_shutdown=_shutdown)


if __name__ == '__main__':
    sys.exit(main())
