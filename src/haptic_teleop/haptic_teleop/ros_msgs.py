"""Conversions between numpy vectors and the geometry messages the teleop nodes exchange."""

from __future__ import annotations

import importlib
import json

from geometry_msgs.msg import PoseStamped, TwistStamped
import numpy as np
from std_msgs.msg import String


def pose_msg(stamp, frame_id: str, position: np.ndarray) -> PoseStamped:
    """Build a PoseStamped at ``position`` with identity orientation."""
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
    msg.pose.orientation.w = 1.0
    return msg


def twist_msg(stamp, frame_id: str, linear: np.ndarray) -> TwistStamped:
    """Build a TwistStamped with linear velocity ``linear`` and no rotation."""
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in linear)
    return msg


def position_of(msg: PoseStamped) -> np.ndarray:
    """Position of a PoseStamped as an array (3,)."""
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])


def linear_of(msg: TwistStamped) -> np.ndarray:
    """Linear velocity of a TwistStamped as an array (3,)."""
    v = msg.twist.linear
    return np.array([v.x, v.y, v.z])


def json_msg(payload: dict) -> String:
    """Wrap ``payload`` as JSON in a std_msgs/String."""
    return String(data=json.dumps(payload, sort_keys=True))


def message_class(msgtype: str) -> type:
    """Import the rclpy class of a ROS type name such as ``geometry_msgs/msg/PoseStamped``."""
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        raise ValueError(f'not a ROS message type name: {msgtype!r}')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError) as error:
        raise ValueError(f'message type {msgtype!r} is not installed') from error
