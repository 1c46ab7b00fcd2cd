<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>skill_learner</name>
  <version>0.1.0</version>
  <description>NN and epsilon-SVR skill learners trained from recorded bags, with a 100 Hz command stream.</description>
  <maintainer email="skill-transfer@example.org">Skill Transfer Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>haptic_teleop</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-joblib</exec_depend>
  <exec_depend>python3-torch-pip</exec_depend>
  <exec_depend>python3-libsvm-official-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
