omni_device:
  ros__parameters:
    hand: expert            # expert | novice | none | relay
    glyph: '3'
    seed: 1
    publish_rate: 100.0     # Hz
    sim_rate: 1000.0        # Hz, stylus integration
    box_half_x: 0.080       # m
    box_half_y: 0.060
    box_half_z: 0.035
    mass: 0.05              # kg
    damping: 0.3            # N s/m
    force_limit: 3.3        # N
    start_at_glyph: true
    writing_surface: false  # virtual paper: the stylus stays at or above z = 0
    learning_rate: 0.0      # novice: plan moves this fraction toward a guided trial's path
    relay_topic: /phantom/pose
