"""Evaluation node: scores a bag, an .npz file or a live trajectory topic against an expert bag.

Service ~/evaluate (std_srvs/Trigger) reads its inputs from parameters at call time:
``expert_bag`` and ``candidate_bag`` (paths inside ``data_root``; bags or .npz files) and
``live``. With ``live`` true, the candidate is what arrived on ``trajectory_topic`` since the
last ~/clear (or since ``live`` was set). The node subscribes to that topic only while ``live``
is true: a 100 Hz stream costs its executor, and the stream's publisher, in every trial of a
run that never scores live. The response message is the JSON of
:func:`lcss_eval.metrics.score` plus sample counts; success=false carries the reason.
"""

from __future__ import annotations

import json

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_srvs.srv import Trigger

from haptic_teleop import ros_util
from haptic_teleop.paths import resolve_inside
from lcss_eval.live_buffer import SampleRing
from lcss_eval.metrics import RESAMPLE_MODES, score
from lcss_eval.trajectory_io import load_trajectory

#: Period of the executor wake-up that lets an idle node handle SIGINT promptly (s).
WAKE_PERIOD_S = 0.2


class EvaluatorNode(Node):
    """ROS shell around :func:`lcss_eval.metrics.score`."""

    def __init__(self) -> None:
        super().__init__('lcss_evaluator')
        ros_util.declare_str(self, 'data_root', '~/.ros/lcss_eval',
                             'Directory that expert_bag and candidate_bag must lie in.')
        ros_util.declare_str(self, 'expert_bag', '', 'Expert bag or .npz (inside data_root).')
        ros_util.declare_str(self, 'candidate_bag', '',
                             'Candidate bag or .npz (inside data_root).')
        ros_util.declare_str(self, 'pose_topic', '/arm/ee_pose',
                             'Pose topic read from the bags.')
        ros_util.declare_bool(self, 'live', False,
                              'Score the live trajectory topic instead of candidate_bag.')
        ros_util.declare_choice(self, 'resample', 'time', RESAMPLE_MODES,
                                'Resampling before scoring (see lcss_eval.metrics).')
        ros_util.declare_str(self, 'trajectory_topic', '/arm/ee_pose',
                             'Live PoseStamped topic scored when live is true (read when '
                             'live is set).')
        max_samples = ros_util.declare_int(self, 'live_max_samples', 60000, 100, 1000000,
                                           'Live samples kept (oldest dropped first).')
        self._live = SampleRing(max_samples)
        self._live_sub = None
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._listen(self.get_parameter('live').value)
        self.create_service(Trigger, '~/evaluate', self._on_evaluate)
        self.create_service(Trigger, '~/clear', self._on_clear)
        # run_node handles SIGINT in Python, which runs only when the executor wakes up:
        # without any timer an idle node would never notice the signal
        self.create_timer(WAKE_PERIOD_S, lambda: None)

    def _on_parameters_set(self, params) -> None:
        for param in params:
            if param.name == 'live':
                self._listen(bool(param.value))

    def _listen(self, live: bool) -> None:
        """Subscribe to ``trajectory_topic`` afresh as ``live`` turns on, unsubscribe as off."""
        if live and self._live_sub is None:
            self._live.clear()
            self._live_sub = self.create_subscription(
                PoseStamped, self.get_parameter('trajectory_topic').value, self._on_pose,
                ros_util.STREAM_QOS)
        elif not live and self._live_sub is not None:
            self.destroy_subscription(self._live_sub)
            self._live_sub = None

    def _on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if not ros_util.all_finite((p.x, p.y, p.z)):
            self.get_logger().warning('dropped a pose with NaN or inf', throttle_duration_sec=5)
            return
        self._live.append((stamp, p.x, p.y, p.z))  # ignored unless newer than the last

    def _on_clear(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        dropped = len(self._live)
        self._live.clear()
        response.success, response.message = True, json.dumps({'dropped': dropped})
        return response

    def _path(self, name: str):
        value = self.get_parameter(name).value
        if not value:
            raise ValueError(f'parameter {name} is empty')
        return resolve_inside(value, self.get_parameter('data_root').value)

    def _on_evaluate(self, request: Trigger.Request, response: Trigger.Response
                     ) -> Trigger.Response:
        try:
            topic = self.get_parameter('pose_topic').value
            expert = load_trajectory(self._path('expert_bag'), topic)
            if self.get_parameter('live').value:
                if len(self._live) < 2:
                    raise ValueError(f'only {len(self._live)} live samples received on '
                                     f'{self.get_parameter("trajectory_topic").value}')
                samples = self._live.samples()
                candidate = (samples[:, 0], samples[:, 1:])
            else:
                candidate = load_trajectory(self._path('candidate_bag'), topic)
            result = score(expert, candidate, self.get_parameter('resample').value)
        except Exception as error:  # bad paths, bags or data: answer and keep serving
            response.success, response.message = False, f'{type(error).__name__}: {error}'
            self.get_logger().warning(f'evaluate refused: {response.message}')
            return response
        result.update(n_expert=len(expert[0]), n_candidate=len(candidate[0]))
        response.success, response.message = True, json.dumps(result)
        self.get_logger().info(f'lcss_5={result["lcss_5"]:.3f} lcss_2_5={result["lcss_2_5"]:.3f}')
        return response


def main(args=None) -> int:
    """Console script ``lcss_evaluator_node``."""
    return ros_util.run_node(EvaluatorNode, args, short_slice=False)
