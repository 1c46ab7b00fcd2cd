"""Root pytest configuration: every test run gets its own ROS domain (see tests/ros_harness)."""

pytest_plugins = ['tests.ros_harness']
