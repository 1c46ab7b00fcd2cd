"""Cross-package DDS test: the expert's hand drives the arm through the workspace mapper.

omni_device_node (haptic_teleop) -> /omni/pose -> workspace_mapper_node (haptic_teleop)
-> /arm/cmd_vel -> arm_sim_node (arm_sim) -> /arm/ee_pose, each a separate process.
"""

import json

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from haptic_teleop.workspace import default_map

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stamped_xyz(messages: list) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in messages])
    xyz = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                    for m in messages])
    return t, xyz


@pytest.mark.ros
def test_arm_writes_what_the_expert_hand_writes(ros_graph) -> None:
    ros_graph.start('arm_sim_node')
    ros_graph.start('workspace_mapper_node')
    ros_graph.start('omni_device_node', {'hand': 'expert', 'glyph': '3', 'seed': 1})
    for topic in ('/omni/pose', '/arm/ee_pose', '/arm/cmd_vel'):
        ros_graph.wait_for_topic(topic, timeout=60)
    states = ros_graph.subscribe('/omni/state', String, LATCHED)
    device = ros_graph.subscribe('/omni/pose', PoseStamped)
    arm = ros_graph.subscribe('/arm/ee_pose', PoseStamped)
    ros_graph.wait_until(lambda: len(arm) > 50, 30, 'arm status')
    reply = ros_graph.call('/omni_device/start', Trigger)
    assert reply.success, reply.message
    duration = json.loads(reply.message)['duration']
    ros_graph.wait_until(lambda: states and json.loads(states[-1].data)['state'] == 'done',
                         duration + 30, 'the hand to finish writing')

    t_dev, p_dev = stamped_xyz(list(device))
    t_arm, p_arm = stamped_xyz(list(arm))
    target = default_map().to_robot(p_dev)
    writing = (t_arm > t_dev[0] + 0.5) & (t_arm < t_dev[-1] - 0.2)
    # the arm lags the hand by about one control period; compare against the target 20 ms
    # earlier and require the '3' to have been written at the mapped place and size
    lagged = np.column_stack([np.interp(t_arm[writing] - 0.02, t_dev, target[:, k])
                              for k in range(3)])
    error = np.linalg.norm(p_arm[writing] - lagged, axis=1)
    assert np.ptp(p_arm[writing][:, 1]) > 0.03, 'the arm did not write a letter-sized path'
    # tracking bounds proper (RMS <= 1 mm) are measured by scripts/bench_teleop.py; here the
    # graph must carry the hand's motion to the pen, also on a loaded machine
    assert np.median(error) < 0.002, f'median tracking error {np.median(error) * 1e3:.2f} mm'
    assert np.percentile(error, 75) < 0.004
    assert p_arm[:, 2].min() > 0.0009  # the pen never goes through the paper
