rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 7269553168
  files:
  - duration:
      nanoseconds: 1998579010
    message_count: 1527
    path: expert_ML_2_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797073735649370171
  - duration:
      nanoseconds: 1999352762
    message_count: 1601
    path: expert_ML_2_1.mcap
    starting_time:
      nanoseconds_since_epoch: 1797073737651932213
  - duration:
      nanoseconds: 1998536140
    message_count: 1592
    path: expert_ML_2_2.mcap
    starting_time:
      nanoseconds_since_epoch: 1797073739652643353
  - duration:
      nanoseconds: 1266232370
    message_count: 954
    path: expert_ML_2_3.mcap
    starting_time:
      nanoseconds_since_epoch: 1797073741652690969
  message_count: 5674
  relative_file_paths:
  - expert_ML_2_0.mcap
  - expert_ML_2_1.mcap
  - expert_ML_2_2.mcap
  - expert_ML_2_3.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797073735649370171
  storage_identifier: mcap
  topics_with_message_count:
  - topic_metadata:
      name: /omni/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
    message_count: 700
  - topic_metadata:
      name: /omni/twist
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 700
  - topic_metadata:
      name: /omni/pen_down
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Bool
      type_description_hash: RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9
    message_count: 700
  - topic_metadata:
      name: /arm/ee_pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
    message_count: 713
  - topic_metadata:
      name: /arm/ee_twist
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 713
  - topic_metadata:
      name: /arm/joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 713
  - topic_metadata:
      name: /arm/pen_contact
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Bool
      type_description_hash: RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9
    message_count: 713
  - topic_metadata:
      name: /arm/cmd_vel
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 722
  version: 9
