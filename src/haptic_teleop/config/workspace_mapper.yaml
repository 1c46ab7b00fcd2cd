workspace_mapper:
  ros__parameters:
    workspace_config: ''    # empty: config/workspace.yaml shipped with haptic_teleop
    enabled: true
    kp: 20.0                # 1/s
    lead_s: 0.005           # s, predicts the hand over the loop latency
    max_speed: 0.5          # m/s
