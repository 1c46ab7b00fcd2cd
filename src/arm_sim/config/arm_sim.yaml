# Parameters of arm_sim_node (defaults). Load with: arm_sim_node --ros-args --params-file <this>
arm_sim:
  ros__parameters:
    rate: 100.0                 # Hz, status and command tick (50..500)
    gui: false                  # PyBullet GUI (needs a display)
    max_speed: 0.25             # m/s, Cartesian pen speed clamp (0.01..1.0)
    reject_speed: 2.0           # m/s, faster commands are invalid: warn and halt (0.05..100)
    dls_damping: 0.02           # maximum DLS damping near singularities (0..0.2)
    stale_timeout: 0.1          # s, no command older than this is executed (0.03..1.0)
    contact_tolerance: 0.0005   # m, pen-paper distance that counts as contact (0..0.005)
    ink_rate: 2.0               # Hz, /arm/ink marker updates (0.1..10)
    data_root: '~/.ros/arm_sim' # ~/save_ink writes only below this directory
    ink_path: 'ink.npy'         # relative to data_root
    # base_yaw, shoulder_pitch, elbow_pitch, wrist_pitch, wrist_roll (rad):
    # pen vertical, tip at (0.30, 0.0, 0.02) in arm_base
    home_joint_positions: [0.0, 0.716918, 1.534425, 0.89025, 0.0]
