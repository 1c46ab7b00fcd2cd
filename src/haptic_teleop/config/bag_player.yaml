bag_player:
  ros__parameters:
    data_root: bags
    bag_path: expert_3_1
    rate: 1.0
    loop: false
    restamp: true
    topics: ['']            # [''] plays every topic
    remap: ['']             # e.g. ['/arm/ee_pose:=/expert/ee_pose']
    wait_for_subscribers_s: 1.0
