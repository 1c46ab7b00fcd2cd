"""lcss_evaluator_node as a real process: bag/npz scoring, live topic scoring, bad paths."""

import json
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from haptic_teleop.ros_util import STREAM_QOS
from lcss_eval.trajectory_io import save_npz


def letter(n=300, offset=0.0):
    t = np.linspace(0.0, 3.0, n)
    return t, np.column_stack([0.3 + 0.02 * np.sin(2 * t) + offset, 0.02 * np.cos(3 * t),
                               0.001 + 0 * t])


def set_params(ros_graph, **values):
    request = SetParameters.Request()
    request.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    response = ros_graph.call('/lcss_evaluator/set_parameters', SetParameters, request)
    assert all(r.successful for r in response.results)


@pytest.mark.ros
def test_evaluate_files_live_topic_and_bad_paths(ros_graph, tmp_path):
    save_npz(tmp_path / 'expert.npz', *letter())
    save_npz(tmp_path / 'cand.npz', *letter(offset=0.003))
    ros_graph.start('lcss_evaluator_node', params={
        'data_root': str(tmp_path), 'expert_bag': 'expert.npz', 'candidate_bag': 'cand.npz'})
    reply = ros_graph.call('/lcss_evaluator/evaluate', Trigger)
    assert reply.success, reply.message
    result = json.loads(reply.message)
    assert result['endpoint_error_m'] == pytest.approx(0.003)
    assert result['frechet'] == pytest.approx(0.003)
    assert result['n_expert'] == 300

    set_params(ros_graph, candidate_bag='../outside.npz')
    reply = ros_graph.call('/lcss_evaluator/evaluate', Trigger)
    assert not reply.success and 'outside the data root' in reply.message

    # live: stream the expert's own path on /arm/ee_pose, restamped on a 100 Hz clock; the
    # node listens only while live is set
    publisher = ros_graph.node.create_publisher(PoseStamped, '/arm/ee_pose', STREAM_QOS)
    time.sleep(2.0)  # time to discover a subscription, were there one
    assert publisher.get_subscription_count() == 0
    set_params(ros_graph, live=True)
    ros_graph.wait_until(lambda: publisher.get_subscription_count() > 0, 30, 'subscriber')
    assert ros_graph.call('/lcss_evaluator/clear', Trigger).success
    t, xyz = letter()
    base = ros_graph.node.get_clock().now().nanoseconds
    for ti, p in zip(t, xyz):
        msg = PoseStamped()
        stamp = base + int(ti * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.header.frame_id = 'arm_base'
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        publisher.publish(msg)
        time.sleep(0.005)  # a 10-deep reliable queue: pace like a 100-200 Hz stream
    reply = ros_graph.call('/lcss_evaluator/evaluate', Trigger)
    assert reply.success, reply.message
    live = json.loads(reply.message)
    assert live['n_candidate'] >= 295
    assert live['lcss_5'] > 0.97
    assert live['frechet'] < 5e-4
    set_params(ros_graph, live=False)
    ros_graph.wait_until(lambda: publisher.get_subscription_count() == 0, 30,
                         'the subscription to go when live is off')
    assert ros_graph.processes[0].alive()
