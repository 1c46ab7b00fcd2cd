bag_recorder:
  ros__parameters:
    topics: [/omni/pose, /omni/twist, /omni/pen_down, /arm/ee_pose, /arm/ee_twist,
             /arm/joint_states, /arm/pen_contact, /arm/cmd_vel]
    data_root: bags
    bag_path: ''
    segment_s: 2.0
