<?xml version="1.0"?>
<!--
  5-DoF tabletop writing arm: base yaw, shoulder pitch, elbow pitch, wrist pitch, wrist roll,
  and a pen tool whose tip frame `pen_tip` sits on the pen axis at the very tip.

  Frame of the model root (base_link) = arm_base: REP-103, x forward, y left, z up, origin at
  the arm base on the table top (table top z = 0, paper top z = 0.001).
  Kinematics (all lengths in m, joint origins along the parent link's z axis):
    base_yaw       z axis,   0.050 above base_link      (turret)
    shoulder_pitch y axis,   0.050 above base_yaw       (shoulder height 0.100 above the table)
    elbow_pitch    y axis,   0.220 along the upper arm  (L1)
    wrist_pitch    y axis,   0.200 along the forearm    (L2)
    wrist_roll     z axis,   0.040 along the wrist link
    pen_tip        fixed,    0.080 along the pen        (wrist pitch axis to tip L3 = 0.120)
  At zero joint angles the arm points straight up. The pen points down (writing pose) when
  shoulder + elbow + wrist pitch = pi. The tip frame is the pen link turned by pi about y, so
  in the writing pose its z axis points up out of the paper and at zero yaw/roll the tip frame
  is aligned with arm_base.
  Inertias are those of solid cylinders of the given mass, radius and length.
-->
<robot name="writing_arm">
  <material name="grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="orange"><color rgba="0.95 0.50 0.10 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.18 1"/></material>
  <material name="ink"><color rgba="0.05 0.10 0.55 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.025"/>
      <mass value="1.5"/>
      <inertia ixx="0.00125" ixy="0" ixz="0" iyy="0.00125" iyz="0" izz="0.001875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.05" length="0.05"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.05" length="0.05"/></geometry>
    </collision>
  </link>

  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="6.0" velocity="2.5"/>
    <dynamics damping="0.01" friction="0.0"/>
  </joint>

  <link name="turret">
    <inertial>
      <origin xyz="0 0 0.025"/>
      <mass value="0.5"/>
      <inertia ixx="0.000304" ixy="0" ixz="0" iyy="0.000304" iyz="0" izz="0.0004"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.04" length="0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.04" length="0.05"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_pitch" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.571" upper="1.920" effort="10.0" velocity="2.0"/>
    <dynamics damping="0.01" friction="0.0"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 0.11"/>
      <mass value="0.40"/>
      <inertia ixx="0.0016533" ixy="0" ixz="0" iyy="0.0016533" iyz="0" izz="0.00008"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.11"/>
      <geometry><cylinder radius="0.02" length="0.22"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.11"/>
      <geometry><cylinder radius="0.02" length="0.18"/></geometry>
    </collision>
  </link>

  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 0.22" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.350" upper="2.618" effort="6.0" velocity="2.5"/>
    <dynamics damping="0.01" friction="0.0"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0 0 0.10"/>
      <mass value="0.30"/>
      <inertia ixx="0.0010243" ixy="0" ixz="0" iyy="0.0010243" iyz="0" izz="0.0000486"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10"/>
      <geometry><cylinder radius="0.018" length="0.20"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.10"/>
      <geometry><cylinder radius="0.018" length="0.16"/></geometry>
    </collision>
  </link>

  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.920" upper="2.269" effort="3.0" velocity="3.0"/>
    <dynamics damping="0.005" friction="0.0"/>
  </joint>

  <link name="wrist">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.12"/>
      <inertia ixx="0.0000228" ixy="0" ixz="0" iyy="0.0000228" iyz="0" izz="0.0000135"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02"/>
      <geometry><cylinder radius="0.015" length="0.04"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="wrist_roll" type="revolute">
    <parent link="wrist"/>
    <child link="pen"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.054" upper="3.054" effort="1.0" velocity="3.0"/>
    <dynamics damping="0.002" friction="0.0"/>
  </joint>

  <link name="pen">
    <inertial>
      <origin xyz="0 0 0.04"/>
      <mass value="0.02"/>
      <inertia ixx="0.0000108" ixy="0" ixz="0" iyy="0.0000108" iyz="0" izz="0.00000025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.037"/>
      <geometry><cylinder radius="0.005" length="0.074"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.077"/>
      <geometry><cylinder radius="0.0015" length="0.006"/></geometry>
      <material name="ink"/>
    </visual>
    <!-- Only the ball point collides: a 1.5 mm sphere touching the tip from inside. -->
    <collision>
      <origin xyz="0 0 0.0785"/>
      <geometry><sphere radius="0.0015"/></geometry>
    </collision>
  </link>

  <joint name="pen_tip_joint" type="fixed">
    <parent link="pen"/>
    <child link="pen_tip"/>
    <origin xyz="0 0 0.08" rpy="0 3.14159265358979 0"/>
  </joint>

  <link name="pen_tip">
    <inertial>
      <mass value="0.0001"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
  </link>
</robot>
