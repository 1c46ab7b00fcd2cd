lcss_evaluator:
  ros__parameters:
    data_root: ~/.ros/lcss_eval
    expert_bag: ''
    candidate_bag: ''
    pose_topic: /arm/ee_pose
    live: false
    resample: time
    trajectory_topic: /arm/ee_pose
    live_max_samples: 60000
