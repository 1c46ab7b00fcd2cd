skill_learner:
  ros__parameters:
    learner: svr            # nn | svr
    use_time: true          # normalised timestep input
    bag_paths: ['expert_3_1']
    skill: '3'
    search: fast            # fast | exhaustive (SVR)
    kernel: rbf             # rbf | linear (SVR)
    model_root: models
    data_root: bags
    n_jobs: 2
    nn_threads: 1
    seed: 0
    lead_compensation: true   # Smith predictor over the commands in flight
    previous_velocity: command  # command | measured (V_prev input)
    lead_in: 0.0            # s the stream holds the start before the skill moves
    lead_out: 0.0           # s the stream holds the end after the skill moved
    stale_timeout: 0.1
