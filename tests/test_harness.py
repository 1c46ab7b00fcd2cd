"""The test harness isolates runs: each live pytest process holds its own ROS domain."""

import os
import subprocess
import sys

from tests.ros_harness import ros_value


def test_this_run_holds_a_locked_domain_another_process_cannot_take() -> None:
    mine = int(os.environ['ROS_DOMAIN_ID'])
    assert 1 <= mine <= 100
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    code = (
        'import os, tests.ros_harness as h; '
        'print(h.claim_domain_id())'
    )
    other = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                           check=True, cwd=os.path.dirname(os.path.dirname(__file__)))
    assert int(other.stdout) != mine


def test_parameter_values_render_as_ros_yaml() -> None:
    assert ros_value(True) == 'true'
    assert ros_value(0.5) == '0.5'
    assert ros_value(['a', "b'c"]) == "['a', 'b''c']"
    assert ros_value([1.0, 2.0]) == '[1.0, 2.0]'
