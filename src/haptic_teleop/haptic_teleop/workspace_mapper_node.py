"""Teleoperation mapper: the hand's device motion becomes an arm Cartesian velocity command.

For every fresh /omni/pose the node maps the device position (optionally predicted ``lead_s``
ahead with /omni/twist) into the arm's frame and publishes on /arm/cmd_vel
``v = map(v_device) + kp * (map(p_device) - p_ee)`` with its norm clamped to ``max_speed``,
stamped now. Poses with NaN are dropped, out-of-box poses clamped (both with a warning). When
the device pose is stale (older than 100 ms) nothing is published, so the arm halts; without
a fresh /arm/ee_pose only the feed-forward term is sent. ``enabled: false`` leaves
/arm/cmd_vel to another commander (the skill learner) and unsubscribes from the device and
arm streams, which would cost a fifth of a core at a 500 Hz device rate for nothing.
"""

from __future__ import annotations

from geometry_msgs.msg import PoseStamped, TwistStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from haptic_teleop import ros_util
from haptic_teleop.paths import resolve_inside
from haptic_teleop.ros_msgs import linear_of, position_of, twist_msg
from haptic_teleop.workspace import (
    WorkspaceMap,
    default_config_path,
    default_map,
    teleop_command,
)


class WorkspaceMapperNode(Node):
    """Maps /omni/pose (+ /omni/twist) and /arm/ee_pose to /arm/cmd_vel."""

    def __init__(self) -> None:
        super().__init__('workspace_mapper')
        config_root = ros_util.declare_str(
            self, 'config_root', str(default_config_path().parent),
            'Directory that workspace_config must lie in.')
        config = ros_util.declare_str(
            self, 'workspace_config', '',
            'Workspace map YAML relative to config_root (empty: the shipped one).')
        self.wmap = (WorkspaceMap.from_yaml(resolve_inside(config, config_root)) if config
                     else default_map())
        self.enabled = ros_util.declare_bool(self, 'enabled', True,
                                             'Publish /arm/cmd_vel (false: leave it to others).')
        self.kp = ros_util.declare_float(self, 'kp', 20.0, 0.0, 200.0,
                                         'Position gain (1/s).')
        self.lead_s = ros_util.declare_float(
            self, 'lead_s', 0.005, 0.0, 0.1, 'Predict the device target this far ahead (s).')
        self.max_speed = ros_util.declare_float(self, 'max_speed', 0.5, 0.01, 2.0,
                                                'Command speed limit (m/s).')
        self.add_on_set_parameters_callback(self._on_parameters)
        self.device_vel = np.zeros(3)
        self.twist_stamp = None
        self.ee_pos: np.ndarray | None = None
        self.ee_stamp = None
        self.device_stamp = None
        self.streaming = False
        self.cmd_pub = self.create_publisher(TwistStamped, '/arm/cmd_vel', ros_util.STREAM_QOS)
        self.streams: list = []
        self._listen(self.enabled)
        self.add_post_set_parameters_callback(self._after_parameters)
        self.create_timer(0.1, self._watch_device)
        self.get_logger().info(
            f'map scale {self.wmap.scale.tolist()} offset {self.wmap.offset.tolist()}, '
            f'kp {self.kp}, lead {self.lead_s} s, enabled {self.enabled}')

    def _on_parameters(self, params) -> SetParametersResult:
        for param in params:
            if param.name in ('enabled', 'kp', 'lead_s', 'max_speed'):
                setattr(self, param.name, param.value)
            elif param.name == 'workspace_config':
                return SetParametersResult(successful=False,
                                           reason='workspace_config is fixed at start-up')
        return SetParametersResult(successful=True)

    def _after_parameters(self, params) -> None:
        if any(param.name == 'enabled' for param in params):
            self._listen(self.enabled)

    def _listen(self, enabled: bool) -> None:
        """Subscribe to the device and arm streams while enabled, else unsubscribe."""
        if enabled and not self.streams:
            self.streams = [
                self.create_subscription(PoseStamped, '/omni/pose', self._on_device_pose,
                                         ros_util.STREAM_QOS),
                self.create_subscription(TwistStamped, '/omni/twist', self._on_device_twist,
                                         ros_util.STREAM_QOS),
                self.create_subscription(PoseStamped, '/arm/ee_pose', self._on_ee_pose,
                                         ros_util.STREAM_QOS)]
        elif not enabled and self.streams:
            for subscription in self.streams:
                self.destroy_subscription(subscription)
            self.streams = []
            self.device_stamp, self.streaming = None, False
            self.get_logger().info('disabled: /arm/cmd_vel is left to other commanders')

    def _watch_device(self) -> None:
        """Log when the device stream starts or goes stale (commands stop with it)."""
        fresh = self.device_stamp is not None and not ros_util.is_stale(self, self.device_stamp)
        if fresh != self.streaming:
            self.streaming = fresh
            self.get_logger().info('device stream fresh: commanding the arm' if fresh else
                                   'device pose stale: no commands (the arm halts)')

    def _on_device_twist(self, msg: TwistStamped) -> None:
        vel = linear_of(msg)
        if np.all(np.isfinite(vel)):
            self.device_vel = vel
            self.twist_stamp = msg.header.stamp

    def _on_ee_pose(self, msg: PoseStamped) -> None:
        pos = position_of(msg)
        if np.all(np.isfinite(pos)):
            self.ee_pos = pos
            self.ee_stamp = msg.header.stamp

    def _on_device_pose(self, msg: PoseStamped) -> None:
        if not self.enabled or ros_util.is_stale(self, msg.header.stamp):
            return
        pos = position_of(msg)
        self.device_stamp = msg.header.stamp
        if not np.all(np.isfinite(pos)):
            self.get_logger().warning('dropping /omni/pose with NaN or inf',
                                      throttle_duration_sec=1.0)
            return
        if not self.wmap.in_device_box(pos, tol=1e-6):
            self.get_logger().warning(
                f'/omni/pose {np.round(pos, 4).tolist()} is outside the device box; clamped',
                throttle_duration_sec=1.0)
        fresh_twist = self.twist_stamp is not None and not ros_util.is_stale(
            self, self.twist_stamp)
        vel = self.device_vel if fresh_twist else np.zeros(3)
        fresh_ee = self.ee_stamp is not None and not ros_util.is_stale(self, self.ee_stamp)
        if not fresh_ee:
            self.get_logger().warning('no fresh /arm/ee_pose: feed-forward only',
                                      throttle_duration_sec=2.0)
        command = teleop_command(self.wmap, self.wmap.clamp_device(pos), vel,
                                 self.ee_pos if fresh_ee else None, self.kp, self.lead_s,
                                 self.max_speed)
        self.cmd_pub.publish(twist_msg(self.get_clock().now().to_msg(), 'arm_base', command))


def main(args=None) -> int:
    """Console script ``workspace_mapper_node``."""
    return ros_util.run_node(WorkspaceMapperNode, args)
