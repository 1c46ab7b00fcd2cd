rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 3875467227
  files:
  - duration:
      nanoseconds: 1999521478
    message_count: 1461
    path: expert_b_1_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797073662726906685
  - duration:
      nanoseconds: 1874448871
    message_count: 1503
    path: expert_b_1_1.mcap
    starting_time:
      nanoseconds_since_epoch: 1797073664727925041
  message_count: 2964
  relative_file_paths:
  - expert_b_1_0.mcap
  - expert_b_1_1.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797073662726906685
  storage_identifier: mcap
  topics_with_message_count:
  - topic_metadata:
      name: /omni/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
    message_count: 377
  - topic_metadata:
      name: /omni/twist
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 377
  - topic_metadata:
      name: /omni/pen_down
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Bool
      type_description_hash: RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9
    message_count: 377
  - topic_metadata:
      name: /arm/ee_pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
    message_count: 364
  - topic_metadata:
      name: /arm/ee_twist
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 364
  - topic_metadata:
      name: /arm/joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 364
  - topic_metadata:
      name: /arm/pen_contact
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Bool
      type_description_hash: RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9
    message_count: 364
  - topic_metadata:
      name: /arm/cmd_vel
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 377
  version: 9
