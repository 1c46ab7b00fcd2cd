# Device (omni frame) -> robot (arm_base frame) workspace map: robot = scale * device + offset.
# Per-axis, no rotation. The device pen-down plane z = 0 maps to the paper surface z = 0.001.
workspace_map:
  scale: [1.0, 1.0, 1.0]
  offset: [0.30, 0.0, 0.001]
  # Device workspace box (m): the simulated Phantom Omni's reachable region.
  device_min: [-0.080, -0.060, -0.035]
  device_max: [0.080, 0.060, 0.035]
