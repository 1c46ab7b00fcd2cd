# Parameters of guidance_node (ranges are enforced; out-of-range values are refused).
guidance:
  ros__parameters:
    mode: active              # active | passive | off
    stiffness: 300.0          # N/m, 0..1000 (Omni: >= 1.02 N/mm, weakest axis)
    damping: 2.0              # N s/m, 0..10
    deadband: 0.0             # m, 0..0.01
    centring_stiffness: 40.0  # N/m (passive mode)
    centring_damping: 0.5     # N s/m (passive mode)
    centring_lag: 0.15        # s (passive mode)
    force_limit: 3.3          # N peak, <= 3.3 (Omni)
    continuous_limit: 0.0     # N RMS (thermal model), 0 = off; Omni continuous 0.88
    thermal_tau: 10.0         # s
    ramp_in: 0.3              # s
    ramp_out: 0.015           # s, <= 0.02 (zero force within 20 ms of stale inputs)
    stale_timeout: 0.1        # s
    max_extrapolation: 0.02   # s, the setpoint path past its last setpoint
    pose_extrapolation: 0.02  # s, the device pose over its age (the novice study: 0)
    interpolation_delay: 0.01 # s
    timing_gain: 0.0          # 1/s, 0..50; 0 = time-indexed centre (the paper's)
    max_lag: 0.0              # s, 0..0.1: longest wait of the centre behind the skill stream
    integral_gain: 0.0        # N/(m s), 0..10000: leaky integral of the error c - x; 0 = off
    integral_leak: 0.5        # s, 0.05..5 (DC stiffness: stiffness + integral_gain * leak)
    integral_limit: 1.5       # N, 0..3.3
    passivity: true
    max_damping: 5.0          # N s/m
    servo_rate: 1000.0        # Hz
    publish_rate: 250.0       # Hz (/omni/force)
    marker_rate: 10.0         # Hz
    servo_spin: 0.0           # s
    servo_priority: 0         # SCHED_FIFO priority of the servo thread, 0 = normal
    workspace_config: workspace.yaml
