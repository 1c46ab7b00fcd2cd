<?xml version="1.0" encoding="UTF-8"?>
<!--
  SROS2 access-control policy of the skill-transfer graph (sros2 policy format 0.2.0).
  One enclave per node executable, /skill_transfer/<executable>; one profile per node
  (default node names, root namespace). Topics and services are the ones the nodes
  create (docs/CONTRACT.md and the node modules). Everything not allowed here is
  denied by DDS security. Generate the signed permissions with
    ros2 security generate_artifacts -k $ROS_SECURITY_KEYSTORE -p docs/sros2_policy.xml
  (see docs/SECURITY.md). NOT exercised on the development machines: no sros2 there.
  Every profile also gets what every rclpy node needs: /rosout, /parameter_events and
  its own parameter and type-description services.
-->
<policy version="0.2.0">
  <enclaves>
    <!-- PyBullet arm (or the real arm driver in its place): the only reader of /arm/cmd_vel. -->
    <enclave path="/skill_transfer/arm_sim_node">
      <profiles>
        <profile ns="/" node="arm_sim">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/arm/joint_states</topic>
            <topic>/arm/ee_pose</topic>
            <topic>/arm/ee_twist</topic>
            <topic>/arm/pen_contact</topic>
            <topic>/arm/ink</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/arm/cmd_vel</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/reset</service>
            <service>~/save_ink</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- Haptic device (simulated, or relaying /phantom/pose of a real driver). -->
    <enclave path="/skill_transfer/omni_device_node">
      <profiles>
        <profile ns="/" node="omni_device">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/omni/pose</topic>
            <topic>/omni/twist</topic>
            <topic>/omni/pen_down</topic>
            <topic>/omni/state</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/omni/force</topic>
            <topic>/phantom/pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/start</service>
            <service>~/stop</service>
            <service>~/forget</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- Teleoperation: device motion -> arm command. -->
    <enclave path="/skill_transfer/workspace_mapper_node">
      <profiles>
        <profile ns="/" node="workspace_mapper">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/arm/cmd_vel</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/omni/pose</topic>
            <topic>/omni/twist</topic>
            <topic>/arm/ee_pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- The only writer of /omni/force (the force on the trainee's hand). -->
    <enclave path="/skill_transfer/guidance_node">
      <profiles>
        <profile ns="/" node="guidance">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/omni/force</topic>
            <topic>/guidance/servo_stats</topic>
            <topic>/guidance/markers</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/skill/target</topic>
            <topic>/arm/cmd_vel</topic>
            <topic>/omni/pose</topic>
            <topic>/omni/twist</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/take_pose_age</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- Learner: second writer of /arm/cmd_vel (skill mode). -->
    <enclave path="/skill_transfer/skill_learner_node">
      <profiles>
        <profile ns="/" node="skill_learner">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/arm/cmd_vel</topic>
            <topic>/skill/target</topic>
            <topic>/skill/state</topic>
            <topic>/skill/progress</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/arm/ee_pose</topic>
            <topic>/arm/ee_twist</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/train</service>
            <service>~/load</service>
            <service>~/start</service>
            <service>~/stop</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- Records; publishes nothing. -->
    <enclave path="/skill_transfer/bag_recorder_node">
      <profiles>
        <profile ns="/" node="bag_recorder">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/omni/pose</topic>
            <topic>/omni/twist</topic>
            <topic>/omni/pen_down</topic>
            <topic>/omni/force</topic>
            <topic>/omni/state</topic>
            <topic>/arm/cmd_vel</topic>
            <topic>/arm/ee_pose</topic>
            <topic>/arm/ee_twist</topic>
            <topic>/arm/joint_states</topic>
            <topic>/arm/pen_contact</topic>
            <topic>/skill/target</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/start</service>
            <service>~/stop</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- Replays demos as device input only: it may NOT publish /arm/cmd_vel, /omni/force or the arm status (play a recorded command stream only into /expert/* via remap). -->
    <enclave path="/skill_transfer/bag_player_node">
      <profiles>
        <profile ns="/" node="bag_player">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/omni/pose</topic>
            <topic>/omni/twist</topic>
            <topic>/omni/pen_down</topic>
            <topic>/bag_player/state</topic>
            <topic>/expert/*</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/play</service>
            <service>~/stop</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- Scores trajectories; publishes nothing. -->
    <enclave path="/skill_transfer/lcss_evaluator_node">
      <profiles>
        <profile ns="/" node="lcss_evaluator">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/arm/ee_pose</topic>
            <topic>/skill/target</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/evaluate</service>
            <service>~/clear</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- Operator console / experiment runner: calls services, watches state; no commands. -->
    <enclave path="/skill_transfer/skill_experiment">
      <profiles>
        <profile ns="/" node="skill_experiment">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/skill/state</topic>
            <topic>/skill/progress</topic>
            <topic>/bag_player/state</topic>
            <topic>/omni/state</topic>
            <topic>/arm/ee_pose</topic>
            <topic>/arm/ee_twist</topic>
            <topic>/arm/pen_contact</topic>
            <topic>/arm/ink</topic>
            <topic>/omni/pose</topic>
            <topic>/omni/force</topic>
            <topic>/skill/target</topic>
            <topic>/guidance/markers</topic>
            <topic>/guidance/servo_stats</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <services request="ALLOW">
            <service>/arm_sim/reset</service>
            <service>/arm_sim/save_ink</service>
            <service>/omni_device/start</service>
            <service>/omni_device/stop</service>
            <service>/omni_device/forget</service>
            <service>/guidance/take_pose_age</service>
            <service>/bag_recorder/start</service>
            <service>/bag_recorder/stop</service>
            <service>/bag_player/play</service>
            <service>/bag_player/stop</service>
            <service>/skill_learner/train</service>
            <service>/skill_learner/load</service>
            <service>/skill_learner/start</service>
            <service>/skill_learner/stop</service>
            <service>/lcss_evaluator/evaluate</service>
            <service>/lcss_evaluator/clear</service>
            <service>/arm_sim/get_parameters</service>
            <service>/arm_sim/set_parameters</service>
            <service>/arm_sim/list_parameters</service>
            <service>/arm_sim/describe_parameters</service>
            <service>/omni_device/get_parameters</service>
            <service>/omni_device/set_parameters</service>
            <service>/omni_device/list_parameters</service>
            <service>/omni_device/describe_parameters</service>
            <service>/workspace_mapper/get_parameters</service>
            <service>/workspace_mapper/set_parameters</service>
            <service>/workspace_mapper/list_parameters</service>
            <service>/workspace_mapper/describe_parameters</service>
            <service>/guidance/get_parameters</service>
            <service>/guidance/set_parameters</service>
            <service>/guidance/list_parameters</service>
            <service>/guidance/describe_parameters</service>
            <service>/skill_learner/get_parameters</service>
            <service>/skill_learner/set_parameters</service>
            <service>/skill_learner/list_parameters</service>
            <service>/skill_learner/describe_parameters</service>
            <service>/bag_recorder/get_parameters</service>
            <service>/bag_recorder/set_parameters</service>
            <service>/bag_recorder/list_parameters</service>
            <service>/bag_recorder/describe_parameters</service>
            <service>/bag_player/get_parameters</service>
            <service>/bag_player/set_parameters</service>
            <service>/bag_player/list_parameters</service>
            <service>/bag_player/describe_parameters</service>
            <service>/lcss_evaluator/get_parameters</service>
            <service>/lcss_evaluator/set_parameters</service>
            <service>/lcss_evaluator/list_parameters</service>
            <service>/lcss_evaluator/describe_parameters</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
